//! The VAE-UNet estimator end to end (feature `vae`): the shipped models load and estimate,
//! `hetpatrol train` lowers the loss and resumes, `hetpatrol evaluate` prints its table and
//! JSON, and bad weights or datasets are clear errors. CPU only, tiny models, a few steps.
use std::sync::Arc;

use hetpatrol_estimator::select::{shipped_model_path, LakeDynamics, ModelFleet};
use hetpatrol_estimator::vae::VaeEstimator;
use hetpatrol_estimator::{Estimator, EstimatorChoice};
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{LoadedMap, NoiseKind};
use hetpatrol_world::lakes::random_lake_sized;

use crate::util::{hetpatrol, reference_map_path, refused, root, stderr, stdout, tmp_dir};

#[test]
fn every_shipped_model_loads_and_estimates_in_unit_range() {
    // Each model on its own fleet, on the embedded lake and on a 57×60 random lake; the
    // age-aware model on a drifting one.
    let fleets = [
        ("nodrone", false, NoiseKind::NoNoise, false, false),
        ("nonoise", true, NoiseKind::NoNoise, false, false),
        ("nonoise_dynamic", true, NoiseKind::NoNoise, false, true),
        ("fisheye", true, NoiseKind::FishEye, true, false),
        ("mean", true, NoiseKind::Mean, false, false),
    ];
    let lake = Arc::new(random_lake_sized(3, 57, 60, 0.3));
    for (name, drones, noise, square, changing_lake) in fleets {
        let dynamics = if changing_lake {
            LakeDynamics::Drifting
        } else {
            LakeDynamics::Static
        };
        let fleet = ModelFleet::on(drones.then_some(noise), dynamics);
        let path = shipped_model_path(&root().join("models"), fleet);
        assert!(path.ends_with(format!("{name}.safetensors")));
        let card = path.with_extension("json");
        let card: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&card).expect("card beside the weights"))
                .expect("card is JSON");
        assert_eq!(card["name"], name);
        let mut est = VaeEstimator::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for map in [
            Arc::new(hetpatrol_grid::default_lake().clone()),
            lake.clone(),
        ] {
            let mut params = FleetParams::defaults().expect("defaults");
            params.drone.noise = noise;
            params.estimator.estimator = EstimatorChoice::Miopic;
            params.estimator.influence_drone_visited_map = square;
            params.world.ground_truth.dynamic = changing_lake;
            if !drones {
                params = params.without_drones();
            }
            let loaded = LoadedMap::from_map(map.clone(), 170.0, "test lake").expect("map");
            let (mut fleet, _) = HeadlessBus::new(loaded, &params, 10_000).expect("fleet");
            for _ in 0..40 {
                fleet.step().expect("step");
            }
            let e = est.estimate(fleet.observations(), &map).expect("estimate");
            let std = e.std.expect("the VAE gives a deviation");
            assert_eq!(e.mean.len(), map.rows() * map.cols());
            for (i, (&m, &s)) in e.mean.iter().zip(&std).enumerate() {
                assert!(
                    m.is_finite() && (0.0..=1.0).contains(&m),
                    "{name}: mean {m}"
                );
                assert!(s.is_finite() && s >= 0.0, "{name}: std {s}");
                if !map.water_mask()[i] {
                    assert_eq!(m, 0.0, "{name}: land is zero");
                }
            }
        }
    }
}

#[test]
fn a_drifting_lake_gets_the_age_aware_model_by_default() {
    // `estimator: auto` (the default) on the default fleet: the static model on a static
    // lake and where peaks only come and go, the age-aware one where the truth drifts; the
    // measurements are kept over the estimate on a static lake only.
    for (dynamic, peak_change, file, kept) in [
        (false, 0, "nonoise.safetensors", true),
        (true, 0, "nonoise_dynamic.safetensors", false),
        (false, 300, "nonoise.safetensors", false),
        (true, 300, "nonoise_dynamic.safetensors", false),
    ] {
        let mut params = FleetParams::defaults().expect("defaults");
        params.estimator.models_dir = root().join("models").display().to_string();
        params.world.ground_truth.dynamic = dynamic;
        params.world.ground_truth.peak_change = peak_change;
        let loaded = LoadedMap::from_map(
            Arc::new(hetpatrol_grid::default_lake().clone()),
            170.0,
            "embedded lake",
        )
        .expect("map");
        let (mut fleet, _) = HeadlessBus::new(loaded, &params, 10_000).expect("fleet");
        let name = fleet.estimator().estimator_name().to_owned();
        assert!(
            name.contains(file),
            "dynamic {dynamic}, peaks {peak_change}: {name}"
        );
        assert_eq!(name.ends_with("+measured"), kept, "{name}");
        for _ in 0..5 {
            fleet.step().expect("step");
        }
    }
}

/// A JSON file the command wrote (state, card).
fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn train_lowers_the_loss_resumes_and_writes_its_card() {
    let out = tmp_dir("train");
    let o = out.display().to_string();
    let common = [
        "--threads",
        "1",
        "train",
        "--noise",
        "nonoise",
        "--scale",
        "32",
        "--batch",
        "8",
        "--frames-per-episode",
        "4",
        "--epoch-batches",
        "6",
        "--val-episodes",
        "2",
        "--lr",
        "3e-3",
        "--out",
        &o,
    ];
    let mut args: Vec<&str> = common.to_vec();
    args.extend(["--epochs", "2"]);
    let r = hetpatrol(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("β2 = 0"),
        "the log says the perceptual term is off"
    );
    let csv = std::fs::read_to_string(out.join("loss.csv")).expect("loss.csv");
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    assert!(rows[1][3] < rows[0][3], "train loss fell: {csv}");
    for f in [
        "best.safetensors",
        "best.adam.safetensors",
        "last.safetensors",
        "last.adam.safetensors",
        "state.json",
        "card.json",
        "loss.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let mut args: Vec<&str> = common.to_vec();
    let ckpt = out.join("last.safetensors").display().to_string();
    args.extend(["--epochs", "3", "--resume", &ckpt]);
    let r = hetpatrol(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("Adam moments from"),
        "resume continues the optimiser: {}",
        stderr(&r)
    );
    let state = read_json(&out.join("state.json"));
    assert_eq!(state["epoch"], 3);
    assert_eq!(state["step"], 18);
    let card = read_json(&out.join("card.json"));
    assert_eq!(card["scale"], 32);
    assert!(
        card["validation"]["imagine10"]["w_rmse"]
            .as_f64()
            .expect("number")
            > 0.0
    );

    // Fine-tuning another fleet's model from these weights: fresh progress, new episodes,
    // the origin and the rate schedule on the card.
    let tuned = tmp_dir("train-init");
    let t = tuned.display().to_string();
    let mut args: Vec<&str> = common[..common.len() - 1].to_vec();
    args.extend([&t, "--epochs", "1", "--init", &ckpt]);
    args.extend([
        "--lr-final",
        "1e-4",
        "--lake-rows",
        "20-30",
        "--lake-cols",
        "20-30",
    ]);
    let r = hetpatrol(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    let tuned_state = read_json(&tuned.join("state.json"));
    assert_eq!(tuned_state["step"], 6);
    assert_eq!(
        tuned_state["episodes"].as_u64().expect("episodes"),
        state["episodes"].as_u64().expect("episodes") + 12,
        "episodes continue after the ones the initial weights saw"
    );
    let card = read_json(&tuned.join("card.json"));
    assert_eq!(card["training"]["initialised_from"]["steps"], 18);
    let optimiser = card["training"]["optimiser"].as_str().expect("optimiser");
    assert!(
        optimiser.contains("falling linearly to 0.0001"),
        "{optimiser}"
    );
    assert!(
        card["training"]["lakes"]
            .as_str()
            .expect("lakes")
            .contains("20-30 rows"),
        "{card}"
    );

    // An age-aware model fine-tuned from the two-input one, on changing truths: the card
    // and the weights say it takes freshness, and the estimator loads it as such.
    let aged = tmp_dir("train-aged");
    let g = aged.display().to_string();
    let mut args: Vec<&str> = common[..common.len() - 1].to_vec();
    args.extend([&g, "--epochs", "1", "--init", &ckpt, "--freshness"]);
    args.extend(["--truths", "static,dynamic-peaks"]);
    let r = hetpatrol(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    let card = read_json(&aged.join("card.json"));
    assert_eq!(
        card["inputs"],
        serde_json::json!(["visited", "miopic", "freshness"])
    );
    assert_eq!(card["freshness_time_s"], 1800.0);
    assert!(card["training"]["ground_truths"]
        .as_str()
        .expect("truths")
        .starts_with("static,dynamic-peaks"));
    let net = hetpatrol_estimator::vae::Network::load(
        &aged.join("best.safetensors"),
        hetpatrol_estimator::vae::tch::Device::Cpu,
    )
    .expect("load");
    assert!(net.net.config().freshness);
    assert_eq!(net.net.freshness_time_s(), Some(1800.0));
    refused(
        &[
            "train",
            "--out",
            &g,
            "--epochs",
            "1",
            "--truths",
            "static,drifting",
        ],
        "drifting",
    );

    let r = hetpatrol(&[
        "train", "--init", &ckpt, "--resume", &ckpt, "--out", &t, "--epochs", "1",
    ]);
    assert!(
        !r.status.success(),
        "--init and --resume exclude each other"
    );
    let lone = tmp_dir("train-lone");
    let lone_ckpt = lone.join("last.safetensors");
    std::fs::copy(out.join("last.safetensors"), &lone_ckpt).expect("copy checkpoint");
    let lone_ckpt = lone_ckpt.display().to_string();
    // Resume without its progress names the missing file.
    refused(
        &[
            "train", "--resume", &lone_ckpt, "--out", &t, "--epochs", "1",
        ],
        "state.json",
    );
    std::fs::copy(out.join("state.json"), lone.join("state.json")).expect("copy state");
    std::fs::write(lone.join("last.adam.safetensors"), b"garbage").expect("write");
    // Unreadable moments are an error naming the file, not a silent restart.
    refused(
        &[
            "train", "--resume", &lone_ckpt, "--out", &t, "--epochs", "1",
        ],
        "last.adam.safetensors",
    );
    refused(
        &[
            "train",
            "--lake-rows",
            "40-20",
            "--out",
            &t,
            "--epochs",
            "1",
        ],
        "MIN ≤ MAX",
    );
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn evaluate_prints_a_table_and_json_keyed_by_model() {
    let png = tmp_dir("eval").join("curves.png");
    let map = reference_map_path().display().to_string();
    let p = png.display().to_string();
    let models = root().join("models").display().to_string();
    let r = hetpatrol(&[
        "evaluate",
        "--map",
        &map,
        "--params",
        "params/reference_ypacarai.yaml",
        "--episodes",
        "2",
        "--steps",
        "12",
        "--models",
        "nodrone,nonoise,knn,gp,miopic",
        "--gp-episodes",
        "1",
        "--gp-stride",
        "4",
        "--models-dir",
        &models,
        "--json",
        "--plot",
        &p,
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let v: serde_json::Value = serde_json::from_str(stdout(&r).trim()).expect("one JSON object");
    for m in ["nodrone", "nonoise", "knn", "gp", "miopic"] {
        for k in ["mse", "rmse", "w_rmse", "r2"] {
            assert!(v["models"][m][k].is_number(), "{m}.{k} in {v}");
        }
        assert_eq!(
            v["models"][m]["w_rmse_by_step"]
                .as_array()
                .expect("array")
                .len(),
            12
        );
    }
    // The report names its protocol: the thesis's by default, with each weights file's hash.
    let protocol = &v["protocol"];
    assert_eq!(protocol["name"], "thesis");
    assert_eq!(protocol["test"], "static");
    assert_eq!(protocol["episodes"], 2);
    assert_eq!(protocol["first_seed"], 10_000);
    assert_eq!(protocol["quantize"], true);
    assert_eq!(protocol["symmetries"], "none");
    assert_eq!(protocol["keep_measured"], false);
    assert_eq!(protocol["gp"]["episodes"], 1);
    let nonoise = root().join("models/nonoise.safetensors");
    let sha = std::process::Command::new("sha256sum")
        .arg(&nonoise)
        .output()
        .expect("sha256sum runs");
    let sha = String::from_utf8_lossy(&sha.stdout);
    assert_eq!(
        protocol["model_files"]["nonoise"]["sha256"].as_str(),
        sha.split_whitespace().next(),
        "the hash coreutils computes"
    );
    assert!(protocol["model_files"].get("knn").is_none());
    // A saved report prints and draws again without re-running the test.
    let dir = tmp_dir("eval-report");
    let saved = dir.join("report.json");
    std::fs::write(&saved, stdout(&r)).expect("report saved");
    let bars = dir.join("bars.png");
    let again = hetpatrol(&[
        "evaluate",
        "--report",
        &saved.display().to_string(),
        "--bars",
        &bars.display().to_string(),
    ]);
    assert!(again.status.success(), "{}", stderr(&again));
    let table = stdout(&again);
    assert!(table.contains("Protocol `Thesis`"), "{table}");
    let nonoise_w = format!(
        "{:.6}",
        v["models"]["nonoise"]["w_rmse"].as_f64().expect("number")
    );
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("| nonoise |") && l.contains(&nonoise_w)),
        "{table}"
    );
    assert!(bars.exists());
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"models\": 3}").expect("written");
    refused(
        &["evaluate", "--report", &bad.display().to_string()],
        "is not a report",
    );
    let r = hetpatrol(&[
        "evaluate",
        "--protocol",
        "deployed",
        "--map",
        &map,
        "--episodes",
        "1",
        "--steps",
        "2",
        "--models",
        "miopic",
        "--json",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let d: serde_json::Value = serde_json::from_str(stdout(&r).trim()).expect("one JSON object");
    assert_eq!(d["protocol"]["name"], "deployed");
    assert_eq!(d["protocol"]["quantize"], false);
    assert_eq!(d["protocol"]["symmetries"], "dihedral");
    assert_eq!(d["protocol"]["keep_measured"], true);
    assert!(png.exists());
    // The same episode with and without the exact measurements kept: by step 30 the drone
    // has covered part of the lake, and keeping its values can only help the network there.
    let run_with = |keep: &str, symmetries: &str, json: bool| {
        let keep = format!("estimator:keep_measured:={keep}");
        let symmetries = format!("estimator:symmetries:={symmetries}");
        let mut args = vec![
            "evaluate",
            "--protocol",
            "params",
            "--map",
            &map,
            "--params",
            "params/reference_ypacarai.yaml",
            "-p",
            &keep,
            "-p",
            &symmetries,
            "--episodes",
            "1",
            "--steps",
            "30",
            "--models",
            "nonoise",
            "--models-dir",
            &models,
        ];
        if json {
            args.push("--json");
        }
        let r = hetpatrol(&args);
        assert!(r.status.success(), "{}", stderr(&r));
        stdout(&r)
    };
    let run = |keep: &str, json: bool| run_with(keep, "dihedral", json);
    let table = run("false", false);
    assert!(table.contains("| nonoise |"), "{table}");
    assert!(table.contains("keep_measured false"), "{table}");
    assert!(table.contains("symmetries dihedral"), "{table}");
    let scores = |out: String| {
        let v: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
        let at_29 = v["models"]["nonoise"]["w_rmse_by_step"][29]
            .as_f64()
            .expect("number");
        (
            v["models"]["nonoise"]["w_rmse"].as_f64().expect("number"),
            at_29,
        )
    };
    let (kept, raw) = (scores(run("true", true)).1, scores(run("false", true)).1);
    assert!(kept < raw, "keeping measurements: {kept} against {raw}");
    // `params` takes the settings from -p; the presets refuse a -p that contradicts them.
    let one_pass = run_with("true", "none", false);
    assert!(one_pass.contains("symmetries none"), "{one_pass}");
    refused(
        &[
            "evaluate",
            "--map",
            &map,
            "-p",
            "estimator:symmetries:=flips",
            "--models",
            "nonoise",
        ],
        "--protocol params",
    );
    refused(
        &[
            "evaluate",
            "--protocol",
            "params",
            "--map",
            &map,
            "-p",
            "estimator:symmetries:=octagonal",
            "--models",
            "nonoise",
        ],
        "unknown variant `octagonal`",
    );
}

#[test]
fn missing_or_corrupt_weights_and_datasets_are_clear_errors() {
    let dir = tmp_dir("bad");
    let bad = dir.join("broken.safetensors");
    std::fs::write(&bad, b"\x08\0\0\0\0\0\0\0{garbage").expect("write");
    let b = bad.display().to_string();
    let r = hetpatrol(&[
        "evaluate",
        "--episodes",
        "1",
        "--steps",
        "2",
        "--models",
        &b,
    ]);
    assert!(!r.status.success());
    assert!(stderr(&r).contains("broken.safetensors"), "{}", stderr(&r));
    let missing = dir.join("none.safetensors").display().to_string();
    let r = hetpatrol(&[
        "evaluate",
        "--episodes",
        "1",
        "--steps",
        "2",
        "--models",
        &missing,
    ]);
    assert!(
        stderr(&r).contains("none.safetensors") && stderr(&r).contains("knn"),
        "{}",
        stderr(&r)
    );
    // A dataset whose frames do not fit the map.
    std::fs::write(dir.join("trajectories_train.npy"), npy_u8(&[2, 3, 2, 5, 5])).expect("write");
    std::fs::write(dir.join("gts_train.npy"), npy_u8(&[2, 5, 5])).expect("write");
    let d = dir.display().to_string();
    let o = dir.join("out").display().to_string();
    let r = hetpatrol(&["train", "--dataset", &d, "--epochs", "1", "--out", &o]);
    assert!(!r.status.success());
    assert!(
        stderr(&r).contains("trajectories_train.npy") && stderr(&r).contains("shape"),
        "{}",
        stderr(&r)
    );
}

/// A zero-filled uint8 NPY file of `shape`.
fn npy_u8(shape: &[usize]) -> Vec<u8> {
    let mut bytes = hetpatrol_learn::npy::header(hetpatrol_learn::npy::Dtype::U8, shape);
    bytes.resize(bytes.len() + shape.iter().product::<usize>(), 0);
    bytes
}
