//! The `fleet_monitor` node: the [`MonitorNode`] over DDS, printing progress.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/fleet/metrics` | `hetpatrol_msgs/FleetMetrics` | map |
//! | in | `/importance_estimate`, `/idleness/asv`, `/idleness/total`, `/world/ground_truth` | `std_msgs/Float32MultiArray` | map |
//! | in | `/tf` | `tf2_msgs/TFMessage` | tf |
//! | in | `/<vehicle>/goal` | `geometry_msgs/PoseStamped` | command |
//! | in | `/diagnostics` | `diagnostic_msgs/DiagnosticArray`: every node's heartbeat ([`crate::liveness`]) | event |
//! | out | `/fleet/markers` | `visualization_msgs/MarkerArray` ([`crate::markers`]) | map |
//! | out | `/<vehicle>/path` | `nav_msgs/Path` | map |
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hetpatrol_coordinator::MetricsReport;
use hetpatrol_msgs::diagnostic_msgs::DiagnosticArray;
use hetpatrol_msgs::geometry_msgs::PoseStamped;
use hetpatrol_msgs::hetpatrol_msgs::FleetMetrics;
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::AgentId;
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::services;
use hetpatrol_shell::{Error, Incoming, Inputs, NodeSetup, WallClock};
use hetpatrol_world::WorldParams;

use crate::liveness::Change;
use crate::markers::View;
use crate::{MonitorInput, MonitorNode, MonitorOutput};

enum In {
    Metrics(FleetMetrics),
    Tf(TFMessage),
    Goal(AgentId, PoseStamped),
    Statuses(DiagnosticArray),
}

/// The metrics message as the coordinator's report.
pub fn report_of(m: &FleetMetrics) -> MetricsReport {
    MetricsReport {
        stamp: cv::stamp_of(m.header.stamp),
        event_index: m.event_index,
        sim_time_s: m.sim_time,
        coverage: f64::from(m.coverage),
        mean_asv_idleness: f64::from(m.mean_asv_idleness),
        mean_total_idleness: f64::from(m.mean_total_idleness),
        weighted_idleness: f64::from(m.weighted_idleness),
        estimate_mse: f64::from(m.estimate_mse),
        estimate_rmse: f64::from(m.estimate_rmse),
        estimate_w_rmse: f64::from(m.estimate_w_rmse),
        asvs_online: m.asvs_online,
        drones_online: m.drones_online,
    }
}

/// Runs the monitor until shutdown, sharing what it saw in `seen`; prints progress unless
/// `quiet`.
///
/// # Errors
/// Setup failures.
pub fn run(setup: &NodeSetup, seen: &Arc<Mutex<MonitorNode>>, quiet: bool) -> Result<(), Error> {
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let loaded = world
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("monitor: loading the map: {e}")))?;
    let (map, georef) = (loaded.map.clone(), loaded.georef.clone());
    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();
    let metrics = node.subscription(&topics::FLEET_METRICS, None)?;
    let estimate = node.subscription(&topics::IMPORTANCE_ESTIMATE, None)?;
    let asv = node.subscription(&topics::ASV_IDLENESS, None)?;
    let total = node.subscription(&topics::TOTAL_IDLENESS, None)?;
    let truth = node.subscription(&topics::GROUND_TRUTH, None)?;
    let tf = node.subscription(&topics::TF, None)?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    seen.lock()
        .unwrap_or_else(|p| p.into_inner())
        .watch(map.clone(), roster.clone());
    let mut goals = Vec::new();
    let mut paths = BTreeMap::new();
    for a in roster.agents() {
        let id = a.to_string();
        goals.push((a, node.subscription(&topics::GOAL, Some(&id))?));
        paths.insert(a, node.publisher(&topics::PATH, Some(&id))?);
    }
    let markers = node.publisher(&topics::MARKERS, None)?;
    // The node's own services (and its `/diagnostics` writer) before it reads the others'.
    let table = setup.parameter_table(&hetpatrol_shell::parameters::NoParams {}, &[]);
    let served = node.services(table, services::read_only)?;
    let statuses = node.subscription(&topics::DIAGNOSTICS, None)?;
    let camera_side = world.influence_side;
    // The view for rviz2, from what the core holds.
    let draw = |core: &MonitorNode, stamp| {
        let view = View {
            georef: &georef,
            trails: &core.trails,
            poses: &core.poses,
            goals: &core.goals,
            camera_side,
            stamp,
        };
        markers.publish(crate::markers::markers(&view));
        for (a, out) in &paths {
            if !core.trails.of(*a).is_empty() {
                out.publish(crate::markers::path(&view, *a));
            }
        }
    };
    // The maps are latched and only the latest is drawn: they are read when the progress
    // timer fires and at the end, not on every update, which would cost the fleet a
    // deserialisation of every map of every state.
    let grids = [&estimate, &asv, &total, &truth];
    // What the core gave back for an input on `topic`: refusals counted, progress printed.
    let answer = |topic: &str, out: &mut Vec<MonitorOutput>| {
        for o in out.drain(..) {
            match o {
                MonitorOutput::Rejected(r) => rejects.refuse(&name, topic, &r),
                MonitorOutput::Progress(l) if !quiet => println!("{l}"),
                MonitorOutput::Progress(_) => {}
            }
        }
    };
    let read_grids = |core: &mut MonitorNode, out: &mut Vec<MonitorOutput>| {
        for (k, sub) in grids.iter().enumerate() {
            let mut latest = None;
            while let Ok(Some((g, _))) = sub.inner().take() {
                latest = Some(g);
            }
            let Some(g) = latest else { continue };
            match cv::field_from_array(&map, &g) {
                Ok(f) => {
                    let input = match k {
                        0 => MonitorInput::Estimate(&f),
                        1 => MonitorInput::AsvIdleness(&f),
                        2 => MonitorInput::TotalIdleness(&f),
                        _ => MonitorInput::Truth(&f),
                    };
                    core.handle(input, out);
                    answer(sub.topic(), out);
                }
                Err(r) => rejects.refuse(&name, sub.topic(), &r),
            }
        }
    };
    // A TF message's poses: those the conversion refused are counted, the rest go to the core.
    let take_tf = |core: &mut MonitorNode, m: &TFMessage, out: &mut Vec<MonitorOutput>| {
        let (poses, refused) = cv::poses_from_tf(&georef, m);
        for r in &refused {
            rejects.refuse(&name, topics::TF.name, r);
        }
        core.handle(MonitorInput::Poses(&poses), out);
        answer(topics::TF.name, out);
    };
    let mut inputs = Inputs::new().serve(served);
    inputs.add(&metrics, In::Metrics);
    inputs.add(&tf, In::Tf);
    for (a, s) in &goals {
        let a = *a;
        inputs.add(s, move |m| In::Goal(a, m));
    }
    inputs.add(&statuses, In::Statuses);
    let clock = WallClock::new();
    let mut last_read = f64::NEG_INFINITY;
    let mut last_draw = f64::NEG_INFINITY;
    let mut out = Vec::new();
    inputs.run(&setup.shutdown, |item| {
        let mut core = match seen.lock() {
            Ok(c) => c,
            Err(p) => p.into_inner(),
        };
        let now = clock.secs();
        core.handle(MonitorInput::Wall(now), &mut out);
        out.clear();
        if now - last_read >= GRID_PERIOD_S {
            last_read = now;
            read_grids(&mut core, &mut out);
        }
        match item {
            Incoming::Msg(In::Metrics(m)) => {
                core.handle(MonitorInput::Metrics(&report_of(&m)), &mut out);
                answer(topics::FLEET_METRICS.name, &mut out);
            }
            Incoming::Msg(In::Tf(m)) => take_tf(&mut core, &m, &mut out),
            Incoming::Msg(In::Statuses(m)) => {
                for s in &m.status {
                    core.handle(MonitorInput::Status(&s.hardware_id), &mut out);
                }
                answer(topics::DIAGNOSTICS.name, &mut out);
            }
            Incoming::Msg(In::Goal(a, m)) => {
                let topic = format!("/{a}/goal");
                match cv::goal_from_msg(&georef, a, &m) {
                    Ok(g) => {
                        core.handle(MonitorInput::Goal(a, georef.cell_to_enu(g.cell)), &mut out);
                        answer(&topic, &mut out);
                    }
                    Err(r) => rejects.refuse(&name, &topic, &r),
                }
            }
            Incoming::Undecodable { topic, error } => {
                rejects.reject(&name, &topic, "undecodable", &error);
            }
            Incoming::Tick => {}
        }
        for c in core.take_changes() {
            match c {
                Change::Lost(n, s) => {
                    tracing::warn!(node = %name, "{n} is silent: no status for {s:.1} s")
                }
                Change::Back(n) => tracing::info!(node = %name, "{n} is back"),
            }
        }
        if now - last_draw >= DRAW_PERIOD_S {
            last_draw = now;
            draw(&core, wall_time(&clock));
        }
        ControlFlow::Continue(Duration::from_millis(100))
    })?;
    let mut core = match seen.lock() {
        Ok(c) => c,
        Err(p) => p.into_inner(),
    };
    // A launch stops the monitor once it has the last state's metrics; poses of the last
    // states may still wait in the reader, and the trails must hold them too.
    let mut out = Vec::new();
    for m in tf.drain(Duration::from_millis(50), Duration::from_secs(1)) {
        match m {
            Ok((m, _)) => take_tf(&mut core, &m, &mut out),
            Err(e) => rejects.reject(&name, tf.topic(), "undecodable", &e),
        }
    }
    read_grids(&mut core, &mut out);
    draw(&core, wall_time(&clock));
    Ok(())
}

/// The markers' stamp: the wall clock, as rviz2 takes them (the poses inside are the fleet's
/// latest, whatever the time base).
fn wall_time(clock: &WallClock) -> hetpatrol_msgs::builtin_interfaces::Time {
    cv::time_of(clock.now())
}

/// How often the monitor sends its markers and paths, seconds.
const DRAW_PERIOD_S: f64 = 1.0;

/// How often the monitor reads the latest maps, seconds.
const GRID_PERIOD_S: f64 = 0.5;
