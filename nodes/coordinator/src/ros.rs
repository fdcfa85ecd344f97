//! The `coordinator` node: the [`CoordinatorNode`] handler over DDS: idleness maps, rewards
//! and fleet metrics.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/tf` | `tf2_msgs/TFMessage`: where every vehicle is | tf |
//! | in | `/asv_k/water_sample`, `/drone_k/snapshot` | who acted, and coverage | sensor |
//! | in | `/importance_estimate/image` | `sensor_msgs/Image` `32FC1` (ω̂, stamped) | map |
//! | in | `/lockstep/tick` | `hetpatrol_msgs/LockstepTick` (lockstep only) | map |
//! | in | `/<vehicle>/claim` of every vehicle | `hetpatrol_msgs/GoalClaim`: the planners' heartbeats | command |
//! | in | `/world/ground_truth` | `std_msgs/Float32MultiArray` (simulation: estimate errors) | map |
//! | in | `/clock` | `rosgraph_msgs/Clock` (sim time without lockstep) | clock |
//! | out | `/idleness/asv`, `/idleness/total` | `std_msgs/Float32MultiArray` | map |
//! | out | `/idleness/asv/image`, `/idleness/total/image` | `sensor_msgs/Image` `32FC1`, stamped | map |
//! | out | `/idleness/asv/grid`, `/idleness/total/grid` | `nav_msgs/OccupancyGrid`, 0–100, −1 land, frame `map` | map |
//! | out | `/asv_k/reward`, `/drone_k/reward` | `hetpatrol_msgs/AgentReward` | event |
//! | out | `/fleet/metrics` | `hetpatrol_msgs/FleetMetrics` | map |
//!
//! Estimate errors in the metrics are filled in while a ground truth is known (simulation),
//! NaN otherwise.
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Duration;

use hetpatrol_grid::{Square, VisitedMask};
use hetpatrol_msgs::hetpatrol_msgs::{
    AgentReward, DroneSnapshot, FleetMetrics, GoalClaim, WaterSample,
};
use hetpatrol_msgs::sensor_msgs::Image;
use hetpatrol_msgs::std_msgs::{Float32MultiArray, Header, FRAME_MAP};
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::{AgentId, AgentKind, Origin, RejectKind, Stamp, VehiclePose};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::services;
use hetpatrol_shell::{
    ClaimsIn, Error, FleetTime, Incoming, Inputs, NodeSetup, Out, Recovery, TimeMsg, WallClock,
};
use hetpatrol_world::WorldParams;

use crate::{
    CoordinatorConfig, CoordinatorInput, CoordinatorNode, CoordinatorOutput, CoordinatorParams,
    MetricsReport,
};

enum In {
    Tf(TFMessage),
    Sample(AgentId, WaterSample, Origin),
    Snapshot(AgentId, DroneSnapshot, Origin),
    Time(TimeMsg),
    Estimate(Image),
    Truth(Float32MultiArray),
    Claim(AgentId, GoalClaim),
}

/// The estimator's drone-square setting, which the coordinator's coverage follows.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct EstimatorSection {
    influence_drone_visited_map: bool,
}

impl hetpatrol_params::Validate for EstimatorSection {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

/// The metrics as a message.
pub fn metrics_msg(m: &MetricsReport) -> FleetMetrics {
    FleetMetrics {
        header: Header {
            stamp: cv::time_of(m.stamp),
            frame_id: FRAME_MAP.to_owned(),
        },
        event_index: m.event_index,
        sim_time: m.sim_time_s,
        coverage: m.coverage as f32,
        mean_asv_idleness: m.mean_asv_idleness as f32,
        mean_total_idleness: m.mean_total_idleness as f32,
        weighted_idleness: m.weighted_idleness as f32,
        asvs_online: m.asvs_online,
        drones_online: m.drones_online,
        estimate_mse: m.estimate_mse as f32,
        estimate_rmse: m.estimate_rmse as f32,
        estimate_w_rmse: m.estimate_w_rmse as f32,
    }
}

/// Runs the coordinator until shutdown; returns it as it ended.
///
/// # Errors
/// Setup failures.
pub fn run(setup: &NodeSetup) -> Result<CoordinatorNode, Error> {
    let params: CoordinatorParams = setup.node_params("coordinator")?;
    let table = setup.parameter_table(&params, &[]);
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let est: EstimatorSection = setup.params.node("estimator", "")?;
    let drone: hetpatrol_drone::DroneParams = setup.params.node("drone_camera", "")?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    let loaded = world
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("coordinator: loading the map: {e}")))?;
    let (map, georef) = (loaded.map.clone(), loaded.georef.clone());
    let square = Square::new(params.influence_side).map_err(|e| Error::Setup(e.to_string()))?;
    let lockstep = setup.lockstep();
    let sim_time = setup.use_sim_time();
    let kin = world.kinematics();
    let mut core = CoordinatorNode::new(
        map.clone(),
        roster.clone(),
        params
            .idleness(&map)
            .map_err(|e| Error::Setup(e.to_string()))?,
        VisitedMask::new(&map, est.influence_drone_visited_map.then_some(square)),
        CoordinatorConfig {
            lockstep,
            lambda: params.min_information_importance,
            timeout_s: params.vehicle_timeout_s,
            rates: params.wall_rates(&map, &kin, roster.drones as usize),
            publish_period_s: params.idleness_period_s,
            horizon_s: if lockstep {
                kin.horizon_s(map.rows(), map.cols(), true)
            } else {
                5.0 + params.idleness_period_s
            },
            wait_s: hetpatrol_protocol::data_wait_s(lockstep, world.pace(setup.use_sim_time())),
            camera: drone.noise,
            camera_side: world.influence_side,
        },
    );

    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();
    let asv_array = node.publisher(&topics::ASV_IDLENESS, None)?;
    let total_array = node.publisher(&topics::TOTAL_IDLENESS, None)?;
    let asv_image = node.publisher(&topics::ASV_IDLENESS_IMAGE, None)?;
    let total_image = node.publisher(&topics::TOTAL_IDLENESS_IMAGE, None)?;
    let asv_grid = node.publisher(&topics::ASV_IDLENESS_GRID, None)?;
    let total_grid = node.publisher(&topics::TOTAL_IDLENESS_GRID, None)?;
    let metrics = node.publisher(&topics::FLEET_METRICS, None)?;
    let mut rewards: BTreeMap<AgentId, Out<AgentReward>> = BTreeMap::new();
    let mut samples = Vec::new();
    let mut snapshots = Vec::new();
    for a in roster.agents() {
        let id = a.to_string();
        rewards.insert(a, node.publisher(&topics::REWARD, Some(&id))?);
        match a.kind {
            AgentKind::Asv => {
                samples.push((a, node.subscription(&topics::WATER_SAMPLE, Some(&id))?))
            }
            AgentKind::Drone => {
                snapshots.push((a, node.subscription(&topics::SNAPSHOT, Some(&id))?))
            }
        }
    }
    let tf = node.subscription(&topics::TF, None)?;
    let estimates = node.subscription(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)?;
    let truths = node.subscription(&topics::GROUND_TRUTH, None)?;
    let claims = ClaimsIn::new(&mut node, roster.agents(), None)?;
    // Ticks in lockstep, /clock with sim time free running.
    let time = FleetTime::subscribe(&mut node, lockstep, sim_time)?;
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
            if let CoordinatorOutput::Rejected(r) = o {
                rejects.refuse(&name, "(history)", &r);
            }
        }
    }
    let mut inputs = Inputs::new().serve(node.services(table, services::read_only)?);
    inputs.add(&tf, In::Tf);
    for (a, s) in &samples {
        let a = *a;
        inputs.add_with_origin(s, move |m, o| In::Sample(a, m, o));
    }
    for (a, s) in &snapshots {
        let a = *a;
        inputs.add_with_origin(s, move |m, o| In::Snapshot(a, m, o));
    }
    inputs.add(&estimates, In::Estimate);
    inputs.add(&truths, In::Truth);
    claims.add_to(&mut inputs, In::Claim);
    time.add_to(&mut inputs, In::Time);
    let topic_of: BTreeMap<AgentId, String> = samples
        .iter()
        .map(|(a, s)| (*a, s.topic().to_owned()))
        .chain(snapshots.iter().map(|(a, s)| (*a, s.topic().to_owned())))
        .collect();
    let topic = |a: &AgentId| topic_of.get(a).map_or("(vehicle)", String::as_str);
    let wall = WallClock::new();
    let mut sim_now: Option<Stamp> = None;
    let mut poses: BTreeMap<AgentId, VehiclePose> = BTreeMap::new();
    let mut out = Vec::new();
    tracing::info!(node = %name, lockstep, asvs = roster.asvs, drones = roster.drones, "coordinator ready");
    // Lockstep: the last state answered. The maps change only when the next state is
    // taken, so a repeat is rebuilt from them rather than kept.
    let mut answered: Option<Stamp> = None;
    inputs.run(&setup.shutdown, |item| {
        let mut live: Option<(AgentId, Origin)> = None;
        // Which topic a refusal by the core is about.
        let from = match &item {
            Incoming::Msg(In::Tf(_)) => topics::TF.name,
            Incoming::Msg(In::Sample(a, ..) | In::Snapshot(a, ..)) => topic(a),
            Incoming::Msg(In::Time(TimeMsg::Tick(_))) => topics::LOCKSTEP_TICK.name,
            Incoming::Msg(In::Estimate(_)) => topics::IMPORTANCE_ESTIMATE_IMAGE.name,
            Incoming::Msg(In::Truth(_)) => topics::GROUND_TRUTH.name,
            Incoming::Msg(In::Claim(a, _)) => claims.topic_of(*a),
            Incoming::Msg(In::Time(TimeMsg::Clock(_)))
            | Incoming::Undecodable { .. }
            | Incoming::Tick => "(clock)",
        };
        match item {
            Incoming::Msg(In::Tf(m)) => {
                let (ps, bad) = cv::poses_from_tf(&georef, &m);
                for r in bad {
                    rejects.refuse(&name, topics::TF.name, &r);
                }
                for p in &ps {
                    poses.insert(p.agent, *p);
                }
                if !ps.is_empty() {
                    core.handle(CoordinatorInput::Poses(&ps), &mut out);
                }
            }
            Incoming::Msg(In::Sample(a, m, o)) => {
                live = Some((a, o));
                match cv::sample_from_msg(&georef, &m, a, |v| poses.get(&v).copied()) {
                    Ok(s) => {
                        core.handle(CoordinatorInput::Sample(&s), &mut out);
                    }
                    Err(r) => rejects.refuse(&name, from, &r),
                }
                recovery.heard(a, o);
            }
            Incoming::Msg(In::Snapshot(a, m, o)) => {
                live = Some((a, o));
                match cv::snapshot_from_msg(&map, &m, a) {
                    Ok(s) => {
                        core.handle(CoordinatorInput::Snapshot(&s), &mut out);
                    }
                    Err(r) => rejects.refuse(&name, from, &r),
                }
                recovery.heard(a, o);
            }
            Incoming::Msg(In::Time(TimeMsg::Tick(m))) => match cv::watermarks_from_msg(&m) {
                // The world repeats a state it still waits on: our maps of it go again,
                // unchanged (the metrics do not: they are a record, once per state).
                Ok(w) if answered == Some(w.stamp) => {
                    let idl = core.idleness();
                    total_image.publish(cv::field_image(&map, idl.total(), w.stamp));
                    asv_image.publish(cv::field_image(&map, idl.asv(), w.stamp));
                }
                Ok(w) => core.handle(CoordinatorInput::Tick(&w), &mut out),
                Err(r) => rejects.refuse(&name, topics::LOCKSTEP_TICK.name, &r),
            },
            Incoming::Msg(In::Estimate(img)) => match cv::field_from_image(&map, &img) {
                Ok((stamp, mean)) => {
                    core.handle(CoordinatorInput::Estimate { stamp, mean: &mean }, &mut out)
                }
                Err(r) => rejects.refuse(&name, topics::IMPORTANCE_ESTIMATE_IMAGE.name, &r),
            },
            Incoming::Msg(In::Truth(m)) => match cv::field_from_array(&map, &m) {
                Ok(t) => core.handle(CoordinatorInput::Truth(&t), &mut out),
                Err(r) => rejects.refuse(&name, topics::GROUND_TRUTH.name, &r),
            },
            Incoming::Msg(In::Claim(a, m)) => match claims.convert(&georef, a, &m) {
                Ok(c) => core.handle(CoordinatorInput::Claim(&c), &mut out),
                Err(r) => rejects.refuse(&name, from, &r),
            },
            Incoming::Msg(In::Time(TimeMsg::Clock(c))) => sim_now = Some(cv::stamp_of(c.clock)),
            Incoming::Undecodable { topic, error } => {
                rejects.reject(&name, &topic, "undecodable", &error)
            }
            Incoming::Tick => {}
        }
        core.handle(CoordinatorInput::Wall(wall.secs()), &mut out);
        if !lockstep {
            // A stalled stream read again: what it brings is handled before the clock moves.
            let mut reread = Vec::new();
            recovery.reread(&mut node, &georef, &map, &rejects, &name, |r| {
                core.handle((&r).into(), &mut reread)
            });
            for o in reread {
                match o {
                    CoordinatorOutput::Rejected(r) => rejects.refuse(&name, "(history)", &r),
                    o => out.push(o),
                }
            }
            let now = if sim_time { sim_now } else { Some(wall.now()) };
            if let Some(now) = now {
                core.handle(CoordinatorInput::Time(now), &mut out);
            }
        }
        for o in out.drain(..) {
            match o {
                CoordinatorOutput::Idleness(stamp) => {
                    let idl = core.idleness();
                    // The stamped total first: the world waits for it.
                    total_image.publish(cv::field_image(&map, idl.total(), stamp));
                    asv_image.publish(cv::field_image(&map, idl.asv(), stamp));
                    if lockstep {
                        answered = Some(stamp);
                    }
                    asv_array.publish(cv::grid_array(&map, idl.asv()));
                    total_array.publish(cv::grid_array(&map, idl.total()));
                    asv_grid.publish(cv::field_grid(&map, &georef, idl.asv(), stamp));
                    total_grid.publish(cv::field_grid(&map, &georef, idl.total(), stamp));
                    metrics.publish(metrics_msg(&core.metrics()));
                }
                CoordinatorOutput::Reward {
                    agent,
                    stamp,
                    reward,
                    event_index,
                } => {
                    if let Some(p) = rewards.get(&agent) {
                        p.publish(AgentReward {
                            header: Header {
                                stamp: cv::time_of(stamp),
                                frame_id: FRAME_MAP.to_owned(),
                            },
                            agent_id: agent.to_string(),
                            reward,
                            event_index,
                        });
                    }
                }
                CoordinatorOutput::Lost(a) => {
                    tracing::warn!(node = %name, "{a} is silent: no longer counted")
                }
                CoordinatorOutput::Rejoined(a) => tracing::info!(node = %name, "{a} is back"),
                CoordinatorOutput::Rejected(r)
                    if r.kind == RejectKind::Duplicate
                        && live.is_some_and(|(a, o)| recovery.forgive(a, o)) => {}
                CoordinatorOutput::Rejected(r) => rejects.refuse(&name, from, &r),
            }
        }
        ControlFlow::Continue(Duration::from_millis(50))
    })?;
    Ok(core)
}
