//! The fleet over real DDS, in this process: one participant per node, loopback only, a
//! domain id of its own per test.
//!
//! The key test replays a headless episode through the node shells and checks that every
//! event, the final miopic map, the visited mask and both idleness maps are identical: one
//! implementation, two transports. The others start nodes in different orders and late,
//! check the latched topics late joiners get, and feed malformed messages to the estimator.
// A failed unwrap is the test's failure report.
#![allow(clippy::unwrap_used)]
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hetpatrol::config::FleetParams;
use hetpatrol::fleet::Fleet;
use hetpatrol::launch::{run_in_process, FleetPlan};
use hetpatrol_grid::{Cell, GridMap};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::geometry_msgs::Point;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
use hetpatrol_msgs::nav_msgs::OccupancyGrid;
use hetpatrol_msgs::std_msgs::{Float32MultiArray, Header};
use hetpatrol_shell::ros2_client::Subscription;
use hetpatrol_shell::{convert, qos, Discovery, NodeSetup, RosNode, Shutdown};
use hetpatrol_world::ros::WorldConfig;

/// Domain ids for this binary's DDS tests: 120, 121, … (one per test; all below 232).
fn domain() -> Discovery {
    static NEXT: AtomicU16 = AtomicU16::new(120);
    Discovery::localhost(NEXT.fetch_add(1, Ordering::SeqCst))
}

/// The fleet with `overrides`; the estimator is the miopic map (as in the headless fleet)
/// unless an override names another.
fn plan(overrides: &[&str], seed: u64) -> FleetPlan {
    let o: Vec<String> = std::iter::once("estimator:estimator:=miopic")
        .chain(overrides.iter().copied())
        .map(str::to_owned)
        .collect();
    FleetPlan::load(None, &o, Some(seed)).expect("valid plan")
}

/// Polls `sub` until a message arrives, or panics after `secs` naming `what`.
fn wait_for<T: 'static + serde::de::DeserializeOwned>(
    sub: &Subscription<T>,
    what: &str,
    secs: u64,
) -> T {
    let t0 = Instant::now();
    loop {
        match sub.take() {
            Ok(Some((m, _))) => return m,
            Ok(None) => {}
            Err(e) => panic!("{what}: {e}"),
        }
        assert!(
            t0.elapsed() < Duration::from_secs(secs),
            "{what} never arrived within {secs} s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs `f` with a shutdown that a watchdog requests after `limit`; says whether it had to.
/// A lockstep that stalls then fails its test, with the nodes' warnings (the world says what
/// it waits for after 10 s) in the test's output, instead of hanging the suite.
fn with_watchdog<T>(limit: Duration, f: impl FnOnce(&Shutdown) -> T) -> (T, bool) {
    use std::sync::atomic::AtomicBool;
    let _ = tracing_subscriber::fmt()
        .with_test_writer()
        .with_env_filter("warn")
        .try_init();
    let shutdown = Shutdown::new();
    let finished = Arc::new(AtomicBool::new(false));
    let fired = Arc::new(AtomicBool::new(false));
    let watchdog = {
        let (shutdown, finished, fired) = (shutdown.clone(), finished.clone(), fired.clone());
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while !finished.load(Ordering::SeqCst) {
                if t0.elapsed() > limit {
                    fired.store(true, Ordering::SeqCst);
                    shutdown.request();
                    return;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        })
    };
    let out = f(&shutdown);
    finished.store(true, Ordering::SeqCst);
    let _ = watchdog.join();
    (out, fired.load(Ordering::SeqCst))
}

fn headless(params: &FleetParams, seed: u64, steps: usize) -> (Fleet, Vec<hetpatrol_world::Event>) {
    let map = Arc::new(hetpatrol_grid::default_lake().clone());
    let (mut fleet, _) = Fleet::new(map, params, seed).expect("fleet");
    let mut events = Vec::new();
    for _ in 0..steps {
        events.push(fleet.step().expect("step").clone());
    }
    (fleet, events)
}

fn check_identical(overrides: &[&str], seed: u64, steps: u64) {
    let plan = plan(overrides, seed);
    let cfg = WorldConfig {
        max_events: Some(steps),
        ..WorldConfig::default()
    };
    let (live, stalled) = with_watchdog(Duration::from_secs(180), |shutdown| {
        run_in_process(&plan, domain(), &cfg, shutdown)
    });
    let live = live.expect("live run");
    assert!(
        !stalled,
        "the lockstep stalled after {} of {steps} events (warnings above say who waited)",
        live.world.events.len()
    );
    let mut params = plan.params.clone();
    params.world.seed = seed;
    let (fleet, events) = headless(&params, seed, steps as usize);
    assert_eq!(live.world.events.len(), events.len());
    for (t, (l, h)) in live.world.events.iter().zip(&events).enumerate() {
        assert_eq!(l.index, h.index, "event {t}");
        assert_eq!(l.time.to_bits(), h.time.to_bits(), "event {t}: time");
        assert_eq!(l.asv_moved, h.asv_moved, "event {t}");
        let captured: Vec<bool> = h.drones.iter().map(|d| d.captured).collect();
        assert_eq!(l.captured, captured, "event {t}: captures");
        if h.asv_moved {
            let ends: Vec<Cell> = h.asvs.iter().map(|r| r.motion.end).collect();
            assert_eq!(l.asvs, ends, "event {t}: ASV cells");
            let samples: Vec<_> = h.asvs.iter().map(|r| r.samples.clone()).collect();
            assert_eq!(l.samples, samples, "event {t}: samples");
        }
        for (k, d) in h.drones.iter().enumerate() {
            if d.captured {
                assert_eq!(l.drones[k], d.cell, "event {t}: drone {k}");
            }
        }
    }
    assert_eq!(live.world.world.asvs(), fleet.world().asvs());
    assert_eq!(live.world.world.drones(), fleet.world().drones());
    assert_eq!(
        live.observations.miopic(),
        fleet.observations().miopic(),
        "final miopic map"
    );
    assert_eq!(
        live.observations.visited().as_slice(),
        fleet.observations().visited().as_slice(),
        "final visited mask"
    );
    assert_eq!(
        live.coordinator.visited().as_slice(),
        fleet.observations().visited().as_slice()
    );
    assert_eq!(
        live.coordinator.idleness().asv(),
        fleet.idleness().asv(),
        "ASV idleness"
    );
    assert_eq!(
        live.coordinator.idleness().total(),
        fleet.idleness().total(),
        "total idleness"
    );
    assert_eq!(live.coordinator.rewards(), fleet.rewards(), "last rewards");
    assert_eq!(
        live.coordinator.history.len() as u64,
        steps + 1,
        "metrics per state"
    );
    assert_eq!(live.rejects.total(), 0, "{:?}", live.rejects.counts());
}

#[test]
fn dds_fleet_reproduces_the_headless_fleet() {
    check_identical(&[], 10_000, 120);
}

#[test]
fn dds_fleet_reproduces_fisheye_and_miopic_modes() {
    // A noisy camera and disk painting make the ingestion order matter.
    check_identical(
        &["drone_camera:noise:=fisheye", "estimator:mode:=miopic"],
        10_003,
        80,
    );
}

fn node(d: Discovery, name: &str) -> RosNode {
    NodeSetup::new(
        d,
        hetpatrol_params::ParamsFile::empty(),
        "/",
        name,
        Shutdown::new(),
    )
    .expect("setup")
    .node()
    .expect("node")
}

#[test]
fn late_joiners_get_the_latched_map_and_estimate_and_any_start_order_works() {
    let d = domain();
    let plan = plan(&[], 10_001);
    let shutdown = Shutdown::new();
    // The world starts alone and waits (lockstep) for everyone else.
    let world = {
        let setup =
            NodeSetup::new(d, plan.file.clone(), "/", "world_sim", shutdown.clone()).unwrap();
        std::thread::spawn(move || {
            hetpatrol_world::ros::run(
                &setup,
                &WorldConfig {
                    max_events: Some(30),
                    ..WorldConfig::default()
                },
            )
        })
    };
    std::thread::sleep(Duration::from_millis(800));
    // A late subscriber still gets the map.
    let mut probe = node(d, "probe");
    let map_sub = probe
        .subscription::<OccupancyGrid>("/map", qos::map())
        .unwrap();
    let grid = wait_for(&map_sub, "/map", 10);
    let lake = hetpatrol_grid::default_lake();
    assert_eq!(grid.grid_shape(), Ok((lake.rows(), lake.cols())));
    assert_eq!(grid.header.frame_id, "map");
    // Then the rest of the fleet, estimator last.
    let mut rest = Vec::new();
    let mut nodes = plan.nodes();
    nodes.retain(|(_, n)| *n != "world_sim");
    nodes.reverse();
    for (ns, name) in nodes {
        let setup = NodeSetup::new(d, plan.file.clone(), &ns, name, shutdown.clone()).unwrap();
        rest.push(std::thread::spawn(move || match name {
            "estimator" => hetpatrol_estimator::ros::run(&setup).map(|o| Some(o.miopic().to_vec())),
            "coordinator" => hetpatrol_coordinator::ros::run(&setup).map(|_| None),
            "asv" => hetpatrol_asv::ros::run(&setup).map(|()| None),
            _ => hetpatrol_drone::ros::run(&setup).map(|()| None),
        }));
        std::thread::sleep(Duration::from_millis(100));
    }
    let world = world.join().expect("world thread").expect("world run");
    let mut miopic = None;
    for h in rest {
        if let Some(m) = h.join().expect("node thread").expect("node run") {
            miopic = Some(m);
        }
    }
    let (fleet, _) = headless(&plan.params, 10_001, 30);
    assert_eq!(world.events.len(), 30);
    assert_eq!(
        miopic.as_deref(),
        Some(fleet.observations().miopic()),
        "same result whatever the start order"
    );

    // A fresh estimator and a late subscriber: the estimate is latched too.
    let mut est_plan = plan.file.clone();
    est_plan
        .set_override("estimator", "use_sim_time:=false")
        .unwrap();
    let sd = Shutdown::new();
    let setup = NodeSetup::new(d, est_plan, "/", "estimator", sd.clone()).unwrap();
    let est = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    std::thread::sleep(Duration::from_millis(500));
    let arr = probe
        .subscription::<Float32MultiArray>("/importance_estimate", qos::map())
        .unwrap();
    let twin = probe
        .subscription::<OccupancyGrid>("/importance_estimate/grid", qos::map())
        .unwrap();
    let a = wait_for(&arr, "/importance_estimate", 10);
    assert_eq!(a.grid_shape(), Ok((lake.rows(), lake.cols())));
    let g = wait_for(&twin, "/importance_estimate/grid", 10);
    assert!(g.data.iter().all(|&v| v == -1 || (0..=100).contains(&v)));
    sd.request();
    est.join()
        .expect("estimator thread")
        .expect("estimator run");
}

#[test]
fn malformed_samples_are_counted_and_never_reach_the_map() {
    let d = domain();
    let plan = plan(&[], 3);
    let mut file = plan.file.clone();
    file.set_override("estimator", "use_sim_time:=false")
        .unwrap();
    let sd = Shutdown::new();
    let setup = NodeSetup::new(d, file, "/", "estimator", sd.clone()).unwrap();
    let rejects = setup.rejects.clone();
    let est_thread = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    let map: &GridMap = hetpatrol_grid::default_lake();
    let georef = convert::georeference(map, 170.0).unwrap();
    let water = map.water_cells()[100];
    let good = WaterSample {
        header: Header::map(Time { sec: 1, nanosec: 0 }),
        agent_id: "asv_0".into(),
        row: water.row,
        col: water.col,
        position: convert::cell_point(&georef, water),
        value: 0.75,
        sequence: 0,
    };
    let land = (0..map.rows() as i32)
        .flat_map(|r| (0..map.cols() as i32).map(move |c| Cell::new(r, c)))
        .find(|&c| !map.is_water(c))
        .unwrap();
    let bad = vec![
        WaterSample {
            value: f32::NAN,
            ..good.clone()
        },
        WaterSample {
            row: 5000,
            ..good.clone()
        },
        WaterSample {
            agent_id: "asv_7".into(),
            ..good.clone()
        },
        WaterSample {
            row: land.row,
            col: land.col,
            position: convert::cell_point(&georef, land),
            ..good.clone()
        },
        WaterSample {
            position: Point {
                x: -1e6,
                y: 0.0,
                z: 0.0,
            },
            ..good.clone()
        },
        WaterSample {
            value: 40.0,
            ..good.clone()
        },
    ];
    let mut pubs = node(d, "bad_asv");
    let sample_pub = pubs
        .publisher::<WaterSample>("/asv_0/water_sample", qos::sensor())
        .unwrap();
    let snap_pub = pubs
        .publisher::<DroneSnapshot>("/drone_0/snapshot", qos::sensor())
        .unwrap();
    let est_sub = pubs
        .subscription::<Float32MultiArray>("/importance_estimate", qos::map())
        .unwrap();
    let _ = wait_for(&est_sub, "initial estimate", 10);
    // Resend until the estimator has counted all of them (the first may precede matching).
    let bad_snapshot = DroneSnapshot {
        header: Header::map(Time::ZERO),
        agent_id: "drone_0".into(),
        centre_row: water.row,
        centre_col: water.col,
        side: 9,
        noise_filter: "nonoise".into(),
        values: vec![0.5; 80],
        valid: vec![true; 81],
        sequence: 0,
    };
    let t0 = Instant::now();
    while rejects.total() < 7 {
        for m in &bad {
            sample_pub.publish(m.clone()).unwrap();
        }
        snap_pub.publish(bad_snapshot.clone()).unwrap();
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "rejects: {:?}",
            rejects.counts()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    // Nothing bad reached the map: only the good sample changes it.
    sample_pub.publish(good.clone()).unwrap();
    let idx = map.index(water).unwrap();
    let t0 = Instant::now();
    let est = loop {
        let a = wait_for(&est_sub, "estimate", 10);
        if a.data[idx] == 0.75 || t0.elapsed() > Duration::from_secs(10) {
            break a;
        }
    };
    assert_eq!(est.data[idx], 0.75);
    assert_eq!(
        est.data.iter().filter(|&&v| v != 0.0).count(),
        1,
        "only the good sample"
    );
    let kinds: Vec<String> = rejects.counts().into_iter().map(|(_, k, _)| k).collect();
    for k in [
        "non_finite",
        "off_map",
        "unknown_agent",
        "not_water",
        "out_of_range",
        "wrong_size",
    ] {
        assert!(kinds.iter().any(|x| x == k), "no {k} reject in {kinds:?}");
    }
    sd.request();
    est_thread
        .join()
        .expect("estimator thread")
        .expect("estimator run");
}

#[test]
fn launch_in_threads_and_in_processes_end_alike() {
    let dir = crate::util::tmp_dir("launch");
    let mut last_lines = Vec::new();
    for mode in ["threads", "processes"] {
        let d = domain();
        let png = dir.join(format!("{mode}.png"));
        let csv = dir.join(format!("{mode}.csv"));
        let mut args = vec![
            "launch".to_owned(),
            "--events".to_owned(),
            "40".to_owned(),
            "--rtf".to_owned(),
            "0".to_owned(),
            "--seed".to_owned(),
            "7".to_owned(),
            "--domain".to_owned(),
            d.domain_id.to_string(),
            "--quiet".to_owned(),
            "--estimator".to_owned(),
            "miopic".to_owned(),
            "--png".to_owned(),
            png.display().to_string(),
            "--csv".to_owned(),
            csv.display().to_string(),
        ];
        if mode == "processes" {
            args.push("--processes".to_owned());
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = crate::util::hetpatrol(&args);
        assert!(
            out.status.success(),
            "{mode}: {}",
            crate::util::stderr(&out)
        );
        assert!(
            crate::util::stdout(&out).contains("40 events"),
            "{mode}: {}",
            crate::util::stdout(&out)
        );
        assert!(
            std::fs::metadata(&png).unwrap().len() > 1000,
            "{mode}: no PNG"
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.starts_with("event_index,sim_time,coverage"), "{mode}");
        last_lines.push(text.lines().last().unwrap().to_owned());
    }
    // Lockstep: the same final metrics whatever the process layout.
    assert_eq!(last_lines[0], last_lines[1]);
}

#[test]
fn the_knn_estimator_publishes_a_finite_estimate_unlike_the_miopic_map() {
    let d = domain();
    let plan = plan(&["estimator:estimator:=knn"], 5);
    let mut file = plan.file.clone();
    file.set_override("estimator", "use_sim_time:=false")
        .unwrap();
    let sd = Shutdown::new();
    let setup = NodeSetup::new(d, file, "/", "estimator", sd.clone()).unwrap();
    let est_thread = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    let map: &GridMap = hetpatrol_grid::default_lake();
    let georef = convert::georeference(map, 170.0).unwrap();
    let cells: Vec<Cell> = [100, 400, 900]
        .iter()
        .map(|&i| map.water_cells()[i])
        .collect();
    let samples: Vec<WaterSample> = cells
        .iter()
        .enumerate()
        .map(|(k, &c)| WaterSample {
            header: Header::map(Time { sec: 1, nanosec: 0 }),
            agent_id: "asv_0".into(),
            row: c.row,
            col: c.col,
            position: convert::cell_point(&georef, c),
            value: 0.3 + 0.2 * k as f32,
            sequence: k as u32,
        })
        .collect();
    let mut probe = node(d, "knn_probe");
    let sample_pub = probe
        .publisher::<WaterSample>("/asv_0/water_sample", qos::sensor())
        .unwrap();
    let est_sub = probe
        .subscription::<Float32MultiArray>("/importance_estimate", qos::map())
        .unwrap();
    let _ = wait_for(&est_sub, "initial estimate", 10);
    let t0 = Instant::now();
    let est = loop {
        for m in &samples {
            sample_pub.publish(m.clone()).unwrap();
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut latest = None;
        while let Ok(Some((m, _))) = est_sub.take() {
            latest = Some(m);
        }
        let all_in =
            |a: &Float32MultiArray| cells.iter().all(|&c| a.data[map.index(c).unwrap()] > 0.0);
        match latest {
            Some(a) if all_in(&a) => break a,
            _ => assert!(
                t0.elapsed() < Duration::from_secs(15),
                "no estimate with every sample"
            ),
        }
    };
    assert_eq!(est.grid_shape(), Ok((map.rows(), map.cols())));
    assert!(
        est.data
            .iter()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
        "finite, in [0, 1]"
    );
    // The miopic map is non-zero on the three sampled cells only; KNN spreads them.
    let mut miopic = vec![0.0_f32; map.rows() * map.cols()];
    for m in &samples {
        miopic[map.index(Cell::new(m.row, m.col)).unwrap()] = m.value;
    }
    assert_ne!(est.data, miopic, "knn is not the miopic map");
    assert!(est.data.iter().filter(|&&v| v > 0.0).count() > cells.len());
    sd.request();
    est_thread
        .join()
        .expect("estimator thread")
        .expect("estimator run");
}

#[test]
fn a_missing_model_file_stops_the_estimator_naming_it() {
    let d = domain();
    let plan = plan(&["estimator:estimator:=/nonexistent/model.safetensors"], 6);
    let setup = NodeSetup::new(d, plan.file.clone(), "/", "estimator", Shutdown::new()).unwrap();
    let err = hetpatrol_estimator::ros::run(&setup)
        .map(|_| ())
        .expect_err("the estimator must not start")
        .to_string();
    assert!(err.contains("/nonexistent/model.safetensors"), "{err}");
    assert!(err.contains("estimator: knn"), "{err}");
    if cfg!(feature = "vae") {
        assert!(err.contains("not found"), "{err}");
    } else {
        assert!(err.contains("lacks the `vae` feature"), "{err}");
    }
}
