//! The `estimator` node: the [`EstimatorNode`] handler over DDS, publishing the importance
//! estimate.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/asv_k/water_sample` | `hetpatrol_msgs/WaterSample` | sensor |
//! | in | `/drone_k/snapshot` | `hetpatrol_msgs/DroneSnapshot` | sensor |
//! | in | `/lockstep/tick` | `hetpatrol_msgs/LockstepTick` (lockstep only) | map |
//! | in | `/clock` | `rosgraph_msgs/Clock` (sim time without lockstep) | clock |
//! | in | `/tf` | vehicle poses, for samples given in a vehicle's frame (without lockstep) | tf |
//! | out | `/importance_estimate` | `std_msgs/Float32MultiArray`, dims `rows`, `cols` | map |
//! | out | `/importance_estimate/grid` | `nav_msgs/OccupancyGrid`, 0–100, −1 land, frame `map` | map |
//! | out | `/importance_estimate/image` | `sensor_msgs/Image` `32FC1`, stamped | map |
//! | out | `/importance_estimate/stddev` | `std_msgs/Float32MultiArray` (estimators with a std only) | map |
//!
//! The estimate comes from the [`Estimator`](crate::Estimator) the `estimator` parameter names
//! (see [`crate::select`]), built once at start: a missing or corrupt model file, or a build
//! without the `vae` feature, stops the node with an error naming the file and the fix
//! (`estimator: knn` is the fallback without libtorch). `auto` picks the shipped model from
//! whether the fleet has drones (`world_sim`'s `drone_starts`) and their camera
//! (`drone_camera`'s `noise`). An estimate that fails at run time is logged and counted, and
//! the last good one stands: the node never publishes NaN.
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Duration;

use hetpatrol_drone::DroneParams;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::{AgentId, AgentKind, Origin, RejectKind, Stamp, VehiclePose};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::services;
use hetpatrol_shell::{
    Error, FleetTime, Incoming, Inputs, NodeSetup, Recovery, TimeMsg, WallClock,
};
use hetpatrol_world::WorldParams;

use crate::select;
use crate::{EstimatorConfig, EstimatorInput, EstimatorNode, EstimatorOutput, EstimatorParams};

enum In {
    Sample(AgentId, WaterSample, Origin),
    Snapshot(AgentId, DroneSnapshot, Origin),
    Time(TimeMsg),
    Tf(TFMessage),
    /// Its params after a set of a live one (`estimate_period_s`).
    Params(EstimatorParams),
}

/// Runs the estimator until shutdown; returns it as it ended.
///
/// # Errors
/// Setup failures (the estimator cannot be built, the map does not load).
pub fn run(setup: &NodeSetup) -> Result<EstimatorNode, Error> {
    let params: EstimatorParams = setup.node_params("estimator")?;
    let table = setup.parameter_table(&params, &["estimate_period_s"]);
    let mut period_s = params.estimate_period_s;
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let drone: DroneParams = setup.params.node("drone_camera", "")?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    let loaded = world
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("estimator: loading the map: {e}")))?;
    let (map, georef) = (loaded.map.clone(), loaded.georef.clone());
    let obs = params
        .observations(&map)
        .map_err(|e| Error::Setup(e.to_string()))?;
    let truth = &world.ground_truth;
    let fleet = params.model_fleet(
        (roster.drones > 0).then_some(drone.noise),
        truth.changes(),
        truth.dynamic,
    );
    let (estimator, fallback) =
        select::build(&params, fleet).map_err(|e| Error::Setup(e.to_string()))?;
    if let Some(why) = &fallback {
        tracing::warn!("{why}");
    }
    let lockstep = setup.lockstep();
    let sim_time = setup.use_sim_time();
    let kin = world.kinematics();
    let mut core = EstimatorNode::new(
        map.clone(),
        roster.clone(),
        drone.filter(),
        obs,
        estimator,
        EstimatorConfig {
            lockstep,
            period_s: params.estimate_period_s,
            horizon_s: if lockstep {
                kin.horizon_s(map.rows(), map.cols(), true)
            } else {
                5.0 + params.estimate_period_s
            },
            wait_s: hetpatrol_protocol::data_wait_s(lockstep, world.pace(setup.use_sim_time())),
        },
    );

    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();
    let array = node.publisher(&topics::IMPORTANCE_ESTIMATE, None)?;
    let stddev = node.publisher(&topics::IMPORTANCE_ESTIMATE_STDDEV, None)?;
    let grid = node.publisher(&topics::IMPORTANCE_ESTIMATE_GRID, None)?;
    let image = node.publisher(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)?;
    let mut samples = Vec::new();
    let mut snapshots = Vec::new();
    for a in roster.agents() {
        let id = a.to_string();
        match a.kind {
            AgentKind::Asv => {
                samples.push((a, node.subscription(&topics::WATER_SAMPLE, Some(&id))?))
            }
            AgentKind::Drone => {
                snapshots.push((a, node.subscription(&topics::SNAPSHOT, Some(&id))?))
            }
        }
    }
    // Ticks in lockstep, /clock with sim time free running.
    let time = FleetTime::subscribe(&mut node, lockstep, sim_time)?;
    let tf = (!lockstep)
        .then(|| node.subscription(&topics::TF, None))
        .transpose()?;
    let mut recovery = Recovery::default();
    if !lockstep {
        // A late start or a restart: take in what our own publishers still hold.
        let asvs: Vec<AgentId> = samples.iter().map(|(a, _)| *a).collect();
        let drones: Vec<AgentId> = snapshots.iter().map(|(a, _)| *a).collect();
        let mut out = Vec::new();
        recovery = Recovery::run(
            &mut node,
            &georef,
            &map,
            &asvs,
            &drones,
            &rejects,
            &name,
            |r| core.handle((&r).into(), &mut out),
        )?;
        for o in out {
            if let EstimatorOutput::Rejected(r) = o {
                rejects.refuse(&name, "(history)", &r);
            }
        }
    }
    let mut inputs = Inputs::new().serve(node.services(table, services::typed(In::Params))?);
    for (a, s) in &samples {
        let a = *a;
        inputs.add_with_origin(s, move |m, o| In::Sample(a, m, o));
    }
    for (a, s) in &snapshots {
        let a = *a;
        inputs.add_with_origin(s, move |m, o| In::Snapshot(a, m, o));
    }
    time.add_to(&mut inputs, In::Time);
    if let Some(t) = &tf {
        inputs.add(t, In::Tf);
    }
    let sample_topics: BTreeMap<AgentId, String> = samples
        .iter()
        .map(|(a, s)| (*a, s.topic().to_owned()))
        .collect();
    let snapshot_topics: BTreeMap<AgentId, String> = snapshots
        .iter()
        .map(|(a, s)| (*a, s.topic().to_owned()))
        .collect();
    let wall = WallClock::new();
    let mut sim_now: Option<Stamp> = None;
    let mut poses: BTreeMap<AgentId, VehiclePose> = BTreeMap::new();
    let mut out = Vec::new();
    tracing::info!(node = %name, estimator = %core.estimator_name(), lockstep, asvs = roster.asvs, drones = roster.drones, "estimator ready");
    // Lockstep: the last state estimated. Until the next is taken, `core.estimate()` is its
    // estimate, so a repeat is rebuilt from it rather than kept.
    let mut answered: Option<Stamp> = None;
    inputs.run(&setup.shutdown, |item| {
        // Which topic a refusal by the core is about.
        let mut from: &str = "(clock)";
        let mut live: Option<(AgentId, Origin)> = None;
        match item {
            Incoming::Msg(In::Sample(a, m, o)) => {
                live = Some((a, o));
                from = &sample_topics[&a];
                match cv::sample_from_msg(&georef, &m, a, |v| poses.get(&v).copied()) {
                    Ok(s) => {
                        core.handle(EstimatorInput::Sample(&s), &mut out);
                    }
                    Err(r) => rejects.refuse(&name, from, &r),
                }
                recovery.heard(a, o);
            }
            Incoming::Msg(In::Snapshot(a, m, o)) => {
                live = Some((a, o));
                from = &snapshot_topics[&a];
                match cv::snapshot_from_msg(&map, &m, a) {
                    Ok(s) => {
                        core.handle(EstimatorInput::Snapshot(&s), &mut out);
                    }
                    Err(r) => rejects.refuse(&name, from, &r),
                }
                recovery.heard(a, o);
            }
            Incoming::Msg(In::Time(TimeMsg::Tick(m))) => {
                from = topics::LOCKSTEP_TICK.name;
                match cv::watermarks_from_msg(&m) {
                    // The world repeats a state it still waits on: our answer may not have
                    // reached it (or the coordinator), so it goes again, unchanged.
                    Ok(w) if answered == Some(w.stamp) => {
                        image.publish(cv::field_image(&map, &core.estimate().mean, w.stamp));
                    }
                    Ok(w) => core.handle(EstimatorInput::Tick(&w), &mut out),
                    Err(r) => rejects.refuse(&name, from, &r),
                }
            }
            Incoming::Msg(In::Time(TimeMsg::Clock(c))) => sim_now = Some(cv::stamp_of(c.clock)),
            Incoming::Msg(In::Tf(m)) => {
                for p in cv::poses_from_tf(&georef, &m).0 {
                    poses.insert(p.agent, p);
                }
            }
            Incoming::Msg(In::Params(p)) => {
                period_s = p.estimate_period_s;
                core.set_period_s(period_s);
            }
            Incoming::Undecodable { topic, error } => {
                rejects.reject(&name, &topic, "undecodable", &error)
            }
            Incoming::Tick => {}
        }
        if !lockstep {
            // A stalled stream read again: what it brings is handled before the clock moves.
            let mut reread = Vec::new();
            recovery.reread(&mut node, &georef, &map, &rejects, &name, |r| {
                core.handle((&r).into(), &mut reread)
            });
            for o in reread {
                match o {
                    EstimatorOutput::Rejected(r) => rejects.refuse(&name, "(history)", &r),
                    o => out.push(o),
                }
            }
            let now = if sim_time { sim_now } else { Some(wall.now()) };
            if let Some(now) = now {
                core.handle(EstimatorInput::Time(now), &mut out);
            }
        }
        for o in out.drain(..) {
            match o {
                EstimatorOutput::Estimate(stamp) => {
                    let e = core.estimate();
                    // The stamped image first: the world and the coordinator wait for it.
                    image.publish(cv::field_image(&map, &e.mean, stamp));
                    if lockstep {
                        answered = Some(stamp);
                    }
                    array.publish(cv::grid_array(&map, &e.mean));
                    if let Some(s) = &e.std {
                        stddev.publish(cv::grid_array(&map, s));
                    }
                    grid.publish(cv::field_grid(&map, &georef, &e.mean, stamp));
                }
                EstimatorOutput::Rejected(r)
                    if r.kind == RejectKind::Duplicate
                        && live.is_some_and(|(a, o)| recovery.forgive(a, o)) => {}
                EstimatorOutput::Rejected(r) => rejects.refuse(&name, from, &r),
                EstimatorOutput::Notice(n) => tracing::warn!(node = %name, "{n}"),
            }
        }
        let wait = if lockstep {
            Duration::from_millis(50)
        } else {
            Duration::from_secs_f64(period_s.clamp(0.001, 0.05))
        };
        ControlFlow::Continue(wait)
    })?;
    if core.errors() > 0 {
        tracing::warn!(node = %name, errors = core.errors(), "estimates that failed (the last good one was kept)");
    }
    Ok(core)
}
