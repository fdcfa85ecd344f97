//! The `hetpatrol` command line, run as a user would.
use crate::util::{hetpatrol, reference_map_path, root, stderr, stdout, tmp_dir};

fn reference_args() -> Vec<String> {
    vec![
        "--map".into(),
        reference_map_path().display().to_string(),
        "--params".into(),
        root()
            .join("params/reference_ypacarai.yaml")
            .display()
            .to_string(),
    ]
}

fn run(args: &[String]) -> std::process::Output {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    hetpatrol(&refs)
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn simulate_json_has_every_field() {
    let mut args = vec![
        "simulate".to_owned(),
        "--episodes".into(),
        "4".into(),
        "--json".into(),
        "--drone-visited-square".into(),
    ];
    args.extend(reference_args());
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(stdout(&out).trim()).expect("one JSON object");
    for key in [
        "events_per_second",
        "episodes",
        "asv_event_fraction",
        "coverage_mean_by_step",
        "coverage90_step_mean",
        "gt_mean",
        "gt_fraction_above_half",
        "asv_idleness_mean_final",
        "total_idleness_mean_final",
        "weighted_idleness_final",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["episodes"], 4);
    assert_eq!(
        v["coverage_mean_by_step"].as_array().map(Vec::len),
        Some(321)
    );
    assert!(v["events_per_second"].as_f64().expect("number") > 0.0);
}

#[test]
fn simulate_defaults_to_the_embedded_lake_and_prints_a_table() {
    let out = hetpatrol(&[
        "simulate",
        "--episodes",
        "2",
        "--steps",
        "50",
        "--no-drones",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("ASV events                   100.0%"),
        "{text}"
    );
    assert!(text.contains("coverage at step"), "{text}");
}

/// Reads a little NPY header by hand: (descr, shape, data offset).
fn npy_header(bytes: &[u8]) -> (String, Vec<usize>, usize) {
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let dict = std::str::from_utf8(&bytes[10..10 + hlen]).expect("ascii header");
    let descr = dict
        .split("'descr': '")
        .nth(1)
        .and_then(|s| s.split('\'').next())
        .expect("descr")
        .to_owned();
    let shape = dict
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .expect("shape")
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    assert_eq!((10 + hlen) % 64, 0, "data is 64-byte aligned");
    (descr, shape, 10 + hlen)
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn dataset_writes_npy_files_and_a_sidecar() {
    let dir = tmp_dir("dataset");
    let mut args = vec![
        "dataset".to_owned(),
        "--set".into(),
        "test".into(),
        "--episodes".into(),
        "3".into(),
        "--quiet".into(),
        "--noise".into(),
        "fisheye".into(),
        "--drone-visited-square".into(),
        "--out".into(),
        dir.display().to_string(),
    ];
    args.extend(reference_args());
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let traj = std::fs::read(dir.join("trajectories_test.npy")).expect("trajectories");
    let (descr, shape, off) = npy_header(&traj);
    assert_eq!(descr, "|u1");
    assert_eq!(shape, vec![3, 321, 2, 57, 60]);
    assert_eq!(traj.len() - off, 3 * 321 * 2 * 57 * 60);
    // Channel 0 is 0/255 only; the visited count never falls within an episode.
    let frame = 2 * 57 * 60;
    let mut last = 0;
    for t in 0..321 {
        let ch0 = &traj[off + t * frame..off + t * frame + 57 * 60];
        assert!(ch0.iter().all(|&v| v == 0 || v == 255));
        let n = ch0.iter().filter(|&&v| v == 255).count();
        assert!(n >= last);
        last = n;
    }
    assert!(
        last as f64 / 2217.0 > 0.9,
        "fisheye + square covers the lake"
    );
    let gts = std::fs::read(dir.join("gts_test.npy")).expect("ground truths");
    let (_, shape, off) = npy_header(&gts);
    assert_eq!(shape, vec![3, 57, 60]);
    assert!(gts[off..].contains(&255), "each truth peaks at 1.0 → 255");
    let side: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("dataset_test.json")).expect("sidecar"))
            .expect("json");
    assert_eq!(side["seeds"], serde_json::json!([10000, 10002]));
    assert_eq!(side["params"]["drone"]["noise"], "fisheye");
    assert_eq!(
        side["params"]["estimator"]["influence_drone_visited_map"],
        true
    );

    // Checked by numpy itself where the test set-up provides a Python with numpy.
    if let Ok(python) = std::env::var("HETPATROL_PYTHON") {
        let script = format!(
            "import numpy as np; t = np.load('{0}/trajectories_test.npy', mmap_mode='r'); g = np.load('{0}/gts_test.npy'); \
             assert t.shape == (3, 321, 2, 57, 60) and t.dtype == np.uint8, t.shape; \
             assert g.shape == (3, 57, 60); assert set(np.unique(t[:, :, 0])) <= {{0, 255}}; print('numpy ok')",
            dir.display()
        );
        let out = std::process::Command::new(python)
            .args(["-c", &script])
            .output()
            .expect("run python");
        assert!(out.status.success(), "numpy: {}", stderr(&out));
        assert!(stdout(&out).contains("numpy ok"));
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "HETPATROL_PYTHON is not set under CI: the numpy check must run there"
        );
    }
}

#[test]
fn dynamic_dataset_has_a_truth_per_frame() {
    let dir = tmp_dir("dynamic");
    let out = hetpatrol(&[
        "dataset",
        "--set",
        "validation",
        "--episodes",
        "2",
        "--steps",
        "20",
        "--dynamic",
        "--quiet",
        "--out",
        &dir.display().to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let gts = std::fs::read(dir.join("gts_validation.npy")).expect("ground truths");
    let (_, shape, off) = npy_header(&gts);
    assert_eq!(shape.len(), 4);
    assert_eq!(&shape[..2], &[2, 20]);
    let cells = shape[2] * shape[3];
    assert_ne!(
        &gts[off..off + cells],
        &gts[off + cells..off + 2 * cells],
        "the truth moves between frames"
    );
}

#[test]
fn render_writes_a_png() {
    let dir = tmp_dir("render");
    let png = dir.join("fleet.png");
    let out = hetpatrol(&[
        "render",
        "--steps",
        "60",
        "--out",
        &png.display().to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let bytes = std::fs::read(&png).expect("png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
}

fn fails_with(args: &[&str], needle: &str) {
    let out = hetpatrol(args);
    assert_eq!(
        out.status.code(),
        Some(2),
        "exit code for {args:?}: {}",
        stderr(&out)
    );
    let err = stderr(&out);
    assert!(
        err.contains(needle),
        "{args:?}: expected {needle:?} in {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_gets_clear_errors() {
    let dir = tmp_dir("bad");
    let bad_map = dir.join("bad.txt");
    std::fs::write(&bad_map, "0 1 0\n1 7 1\n").expect("write");
    let m = bad_map.display().to_string();
    fails_with(
        &["simulate", "--episodes", "1", "--map", &m],
        "line 2, column 3",
    );
    std::fs::write(&bad_map, "0 1 0\n1 1\n").expect("write");
    fails_with(&["simulate", "--episodes", "1", "--map", &m], "line 2");
    let bad_json = dir.join("bad.geojson");
    std::fs::write(
        &bad_json,
        "{\"type\": \"Polygon\", \"coordinates\": [[[0, 0], [1, 0]]]}",
    )
    .expect("write");
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "--map",
            &bad_json.display().to_string(),
        ],
        "bad.geojson",
    );
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "--map",
            "/nonexistent/lake.txt",
        ],
        "/nonexistent/lake.txt",
    );
    fails_with(
        &["simulate", "--episodes", "1", "-p", "asv:lookahed:=3"],
        "lookahed",
    );
    fails_with(
        &["simulate", "--episodes", "1", "-p", "influence_radius:=-1"],
        "influence_radius",
    );
    fails_with(
        &["simulate", "--episodes", "1", "-p", "influence_side:=8"],
        "influence_side",
    );
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "-p",
            "world_sim:asv_starts:=[]",
        ],
        "asv_starts",
    );
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "-p",
            "coordinator:forgetting_factor:=2",
        ],
        "forgetting_factor",
    );
    let params = dir.join("p.yaml");
    std::fs::write(
        &params,
        "world_sim:\n  ros__parameters:\n    ground_truth:\n      max_peak: 3\n",
    )
    .expect("write");
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "--params",
            &params.display().to_string(),
        ],
        "ground_truth.max_peak",
    );
    std::fs::write(&params, "world_sim: [1, 2\n").expect("write");
    fails_with(
        &[
            "simulate",
            "--episodes",
            "1",
            "--params",
            &params.display().to_string(),
        ],
        "p.yaml",
    );
    fails_with(&["simulate", "--episodes", "0"], "--episodes");
    // The launcher refuses bad arguments before any node starts (domain 210, loopback only,
    // in case one did).
    fails_with(
        &["launch", "--domain", "210", "--respawn-delay=-1"],
        "--respawn-delay",
    );
    fails_with(&["launch", "--domain", "210", "--duration", "5x"], "5x");
    fails_with(
        &[
            "launch",
            "--domain",
            "210",
            "-p",
            "world_sim:external_vehicles:=[asv_9]",
        ],
        "external_vehicles",
    );
    fails_with(
        &[
            "launch",
            "--domain",
            "210",
            "-p",
            "asv:bridge:=carrier_pigeon",
        ],
        "carrier_pigeon",
    );
    // A real vehicle in the deterministic mode is a contradiction, named as such.
    fails_with(
        &[
            "launch",
            "--domain",
            "210",
            "--quiet",
            "-p",
            "world_sim:external_vehicles:=[asv_3]",
        ],
        "lockstep",
    );
    // The lake host's refusals, before any namespace, relay or participant exists.
    fails_with(&["launch", "--domain", "210", "--lake-host"], "--processes");
    let on_lake_host = |extra: &[&str], needle: &str| {
        let mut args = vec!["launch", "--domain", "210", "--processes", "--lake-host"];
        args.extend_from_slice(extra);
        fails_with(&args, needle);
    };
    on_lake_host(&["--link", "5:loss=lots"], "lots");
    // 8 ASVs and a drone on the lake, 3 nodes on the shore: 13 participants, one more than
    // RustDDS finds on a loopback.
    on_lake_host(
        &[
            "-p",
            "world_sim:asv_starts:=[60, 17, 68, 24, 61, 28, 53, 24, 60, 30, 62, 20, 64, 22, 66, 26]",
        ],
        "at most 12",
    );
    // Static peers need the LAN range: they could not reach a loopback-only participant.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hetpatrol"))
        .args(["launch", "--domain", "210"])
        .env("ROS_STATIC_PEERS", "10.77.0.2")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .env("HETPATROL_LOG", "warn")
        .output()
        .expect("run hetpatrol");
    let err = stderr(&out);
    assert!(
        !out.status.success()
            && err.contains("ROS_STATIC_PEERS needs ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET"),
        "{err}"
    );
}

/// `hetpatrol patrol --json` on the embedded lake: the report's schema, figures within their
/// ranges, and the truth oracle actually steering the guided planners.
#[test]
fn patrol_json_reports_every_pair_and_the_oracle_steers() {
    let patrol = |estimator: &str| -> serde_json::Value {
        let out = hetpatrol(&[
            "patrol",
            "--asv-planners",
            "lawnmower,greedy,mcts",
            "--drone-planners",
            "random",
            "--episodes",
            "2",
            "--frames",
            "40",
            "--estimator",
            estimator,
            "--json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_str(stdout(&out).trim()).expect("one JSON object")
    };
    let truth = patrol("truth");
    assert_eq!(truth["protocol"]["guidance"], "truth");
    assert_eq!(truth["protocol"]["episodes"], 2);
    assert_eq!(truth["protocol"]["seed"], 10_000);
    let times = &truth["random_frame_times"];
    assert!(
        times["80"].as_f64().is_some() && times["40"].as_f64().is_some(),
        "{times}"
    );
    for pair in ["lawnmower+random", "greedy+random", "mcts+random"] {
        let run = &truth["runs"][pair];
        for figure in [
            "asv_weighted_idleness",
            "asv_weighted_idleness_at_time",
            "total_weighted_idleness",
            "total_weighted_idleness_at_time",
            "mean_idleness",
        ] {
            let m = run[figure]["40"]["mean"].as_f64();
            assert!(
                m.is_some_and(|m| (0.0..=1.0).contains(&m)),
                "{pair} {figure}: {run}"
            );
        }
        let c90 = run["coverage90_frame"]["mean"].as_f64().expect("number");
        assert!((1.0..=41.0).contains(&c90), "{pair}: {c90}");
        assert!(run["w_rmse_mean"]["mean"].as_f64().is_some());
        // No fleet holds less than the instant's bound; less capacity, a higher bound.
        let bounds = &run["asv_weighted_idleness_bounds_at_time"];
        let at = |v: &serde_json::Value| v["40"]["mean"].as_f64().expect("number");
        assert!(at(&bounds["snapshot"]) <= at(&run["asv_weighted_idleness_at_time"]) + 1e-9);
        assert!(at(&bounds["steady"]) <= at(&bounds["steady_fresh_cells"]));
    }
    // 4 ASVs with the radius-2 disk (13 cells), moving 2 cells: 52 cells an aging, or 40
    // that a diagonal move adds (10 each, counted by hand).
    let cap = &truth["protocol"]["capacity_cells_per_aging"];
    assert_eq!(cap["every_disk_cell"], 52.0);
    assert_eq!(cap["fresh_cells"], 40.0);
    // The lawnmower reads no map, so the oracle cannot change it; greedy reads the truth
    // instead of the miopic map, so its paths, and the idleness they leave, differ.
    let miopic = patrol("miopic");
    assert_eq!(miopic["protocol"]["guidance"], "estimate");
    let figure = |v: &serde_json::Value, pair: &str| {
        v["runs"][pair]["asv_weighted_idleness"]["40"]["mean"].clone()
    };
    assert_eq!(
        figure(&truth, "lawnmower+random"),
        figure(&miopic, "lawnmower+random")
    );
    assert_ne!(
        figure(&truth, "greedy+random"),
        figure(&miopic, "greedy+random")
    );
}

/// `hetpatrol launch --record` then `hetpatrol replay` of the recording: the replay ends with
/// the live run's final metrics, writes its PNG, its CSV and an MCAP of its own; a file that is
/// not MCAP is a clear error (domains 211 and 212, loopback only).
#[test]
fn a_recorded_launch_replays_to_its_final_metrics() {
    let dir = tmp_dir("replay");
    let p = |f: &str| dir.join(f).display().to_string();
    let live = hetpatrol(&[
        "launch",
        "--domain",
        "211",
        "--quiet",
        "--events",
        "15",
        "--rtf",
        "0",
        "--estimator",
        "miopic",
        "--record",
        &p("run.mcap"),
        "--png",
        &p("live.png"),
        "--csv",
        &p("live.csv"),
    ]);
    assert!(live.status.success(), "launch: {}", stderr(&live));
    let replay = hetpatrol(&[
        "replay",
        &p("run.mcap"),
        "--domain",
        "212",
        "-p",
        "estimator:estimator:=miopic",
        "--png",
        &p("replay.png"),
        "--csv",
        &p("replay.csv"),
        "--out",
        &p("replay.mcap"),
    ]);
    assert!(replay.status.success(), "replay: {}", stderr(&replay));
    let last_row = |f: &str| {
        let text = std::fs::read_to_string(dir.join(f)).expect("a CSV");
        text.lines().last().expect("rows").to_owned()
    };
    assert_eq!(last_row("replay.csv"), last_row("live.csv"));
    assert!(last_row("live.csv").starts_with(|c: char| c.is_ascii_digit()));
    assert!(
        std::fs::metadata(dir.join("replay.png"))
            .expect("a PNG")
            .len()
            > 0
    );
    let out = std::fs::read(dir.join("replay.mcap")).expect("an MCAP");
    assert!(out.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");
    std::fs::write(dir.join("not.mcap"), "no").expect("written");
    let bad = hetpatrol(&["replay", &p("not.mcap"), "--domain", "212"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("is not an MCAP file"),
        "{}",
        stderr(&bad)
    );
}

/// A free-running launch recorded and replayed at its recorded pace: the replayed estimator
/// admits every water sample and snapshot the recording holds (domains 215 and 216). At 100×
/// real time a report often reaches the estimator before the clock that covers it, more than
/// the 5 s horizon ahead: it must wait for that clock, not be refused.
#[test]
fn a_free_running_recording_replays_with_all_its_data() {
    let dir = tmp_dir("replay-free");
    let p = |f: &str| dir.join(f).display().to_string();
    let free = ["-p", "lockstep:=false", "-p", "estimator:estimator:=miopic"];
    let mut args = vec![
        "launch",
        "--domain",
        "215",
        "--quiet",
        "--rtf",
        "100",
        "--duration",
        "20m",
    ];
    args.extend(free);
    let (bag, png, csv) = (p("run.mcap"), p("live.png"), p("live.csv"));
    args.extend(["--record", &bag, "--png", &png, "--csv", &csv]);
    let live = hetpatrol(&args);
    assert!(live.status.success(), "launch: {}", stderr(&live));
    let (png, csv) = (p("replay.png"), p("replay.csv"));
    let mut args = vec![
        "replay", &bag, "--domain", "216", "--png", &png, "--csv", &csv,
    ];
    args.extend(free);
    let replay = hetpatrol(&args);
    assert!(replay.status.success(), "replay: {}", stderr(&replay));
    let (recorded, admitted, line) = data_account(&replay);
    // 20 sim minutes: about ten moves of 102 s for each of 4 ASVs, a sample each, and the
    // drone's photos.
    assert!(recorded >= 20, "{line}");
    assert_eq!(admitted, recorded, "{line}\n{}", stderr(&replay));
}

/// The closing data account of a replay (`samples and snapshots: 45 recorded, 45 admitted
/// …`): (recorded, admitted, the line).
fn data_account(replay: &std::process::Output) -> (u64, u64, String) {
    let out = stdout(replay);
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("samples and snapshots: "))
        .unwrap_or_else(|| panic!("no data account in: {out}"))
        .to_owned();
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let [recorded, admitted] = numbers[..] else {
        panic!("{line}");
    };
    (recorded, admitted, line)
}

/// A wall-time recording (a real mission's kind) has no /clock. Replayed at 4× its pace, the
/// player plays the recording's own time on /clock and the nodes follow it, so they age their
/// maps by recorded seconds: the replay's metrics span the recorded mission and end with its
/// idleness, not a quarter of it as the wall clock would give, and every sample and snapshot
/// is admitted (domains 217 and 218).
#[test]
fn a_wall_time_recording_replays_faster_on_its_own_time() {
    let dir = tmp_dir("replay-wall");
    let p = |f: &str| dir.join(f).display().to_string();
    let (pond, starts) = crate::util::pond(&[0.15, 0.35, 0.55, 0.75, 0.5]);
    let fleet: Vec<String> = crate::util::pond_params(&pond, &starts[..4], &starts[4..])
        .into_iter()
        .flat_map(|o| ["-p".to_owned(), o])
        .collect();
    let fleet: Vec<&str> = fleet.iter().map(String::as_str).collect();
    let (bag, live_csv, replay_csv) = (p("run.mcap"), p("live.csv"), p("replay.csv"));
    let mut args = vec![
        "launch",
        "--wall-time",
        "--duration",
        "24",
        "--domain",
        "217",
        "--quiet",
    ];
    args.extend([
        "--estimator",
        "miopic",
        "--record",
        &bag,
        "--csv",
        &live_csv,
    ]);
    let live_png = p("live.png");
    args.extend(["--png", &live_png]);
    args.extend(&fleet);
    let live = hetpatrol(&args);
    assert!(live.status.success(), "launch: {}", stderr(&live));
    let replay_png = p("replay.png");
    let mut args = vec![
        "replay",
        &bag,
        "--rate",
        "4",
        "--domain",
        "218",
        "--csv",
        &replay_csv,
        "--png",
        &replay_png,
    ];
    args.extend([
        "-p",
        "use_sim_time:=false",
        "-p",
        "lockstep:=false",
        "-p",
        "estimator:estimator:=miopic",
    ]);
    args.extend(&fleet);
    let t0 = std::time::Instant::now();
    let replay = hetpatrol(&args);
    let wall = t0.elapsed().as_secs_f64();
    assert!(replay.status.success(), "replay: {}", stderr(&replay));
    let (recorded, admitted, line) = data_account(&replay);
    // 24 s at a sample per 2.5 s cell: about nine per ASV.
    assert!(recorded >= 20, "{line}");
    assert_eq!(admitted, recorded, "{line}\n{}", stderr(&replay));
    // It played faster than recorded (24 s of mission, start-up aside).
    assert!(wall < 24.0, "{wall} s");
    let rows = |f: &str| crate::util::metrics_rows(&std::fs::read_to_string(f).expect("a CSV"));
    let (live, replayed) = (rows(&live_csv), rows(&replay_csv));
    // The replay's stamps are the recording's: its metrics end where the mission's did (the
    // clock runs 2 s past the last message, and the coordinator reports once a second), and
    // span the mission, not the quarter of it that passed on the wall.
    let end = |r: &[crate::util::MetricsRow]| r.last().expect("metrics").stamp_s;
    let (a, b) = (end(&live), end(&replayed));
    assert!(
        (b - a).abs() <= 3.0,
        "the replay's metrics end at {b:.1}, the mission's at {a:.1}"
    );
    let span = |r: &[crate::util::MetricsRow]| end(r) - r[0].stamp_s;
    let (a, b) = (span(&live), span(&replayed));
    assert!(
        b >= 0.8 * a,
        "the replay's metrics span {b:.1} s of the {a:.1} s recorded"
    );
    // Idleness ages by recorded seconds: the end of the replay is where the mission ended.
    let (a, b) = (
        live.last().expect("metrics").mean_asv_idleness,
        replayed.last().expect("metrics").mean_asv_idleness,
    );
    assert!(
        (b - a).abs() <= 0.2 * a,
        "mean ASV idleness {b} at the replay's end, {a} at the mission's"
    );
}

/// One HTTP GET on loopback: the status line and the body.
fn http_get(addr: &str, path: &str) -> Option<(String, Vec<u8>)> {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .ok()?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).ok()?;
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n")?;
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let status = head.lines().next()?.to_owned();
    Some((status, raw[split + 4..].to_vec()))
}

/// `hetpatrol launch --view`: while the fleet runs, the page, the metrics as JSON and the
/// fleet's render as a PNG are served on loopback (domain 213, port 18731 of the test's own
/// network namespace).
#[test]
fn the_live_view_serves_the_page_the_metrics_and_the_render() {
    let dir = tmp_dir("view");
    let p = |f: &str| dir.join(f).display().to_string();
    let addr = "127.0.0.1:18731";
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hetpatrol"))
        .args([
            "launch",
            "--domain",
            "213",
            "--quiet",
            "--events",
            "400",
            "--rtf",
            "0",
            "--estimator",
            "miopic",
            "--png",
            &p("live.png"),
            "--csv",
            &p("live.csv"),
            "--view",
            addr,
        ])
        .env("HETPATROL_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run hetpatrol");
    let t0 = std::time::Instant::now();
    let mut metrics = None;
    while t0.elapsed() < std::time::Duration::from_secs(60) {
        if let Some((status, body)) = http_get(addr, "/metrics.json") {
            let v: serde_json::Value = serde_json::from_slice(&body).expect("JSON");
            if status.contains("200") && !v["rows"].as_array().expect("rows").is_empty() {
                metrics = Some(v);
                break;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let frame = http_get(addr, "/frame.png");
    let page = http_get(addr, "/");
    let missing = http_get(addr, "/nope");
    let _ = child.kill();
    let _ = child.wait();
    let metrics = metrics.expect("metrics while the fleet runs");
    let row = &metrics["rows"][0];
    for k in [
        "sim_time_s",
        "coverage",
        "weighted_idleness",
        "estimate_w_rmse",
    ] {
        assert!(row[k].is_number(), "{k} in {row}");
    }
    let (status, png) = frame.expect("the render");
    assert!(status.contains("200"), "{status}");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "a PNG");
    let (status, html) = page.expect("the page");
    assert!(status.contains("200"), "{status}");
    let html = String::from_utf8(html).expect("text");
    assert!(html.contains("/frame.png") && html.contains("/metrics.json"));
    assert!(missing.expect("an answer").0.contains("404"));
}

/// A hub that cannot start (here the estimator, its VAE-UNet weights missing) ends a launch in
/// threads at once with its reason, where the lockstep world would otherwise wait for its
/// estimate until interrupted (domain 214, loopback only).
#[test]
fn a_hub_that_cannot_start_ends_the_launch_with_its_reason() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hetpatrol"))
        .args([
            "launch",
            "--domain",
            "214",
            "--quiet",
            "--events",
            "20",
            "--rtf",
            "0",
            "--estimator",
            "vae",
            "-p",
            "estimator:models_dir:=/nonexistent/models",
        ])
        .env("HETPATROL_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run hetpatrol");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the launch was still waiting 60 s after its estimator failed");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut err)
        .expect("stderr");
    assert!(!status.success(), "{err}");
    assert!(err.contains("stopped before the end"), "{err}");
    assert!(
        err.contains("not found"),
        "the estimator's own reason: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
