//! `hetpatrol evaluate`: the thesis's estimator tests (chapter 4, SYSTEM.md §8–§9) and the
//! VAE benchmarks.
//!
//! Each model runs on its own fleet: `nodrone` on ASV-only episodes, `nonoise`,
//! `nonoise_dynamic` (the age-aware model; each name scores its own model on every test), `fisheye`
//! (drone-visited squares) and `mean` on 4 ASVs + 1 drone with their noise filter; the
//! baselines `miopic`, `knn`, `gp` on the NoNoise fleet unless `--noise` says otherwise; a
//! `.safetensors` path on the fleet the flags describe. Test episodes use seeds 10000.., so
//! every model sees the same ground truths and the ASV paths of the same seeds.
//! Metrics are per frame on water cells, then averaged over all frames; the per-step curve
//! is the mean over episodes per step.
//!
//! The [`ProtocolKind`] says how estimates are made and scored. `thesis` (the default) is how
//! the thesis scored its networks: one `imagine(10)` pass of the network alone, on frames
//! and truths cut to uint8 as its NPY datasets held them. `deployed` is what the estimator
//! node publishes: measured cells kept, the mean over the grid's eight symmetries, full
//! precision. Every report names its protocol, with the hash of each model file.
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};
use hetpatrol_estimator::vae::tch::{self, Device, Kind, Tensor};
use hetpatrol_estimator::vae::{
    trainable_parameters, vae_loss, LossWeights, ModelConfig, Network, VaeEstimator,
};
use hetpatrol_estimator::{
    score, select, Estimator, EstimatorChoice, EstimatorParams, KeepMeasuredChoice, LakeDynamics,
    ModelFleet, Staleness, Symmetries,
};
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{uint8, GridMap, LoadedMap, NoiseKind};
use hetpatrol_world::ShekelParams;
use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize};
use tracing::info;

use hetpatrol_fleet::ScenarioArgs;
use hetpatrol_render::{plot_bars, plot_lines};

use crate::train::ScoreMean;

/// The four tests of thesis §4.4.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TestKind {
    /// Static truth, 50 episodes × 321 steps.
    Static,
    /// A peak added or removed every 300 steps, 20 × 3001.
    Peaks,
    /// Peaks drift every step, 20 × 3001.
    Dynamic,
    /// Both, 20 × 3001.
    DynamicPeaks,
}

impl TestKind {
    /// `(episodes, steps)` of the test.
    pub fn defaults(self) -> (usize, usize) {
        match self {
            TestKind::Static => (50, 321),
            _ => (20, 3001),
        }
    }

    /// Sets the ground truth's dynamics to this test's: drift every step (dynamic), a peak
    /// added or removed every 300 steps (peaks), both, or neither.
    pub fn apply(self, gt: &mut ShekelParams) {
        let (dynamic, peak_change) = match self {
            TestKind::Static => (false, 0),
            TestKind::Peaks => (false, 300),
            TestKind::Dynamic => (true, 0),
            TestKind::DynamicPeaks => (true, 300),
        };
        gt.dynamic = dynamic;
        gt.peak_change = peak_change;
    }
}

/// How estimates are made and scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProtocolKind {
    /// The thesis's: the network alone, one pass, uint8-quantised frames and truths.
    Thesis,
    /// The estimator node's defaults: measured cells kept (on a static lake only:
    /// `keep_measured: auto`), eight symmetries, full precision.
    Deployed,
    /// `estimator:keep_measured` and `estimator:symmetries` as the params and `-p` set them.
    Params,
}

impl ProtocolKind {
    /// `(keep_measured, symmetries, quantize)`, or `None` to take them from the params.
    fn settings(self) -> Option<(KeepMeasuredChoice, Symmetries, bool)> {
        match self {
            ProtocolKind::Thesis => Some((KeepMeasuredChoice::Never, Symmetries::None, true)),
            ProtocolKind::Deployed => {
                Some((KeepMeasuredChoice::default(), Symmetries::Dihedral, false))
            }
            ProtocolKind::Params => None,
        }
    }
}

/// The protocol of a report: enough to reproduce it, and to tell two reports apart.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Protocol {
    /// `thesis`, `deployed` or `params`.
    pub name: ProtocolKind,
    /// Which test.
    pub test: TestKind,
    /// Episodes per model (the GP may score fewer: see `gp_episodes`).
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// Seed of the first episode.
    pub first_seed: u64,
    /// Frames and truths cut to `⌊255·x⌋ / 255` before estimating and scoring.
    pub quantize: bool,
    /// The grid symmetries a VAE-UNet estimate averages.
    pub symmetries: Symmetries,
    /// Whether exact measurements overwrite the estimate (`keep_measured: auto` resolved
    /// for the test's truth).
    pub keep_measured: bool,
    /// Prior samples per VAE-UNet estimate.
    pub samples: i64,
    /// The map, as loaded.
    pub map: String,
    /// Water cells of the map.
    pub water_cells: usize,
    /// GP episodes and step stride, when the GP is scored.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gp: Option<GpSubset>,
    /// The weights file of each network model and its SHA-256.
    pub model_files: BTreeMap<String, ModelFile>,
}

/// The GP's thinned evaluation.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct GpSubset {
    /// Episodes.
    pub episodes: usize,
    /// Every this many steps.
    pub stride: usize,
}

/// A weights file and its SHA-256, hex.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelFile {
    /// Path as given.
    pub file: String,
    /// SHA-256 of its bytes.
    pub sha256: String,
}

/// SHA-256 of a file, hex.
///
/// # Errors
/// The file cannot be read.
pub fn sha256_hex(path: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// `hetpatrol evaluate`.
#[derive(clap::Args, Debug, Clone)]
pub struct EvaluateArgs {
    /// Map, params file and overrides; `--noise` sets the baselines' fleet.
    #[command(flatten)]
    pub fleet: ScenarioArgs,
    /// Which test.
    #[arg(long, value_enum, default_value = "static")]
    pub test: TestKind,
    /// Episodes (default 50 for static, 20 otherwise).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Steps per episode (default 321 for static, 3001 otherwise).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Comma-separated: nodrone, nonoise, nonoise_dynamic, fisheye, mean, miopic, knn, gp, or
    /// .safetensors paths.
    #[arg(long, default_value = "nodrone,nonoise,fisheye,mean,miopic,knn")]
    pub models: String,
    /// Folder of the shipped models.
    #[arg(long, default_value = "models")]
    pub models_dir: String,
    /// The GP refits its hyperparameters at every estimate (O(n³)): evaluate it on at most
    /// this many episodes…
    #[arg(long, default_value_t = 10)]
    pub gp_episodes: usize,
    /// …and on every K-th step only.
    #[arg(long, default_value_t = 10)]
    pub gp_stride: usize,
    /// Prior samples per VAE estimate.
    #[arg(long, default_value_t = 10)]
    pub samples: i64,
    /// First test seed.
    #[arg(long, default_value_t = 10_000)]
    pub seed: u64,
    /// How estimates are made and scored: `thesis` (network alone, one pass, uint8 frames),
    /// `deployed` (the estimator node's defaults) or `params` (`estimator:keep_measured`
    /// and `estimator:symmetries` from the params and `-p`).
    #[arg(long, value_enum, default_value = "thesis")]
    pub protocol: ProtocolKind,
    /// Cut frames and truths to uint8 (`⌊255·x⌋`) as the thesis's datasets did (default: on
    /// for `--protocol thesis`, off otherwise).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    pub quantize: Option<bool>,
    /// Print `{"protocol": …, "models": {name: results}}` instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Draw per-step W_RMSE curves to this PNG (30-step moving average for long tests).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Draw each model's W_RMSE as bars beside the thesis's to this PNG (static test).
    #[arg(long)]
    pub bars: Option<PathBuf>,
    /// Instead of running the test, read a report `--json` wrote and print or draw it again.
    #[arg(long, value_name = "REPORT.json")]
    pub report: Option<PathBuf>,
    /// Instead of a test, benchmark the VAE: imagine(10) latency and training samples/s.
    #[arg(long)]
    pub bench: bool,
    /// Scales to benchmark with --bench.
    #[arg(long, default_value = "2,4,8")]
    pub bench_scales: String,
}

/// A saved `--json` report, read back by `--report`.
#[derive(Debug, Deserialize)]
struct Report {
    protocol: Protocol,
    models: BTreeMap<String, ModelResult>,
}

/// JSON has no NaN: the per-step curve writes an unscored step as null.
fn nan_for_null<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// Models in the order the thesis tabulates them, then the baselines, then the rest by name.
fn table_order(name: &str) -> (usize, String) {
    let known = [
        "nonoise",
        "nonoise_dynamic",
        "fisheye",
        "nodrone",
        "mean",
        "miopic",
        "knn",
        "gp",
    ];
    let rank = known.iter().position(|k| *k == name).unwrap_or(known.len());
    (rank, name.to_owned())
}

/// One model's results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelResult {
    /// Mean per-frame MSE.
    pub mse: f64,
    /// Mean per-frame RMSE.
    pub rmse: f64,
    /// Mean per-frame W_RMSE.
    pub w_rmse: f64,
    /// Mean per-frame R².
    pub r2: f64,
    /// Mean over episodes of W_RMSE per step (null where a step was not evaluated).
    #[serde(deserialize_with = "nan_for_null")]
    pub w_rmse_by_step: Vec<f64>,
    /// Frames scored.
    pub frames: usize,
    /// Episodes.
    pub episodes: usize,
    /// Seconds of estimation per frame.
    #[serde(default)]
    pub seconds_per_frame: f64,
}

/// The thesis's test-set W_RMSE (SYSTEM.md §9), for the table.
fn thesis(name: &str) -> Option<(f64, f64, f64)> {
    match name {
        "nonoise" => Some((0.000313, 0.004977, 0.007817)),
        "fisheye" => Some((0.000431, 0.009038, 0.014543)),
        "nodrone" => Some((0.001339, 0.013909, 0.022151)),
        "mean" => Some((0.002413, 0.037542, 0.062037)),
        _ => None,
    }
}

/// The fleet of a model name (see the module docs).
fn model_fleet(name: &str, base: &FleetParams, noise_flag: Option<NoiseKind>) -> FleetParams {
    let mut p = base.clone();
    match name {
        "nodrone" => p = p.without_drones(),
        "nonoise" | "nonoise_dynamic" | "mean" => {
            p.drone.noise =
                NoiseKind::parse(name.trim_end_matches("_dynamic")).unwrap_or(NoiseKind::NoNoise);
            p.estimator.influence_drone_visited_map = false;
        }
        "fisheye" => {
            p.drone.noise = NoiseKind::FishEye;
            p.estimator.influence_drone_visited_map = true;
        }
        "miopic" | "knn" | "gp" => {
            p.drone.noise = noise_flag.unwrap_or(NoiseKind::NoNoise);
        }
        _ => {}
    }
    p
}

/// The estimator of a model name, built exactly as the node builds it from `params` (the one
/// place an estimator is made, [`select::build`]): a shipped model name is the shipped model
/// of its fleet, wrapped in `KeepMeasured` with `estimator:keep_measured`, a VAE-UNet
/// averaged over `estimator:symmetries` with `samples` prior samples.
fn make_estimator(
    name: &str,
    a: &EvaluateArgs,
    params: &FleetParams,
) -> Result<Box<dyn Estimator>> {
    let mut p = params.estimator.clone();
    p.models_dir.clone_from(&a.models_dir);
    p.prior_samples = a.samples;
    p.estimator = match model_file(name, a, params) {
        // A shipped name is its own file, whatever the test's truth does; `vae` would pick
        // by the truth.
        Some(file) if SHIPPED.contains(&name) => EstimatorChoice::File(file),
        _ => EstimatorChoice::parse(name)?,
    };
    let (est, _) = select::build(&p, params.model_fleet())
        .with_context(|| format!("building model `{name}` (try --models knn as a fallback)"))?;
    Ok(est)
}

/// Model names that are shipped networks, each loaded for its own fleet's drones and noise;
/// `nonoise_dynamic` is the age-aware NoNoise model for drifting lakes.
const SHIPPED: [&str; 5] = ["nodrone", "nonoise", "nonoise_dynamic", "fisheye", "mean"];

/// The mission a shipped model name stands for: its fleet's drones, and a changing lake for
/// the age-aware model only, so that every test scores the model it names (the node picks
/// by its world's truth instead; the estimator is still told what the test's lake does).
fn shipped_fleet(name: &str, params: &FleetParams) -> ModelFleet {
    let lake = if name.ends_with("_dynamic") {
        LakeDynamics::Drifting
    } else {
        LakeDynamics::Static
    };
    ModelFleet::on(params.drones(), lake)
}

/// The weights file a model name loads, if it is a network.
fn model_file(name: &str, a: &EvaluateArgs, params: &FleetParams) -> Option<PathBuf> {
    if SHIPPED.contains(&name) {
        Some(select::shipped_model_path(
            Path::new(&a.models_dir),
            shipped_fleet(name, params),
        ))
    } else if name.ends_with(".safetensors") {
        Some(PathBuf::from(name))
    } else {
        None
    }
}

/// Scores one model on `episodes` test episodes.
#[allow(clippy::too_many_arguments)]
fn evaluate_model(
    name: &str,
    loaded: &LoadedMap,
    params: &FleetParams,
    a: &EvaluateArgs,
    episodes: usize,
    steps: usize,
    stride: usize,
    quantize: bool,
) -> Result<ModelResult> {
    // Fail early, on the caller's thread, with the file name.
    drop(make_estimator(name, a, params)?);
    let map = &*loaded.map;
    let started = Instant::now();
    let per_episode = (0..episodes)
        .into_par_iter()
        .map(|k| -> Result<(ScoreMean, Vec<f64>, f64)> {
            let seed = a.seed + k as u64;
            let mut est = make_estimator(name, a, params)?;
            let (mut fleet, _) = HeadlessBus::with_miopic(loaded.clone(), params, seed)?;
            let mut acc = ScoreMean::default();
            let mut curve = vec![f64::NAN; steps];
            let mut secs = 0.0;
            let mut truth_u8 = Vec::new();
            for (t, slot) in curve.iter_mut().enumerate() {
                fleet.step()?;
                if t % stride != 0 {
                    continue;
                }
                let truth = fleet.world().truth().values();
                let (quantized, truth) = if quantize {
                    truth_u8.clear();
                    truth_u8.extend(truth.iter().map(|&v| uint8::round_trip(v)));
                    (Some(fleet.observations().quantized()), &truth_u8[..])
                } else {
                    (None, truth)
                };
                let obs = quantized.as_ref().unwrap_or(fleet.observations());
                let t0 = Instant::now();
                let e = est.estimate(obs, map)?;
                secs += t0.elapsed().as_secs_f64();
                let s = score(&e.mean, truth, map.water_mask());
                acc.add(&s);
                *slot = s.w_rmse;
            }
            Ok((acc, curve, secs))
        })
        .collect::<Result<Vec<_>>>()
        .with_context(|| format!("evaluating `{name}`"))?;
    let mut acc = ScoreMean::default();
    let mut by_step = vec![0.0; steps];
    let mut secs = 0.0;
    for (m, _, s) in &per_episode {
        acc.merge(m);
        secs += s;
    }
    for (t, v) in by_step.iter_mut().enumerate() {
        let vals: Vec<f64> = per_episode
            .iter()
            .map(|e| e.1[t])
            .filter(|v| v.is_finite())
            .collect();
        *v = if vals.is_empty() {
            f64::NAN
        } else {
            vals.iter().sum::<f64>() / vals.len() as f64
        };
    }
    let m = acc.mean();
    let frames = acc.frames();
    info!(
        model = name,
        frames,
        seconds = started.elapsed().as_secs_f64(),
        "w_rmse {:.5}",
        m.w_rmse
    );
    Ok(ModelResult {
        mse: m.mse,
        rmse: m.rmse,
        w_rmse: m.w_rmse,
        r2: m.r2,
        w_rmse_by_step: by_step,
        frames,
        episodes,
        seconds_per_frame: secs / frames.max(1) as f64,
    })
}

/// A trailing moving average over `window` points (NaNs skipped).
pub fn moving_average(xs: &[f64], window: usize) -> Vec<f64> {
    (0..xs.len())
        .map(|i| {
            let lo = (i + 1).saturating_sub(window);
            let v: Vec<f64> = xs[lo..=i]
                .iter()
                .copied()
                .filter(|v| v.is_finite())
                .collect();
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        })
        .collect()
}

/// Runs `hetpatrol evaluate`.
pub fn run(a: EvaluateArgs) -> Result<ExitCode> {
    tch::set_num_threads(1);
    if a.bench {
        return bench(&a);
    }
    if let Some(path) = &a.report {
        let (protocol, results) = read_report(path)?;
        show(&a, &protocol, &results)?;
        return Ok(ExitCode::SUCCESS);
    }
    let (def_eps, def_steps) = a.test.defaults();
    let episodes = a.episodes.unwrap_or(def_eps);
    let steps = a.steps.unwrap_or(def_steps);
    ensure!(
        episodes > 0 && steps > 0,
        "--episodes and --steps must be at least 1"
    );
    let mut base = a.fleet.params()?;
    let quantize = match a.protocol.settings() {
        Some((keep_measured, symmetries, quantize)) => {
            // A preset that quietly overrode the user's own setting would report numbers for
            // a protocol they did not ask for.
            if let Some(o) = a.fleet.overrides.iter().find(|o| {
                let name = o.split(":=").next().unwrap_or_default();
                name.ends_with("keep_measured") || name.ends_with("symmetries")
            }) {
                bail!(
                    "-p {o} conflicts with --protocol {:?}, which sets keep_measured and \
                     symmetries itself; use --protocol params to take them from -p",
                    a.protocol
                );
            }
            base.estimator.keep_measured = keep_measured;
            base.estimator.symmetries = symmetries;
            a.quantize.unwrap_or(quantize)
        }
        None => a.quantize.unwrap_or(false),
    };
    a.test.apply(&mut base.world.ground_truth);
    // Resolved here, for the test's truth: the model names pick their networks by name, not
    // by the truth (`shipped_fleet`), so `auto` must not be resolved from them.
    let keep = base
        .estimator
        .keep_measured
        .keeps(base.world.ground_truth.changes());
    base.estimator.keep_measured = keep.into();
    let loaded = a.fleet.map(&base)?;
    let (map, source) = (&*loaded.map, loaded.description.clone());
    let names: Vec<String> = a
        .models
        .split(',')
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .collect();
    ensure!(!names.is_empty(), "--models names no model");
    let gp = GpSubset {
        episodes: episodes.min(a.gp_episodes.max(1)),
        stride: a.gp_stride.max(1),
    };
    let mut protocol = Protocol {
        name: a.protocol,
        test: a.test,
        episodes,
        steps,
        first_seed: a.seed,
        quantize,
        symmetries: base.estimator.symmetries,
        keep_measured: keep,
        samples: a.samples,
        map: source.clone(),
        water_cells: map.water_count(),
        gp: names.iter().any(|n| n == "gp").then_some(gp),
        model_files: BTreeMap::new(),
    };
    let mut results: Vec<(String, ModelResult)> = Vec::new();
    for name in &names {
        let params = model_fleet(name, &base, a.fleet.noise);
        let (eps, stride) = if name == "gp" {
            (gp.episodes, gp.stride)
        } else {
            (episodes, 1)
        };
        let r = evaluate_model(name, &loaded, &params, &a, eps, steps, stride, quantize)?;
        if let Some(file) = model_file(name, &a, &params) {
            let sha256 = sha256_hex(&file)?;
            protocol.model_files.insert(
                name.clone(),
                ModelFile {
                    file: file.display().to_string(),
                    sha256,
                },
            );
        }
        results.push((name.clone(), r));
    }
    show(&a, &protocol, &results)?;
    Ok(ExitCode::SUCCESS)
}

/// A report `--json` wrote, its models in table order.
fn read_report(path: &Path) -> Result<(Protocol, Vec<(String, ModelResult)>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let saved: Report = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a report of `evaluate --json`", path.display()))?;
    let mut results: Vec<_> = saved.models.into_iter().collect();
    results.sort_by_key(|(n, _)| table_order(n));
    Ok((saved.protocol, results))
}

/// Prints the results (JSON or tables) and draws the bars and curves asked for.
fn show(a: &EvaluateArgs, protocol: &Protocol, results: &[(String, ModelResult)]) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if a.json {
        let models: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|(n, r)| Ok((n.clone(), serde_json::to_value(r)?)))
            .collect::<Result<_>>()?;
        let report = serde_json::json!({ "protocol": protocol, "models": models });
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        let nodrone = results
            .iter()
            .find(|(n, _)| n == "nodrone")
            .map(|(_, r)| r.w_rmse);
        writeln!(
            out,
            "{:?} test on {} ({} water cells), {} episodes × {} steps, seeds {}..",
            protocol.test,
            protocol.map,
            protocol.water_cells,
            protocol.episodes,
            protocol.steps,
            protocol.first_seed
        )?;
        writeln!(
            out,
            "Protocol `{:?}`: {}",
            protocol.name,
            if protocol.quantize {
                "frames and truths cut to uint8 (⌊255·x⌋), as the thesis's datasets held them."
            } else {
                "full-precision frames and truths."
            }
        )?;
        writeln!(
            out,
            "{}",
            if protocol.keep_measured {
                "Estimates keep the exact measurements (estimator:keep_measured true; false gives the estimators' own output, the thesis's protocol)."
            } else {
                "Estimates are the estimators' own output (estimator:keep_measured false, the thesis's protocol)."
            }
        )?;
        writeln!(
            out,
            "{}",
            match protocol.symmetries {
                Symmetries::None => "VAE-UNet estimates are one network pass (estimator:symmetries none, the thesis's protocol).",
                Symmetries::Flips => "VAE-UNet estimates are the mean of the 4 mirror images of the grid (estimator:symmetries flips; none gives one pass, the thesis's protocol).",
                Symmetries::Dihedral => "VAE-UNet estimates are the mean of the 8 symmetries of the grid (estimator:symmetries dihedral; none gives one pass, the thesis's protocol).",
            }
        )?;
        writeln!(
            out,
            "| model | MSE | RMSE | W_RMSE | R² | W_RMSE vs NoDrone | thesis W_RMSE (vs NoDrone) | frames | ms/estimate |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|---|---|---|")?;
        for (n, r) in results {
            let vs = match nodrone {
                Some(b) if n != "nodrone" => format!("{:+.0}%", 100.0 * (r.w_rmse / b - 1.0)),
                _ => "—".into(),
            };
            // The thesis tabulates the static test only (SYSTEM.md §9); it shows the other
            // tests as curves, so their rows have nothing to stand beside.
            let th = match thesis(n).filter(|_| protocol.test == TestKind::Static) {
                Some((_, _, w)) if n != "nodrone" => {
                    format!("{w:.6} ({:+.0}%)", 100.0 * (w / 0.022151 - 1.0))
                }
                Some((_, _, w)) => format!("{w:.6}"),
                None => "—".into(),
            };
            writeln!(
                out,
                "| {n} | {:.6} | {:.6} | {:.6} | {:.4} | {vs} | {th} | {} | {:.2} |",
                r.mse,
                r.rmse,
                r.w_rmse,
                r.r2,
                r.frames,
                1e3 * r.seconds_per_frame
            )?;
        }
        if let Some(gp) = protocol.gp {
            writeln!(
                out,
                "(gp: {} episodes, every {}th step — it refits its kernel at every estimate)",
                gp.episodes, gp.stride
            )?;
        }
        for (n, f) in &protocol.model_files {
            writeln!(out, "{n}: {} (sha256 {})", f.file, f.sha256)?;
        }
    }
    if let Some(path) = &a.bars {
        let groups: Vec<String> = results.iter().map(|(n, _)| n.clone()).collect();
        let mut series = vec![(
            format!("hetpatrol, {:?} protocol", protocol.name).to_lowercase(),
            results.iter().map(|(_, r)| Some(r.w_rmse)).collect(),
        )];
        if protocol.test == TestKind::Static {
            series.push((
                "thesis".to_owned(),
                results
                    .iter()
                    .map(|(n, _)| thesis(n).map(|t| t.2))
                    .collect(),
            ));
        }
        plot_bars(
            path,
            &format!(
                "{:?} test on {}: W_RMSE per model",
                protocol.test, protocol.map
            ),
            "W_RMSE",
            &groups,
            &series,
        )?;
        info!("wrote {}", path.display());
    }
    if let Some(path) = &a.plot {
        let smooth = protocol.steps > 500;
        let series: Vec<(String, Vec<(f64, f64)>)> = results
            .iter()
            .map(|(n, r)| {
                let ys = if smooth {
                    moving_average(&r.w_rmse_by_step, 30)
                } else {
                    r.w_rmse_by_step.clone()
                };
                (
                    n.clone(),
                    ys.iter()
                        .enumerate()
                        .map(|(t, &y)| (t as f64, y))
                        .filter(|p| p.1.is_finite())
                        .collect(),
                )
            })
            .collect();
        plot_lines(
            path,
            &format!(
                "{:?} test: W_RMSE per step{}",
                protocol.test,
                if smooth {
                    " (30-step moving average)"
                } else {
                    ""
                }
            ),
            "step",
            "W_RMSE (log)",
            &series,
            true,
        )?;
        info!("wrote {}", path.display());
    }
    Ok(())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Wall times in ms of `reps` calls of `f` after `warmup` untimed ones, sorted.
fn sorted_ms(warmup: usize, reps: usize, mut f: impl FnMut() -> Result<()>) -> Result<Vec<f64>> {
    for _ in 0..warmup {
        f()?;
    }
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let started = Instant::now();
        f()?;
        times.push(1e3 * started.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok(times)
}

/// `hetpatrol evaluate --bench`: imagine(10) latency on a 57×60 grid at batch 1, 1 and 2
/// threads (p50/p99), the estimator's latency averaged over the flips and over the
/// dihedral group (p50), and training samples/s (batch 16, 57×60) per scale.
fn bench(a: &EvaluateArgs) -> Result<ExitCode> {
    let scales: Vec<i64> = a
        .bench_scales
        .split(',')
        .map(|s| s.trim().parse::<i64>())
        .collect::<Result<_, _>>()
        .context("--bench-scales: comma-separated integers")?;
    let (h, w) = (57i64, 60i64);
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "| scale | inputs | params | threads | imagine(10) p50 ms | p99 ms | flips p50 ms | dihedral p50 ms | train samples/s (batch 16) |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|---|---|---|")?;
    let text = vec![vec!["1"; w as usize].join(" "); h as usize].join("\n");
    let lake = GridMap::from_text(&text).context("bench lake")?;
    let lake_obs = EstimatorParams::default()
        .observations(&lake)
        .context("bench observations")?;
    // Every scale with the two inputs, and with the age-aware model's third.
    let configs = scales
        .iter()
        .flat_map(|&s| [false, true].map(|f| ModelConfig::new(s).map(|c| c.with_freshness(f))))
        .collect::<Result<Vec<_>, _>>()?;
    for cfg in configs {
        let (scale, inputs) = (cfg.scale, cfg.inputs());
        tch::manual_seed(0);
        let net = Network::new(&cfg, Device::Cpu);
        let params = trainable_parameters(&net.vs);
        let obs = Tensor::rand([1, inputs, h, w], (Kind::Float, Device::Cpu));
        let mask = Tensor::ones([1, 1, h, w], (Kind::Float, Device::Cpu));
        for threads in [1, 2] {
            tch::set_num_threads(threads);
            let reps = if scale <= 2 { 30 } else { 100 };
            let times = sorted_ms(3, reps, || {
                let im = net.net.imagine(&obs, &mask, 10);
                let _ = im.mean.double_value(&[0, 0, 0, 0]);
                Ok(())
            })?;
            // The estimator as the node runs it, over the flips and the dihedral group.
            let mut est = VaeEstimator::from_network(Network::new(&cfg, Device::Cpu), "bench");
            est.staleness = Staleness::Trained;
            let mut ensemble = |symmetries: Symmetries| -> Result<f64> {
                est.symmetries = symmetries;
                let t = sorted_ms(1, if scale <= 2 { 10 } else { 30 }, || {
                    est.estimate(&lake_obs, &lake)?;
                    Ok(())
                })?;
                Ok(percentile(&t, 0.5))
            };
            let flips = ensemble(Symmetries::Flips)?;
            let dihedral = ensemble(Symmetries::Dihedral)?;
            // Training throughput: a few steps of batch 16 on random frames.
            let mut train_net = Network::new(&cfg, Device::Cpu);
            let mut opt = crate::adam::Adam::new(&train_net.vs, 1e-3);
            let xb = Tensor::rand([16, inputs, h, w], (Kind::Float, Device::Cpu));
            let yb = Tensor::rand([16, 1, h, w], (Kind::Float, Device::Cpu));
            let steps = if scale <= 2 { 3 } else { 8 };
            let mut run_step = |n: &mut Network| {
                let o = n.net.forward_t(&xb, Some(&yb), &mask, true);
                let l = vae_loss(&o, &yb, &mask, &LossWeights::default(), None);
                opt.backward_step(&l.total);
            };
            run_step(&mut train_net);
            let t = Instant::now();
            for _ in 0..steps {
                run_step(&mut train_net);
            }
            let sps = (16 * steps) as f64 / t.elapsed().as_secs_f64();
            writeln!(
                out,
                "| {scale} | {inputs} | {params} | {threads} | {:.2} | {:.2} | {flips:.2} | {dihedral:.2} | {sps:.1} |",
                percentile(&times, 0.5),
                percentile(&times, 0.99)
            )?;
        }
    }
    writeln!(
        out,
        "(CPU: {}; OMP_WAIT_POLICY={})",
        std::fs::read_to_string("/proc/cpuinfo")
            .unwrap_or_default()
            .lines()
            .find_map(|l| l.strip_prefix("model name"))
            .map(|s| s.trim_start_matches([' ', '\t', ':']).to_owned())
            .unwrap_or_default(),
        std::env::var("OMP_WAIT_POLICY").unwrap_or_else(|_| "unset".into())
    )?;
    if scales.is_empty() {
        bail!("--bench-scales is empty");
    }
    Ok(ExitCode::SUCCESS)
}
