//! Unit tests of the VAE-UNet: shapes, size, KL, persistence, learning, VGG loading.
use super::*;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("hetpatrol-vae-{}-{name}", std::process::id()))
}

/// libtorch's random generator is global: tests that draw from it hold this lock, so a
/// seeded draw is not interleaved with another test's.
static RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn setup() -> std::sync::MutexGuard<'static, ()> {
    let guard = RNG
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    // Keep libtorch to one thread (2-core machines run tests side by side).
    tch::set_num_threads(1);
    tch::manual_seed(42);
    guard
}

#[test]
fn parameter_count_at_scale_2_is_the_thesis_network() {
    let _rng = setup();
    let n = Network::new(&ModelConfig::new(2).expect("valid"), Device::Cpu);
    // Reference notes §11.2: UNet 7,762,753 + prior 101,664 + posterior 101,952.
    assert_eq!(trainable_parameters(&n.vs), 7_966_369);
}

#[test]
fn shapes_on_odd_grids_and_land_is_zero() {
    let _rng = setup();
    let n = Network::new(&ModelConfig::new(16).expect("valid"), Device::Cpu);
    for (h, w) in [(57, 60), (109, 45), (31, 17)] {
        let obs = Tensor::rand([2, 2, h, w], (Kind::Float, Device::Cpu));
        let mask = Tensor::ones([1, 1, h, w], (Kind::Float, Device::Cpu));
        let _ = mask.narrow(3, 0, 1).fill_(0.0);
        let gt = Tensor::rand([2, 1, h, w], (Kind::Float, Device::Cpu));
        let out = n.net.forward_t(&obs, Some(&gt), &mask, true);
        assert_eq!(out.prediction.size(), [2, 1, h, w]);
        assert_eq!(out.prior.mu.size(), [2, 4]);
        let im = n.net.imagine(&obs, &mask, 10);
        assert_eq!(im.mean.size(), [2, 1, h, w]);
        assert_eq!(im.std.size(), [2, 1, h, w]);
        assert_eq!(im.mean.narrow(3, 0, 1).abs().max().double_value(&[]), 0.0);
        let (lo, hi) = (
            im.mean.min().double_value(&[]),
            im.mean.max().double_value(&[]),
        );
        assert!((0.0..=1.0).contains(&lo) && hi <= 1.0 && hi > 0.0);
        assert!(im.std.min().double_value(&[]) >= 0.0);
    }
}

#[test]
fn scales_must_divide_64() {
    assert!(ModelConfig::new(3).is_err());
    assert!(ModelConfig::new(0).is_err());
    assert_eq!(ModelConfig::new(8).expect("valid").base(), 8);
}

#[test]
fn kl_matches_a_hand_computed_value() {
    // q = N(1, σ²=e^0.5), p = N(0, σ²=e^-0.5) in channel 0; identical in channel 1.
    // KL = ½(log σp² − log σq² + (σq² + (μq−μp)²)/σp² − 1)
    //    = ½(−0.5 − 0.5 + (e^0.5 + 1)·e^0.5 − 1) = ½(e + e^0.5 − 2) ≈ 1.1835;
    // the mean over the two channels is half that.
    let q = Gaussian {
        mu: Tensor::from_slice(&[1.0f32, 0.3]).view([1, 2]),
        logvar: Tensor::from_slice(&[0.5f32, 0.2]).view([1, 2]),
    };
    let p = Gaussian {
        mu: Tensor::from_slice(&[0.0f32, 0.3]).view([1, 2]),
        logvar: Tensor::from_slice(&[-0.5f32, 0.2]).view([1, 2]),
    };
    let e = std::f64::consts::E;
    let want = 0.5 * (e + e.sqrt() - 2.0) / 2.0;
    let got = kl_divergence(&q, &p).double_value(&[]);
    assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    assert!(kl_divergence(&p, &p).double_value(&[]).abs() < 1e-7);
}

#[test]
fn masked_mse_ignores_land() {
    let p = Tensor::from_slice(&[0.5f32, 1.0, 0.0, 0.2]).view([1, 1, 2, 2]);
    let y = Tensor::from_slice(&[0.0f32, 1.0, 1.0, 0.2]).view([1, 1, 2, 2]);
    let m = Tensor::from_slice(&[1.0f32, 1.0, 0.0, 1.0]).view([1, 1, 2, 2]);
    let got = masked_mse(&p, &y, &m).double_value(&[]);
    assert!((got - 0.25 / 3.0).abs() < 1e-7);
}

#[test]
fn save_load_round_trip_is_bit_exact() {
    let _rng = setup();
    let cfg = ModelConfig::new(16).expect("valid");
    let mut a = Network::new(&cfg, Device::Cpu);
    // One training step so BN statistics are not the initial ones.
    let obs = Tensor::rand([4, 2, 33, 21], (Kind::Float, Device::Cpu));
    let gt = Tensor::rand([4, 1, 33, 21], (Kind::Float, Device::Cpu));
    let mask = Tensor::ones([1, 1, 33, 21], (Kind::Float, Device::Cpu));
    let mut opt = nn::OptimizerConfig::build(nn::Adam::default(), &a.vs, 1e-3).expect("adam");
    let out = a.net.forward_t(&obs, Some(&gt), &mask, true);
    opt.backward_step(&vae_loss(&out, &gt, &mask, &LossWeights::default(), None).total);
    let path = tmp("roundtrip.safetensors");
    a.save(&path).expect("save");
    let b = Network::load(&path, Device::Cpu).expect("load");
    assert_eq!(b.net.config(), cfg);
    for (name, t) in a.vs.variables() {
        let u = &b.vs.variables()[&name];
        assert!(t.equal(u), "{name} differs after the round trip");
    }
    tch::manual_seed(7);
    let x = a.net.imagine(&obs, &mask, 5).mean;
    tch::manual_seed(7);
    let y = b.net.imagine(&obs, &mask, 5).mean;
    assert!(x.equal(&y));
    let _ = std::fs::remove_file(&path);
    a.vs.freeze();
}

#[test]
fn a_widened_model_computes_what_its_source_did_whatever_the_freshness() {
    let _rng = setup();
    let cfg = ModelConfig::new(16).expect("valid");
    let a = Network::new(&cfg, Device::Cpu);
    // A training step, so BN statistics and weights are not the initial ones.
    let (h, w) = (33, 21);
    let obs = Tensor::rand([4, 2, h, w], (Kind::Float, Device::Cpu));
    let gt = Tensor::rand([4, 1, h, w], (Kind::Float, Device::Cpu));
    let mask = Tensor::ones([1, 1, h, w], (Kind::Float, Device::Cpu));
    let mut opt = nn::OptimizerConfig::build(nn::Adam::default(), &a.vs, 1e-3).expect("adam");
    let out = a.net.forward_t(&obs, Some(&gt), &mask, true);
    opt.backward_step(&vae_loss(&out, &gt, &mask, &LossWeights::default(), None).total);
    let path = tmp("widen.safetensors");
    a.save(&path).expect("save");
    let wide_cfg = cfg.with_freshness(true);
    let b = Network::widened_from(&path, &wide_cfg, Device::Cpu).expect("widen");
    assert_eq!(b.net.config().inputs(), 3);
    assert_eq!(b.net.freshness_time_s(), Some(FRESHNESS_TIME_S));
    // 2-input weights + 8·(3·3) zero weights per first conv of the backbone and the prior
    // encoder, and as many for the posterior's.
    let base = cfg.base();
    assert_eq!(
        trainable_parameters(&b.vs) - trainable_parameters(&a.vs),
        3 * base * 9
    );
    let fresh = Tensor::rand([4, 1, h, w], (Kind::Float, Device::Cpu));
    let wide_obs = Tensor::cat(&[&obs, &fresh], 1);
    let eps = Tensor::randn([3, 4, base, h, w], (Kind::Float, Device::Cpu));
    let x = a.net.imagine_with(&obs, &mask, &eps).mean;
    let y = b.net.imagine_with(&wide_obs, &mask, &eps).mean;
    assert!(x.allclose(&y, 1e-6, 1e-6, false), "the widened net differs");
    // The posterior sees the truth in its new place.
    let (pa, pb) = tch::no_grad(|| {
        (
            a.net.forward_t(&obs, Some(&gt), &mask, false).posterior,
            b.net
                .forward_t(&wide_obs, Some(&gt), &mask, false)
                .posterior,
        )
    });
    let (pa, pb) = (pa.expect("posterior"), pb.expect("posterior"));
    assert!(pa.mu.allclose(&pb.mu, 1e-6, 1e-6, false));
    // Saved and loaded again, the file says what it is.
    let wide = tmp("wide.safetensors");
    b.save(&wide).expect("save");
    assert_eq!(scale_of(&wide).expect("config"), wide_cfg);
    let c = Network::load(&wide, Device::Cpu).expect("load");
    assert_eq!(c.net.freshness_time_s(), Some(FRESHNESS_TIME_S));
    // A model with freshness cannot be narrowed back.
    assert!(Network::widened_from(&wide, &cfg, Device::Cpu).is_err());
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(&wide);
}

#[test]
fn missing_and_corrupt_weights_name_the_file() {
    let missing = tmp("nope.safetensors");
    let e = VaeEstimator::load(&missing)
        .expect_err("missing")
        .to_string();
    assert!(
        e.contains("nope.safetensors") && e.contains("no such file"),
        "{e}"
    );
    let corrupt = tmp("corrupt.safetensors");
    std::fs::write(&corrupt, b"not a model").expect("write");
    let e = VaeEstimator::load(&corrupt)
        .expect_err("corrupt")
        .to_string();
    assert!(e.contains("corrupt.safetensors"), "{e}");
    let _ = std::fs::remove_file(&corrupt);
}

#[test]
fn a_few_training_steps_lower_the_loss() {
    let _rng = setup();
    let n = Network::new(&ModelConfig::new(16).expect("valid"), Device::Cpu);
    let mut opt = nn::OptimizerConfig::build(nn::Adam::default(), &n.vs, 3e-3).expect("adam");
    // A fixed toy batch: the truth is a smooth ramp, the miopic map shows it on a few cells.
    let (h, w) = (24i64, 20i64);
    let ramp = Tensor::arange(w, (Kind::Float, Device::Cpu)).view([1, 1, 1, w]) / w as f64;
    let gt = ramp.expand([8, 1, h, w], false).contiguous();
    let visited = Tensor::rand([8, 1, h, w], (Kind::Float, Device::Cpu))
        .gt(0.8)
        .to_kind(Kind::Float);
    let obs = Tensor::cat(&[&visited, &(&gt * &visited)], 1);
    let mask = Tensor::ones([1, 1, h, w], (Kind::Float, Device::Cpu));
    let weights = LossWeights::default();
    let mut first = None;
    let mut last = 0.0;
    for _ in 0..25 {
        let out = n.net.forward_t(&obs, Some(&gt), &mask, true);
        let l = vae_loss(&out, &gt, &mask, &weights, None);
        first.get_or_insert(l.mse);
        last = l.mse;
        opt.backward_step(&l.total);
    }
    let first = first.expect("ran");
    assert!(last < 0.8 * first, "mse {first} -> {last}");
}

#[test]
fn vgg_loader_reads_torchvision_names() {
    let _rng = setup();
    // A VGG-shaped trunk with tiny widths, saved with torchvision's names, loads back with
    // its widths read from the file and gives the same features.
    let small = Vgg16Features::new(Device::Cpu, [2, 3, 4, 5]);
    let path = tmp("vgg.safetensors");
    small.save(&path).expect("save");
    let loaded = Vgg16Features::load(&path, Device::Cpu).expect("load");
    let x = Tensor::rand([2, 1, 57, 60], (Kind::Float, Device::Cpu));
    let (a, b) = (small.taps(&x), loaded.taps(&x));
    assert_eq!(a.len(), 4);
    assert_eq!(a[3].size(), [2, 5, 7, 7]);
    for (a, b) in a.iter().zip(&b) {
        assert!(a.equal(b));
    }
    let y = Tensor::rand([2, 1, 57, 60], (Kind::Float, Device::Cpu)).set_requires_grad(true);
    let pl = loaded.perceptual(&y, &x);
    assert!(pl.double_value(&[]) > 0.0);
    pl.backward();
    assert!(
        y.grad().abs().sum(Kind::Float).double_value(&[]) > 0.0,
        "gradient reaches the output"
    );
    let names: Vec<String> = tch::Tensor::read_safetensors(&path)
        .expect("read")
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    for n in [
        "features.0.weight",
        "features.8.running_var",
        "features.27.bias",
        "features.28.weight",
    ] {
        assert!(names.iter().any(|m| m == n), "{n} missing from {names:?}");
    }
    let wrong = tmp("notvgg.safetensors");
    Tensor::write_safetensors(
        &[("x", Tensor::zeros([1], (Kind::Float, Device::Cpu)))],
        &wrong,
    )
    .expect("write");
    let e = Vgg16Features::load(&wrong, Device::Cpu)
        .expect_err("not vgg")
        .to_string();
    assert!(
        e.contains("notvgg.safetensors") && e.contains("features.0.weight"),
        "{e}"
    );
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(&wrong);
}

#[test]
fn a_new_lake_of_the_same_size_gets_its_own_land() {
    let _rng = setup();
    let n = Network::new(&ModelConfig::new(16).expect("valid"), Device::Cpu);
    let mut est = VaeEstimator::from_network(n, "tiny");
    est.samples = 2;
    let row = |land_col: usize| {
        (0..20)
            .map(|c| if c == land_col { "0" } else { "1" })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let lake = |land_col| {
        let text = vec![row(land_col); 20].join("\n");
        GridMap::from_text(&text).expect("valid")
    };
    for land_col in [0, 7] {
        let map = lake(land_col);
        let obs = crate::EstimatorParams::default()
            .observations(&map)
            .expect("valid");
        let e = est.estimate(&obs, &map).expect("estimate");
        for r in 0..20 {
            for c in 0..20 {
                let v = e.mean[r * 20 + c];
                if c == land_col {
                    assert_eq!(v, 0.0, "land ({r},{c}) of lake {land_col}");
                } else {
                    assert!(v > 0.0, "water ({r},{c}) of lake {land_col}: {v}");
                }
            }
        }
    }
}

/// A scale-16 network whose prior has no spread, so its estimate is a deterministic
/// function of the input.
fn noiseless_estimator() -> VaeEstimator {
    let n = Network::new(&ModelConfig::new(16).expect("valid"), Device::Cpu);
    tch::no_grad(|| {
        for (name, mut t) in n.vs.variables() {
            if name.starts_with("prior_encoder.logvar.") {
                let _ = t.fill_(if name.ends_with("bias") { -80.0 } else { 0.0 });
            }
        }
    });
    let mut est = VaeEstimator::from_network(n, "tiny");
    est.samples = 2;
    est
}

#[test]
fn the_symmetry_ensemble_commutes_with_mirroring_and_transposing() {
    use hetpatrol_grid::{Cell, Sample};
    let _rng = setup();
    let mut est = noiseless_estimator();
    let (h, w) = (17usize, 21usize);
    // An irregular lake, so no symmetry of the input hides one of the network.
    let water = |r: usize, c: usize| (r * 7 + c * 3) % 11 != 0 && !(r < 4 && c > 15);
    let text = |rows: usize, cols: usize, at: &dyn Fn(usize, usize) -> bool| {
        (0..rows)
            .map(|r| {
                (0..cols)
                    .map(|c| if at(r, c) { "1" } else { "0" })
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let cells: Vec<(usize, usize, f32)> = [(2, 3, 0.9), (8, 10, 0.4), (15, 19, 0.7), (5, 14, 0.2)]
        .into_iter()
        .filter(|&(r, c, _)| water(r, c))
        .collect();
    assert!(cells.len() >= 3);
    // (row, col) of the original grid → the transformed grid's cell and its shape.
    type Move = fn(usize, usize, usize, usize) -> (usize, usize);
    let moves: [(&str, Move); 2] = [
        ("left-right mirror", |r, c, _, w| (r, w - 1 - c)),
        ("transpose", |r, c, _, _| (c, r)),
    ];
    let estimate = |est: &mut VaeEstimator, mv: Option<Move>| {
        // A move transposes when stepping one column changes the row.
        let (th, tw) = match mv {
            Some(m) if m(0, 0, h, w).0 != m(0, 1, h, w).0 => (w, h),
            _ => (h, w),
        };
        let at = |r: usize, c: usize| {
            (0..h).any(|r0| {
                (0..w).any(|c0| {
                    let to = mv.map_or((r0, c0), |m| m(r0, c0, h, w));
                    to == (r, c) && water(r0, c0)
                })
            })
        };
        let map = GridMap::from_text(&text(th, tw, &at)).expect("valid");
        let mut obs = crate::EstimatorParams::default()
            .observations(&map)
            .expect("valid");
        let samples: Vec<Sample> = cells
            .iter()
            .map(|&(r, c, value)| {
                let (r, c) = mv.map_or((r, c), |m| m(r, c, h, w));
                Sample {
                    cell: Cell::new(r as i32, c as i32),
                    value,
                }
            })
            .collect();
        for (k, &sample) in samples.iter().enumerate() {
            obs.ingest_sample(
                &map,
                &hetpatrol_protocol::SampleReport {
                    agent: hetpatrol_protocol::AgentId::asv(0),
                    stamp: hetpatrol_protocol::Stamp::ZERO,
                    sequence: k as u32,
                    sample,
                },
            );
        }
        let e = est.estimate(&obs, &map).expect("estimate");
        // Back on the original grid.
        let mut mean = vec![0.0f32; h * w];
        let mut std = vec![0.0f32; h * w];
        for r in 0..h {
            for c in 0..w {
                let (tr, tc) = mv.map_or((r, c), |m| m(r, c, h, w));
                mean[r * w + c] = e.mean[tr * tw + tc];
                std[r * w + c] = e.std.as_ref().expect("std")[tr * tw + tc];
            }
        }
        (mean, std)
    };
    let largest_gap = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    for (name, mv) in moves {
        est.symmetries = Symmetries::Dihedral;
        let (m0, s0) = estimate(&mut est, None);
        let (m1, s1) = estimate(&mut est, Some(mv));
        assert!(
            largest_gap(&m0, &m1) < 1e-5,
            "dihedral, {name}: {}",
            largest_gap(&m0, &m1)
        );
        assert!(largest_gap(&s0, &s1) < 1e-5, "dihedral std, {name}");
        // The spread between the eight passes is in the standard deviation.
        assert!(s0.iter().any(|&s| s > 1e-4), "dihedral std is the spread");
        // A single pass of an untrained network is not symmetric: the test can tell.
        est.symmetries = Symmetries::None;
        let (n0, _) = estimate(&mut est, None);
        let (n1, _) = estimate(&mut est, Some(mv));
        assert!(
            largest_gap(&n0, &n1) > 1e-4,
            "one pass, {name}: {}",
            largest_gap(&n0, &n1)
        );
    }
    // The ensemble is the plain mean of one pass over each of the eight symmetric lakes.
    // That is what makes it safe: the squared error of a mean is at most the mean of the
    // squared errors (convexity), whatever the truth, so it never does worse than the
    // average single pass.
    let dihedral_group: [Move; 8] = [
        |r, c, _, _| (r, c),
        |r, c, _, w| (r, w - 1 - c),
        |r, c, h, _| (h - 1 - r, c),
        |r, c, h, w| (h - 1 - r, w - 1 - c),
        |r, c, _, _| (c, r),
        |r, c, h, _| (c, h - 1 - r),
        |r, c, _, w| (w - 1 - c, r),
        |r, c, h, w| (w - 1 - c, h - 1 - r),
    ];
    est.symmetries = Symmetries::None;
    let passes: Vec<Vec<f32>> = dihedral_group
        .iter()
        .map(|&m| estimate(&mut est, Some(m)).0)
        .collect();
    let mean_of_passes: Vec<f32> = (0..h * w)
        .map(|i| passes.iter().map(|p| p[i]).sum::<f32>() / 8.0)
        .collect();
    est.symmetries = Symmetries::Dihedral;
    let (ensemble, _) = estimate(&mut est, None);
    assert!(
        largest_gap(&ensemble, &mean_of_passes) < 1e-5,
        "dihedral against the mean of eight passes: {}",
        largest_gap(&ensemble, &mean_of_passes)
    );
    // Flips alone handle the mirror, not the transpose.
    est.symmetries = Symmetries::Flips;
    let (f0, _) = estimate(&mut est, None);
    let (f1, _) = estimate(&mut est, Some(moves[0].1));
    assert!(largest_gap(&f0, &f1) < 1e-5, "flips, mirror");
    let (f2, _) = estimate(&mut est, Some(moves[1].1));
    assert!(
        largest_gap(&f0, &f2) > 1e-4,
        "flips, transpose: {}",
        largest_gap(&f0, &f2)
    );
}

#[test]
fn the_freshness_channel_reads_age_with_the_time_constant_the_lake_is_given() {
    use crate::{MiopicMode, Staleness};
    use hetpatrol_grid::{Cell, Disk, Sample, Square};
    use hetpatrol_protocol::{AgentId, SampleReport, Stamp};
    let map = GridMap::from_text("1 1 1\n1 1 1\n").expect("valid");
    let mut obs = Observations::new(
        &map,
        MiopicMode::None,
        Disk::new(0.0).expect("r"),
        Square::new(1).expect("s"),
        false,
    );
    let report = |seq, t_s: i64, cell| SampleReport {
        agent: AgentId::asv(0),
        stamp: Stamp::from_nanos(t_s * 1_000_000_000),
        sequence: seq,
        sample: Sample { cell, value: 0.5 },
    };
    // Cell (0, 0) measured 200 s before the newest report, at (1, 2).
    obs.ingest_sample(&map, &report(0, 100, Cell::new(0, 0)));
    obs.ingest_sample(&map, &report(1, 300, Cell::new(1, 2)));
    let enc = InputEncoding {
        cfg: ModelConfig::new(8).expect("valid").with_freshness(true),
        freshness_time_s: 100.0,
    };
    let fresh = |staleness| enc.channels(&obs, staleness)[2 * 6..].to_vec();
    // Hand values: e^(−200/100) with the trained constant, e^(−200/400) with 400 s given,
    // and 1 on a lake that does not change; the newest cell 1, the others 0.
    for (staleness, old) in [
        (Staleness::Trained, (-2.0f32).exp()),
        (Staleness::TimeConstant(400.0), (-0.5f32).exp()),
        (Staleness::Never, 1.0),
    ] {
        let f = fresh(staleness);
        assert!((f[0] - old).abs() < 1e-6, "{staleness:?}: {}", f[0]);
        assert_eq!(f[5], 1.0);
        assert_eq!(f.iter().filter(|&&v| v == 0.0).count(), 4);
    }
    // A two-input model has no such channel.
    let plain = InputEncoding {
        cfg: ModelConfig::new(8).expect("valid"),
        freshness_time_s: 100.0,
    };
    assert_eq!(plain.channels(&obs, Staleness::Trained).len(), 2 * 6);
}
