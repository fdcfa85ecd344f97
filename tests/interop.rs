//! A real ROS 2 peer: rclpy (ROS 2 Kilted, Fast DDS, from PyPI) against the Rust nodes.
//!
//! Needs the venv of `scripts/setup-ros-venv`, named by `HETPATROL_ROS_PYTHON`. Without that
//! variable the tests print why and pass without running; with it set, a venv that cannot
//! import rclpy, hetpatrol_msgs and mavros_msgs fails them loudly. Every rclpy process runs with
//! `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` and a domain of its own (140, 141, …).
// A failed unwrap is the test's failure report.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, AtomicU16, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hetpatrol::launch::{run_in_process, LaunchPlan};
use hetpatrol_grid::{Cell, LatLon};
use hetpatrol_shell::{Discovery, NodeSetup, Shutdown};

use crate::util::{rclpy_command, ros_python, script, text};

fn domain() -> Discovery {
    static NEXT: AtomicU16 = AtomicU16::new(140);
    Discovery::localhost(NEXT.fetch_add(1, Ordering::SeqCst))
}

fn rclpy(py: &std::path::Path, d: Discovery, name: &str, args: &[String]) -> Output {
    rclpy_command(py, d.domain_id, name)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {name}: {e}"))
}

/// The default fleet (seed 10000, the miopic estimate) at `rtf` times real time on `d`, in
/// threads of this process; stop it with the shutdown, then join the thread.
fn default_fleet(
    d: Discovery,
    rtf: u32,
) -> (
    LaunchPlan,
    Shutdown,
    std::thread::JoinHandle<anyhow::Result<hetpatrol::launch::LiveRun>>,
) {
    let plan = LaunchPlan::load(
        None,
        &[
            "world_sim:seed:=10000".to_owned(),
            format!("world_sim:real_time_factor:={rtf}"),
            "estimator:estimator:=miopic".to_owned(),
        ],
    )
    .unwrap();
    let sd = Shutdown::new();
    let fleet = {
        let (plan, sd) = (plan.clone(), sd.clone());
        std::thread::spawn(move || run_in_process(&plan, d, &sd, true))
    };
    (plan, sd, fleet)
}

#[test]
fn rclpy_reads_the_estimate_and_its_georeferenced_grid() {
    let Some(py) = ros_python() else { return };
    let d = domain();
    let (plan, sd, fleet) = default_fleet(d, 500);
    std::thread::sleep(Duration::from_secs(2));
    let map = &plan.loaded.map;
    let land = map.rows() * map.cols() - map.water_count();
    let cell = plan.params.world.cell_size_m;
    let t0 = Instant::now();
    let out = rclpy(
        &py,
        d,
        "listen_estimate.py",
        &[
            map.rows().to_string(),
            map.cols().to_string(),
            cell.to_string(),
            land.to_string(),
            "20".to_owned(),
        ],
    );
    let took = t0.elapsed();
    sd.request();
    let _ = fleet.join();
    assert!(out.status.success(), "rclpy listener: {}", text(&out));
    eprintln!(
        "rclpy listener ({took:.1?} with interpreter start): {}",
        text(&out)
    );
}

/// What `ros2 node list`, `ros2 topic list -t`, `ros2 param` and rqt's monitors see of the
/// default fleet: every node in the graph, the estimate's and the diagnostics' topics with
/// their types, the estimator's parameters (a live one set and read back, read-only and
/// undeclared ones refused with a reason), a refused sample counted on `/diagnostics`, and the
/// refusal of a set on `/rosout`.
#[test]
fn rclpy_sees_the_graph_parameters_and_diagnostics() {
    let Some(py) = ros_python() else { return };
    let d = domain();
    let (plan, sd, fleet) = default_fleet(d, 50);
    let roster = plan.params.world.roster().unwrap();
    let mut nodes: Vec<String> = ["/world_sim", "/estimator", "/coordinator"]
        .map(str::to_owned)
        .to_vec();
    nodes.extend((0..roster.asvs).map(|k| format!("/asv_{k}/asv")));
    nodes.extend((0..roster.drones).map(|k| format!("/drone_{k}/drone_camera")));
    let mut args = vec!["60".to_owned()];
    args.extend(nodes);
    let out = rclpy(&py, d, "introspect.py", &args);
    sd.request();
    let _ = fleet.join();
    assert!(out.status.success(), "rclpy introspection: {}", text(&out));
    eprintln!("rclpy introspection: {}", text(&out));
}

/// `hetpatrol launch --record`: a deterministic run recorded by the recorder node reads back
/// in mcap-ros2-support (the decoder of Foxglove's MCAP tools) from the schemas in the file
/// alone: every message of every topic decodes, and the last `/importance_estimate` recorded
/// is the live estimator's final estimate, value for value.
#[test]
fn a_recorded_run_decodes_in_mcap_ros2_with_the_final_estimate() {
    let Some(py) = ros_python() else { return };
    let d = domain();
    let plan = LaunchPlan::load(
        None,
        &[
            "world_sim:seed:=10000".to_owned(),
            "world_sim:max_events:=30".to_owned(),
            "world_sim:real_time_factor:=0".to_owned(),
            "estimator:estimator:=miopic".to_owned(),
        ],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.mcap");
    let recorder = hetpatrol::record::Recorder::start(&plan.file, d, &bag).unwrap();
    let live = run_in_process(&plan, d, &Shutdown::new(), true).unwrap();
    let counts = recorder.finish().unwrap();
    let out = rclpy(&py, d, "read_bag.py", &[bag.display().to_string()]);
    assert!(out.status.success(), "read_bag: {}", text(&out));
    let read: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(read["profile"], "ros2");
    let topics = read["topics"].as_object().unwrap();
    // Every message recorded decodes, topic by topic.
    assert_eq!(topics.len(), counts.len(), "{topics:?} vs {counts:?}");
    for (topic, n) in &counts {
        assert_eq!(topics[topic]["decoded"], *n, "{topic}");
    }
    let mut want = vec![
        "/clock",
        "/map",
        "/map/datum",
        "/world/ground_truth",
        "/lockstep/tick",
        "/tf",
        "/importance_estimate",
        "/importance_estimate/grid",
        "/importance_estimate/image",
        "/idleness/asv",
        "/idleness/total",
        "/idleness/asv/grid",
        "/idleness/total/image",
        "/fleet/metrics",
        "/asv_0/claim",
        "/diagnostics",
        "/asv_0/pose",
        "/asv_0/fix",
        "/asv_0/water_sample",
        "/asv_0/goal",
        "/asv_0/goal/fix",
        "/drone_0/capture",
        "/drone_0/snapshot",
    ];
    want.retain(|t| !topics.contains_key(*t));
    assert!(want.is_empty(), "not recorded: {want:?}");
    assert_eq!(topics["/tf"]["type"], "tf2_msgs/msg/TFMessage");
    let expected =
        hetpatrol_shell::convert::grid_array(&plan.loaded.map, &live.estimator.estimate().mean);
    let last = &read["last_estimate"];
    let data: Vec<f32> = last["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(
        data, expected.data,
        "the last recorded estimate is the final one"
    );
    assert_eq!(last["dims"][0][0], "rows");
}

/// `package.xml` is valid for catkin_pkg (what colcon and rosdep parse), and the layout
/// `scripts/install-ros` writes is what `ros2 run hetpatrol NODE` reads: the package in the
/// ament index of the prefix (ament_index_python), each node at `lib/hetpatrol/NODE`. The
/// executables here are stand-ins (scripts that run the `hetpatrol` binary), since
/// building the node binaries is the release build's work; the layout is what is tested.
#[test]
fn ros2_run_finds_the_installed_package() {
    let Some(py) = ros_python() else { return };
    let nodes = [
        "world_sim",
        "asv",
        "drone_camera",
        "estimator",
        "coordinator",
        "fleet_monitor",
        "fleet_recorder",
    ];
    let bins = tempfile::tempdir().unwrap();
    for n in nodes {
        let exe = bins.path().join(n);
        let body = format!(
            "#!/bin/sh\nexec {} \"$@\"\n",
            env!("CARGO_BIN_EXE_hetpatrol")
        );
        std::fs::write(&exe, body).unwrap();
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let prefix = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let install = Command::new(root.join("scripts/install-ros"))
        .arg(prefix.path())
        .arg("--from")
        .arg(bins.path())
        .output()
        .unwrap();
    assert!(install.status.success(), "install-ros: {}", text(&install));
    let setup = std::fs::read_to_string(prefix.path().join("local_setup.sh")).unwrap();
    assert!(setup.contains("AMENT_PREFIX_PATH"), "{setup}");
    let out = Command::new(&py)
        .arg(script("find_package.py"))
        .args(nodes)
        .env("AMENT_PREFIX_PATH", prefix.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "find_package: {}", text(&out));
    let found: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(found["executables"].as_object().unwrap().len(), nodes.len());
    assert_eq!(found["version"], env!("CARGO_PKG_VERSION"));
    let depends = found["exec_depends"].as_array().unwrap();
    assert!(depends.iter().any(|d| d == "hetpatrol_msgs"), "{depends:?}");
}

/// `/rosout` carries the nodes' log: an rclpy node sends the estimator a NaN sample and reads
/// the estimator's refusal back as an `rcl_interfaces/Log` at WARN.
#[test]
fn rclpy_reads_a_refusal_on_rosout() {
    let Some(py) = ros_python() else { return };
    let d = domain();
    let (_, sd, fleet) = default_fleet(d, 100);
    let out = rclpy(&py, d, "rosout_probe.py", &["30".to_owned()]);
    sd.request();
    let _ = fleet.join();
    assert!(out.status.success(), "rosout probe: {}", text(&out));
    let line = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    let msg = v["refusal"]["msg"].as_str().unwrap();
    assert!(msg.contains("water_sample"), "{v}");
    eprintln!("rosout: {v}");
}

/// What the boat script reports.
struct BoatLog {
    setpoints: Vec<LatLon>,
    samples: Vec<LatLon>,
}

fn boat_log(out: &Output) -> BoatLog {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON from the boat: {}", text(out)));
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    let pts = |key: &str| -> Vec<LatLon> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| LatLon::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect()
    };
    BoatLog {
        setpoints: pts("setpoints"),
        samples: pts("samples"),
    }
}

/// A wall-time fleet of 3 simulated ASVs and 1 drone on a pond, which a boat played by rclpy
/// joins as `asv_3` through `bridge`; the boat's planner steers it, and its samples and track
/// reach the estimator and the coordinator.
fn real_boat_joins_a_wall_time_fleet(bridge: &str) {
    let Some(py) = ros_python() else { return };
    let d = domain();
    let (pond, starts) = crate::util::pond(&[0.2, 0.4, 0.6, 0.8, 0.5]);
    let seconds = 30.0;
    let o: Vec<String> = crate::util::pond_params(&pond, &starts[..4], &starts[4..])
        .into_iter()
        .chain([
            "world_sim:external_vehicles:=[asv_3]".to_owned(),
            format!("world_sim:duration_s:={}", seconds + 8.0),
            format!("/asv_3/asv:bridge:={bridge}"),
            "use_sim_time:=false".to_owned(),
            "lockstep:=false".to_owned(),
            // The miopic estimate shows the boat's values exactly where it sampled.
            "estimator:estimator:=miopic".to_owned(),
        ])
        .collect();
    let plan = LaunchPlan::load(None, &o).unwrap();
    assert!(!plan
        .roster
        .is_simulated(hetpatrol_protocol::AgentId::asv(3)));
    let sd = Shutdown::new();
    let fleet = {
        let (plan, sd) = (plan.clone(), sd.clone());
        std::thread::spawn(move || run_in_process(&plan, d, &sd, true))
    };
    let georef = &plan.loaded.georef;
    let start = georef.cell_to_latlon(starts[3]);
    let value = 0.625f32;
    // Which cells ever held the boat's value in a published estimate (a drone snapshot or a
    // simulated ASV may overwrite one later, as it should).
    let stop = Arc::new(AtomicBool::new(false));
    let watcher = {
        let stop = stop.clone();
        let n = plan.loaded.map.rows() * plan.loaded.map.cols();
        std::thread::spawn(move || {
            let mut node = NodeSetup::new(
                d,
                hetpatrol_params::ParamsFile::empty(),
                "/",
                "estimate_watcher",
                Shutdown::new(),
            )
            .unwrap()
            .node()
            .unwrap();
            let sub = node
                .subscription(&hetpatrol_msgs::topics::IMPORTANCE_ESTIMATE, None)
                .unwrap();
            let mut held = vec![false; n];
            while !stop.load(Ordering::SeqCst) {
                while let Ok(Some((m, _))) = sub.inner().take() {
                    for (h, &v) in held.iter_mut().zip(&m.data) {
                        *h |= v == value;
                    }
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            held
        })
    };
    let out = rclpy(
        &py,
        d,
        "real_boat.py",
        &[
            bridge.to_owned(),
            "asv_3".to_owned(),
            start.lat.to_string(),
            start.lon.to_string(),
            "2.0".to_owned(),
            value.to_string(),
            seconds.to_string(),
        ],
    );
    let live = fleet.join().unwrap();
    stop.store(true, Ordering::SeqCst);
    let held = watcher.join().unwrap();
    assert!(out.status.success(), "the boat: {}", text(&out));
    let live = live.expect("the fleet ran to its end");
    let log = boat_log(&out);
    let map = &plan.loaded.map;
    // The planner steered the boat: several setpoints, each on water.
    let targets: Vec<Cell> = log
        .setpoints
        .iter()
        .map(|&p| georef.latlon_to_cell(p).expect("a setpoint on the grid"))
        .collect();
    assert!(targets.len() >= 3, "setpoints {:?}", log.setpoints);
    for c in &targets {
        assert!(map.is_water(*c), "setpoint at {c} is on land");
    }
    // Its samples are in the estimate, at the cells where it took them.
    let sampled: std::collections::BTreeSet<Cell> = log
        .samples
        .iter()
        .filter_map(|&p| georef.latlon_to_cell(p))
        .collect();
    assert!(
        sampled.len() >= 3,
        "the boat crossed only {} cells",
        sampled.len()
    );
    let holding = sampled
        .iter()
        .filter(|&&c| held[map.index(c).unwrap()])
        .count();
    // The boat's last sample may go out after the estimator's last estimate, and one that
    // straddles a cell edge may land in the cell next door.
    assert!(
        holding * 10 >= sampled.len() * 8,
        "only {holding} of the {} cells the boat sampled ever held its value",
        sampled.len()
    );
    // The coordinator reset idleness along its track.
    let idl = live.coordinator.idleness().asv();
    let mean = |cells: &mut dyn Iterator<Item = usize>| {
        let v: Vec<f32> = cells.map(|i| idl[i]).collect();
        v.iter().sum::<f32>() / v.len().max(1) as f32
    };
    let on_track = mean(&mut sampled.iter().map(|&c| map.index(c).unwrap()));
    let everywhere = mean(&mut map.water_cells().iter().map(|&c| map.index(c).unwrap()));
    assert!(
        on_track < 0.5 * everywhere,
        "ASV idleness on the boat's track {on_track}, over the pond {everywhere}"
    );
    let bad: Vec<_> = live
        .rejects
        .counts()
        .into_iter()
        .filter(|(t, _, _)| t.starts_with("/asv_3"))
        .collect();
    assert!(bad.is_empty(), "the boat's messages were refused: {bad:?}");
    eprintln!(
        "{bridge} boat: {} setpoints, {} cells sampled, idleness {on_track:.3} on its track vs {everywhere:.3}",
        targets.len(),
        sampled.len()
    );
}

#[test]
fn a_mavros_boat_joins_a_wall_time_fleet() {
    real_boat_joins_a_wall_time_fleet("mavros");
}

#[test]
fn a_plain_ros_boat_joins_a_wall_time_fleet() {
    real_boat_joins_a_wall_time_fleet("ros");
}

/// rcl itself (rclpy's YAML parser, as `ros2 run … --params-file` uses it) reads the shipped
/// params files, and two files laid one over the other, to the values our nodes read.
#[test]
fn rcl_reads_the_params_files_to_the_values_the_nodes_read() {
    use hetpatrol_fleet::FleetParams;
    use hetpatrol_params::ParamsFile;
    let Some(py) = ros_python() else { return };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let later = crate::util::tmp_dir("rcl_params").join("later.yaml");
    std::fs::write(
        &later,
        "/**:\n  ros__parameters:\n    influence_radius: 3.0\n\
         asv:\n  ros__parameters:\n    planner: mcts\n    mcts_rollouts: 40\n\
         world_sim:\n  ros__parameters:\n    asv_starts: [30, 20, 31, 21]\n    ground_truth:\n      max_peaks: 3\n",
    )
    .unwrap();
    let cases = [
        vec![root.join("params/fleet_default.yaml")],
        vec![root.join("params/reference_ypacarai.yaml")],
        vec![root.join("params/fleet_default.yaml"), later.clone()],
    ];
    let nodes = [
        "world_sim",
        "asv",
        "drone_camera",
        "coordinator",
        "estimator",
    ];
    for files in &cases {
        let args: Vec<String> = files
            .iter()
            .map(|f| f.display().to_string())
            .chain(std::iter::once("--".to_owned()))
            .chain(nodes.iter().map(|n| (*n).to_owned()))
            .collect();
        let out = rclpy(&py, domain(), "read_params.py", &args);
        assert!(
            out.status.success(),
            "rcl refused {files:?}: {}",
            text(&out)
        );
        let rcl: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

        let mut file = ParamsFile::load(&files[0]).unwrap();
        for f in &files[1..] {
            file.merge(ParamsFile::load(f).unwrap());
        }
        let ours = FleetParams::from_file(&file).unwrap();
        let sections = [
            serde_json::to_value(&ours.world).unwrap(),
            serde_json::to_value(&ours.asv).unwrap(),
            serde_json::to_value(&ours.drone).unwrap(),
            serde_json::to_value(&ours.coordinator).unwrap(),
            serde_json::to_value(&ours.estimator).unwrap(),
        ];
        for (node, section) in nodes.iter().zip(sections) {
            let mut flat = serde_json::Map::new();
            flatten("", &section, &mut flat);
            let mut compared = 0;
            for (name, value) in rcl[node].as_object().unwrap() {
                let Some(mine) = flat.get(name) else {
                    // ROS-wide names, and `/**` names this node does not declare.
                    continue;
                };
                let same = match (mine.as_f64(), value.as_f64()) {
                    (Some(a), Some(b)) => a == b,
                    _ => mine == value,
                };
                assert!(same, "{files:?} {node}.{name}: ours {mine}, rcl {value}");
                compared += 1;
            }
            assert!(
                compared >= 3,
                "{files:?} {node}: only {compared} parameters compared"
            );
        }
        if files.len() == 2 {
            assert_eq!(ours.asv.planner, hetpatrol_asv::AsvPlanner::Mcts);
            assert_eq!(ours.world.asv_starts, vec![[30, 20], [31, 21]]);
            assert_eq!(ours.world.ground_truth.max_peaks, 3);
            assert_eq!(ours.coordinator.influence_radius, 3.0);
            assert!(!ours.world.ground_truth.dynamic, "kept from the first file");
        }
    }
}

/// Nested maps as rcl names them: `a.b`.
fn flatten(
    prefix: &str,
    v: &serde_json::Value,
    out: &mut serde_json::Map<String, serde_json::Value>,
) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out);
            }
        }
        other => {
            out.insert(prefix.to_owned(), other.clone());
        }
    }
}
