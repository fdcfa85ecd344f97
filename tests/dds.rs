//! The fleet over real DDS, in this process: one participant per node, loopback only, a
//! domain id of its own per test.
//!
//! The key tests run a lockstep fleet over DDS and the headless bus on the same seed and check
//! that they agree bit for bit: vehicle positions, the estimator's inputs and estimate, both
//! idleness maps, the rewards, every metrics report the monitor saw and every trail. One
//! implementation of each behaviour, two transports. The others start the nodes in every order,
//! feed bad messages to a running fleet, and check the latched topics a late joiner gets.
// A failed unwrap is the test's failure report.
#![allow(clippy::unwrap_used)]
use std::sync::atomic::{AtomicBool, AtomicU16, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hetpatrol::launch::{run_in_process, spawn_node, Finished, LaunchPlan, LiveRun};
use hetpatrol_coordinator::MetricsReport;
use hetpatrol_fleet::HeadlessBus;
use hetpatrol_grid::Cell;
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::geometry_msgs::{Point, PoseStamped};
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, LockstepTick, WaterSample};
use hetpatrol_msgs::std_msgs::Header;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::Stamp;
use hetpatrol_shell::{convert, Discovery, In, NodeSetup, RosNode, Shutdown};

/// Domain ids for this binary's DDS tests: 100, 101, … (one per fleet run; all below 140,
/// where the interop tests start).
fn domain() -> Discovery {
    static NEXT: AtomicU16 = AtomicU16::new(100);
    Discovery::localhost(NEXT.fetch_add(1, Ordering::SeqCst))
}

/// A lockstep fleet of `events` events as fast as it answers, with `overrides`; the estimator
/// is the miopic map unless an override names another.
fn plan(overrides: &[&str], seed: u64, events: u64) -> LaunchPlan {
    let o: Vec<String> = ["estimator:estimator:=miopic".to_owned()]
        .into_iter()
        .chain(overrides.iter().map(|s| (*s).to_owned()))
        .chain([
            format!("world_sim:seed:={seed}"),
            format!("world_sim:max_events:={events}"),
            "world_sim:real_time_factor:=0".to_owned(),
        ])
        .collect();
    LaunchPlan::load(None, &o).expect("valid plan")
}

/// Runs `f` with a shutdown that a watchdog requests after `limit`; says whether it had to.
/// A lockstep that stalls then fails its test, with the nodes' warnings (the world says what
/// it waits for) in the test's output, instead of hanging the suite.
fn with_watchdog<T>(limit: Duration, f: impl FnOnce(&Shutdown) -> T) -> (T, bool) {
    hetpatrol_shell::init_test_logging("warn");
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
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    let out = f(&shutdown);
    finished.store(true, Ordering::SeqCst);
    let _ = watchdog.join();
    (out, fired.load(Ordering::SeqCst))
}

/// The headless bus of `plan` after `events` steps, and the coordinator's metrics after each
/// (index `k - 1` holds the state after event `k`).
fn headless(plan: &LaunchPlan, events: u64) -> (HeadlessBus, Vec<MetricsReport>) {
    let (mut bus, _) =
        HeadlessBus::new(plan.loaded.clone(), &plan.params, plan.params.world.seed).unwrap();
    let mut metrics = Vec::new();
    for _ in 0..events {
        bus.step().unwrap();
        metrics.push(bus.coordinator_metrics());
    }
    (bus, metrics)
}

/// The metrics as they travel in `hetpatrol_msgs/FleetMetrics` (f32 fields), as bits.
fn on_the_wire(m: &MetricsReport) -> Vec<u64> {
    let f = |x: f64| u64::from((x as f32).to_bits());
    vec![
        m.event_index,
        m.stamp.nanos() as u64,
        m.sim_time_s.to_bits(),
        f(m.coverage),
        f(m.mean_asv_idleness),
        f(m.mean_total_idleness),
        f(m.weighted_idleness),
        f(m.estimate_mse),
        f(m.estimate_rmse),
        f(m.estimate_w_rmse),
        u64::from(m.asvs_online),
        u64::from(m.drones_online),
    ]
}

/// Asserts two fields are identical bit for bit; on failure names the first cells that
/// differ instead of printing thousands of values.
fn assert_same(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: sizes");
    let diff: Vec<(usize, f32, f32)> = a
        .iter()
        .zip(b)
        .enumerate()
        .filter(|(_, (x, y))| x.to_bits() != y.to_bits())
        .map(|(i, (x, y))| (i, *x, *y))
        .collect();
    assert!(
        diff.is_empty(),
        "{what}: {} cells differ, first (index, live, headless): {:?}",
        diff.len(),
        &diff[..diff.len().min(8)]
    );
}

/// Runs `plan` live in this process under a watchdog.
fn live(plan: &LaunchPlan, limit_s: u64) -> LiveRun {
    let (run, stalled) = with_watchdog(Duration::from_secs(limit_s), |shutdown| {
        run_in_process(plan, domain(), shutdown, true)
    });
    assert!(
        !stalled,
        "the lockstep stalled (the warnings above say who waited)"
    );
    run.expect("live run")
}

/// Asserts that a live run and the headless bus of the same plan agree bit for bit.
fn assert_identical(live: &LiveRun, bus: &HeadlessBus, metrics: &[MetricsReport], events: u64) {
    let w = &live.world;
    assert_eq!(w.world().events(), events, "events run");
    assert_eq!(w.stamp(), bus.world_node().stamp(), "the last state's time");
    assert_eq!(w.world().asvs(), bus.world().asvs(), "ASV cells");
    assert_eq!(w.world().drones(), bus.world().drones(), "drone cells");
    assert_same(w.truth(), bus.world_node().truth(), "ground truth");
    let (lo, ho) = (live.estimator.observations(), bus.observations());
    assert_same(lo.miopic(), ho.miopic(), "miopic map");
    assert_eq!(lo.exact(), ho.exact(), "exact cells");
    assert_eq!(
        lo.visited().as_slice(),
        ho.visited().as_slice(),
        "visited mask"
    );
    let (le, he) = (live.estimator.estimate(), bus.estimate());
    assert_same(&le.mean, &he.mean, "estimate");
    assert_eq!(le.std.is_some(), he.std.is_some(), "estimate std");
    if let (Some(l), Some(h)) = (&le.std, &he.std) {
        assert_same(l, h, "estimate std");
    }
    let (lc, hc) = (&live.coordinator, bus.coordinator());
    assert_same(lc.idleness().asv(), hc.idleness().asv(), "ASV idleness");
    assert_same(
        lc.idleness().total(),
        hc.idleness().total(),
        "total idleness",
    );
    assert_eq!(lc.rewards(), hc.rewards(), "the last event's rewards");
    assert_eq!(
        lc.reward_totals(),
        hc.reward_totals(),
        "rewards summed over the run"
    );
    // The monitor is not part of the lockstep: it may miss a latched report under load, but
    // what it saw must match, and it must have seen the last state.
    let seen: Vec<&MetricsReport> = live
        .monitor
        .metrics
        .iter()
        .filter(|m| m.event_index > 0)
        .collect();
    assert!(
        seen.last().is_some_and(|m| m.event_index == events),
        "the monitor saw the last state"
    );
    for m in seen {
        let h = &metrics[(m.event_index - 1) as usize];
        assert_eq!(
            on_the_wire(m),
            on_the_wire(h),
            "metrics of event {}",
            m.event_index
        );
    }
    assert_eq!(&live.monitor.trails, bus.trails(), "every vehicle's trail");
    assert_eq!(live.rejects.total(), 0, "{:?}", live.rejects.counts());
}

fn check_identical(overrides: &[&str], seed: u64, events: u64) {
    let plan = plan(overrides, seed, events);
    let run = live(&plan, 240);
    let (bus, metrics) = headless(&plan, events);
    assert_identical(&run, &bus, &metrics, events);
}

#[test]
fn dds_fleet_reproduces_the_headless_fleet() {
    check_identical(&[], 10_000, 120);
}

#[test]
fn dds_fleet_reproduces_fisheye_disk_painting_and_knn() {
    // A noisy camera and disk painting make the order of writes matter; KNN makes the
    // estimate depend on every one of them.
    check_identical(
        &[
            "drone_camera:noise:=fisheye",
            "estimator:mode:=miopic",
            "estimator:estimator:=knn",
        ],
        10_003,
        60,
    );
}

#[test]
fn dds_fleet_reproduces_the_guided_fleet() {
    // The greedy ASVs decide on the estimate and idleness of each state, in consensus; the
    // drone seeks idleness. Over DDS each planner must wait for exactly those maps.
    check_identical(
        &["asv:planner:=greedy", "drone_camera:planner:=idleness"],
        10_001,
        60,
    );
}

#[test]
fn dds_fleet_reproduces_the_uct_and_lawnmower_fleets() {
    // UCT plans in consensus like greedy, from the same maps; the lawnmower reads no map but
    // sweeps a band of rows that each ASV node computes from the map and the fleet's size.
    check_identical(&["asv:planner:=mcts"], 10_006, 30);
    check_identical(&["asv:planner:=lawnmower"], 10_007, 30);
}

#[test]
fn dds_fleet_reproduces_a_larger_fleet() {
    check_identical(
        &[
            "world_sim:asv_starts:=[[20,10],[40,20],[60,25],[80,30],[30,15],[50,20]]",
            "world_sim:drone_starts:=[[50,20],[70,25]]",
        ],
        10_004,
        40,
    );
}

#[cfg(feature = "vae")]
#[test]
fn dds_fleet_reproduces_the_learned_fleet() {
    // Every ASV node asks its own copy of the shipped network; the consensus is computed by
    // all of them from the same state and must agree with the headless one.
    let weights = std::path::Path::new(hetpatrol_asv::DEFAULT_DDQN_WEIGHTS);
    assert!(
        weights.exists(),
        "the shipped planner {} is missing",
        weights.display()
    );
    check_identical(
        &["asv:planner:=ddqn", "drone_camera:planner:=idleness"],
        10_008,
        40,
    );
}

#[cfg(feature = "vae")]
#[test]
fn dds_fleet_reproduces_the_headless_fleet_with_the_shipped_vae() {
    // The prior noise is fixed per grid shape, so the VAE's estimate is a pure function of
    // its inputs and the two transports agree on it too.
    let model = std::path::Path::new("models/nonoise.safetensors");
    assert!(
        model.exists(),
        "the shipped model {} is missing",
        model.display()
    );
    check_identical(
        &[
            "estimator:estimator:=vae",
            "estimator:symmetries:=none",
            "estimator:prior_samples:=2",
        ],
        10_005,
        12,
    );
}

/// The order the node kinds start in: world, estimator, coordinator, ASVs, drones.
const KINDS: [&str; 5] = [
    "world_sim",
    "estimator",
    "coordinator",
    "asv",
    "drone_camera",
];

/// Joins `h` unless it is still running at `deadline`, when it is left behind. A node
/// stuck inside RustDDS (seen once: an ASV creating a writer while the participant's
/// discovery thread waited on a full channel to it) then fails its start instead of hanging
/// the suite.
fn join_by<T>(h: std::thread::JoinHandle<T>, deadline: Instant) -> Option<std::thread::Result<T>> {
    while !h.is_finished() {
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Some(h.join())
}

/// Starts every node of `plan` kind by kind in `order` (indices into [`KINDS`]), a pause
/// between kinds; returns the world, estimator and coordinator as they ended (none if a
/// node never returned), and what the fleet waited for when it did not finish within
/// `limit`.
fn try_in_order(
    plan: &LaunchPlan,
    order: &[usize],
    d: Discovery,
    limit: Duration,
) -> (Option<LiveRun>, Option<String>) {
    let mut waited = None;
    let deadline = Instant::now() + limit + Duration::from_secs(30);
    let (run, stalled) = with_watchdog(limit, |shutdown| {
        let rejects = hetpatrol_shell::Rejects::default();
        let mut handles = Vec::new();
        for &k in order {
            for (ns, name) in plan.nodes().into_iter().filter(|(_, n)| *n == KINDS[k]) {
                let mut setup =
                    NodeSetup::new(d, plan.file.clone(), &ns, name, shutdown.clone()).unwrap();
                setup.rejects = rejects.clone();
                handles.push((name, spawn_node(setup).unwrap()));
            }
            std::thread::sleep(Duration::from_millis(150));
        }
        let (mut world, mut estimator, mut coordinator) = (None, None, None);
        // The world ends first; then everyone else is told to stop.
        let w = handles.iter().position(|(n, _)| *n == "world_sim").unwrap();
        let (_, h) = handles.remove(w);
        let mut stuck = Vec::new();
        match join_by(h, deadline) {
            Some(Ok(Ok(Finished::World(x)))) => world = Some(x),
            None => stuck.push("world_sim"),
            Some(_) => {}
        }
        shutdown.request();
        for (name, h) in handles {
            match join_by(h, deadline).map(|r| r.expect("node thread")) {
                Some(Ok(Finished::Estimator(x))) => estimator = Some(x),
                Some(Ok(Finished::Coordinator(x))) => coordinator = Some(x),
                Some(Ok(_)) => {}
                Some(Err(e)) => panic!("{name}: {e}"),
                None => stuck.push(name),
            }
        }
        if !stuck.is_empty() {
            waited = Some(format!(
                "start order {order:?}: {stuck:?} never returned (a thread stuck in DDS)"
            ));
            return None;
        }
        let world = world.expect("the world ran");
        if !world.done() {
            waited = Some(format!(
                "start order {order:?}: the world waits for {}; the estimator for {:?} (last state taken {:?}, pending {:?}); the coordinator for {:?}",
                world.waiting(),
                estimator.as_ref().map(|e| e.waiting()),
                estimator.as_ref().map(|e| e.intake().last_taken()),
                estimator.as_ref().map(|e| e.intake().pending().cloned()),
                coordinator.as_ref().map(|c| c.waiting()),
            ));
        }
        Some(LiveRun {
            world: *world,
            estimator: *estimator.expect("the estimator ran"),
            coordinator: *coordinator.expect("the coordinator ran"),
            monitor: hetpatrol_monitor::MonitorNode::default(),
            rejects,
            seconds: 0.0,
        })
    });
    // A node that never returned is a stall whatever the watchdog saw.
    let stalled = stalled || run.is_none();
    (run, waited.filter(|_| stalled))
}

/// Every order of `0..n`, by Heap's algorithm.
fn permutations(n: usize) -> Vec<Vec<usize>> {
    fn heap(k: usize, a: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if k <= 1 {
            out.push(a.clone());
            return;
        }
        for i in 0..k {
            heap(k - 1, a, out);
            a.swap(if k % 2 == 0 { i } else { 0 }, k - 1);
        }
    }
    let mut out = Vec::new();
    heap(n, &mut (0..n).collect(), &mut out);
    out
}

#[test]
fn every_start_order_of_the_node_kinds_gives_the_same_run() {
    let events = 16;
    let plan = plan(&[], 10_001, events);
    let (bus, _) = headless(&plan, events);
    // What the headless fleet ended with (the bus itself stays on this thread).
    let want = (
        bus.world().asvs().to_vec(),
        bus.world().drones().to_vec(),
        bus.observations().miopic().to_vec(),
        bus.idleness().total().to_vec(),
        bus.coordinator().reward_totals().clone(),
    );
    let orders = permutations(KINDS.len());
    // 5! orders, each once.
    assert_eq!(orders.len(), 120);
    assert_eq!(
        orders
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        120
    );
    // Four fleets at a time, each worker on a domain of its own, one run after another. A
    // fleet that has not finished its 16 events in 30 s (they take 2 s) is stalled: about
    // one start in a thousand leaves a DDS reader without a writer's data for good (see the
    // README's Limits). Such a start is reported and run again, once; the same order stalling
    // twice, or more than two stalls in all, fails.
    const WORKERS: usize = 4;
    let stalls = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for w in 0..WORKERS {
            let (plan, want, orders, d, stalls) = (&plan, &want, &orders, domain(), &stalls);
            s.spawn(move || {
                for order in orders.iter().skip(w).step_by(WORKERS) {
                    let limit = Duration::from_secs(30);
                    let (mut run, mut stalled) = try_in_order(plan, order, d, limit);
                    if let Some(why) = stalled.take() {
                        eprintln!("stalled, run again: {why}");
                        stalls.lock().unwrap().push(why);
                        (run, stalled) = try_in_order(plan, order, d, limit);
                        assert!(stalled.is_none(), "stalled twice: {stalled:?}");
                    }
                    let run = run.expect("every node returned");
                    assert!(run.world.done(), "{order:?}: the world finished");
                    assert_eq!(run.world.world().events(), events, "{order:?}");
                    assert_eq!(run.world.world().asvs().to_vec(), want.0, "{order:?}: ASVs");
                    assert_eq!(run.world.world().drones().to_vec(), want.1, "{order:?}");
                    assert_same(
                        run.estimator.observations().miopic(),
                        &want.2,
                        &format!("{order:?}: miopic map"),
                    );
                    assert_same(
                        run.coordinator.idleness().total(),
                        &want.3,
                        &format!("{order:?}: total idleness"),
                    );
                    assert_eq!(
                        run.coordinator.reward_totals(),
                        &want.4,
                        "{order:?}: rewards"
                    );
                    assert_eq!(
                        run.rejects.total(),
                        0,
                        "{order:?}: {:?}",
                        run.rejects.counts()
                    );
                }
            });
        }
    });
    let stalls = stalls.into_inner().unwrap();
    assert!(
        stalls.len() <= 2,
        "{} of 120 starts stalled: {stalls:#?}",
        stalls.len()
    );
}

fn probe(d: Discovery, name: &str) -> RosNode {
    NodeSetup::new(
        d,
        hetpatrol_params::ParamsFile::empty(),
        "/",
        name,
        Shutdown::new(),
    )
    .unwrap()
    .node()
    .unwrap()
}

/// Polls `sub` until a message arrives, or panics after `secs` naming it.
fn wait_for<T: 'static + serde::de::DeserializeOwned>(sub: &In<T>, secs: u64) -> T {
    let t0 = Instant::now();
    loop {
        match sub.inner().take() {
            Ok(Some((m, _))) => return m,
            Ok(None) => {}
            Err(e) => panic!("{}: {e}", sub.topic()),
        }
        assert!(
            t0.elapsed() < Duration::from_secs(secs),
            "{} never arrived within {secs} s",
            sub.topic()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn bad_messages_into_a_running_fleet_are_counted_and_change_nothing() {
    // A saboteur publishes, all along the run, one message of each kind of bad input on the
    // fleet's own topics. Each must be refused with its reason and counted, and the run must
    // be exactly the run without it.
    let events = 40;
    let mut plan = plan(&[], 10_002, events);
    // Slow enough (about 4 s) for the saboteur to hit every state.
    plan.file
        .apply_override("world_sim:real_time_factor:=1000")
        .unwrap();
    let d = domain();
    let map = plan.loaded.map.clone();
    let georef = plan.loaded.georef.clone();
    let water = map.water_cells()[200];
    let stop = Arc::new(AtomicBool::new(false));
    let saboteur = {
        let (stop, map, georef) = (stop.clone(), map.clone(), georef.clone());
        std::thread::spawn(move || {
            let mut node = probe(d, "saboteur");
            let samples = node
                .publisher(&topics::WATER_SAMPLE, Some("asv_0"))
                .unwrap();
            let snapshots = node.publisher(&topics::SNAPSHOT, Some("drone_0")).unwrap();
            let ticks = node.publisher(&topics::LOCKSTEP_TICK, None).unwrap();
            let images = node
                .publisher(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)
                .unwrap();
            let goals = node.publisher(&topics::GOAL, Some("asv_1")).unwrap();
            let tf = node.publisher(&topics::TF, None).unwrap();
            // A pose of asv_0 far in the future: were it taken, no real pose would be new
            // enough to replace it.
            let future_pose = convert::tf_msg(&[hetpatrol_protocol::VehiclePose {
                agent: hetpatrol_protocol::AgentId::asv(0),
                stamp: Stamp::from_secs_f64(1e9),
                cell: water,
                position: georef.cell_to_enu(water),
                yaw: 0.0,
            }]);
            let fix = georef.cell_to_latlon(water);
            let sample = |secs: i32, agent: &str| WaterSample {
                header: Header::map(Time {
                    sec: secs,
                    nanosec: 0,
                }),
                agent_id: agent.into(),
                position: cell_point(&georef, water),
                latitude: fix.lat,
                longitude: fix.lon,
                value: 0.5,
                sequence: 1_000_000,
            };
            let n = map.rows() * map.cols();
            let mut image = convert::field_image(&map, &vec![0.5; n], Stamp::ZERO);
            image.data[..4].copy_from_slice(&7.0f32.to_le_bytes());
            let off_map = PoseStamped {
                header: Header::map(Time { sec: 1, nanosec: 0 }),
                pose: hetpatrol_msgs::geometry_msgs::Pose {
                    position: Point {
                        x: -1e7,
                        y: 0.0,
                        z: 0.0,
                    },
                    ..Default::default()
                },
            };
            while !stop.load(Ordering::SeqCst) {
                // A sample a million seconds ahead of the fleet's time.
                samples.publish(sample(1_000_000, "asv_0"));
                // A sample of another vehicle on asv_0's topic.
                samples.publish(sample(1, "asv_9"));
                // A snapshot through a filter the fleet's camera does not have.
                snapshots.publish(DroneSnapshot {
                    header: Header::map(Time { sec: 1, nanosec: 0 }),
                    agent_id: "drone_0".into(),
                    centre_row: water.row,
                    centre_col: water.col,
                    side: 9,
                    noise_filter: "fisheye".into(),
                    values: vec![0.5; 81],
                    valid: vec![true; 81],
                    sequence: 1_000_000,
                });
                // A tick whose two lists do not pair up.
                ticks.publish(LockstepTick {
                    header: Header::map(Time { sec: 0, nanosec: 0 }),
                    agent_ids: vec!["asv_0".into(), "asv_1".into()],
                    next_sequence: vec![1],
                });
                // An estimate with a value of 7 in it.
                images.publish(image.clone());
                // A goal far off the map.
                goals.publish(off_map.clone());
                tf.publish(future_pose.clone());
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    let (run, stalled) = with_watchdog(Duration::from_secs(120), |shutdown| {
        run_in_process(&plan, d, shutdown, true)
    });
    stop.store(true, Ordering::SeqCst);
    saboteur.join().unwrap();
    assert!(!stalled, "the lockstep stalled");
    let run = run.expect("live run");
    let counts = run.rejects.counts();
    let has = |topic: &str, kind: &str| {
        counts
            .iter()
            .any(|(t, k, n)| t.ends_with(topic) && k == kind && *n > 0)
    };
    for (topic, kind) in [
        ("/asv_0/water_sample", "future"),
        ("/asv_0/water_sample", "unknown_agent"),
        ("/drone_0/snapshot", "wrong_filter"),
        ("/lockstep/tick", "wrong_size"),
        ("/importance_estimate/image", "out_of_range"),
        ("/asv_1/goal", "off_map"),
        ("/tf", "future"),
    ] {
        assert!(has(topic, kind), "no {kind} on {topic} in {counts:?}");
    }
    // Identical to the run nobody disturbed.
    let plan0 = {
        let mut p = plan.clone();
        p.file
            .apply_override("world_sim:real_time_factor:=0")
            .unwrap();
        p
    };
    let (bus, _) = headless(&plan0, events);
    assert_eq!(run.world.world().asvs(), bus.world().asvs());
    assert_same(
        run.estimator.observations().miopic(),
        bus.observations().miopic(),
        "no bad sample or snapshot reached the map",
    );
    assert_same(
        &run.estimator.estimate().mean,
        &bus.estimate().mean,
        "estimate",
    );
    assert_same(
        run.coordinator.idleness().total(),
        bus.idleness().total(),
        "no bad estimate reached the idleness",
    );
    assert_eq!(
        run.coordinator.reward_totals(),
        bus.coordinator().reward_totals()
    );
}

#[test]
fn a_late_joiner_gets_the_latched_map_datum_and_estimate() {
    let d = domain();
    // A long run at a real-time pace: the newcomer joins while it goes on.
    let mut plan = plan(&[], 10_006, 1_000_000);
    plan.file
        .apply_override("world_sim:real_time_factor:=500")
        .unwrap();
    let shutdown = Shutdown::new();
    let fleet = {
        let (plan, shutdown) = (plan.clone(), shutdown.clone());
        std::thread::spawn(move || run_in_process(&plan, d, &shutdown, true))
    };
    std::thread::sleep(Duration::from_millis(1500));
    let mut node = probe(d, "late_joiner");
    let grid = wait_for(&node.subscription(&topics::MAP, None).unwrap(), 10);
    let datum = wait_for(&node.subscription(&topics::MAP_DATUM, None).unwrap(), 10);
    let truth = wait_for(&node.subscription(&topics::GROUND_TRUTH, None).unwrap(), 10);
    let estimate = wait_for(
        &node
            .subscription(&topics::IMPORTANCE_ESTIMATE, None)
            .unwrap(),
        10,
    );
    let total = wait_for(
        &node.subscription(&topics::TOTAL_IDLENESS, None).unwrap(),
        10,
    );
    let tf = wait_for(&node.subscription(&topics::TF, None).unwrap(), 10);
    shutdown.request();
    let ended = fleet.join().unwrap();
    assert!(ended.is_err(), "the run was cut short, and says so");
    let map = &plan.loaded.map;
    let n = map.rows() * map.cols();
    assert_eq!(grid.grid_shape(), Ok((map.rows(), map.cols())));
    assert_eq!(grid.header.frame_id, "map");
    assert_eq!(
        (datum.rows as usize, datum.cols as usize),
        (map.rows(), map.cols())
    );
    assert_eq!(datum.cell_size_m, 170.0, "the shipped params' cell size");
    assert!(datum.georeferenced, "the embedded lake is georeferenced");
    let sw = plan.loaded.georef.south_west();
    assert_eq!((datum.latitude, datum.longitude), (sw.lat, sw.lon));
    assert_eq!(truth.data.len(), n);
    assert_eq!(estimate.grid_shape(), Ok((map.rows(), map.cols())));
    assert!(estimate.data.iter().all(|v| (0.0..=1.0).contains(v)));
    assert_eq!(total.data.len(), n);
    // The TF history a newcomer gets holds every vehicle of the fleet.
    assert!(!tf.transforms.is_empty());
    assert!(tf.transforms.iter().all(|t| t.header.frame_id == "map"));
}

#[test]
fn a_missing_model_file_stops_the_estimator_naming_it() {
    let plan = plan(
        &["estimator:estimator:=/nonexistent/model.safetensors"],
        6,
        1,
    );
    let setup = NodeSetup::new(
        domain(),
        plan.file.clone(),
        "/",
        "estimator",
        Shutdown::new(),
    )
    .unwrap();
    let err = hetpatrol_estimator::ros::run(&setup)
        .map(|_| ())
        .expect_err("the estimator must not start")
        .to_string();
    assert!(err.contains("/nonexistent/model.safetensors"), "{err}");
    if cfg!(feature = "vae") {
        assert!(
            err.contains("not found") || err.contains("No such file"),
            "{err}"
        );
    } else {
        assert!(err.contains("vae"), "{err}");
    }
}

#[test]
fn launch_in_threads_and_in_processes_end_alike() {
    let dir = crate::util::tmp_dir("launch");
    let mut last_lines = Vec::new();
    for mode in ["threads", "processes"] {
        let d = domain();
        let png = dir.join(format!("{mode}.png"));
        let csv = dir.join(format!("{mode}.csv"));
        let mut args: Vec<String> = [
            "launch",
            "--events",
            "40",
            "--rtf",
            "0",
            "--seed",
            "7",
            "--quiet",
            "--estimator",
            "miopic",
            "--domain",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
        args.push(d.domain_id.to_string());
        args.extend(["--png".to_owned(), png.display().to_string()]);
        args.extend(["--csv".to_owned(), csv.display().to_string()]);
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
        assert!(
            text.starts_with("stamp_s,event_index,sim_time_s,coverage"),
            "{mode}"
        );
        last_lines.push(text.lines().last().unwrap().to_owned());
    }
    // Lockstep: the same final metrics whatever the process layout.
    assert_eq!(last_lines[0], last_lines[1]);
    assert_eq!(
        last_lines[0].split(',').nth(1),
        Some("40"),
        "{}",
        last_lines[0]
    );
}

/// The `map`-frame position of a cell's centre.
fn cell_point(georef: &hetpatrol_grid::Georeference, c: Cell) -> Point {
    let p = georef.cell_to_enu(c);
    Point {
        x: p.x,
        y: p.y,
        z: 0.0,
    }
}

/// Samples on the free-running estimator's topics, stamped now.
fn wall_sample(
    georef: &hetpatrol_grid::Georeference,
    c: Cell,
    value: f32,
    seq: u32,
) -> WaterSample {
    let now = hetpatrol_shell::wall_stamp();
    let fix = georef.cell_to_latlon(c);
    WaterSample {
        header: Header::map(convert::time_of(now)),
        agent_id: "asv_0".into(),
        position: cell_point(georef, c),
        latitude: fix.lat,
        longitude: fix.lon,
        value,
        sequence: seq,
    }
}

#[test]
fn a_free_running_estimator_takes_a_real_vehicles_samples() {
    // Wall time, no world: samples stamped with the wall clock, as a real vehicle sends
    // them. KNN spreads them over the lake.
    let d = domain();
    let plan = plan(
        &[
            "estimator:estimator:=knn",
            "lockstep:=false",
            "use_sim_time:=false",
        ],
        5,
        1,
    );
    let sd = Shutdown::new();
    let setup = NodeSetup::new(d, plan.file.clone(), "/", "estimator", sd.clone()).unwrap();
    let rejects = setup.rejects.clone();
    let est_thread = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    let map = &plan.loaded.map;
    let georef = &plan.loaded.georef;
    let cells: Vec<Cell> = [100, 400, 900]
        .iter()
        .map(|&i| map.water_cells()[i])
        .collect();
    let mut node = probe(d, "real_asv_0");
    let samples = node
        .publisher(&topics::WATER_SAMPLE, Some("asv_0"))
        .unwrap();
    let est_sub = node
        .subscription(&topics::IMPORTANCE_ESTIMATE, None)
        .unwrap();
    let t0 = Instant::now();
    let mut seq = 0;
    let est = loop {
        for (k, &c) in cells.iter().enumerate() {
            samples.publish(wall_sample(georef, c, 0.3 + 0.2 * k as f32, seq));
            seq += 1;
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut latest = None;
        while let Ok(Some((m, _))) = est_sub.inner().take() {
            latest = Some(m);
        }
        let all_in = |a: &hetpatrol_msgs::std_msgs::Float32MultiArray| {
            cells.iter().all(|&c| a.data[map.index(c).unwrap()] > 0.0)
        };
        match latest {
            Some(a) if all_in(&a) => break a,
            _ => assert!(
                t0.elapsed() < Duration::from_secs(15),
                "no estimate with every sample"
            ),
        }
    };
    assert!(est
        .data
        .iter()
        .all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    assert!(
        est.data.iter().filter(|&&v| v > 0.0).count() > 10 * cells.len(),
        "KNN spreads three samples over the lake"
    );
    assert_eq!(rejects.total(), 0, "{:?}", rejects.counts());
    sd.request();
    est_thread.join().unwrap().unwrap();
}

#[test]
fn a_free_running_estimator_reads_a_stalled_stream_again_from_its_history() {
    // The estimator's live subscription to asv_0's samples stalls for good after 5 messages
    // (an injected fault: the node drops what the reader still takes in, as a reader that
    // RustDDS left stalled delivers nothing). The world's durable writer goes on. The
    // silence must make the estimator read the writer's history again and take in every
    // sample once.
    let d = domain();
    let plan = plan(&["lockstep:=false", "use_sim_time:=false"], 5, 1);
    let sd = Shutdown::new();
    let mut setup = NodeSetup::new(d, plan.file.clone(), "/", "estimator", sd.clone()).unwrap();
    setup.stalls.insert("/asv_0/water_sample".to_owned(), 5);
    let rejects = setup.rejects.clone();
    let est_thread = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    let map = &plan.loaded.map;
    let georef = &plan.loaded.georef;
    let water = map.water_cells();
    // Cells apart: the miopic estimate (mode none) holds each sample at its own cell.
    let cells: Vec<Cell> = (0..20).map(|k| water[k * water.len() / 21 + 5]).collect();
    let value = |k: usize| 0.1 + 0.04 * k as f32;
    let mut watcher = probe(d, "watcher");
    let est_sub = watcher
        .subscription(&topics::IMPORTANCE_ESTIMATE, None)
        .unwrap();
    let mut world = probe(d, "world_sim");
    let samples = world
        .publisher(&topics::WATER_SAMPLE, Some("asv_0"))
        .unwrap();
    // After the estimator's start (it takes the history of the publishers it finds within
    // 5 s), five samples a second for 4 s: the stall comes after the first second.
    std::thread::sleep(Duration::from_secs(6));
    for (k, &c) in cells.iter().enumerate() {
        samples.publish(wall_sample(georef, c, value(k), k as u32));
        std::thread::sleep(Duration::from_millis(200));
    }
    let t0 = Instant::now();
    loop {
        let mut latest = None;
        while let Ok(Some((m, _))) = est_sub.inner().take() {
            latest = Some(m);
        }
        let holds = |a: &hetpatrol_msgs::std_msgs::Float32MultiArray| {
            (0..cells.len()).all(|k| (a.data[map.index(cells[k]).unwrap()] - value(k)).abs() < 1e-6)
        };
        if latest.as_ref().is_some_and(holds) {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no estimate with every sample"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    sd.request();
    let core = est_thread.join().unwrap().unwrap();
    let asv = hetpatrol_protocol::AgentId::asv(0);
    assert_eq!(core.intake().admitted(asv), 20, "every sample, once");
    assert_eq!(core.lost(), 0);
    assert_eq!(rejects.total(), 0, "{:?}", rejects.counts());
}

#[test]
fn a_free_running_guided_planner_reads_a_stalled_map_again_from_its_history() {
    // asv_0's greedy planner, free running: its live subscription to the importance
    // estimate stalls for good after the first map (an injected fault, as a transient-local
    // reader that RustDDS left stalled after a partition delivers nothing). A durable probe
    // "estimator" then publishes newer maps. The silence must make the planner read the
    // publisher's history again and plan on the newest map, not on the first.
    let d = domain();
    let plan = plan(
        &[
            "lockstep:=false",
            "use_sim_time:=false",
            "asv:planner:=greedy",
        ],
        5,
        1,
    );
    let sd = Shutdown::new();
    let mut setup = NodeSetup::new(d, plan.file.clone(), "/asv_0", "asv", sd.clone()).unwrap();
    setup
        .stalls
        .insert(topics::IMPORTANCE_ESTIMATE_IMAGE.name.to_owned(), 1);
    let rejects = setup.rejects.clone();
    let planner = std::thread::spawn(move || hetpatrol_asv::ros::run(&setup));
    let map = &plan.loaded.map;
    let n = map.rows() * map.cols();
    let mut estimator = probe(d, "estimator");
    let images = estimator
        .publisher(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)
        .unwrap();
    // One map the live subscription delivers, then three it drops, a second apart.
    std::thread::sleep(Duration::from_secs(2));
    let t0 = hetpatrol_shell::wall_stamp();
    let value = |k: usize| 0.1 + 0.2 * k as f32;
    for k in 0..4 {
        let stamp = Stamp::from_secs_f64(t0.secs_since(Stamp::ZERO) + k as f64);
        images.publish(convert::field_image(map, &vec![value(k); n], stamp));
        std::thread::sleep(Duration::from_secs(1));
    }
    // The first silence is read again 3 s after the first map (the planner knows no
    // interval yet), so well within 10 s.
    std::thread::sleep(Duration::from_secs(8));
    sd.request();
    let core = planner.join().unwrap().unwrap();
    let (estimate, _) = core.guidance().maps();
    let water = map.index(map.water_cells()[0]).unwrap();
    assert!(
        (estimate[water] - value(3)).abs() < 1e-6,
        "the planner holds {} on water, not the newest map's {}",
        estimate[water],
        value(3)
    );
    assert_eq!(rejects.total(), 0, "{:?}", rejects.counts());
}

#[test]
fn killed_nodes_are_dropped_respawned_and_recover_their_state() {
    // A wall-time fleet on a pond, one process per node, restarting the dead after 5 s.
    // kill -9 one ASV's planner, then the estimator, then the coordinator; the rest must go
    // on, the coordinator must drop the ASV within vehicle_timeout_s and count it again once
    // it is back, and the restarted estimator and coordinator must carry on from the data
    // published before them instead of starting from an empty lake.
    use std::process::Command;
    let (pond, starts) = crate::util::pond(&[0.15, 0.35, 0.55, 0.75, 0.5]);
    let dir = crate::util::tmp_dir("faults");
    let csv = dir.join("faults.csv");
    let d = domain();
    let timeout_s = 2.0;
    let mut args: Vec<String> = [
        "launch",
        "--processes",
        "--respawn",
        "--respawn-delay",
        "5",
        "--wall-time",
        "--duration",
        "46",
        "--estimator",
        "miopic",
        "--quiet",
        "--domain",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    args.push(d.domain_id.to_string());
    args.extend(["--csv".to_owned(), csv.display().to_string()]);
    args.extend([
        "--png".to_owned(),
        dir.join("faults.png").display().to_string(),
    ]);
    for o in crate::util::pond_params(&pond, &starts[..4], &starts[4..])
        .into_iter()
        .chain([format!("vehicle_timeout_s:={timeout_s}")])
    {
        args.extend(["-p".to_owned(), o]);
    }
    // Times are wall-clock Unix seconds, the CSV's `stamp_s` in wall time.
    let launch = crate::util::Supervised::spawn(
        Command::new(env!("CARGO_BIN_EXE_hetpatrol"))
            .args(&args)
            .env("HETPATROL_LOG", "warn"),
    );
    let asv_killed = launch.kill_at("/asv_1 asv", 10.0);
    let est_killed = launch.kill_at("/ estimator", 20.0);
    let coord_killed = launch.kill_at("/ coordinator", 30.0);
    let (status, stdout, _) = launch.finish();
    assert!(status.success(), "launch: {stdout:?}");
    for node in ["/asv_1 asv", "/ estimator", "/ coordinator"] {
        assert!(
            stdout
                .iter()
                .any(|l| l.contains(node) && l.contains("(restart 1)")),
            "{node} was not restarted: {stdout:?}"
        );
    }
    let rows = crate::util::metrics_rows(&std::fs::read_to_string(&csv).unwrap());
    let between = |a: f64, b: f64| -> Vec<&crate::util::MetricsRow> {
        rows.iter()
            .filter(|r| r.stamp_s >= a && r.stamp_s < b)
            .collect()
    };
    // Before the first kill every ASV is counted (once the fleet has found itself).
    let settled = between(asv_killed - 4.0, asv_killed - 0.5);
    assert!(
        !settled.is_empty() && settled.iter().all(|r| r.asvs_online == 4),
        "{settled:?}"
    );
    // Dropped within the timeout (plus a publication period and some slack), counted again
    // after the restart.
    let gone = between(asv_killed + timeout_s + 1.2, asv_killed + 5.0);
    assert!(
        !gone.is_empty() && gone.iter().all(|r| r.asvs_online == 3),
        "{gone:?}"
    );
    let back = between(asv_killed + 5.0 + 3.0, est_killed - 0.5);
    assert!(
        !back.is_empty() && back.iter().all(|r| r.asvs_online == 4),
        "{back:?}"
    );
    // The rest of the fleet went on while asv_1 was gone: coverage grew.
    let down = between(asv_killed, asv_killed + 5.0);
    assert!(
        down.last().unwrap().coverage > down.first().unwrap().coverage,
        "{down:?}"
    );
    // The restarted estimator started from what was published before it: its estimate is
    // no worse than the one before the kill (the miopic map of an empty lake would be far
    // worse), and it keeps improving.
    let before = between(est_killed - 2.0, est_killed);
    let after = between(est_killed + 5.0 + 3.0, coord_killed);
    let (b, a) = (before.last().unwrap(), after.first().unwrap());
    let empty = rows
        .iter()
        .map(|r| r.estimate_rmse)
        .find(|e| e.is_finite())
        .unwrap();
    assert!(
        a.estimate_rmse <= b.estimate_rmse + 0.1 * (empty - b.estimate_rmse),
        "estimate RMSE {} before the estimator's restart, {} after (empty lake {empty})",
        b.estimate_rmse,
        a.estimate_rmse
    );
    // The restarted coordinator recovered coverage from the samples and snapshots.
    let before = between(coord_killed - 2.0, coord_killed);
    let after = between(coord_killed + 5.0 + 2.0, coord_killed + 14.0);
    let (b, a) = (before.last().unwrap(), after.first().unwrap());
    assert!(
        a.coverage >= 0.95 * b.coverage,
        "coverage {} before the coordinator's restart, {} after",
        b.coverage,
        a.coverage
    );
    assert!(after.iter().all(|r| r.asvs_online == 4), "{after:?}");
}

/// `hetpatrol replay`: a deterministic run recorded to MCAP and played to a fresh estimator and
/// coordinator over DDS gives what the live nodes ended with: the same estimate, the same
/// idleness maps and metrics, value for value.
#[test]
fn a_replayed_recording_ends_as_the_live_run() {
    let p = plan(&[], 10_003, 25);
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.mcap");
    let d = domain();
    let recorder = hetpatrol::record::Recorder::start(&p.file, d, &bag).unwrap();
    let (live, stalled) = with_watchdog(Duration::from_secs(120), |sd| {
        run_in_process(&p, d, sd, true)
    });
    let counts = recorder.finish().unwrap();
    assert!(!stalled, "the live run stalled");
    let live = live.unwrap();
    assert_eq!(
        counts["/lockstep/tick"], 26,
        "a tick per state, the first included"
    );
    let messages = hetpatrol::replay::read(&bag).unwrap();
    let (replayed, stalled) = with_watchdog(Duration::from_secs(120), |_| {
        hetpatrol::replay::replay(&p, &messages, domain(), 1.0, None)
    });
    assert!(!stalled, "the replay stalled");
    let r = replayed.unwrap();
    assert!(
        r.played > 0 && r.skipped > 0,
        "{} played, {} skipped",
        r.played,
        r.skipped
    );
    assert_eq!(
        r.estimator.estimate().mean,
        live.estimator.estimate().mean,
        "the replay's estimate"
    );
    assert_eq!(
        r.coordinator.metrics(),
        live.coordinator.metrics(),
        "the replay's metrics"
    );
    assert_eq!(
        r.coordinator.idleness().asv(),
        live.coordinator.idleness().asv()
    );
    assert_eq!(
        r.coordinator.idleness().total(),
        live.coordinator.idleness().total()
    );
}

/// The fleet's heartbeat: every node's status on `/diagnostics` once a second, which the
/// monitor watches. A node that stops is reported lost within seconds
/// (`hetpatrol_monitor::liveness::SILENT_AFTER_S` plus a status period), not at the end of its
/// DDS lease.
#[test]
fn the_monitor_reports_a_silent_node_within_seconds() {
    hetpatrol_shell::init_test_logging("warn");
    let p = plan(&[], 10_004, 10);
    let d = domain();
    let monitor_stop = Shutdown::new();
    let (seen, monitor) = hetpatrol::launch::spawn_monitor(&p, d, &monitor_stop, true).unwrap();
    let estimator_stop = Shutdown::new();
    let setup =
        NodeSetup::new(d, p.file.clone(), "/", "estimator", estimator_stop.clone()).unwrap();
    let estimator = spawn_node(setup).unwrap();
    let known = |s: &str| seen.lock().unwrap().liveness.known().any(|n| n == s);
    let lost = |s: &str| seen.lock().unwrap().liveness.lost().any(|n| n == s);
    let t0 = Instant::now();
    while !known("/estimator") && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(known("/estimator"), "the estimator's status never came");
    estimator_stop.request();
    let _ = estimator.join();
    let stopped = Instant::now();
    while !lost("/estimator") && stopped.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let took = stopped.elapsed();
    monitor_stop.request();
    let _ = monitor.join();
    assert!(
        lost("/estimator"),
        "the stopped estimator was never reported lost"
    );
    eprintln!("a stopped estimator was reported lost after {took:.1?}");
    assert!(
        took < Duration::from_secs(10),
        "reported after {took:?}, not within seconds"
    );
}
