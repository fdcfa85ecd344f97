//! The `asv` node: one per vehicle, in namespace `/asv_k`, the [`AsvNode`] planner over DDS.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/tf` | `tf2_msgs/TFMessage`: every vehicle's pose (its own, with `bridge: sim`) | tf |
//! | in | `/<vehicle>/claim` of every other vehicle | `hetpatrol_msgs/GoalClaim`: the other planners' goals | command |
//! | in | `/lockstep/tick` (lockstep), `/clock` (sim time without lockstep) | the fleet's time, which poses are checked against (else the wall clock) | map, clock |
//! | in | `/importance_estimate/image`, `/idleness/asv/image` (guided planners; free running, a silent one is read again from its publisher's history: `LatestReadings`) | `sensor_msgs/Image` (32FC1, stamped with their state) | map |
//! | in | `pose`, `fix` (`bridge: ros`) | `geometry_msgs/PoseStamped`, `sensor_msgs/NavSatFix` | sensor, best effort |
//! | in | `mavros/global_position/global` (`bridge: mavros`) | `sensor_msgs/NavSatFix` | sensor best effort |
//! | out | `goal`, `goal/fix` | `geometry_msgs/PoseStamped` (map), `sensor_msgs/NavSatFix` | command |
//! | out | `claim` | `hetpatrol_msgs/GoalClaim` (every decision, then every `heartbeat_s`) | command |
//! | out | `mavros/setpoint_raw/global` (`bridge: mavros`) | `mavros_msgs/GlobalPositionTarget` | command |
//! | out | `/tf`, `pose`, `fix` (bridged vehicles) | the vehicle's pose from its fix | tf, sensor |
//!
//! The map, the fleet and the vehicle speeds come from the `world_sim` section of the shared
//! params file, the rewards a guided planner plans for from the `coordinator` section; the
//! planner's random stream is `stream_seed(seed, "asv", k)`.
use std::ops::ControlFlow;
use std::time::Duration;

use hetpatrol_grid::GridMap;
use hetpatrol_msgs::hetpatrol_msgs::GoalClaim;
use hetpatrol_msgs::sensor_msgs::Image;
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics::{self, Topic};
use hetpatrol_protocol::{AgentId, AgentKind, GuideMap, Origin, Reject, RewardModel};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::services;
use hetpatrol_shell::{
    ClaimsIn, Error, FleetTime, Incoming, Inputs, LatestReadings, NodeSetup, TimeMsg, VehicleIn,
    VehicleMsg, VehicleOut, VehicleUpdate, WallClock,
};
use hetpatrol_world::WorldParams;

use crate::{AsvConfig, AsvInput, AsvNode, AsvOutput, AsvParams};

enum In {
    Tf(TFMessage),
    Claim(AgentId, GoalClaim),
    Vehicle(VehicleMsg),
    Time(TimeMsg),
    /// A guidance map's image.
    Guide(GuideMap, Image, Origin),
}

/// The agent of a node's namespace token (`asv_3`), which must be of `kind`.
///
/// # Errors
/// [`Error::Args`] when it is not.
pub fn agent_of(token: &str, kind: AgentKind) -> Result<AgentId, Error> {
    AgentId::parse(token)
        .ok()
        .filter(|a| a.kind == kind)
        .ok_or_else(|| {
            Error::Args(format!(
                "this node runs in a vehicle's namespace, /{}<k>, not {token:?}",
                kind.prefix()
            ))
        })
}

/// Runs ASV node `k` (from its namespace) until shutdown; returns its planner.
///
/// # Errors
/// Setup failures.
pub fn run(setup: &NodeSetup) -> Result<AsvNode, Error> {
    let agent = agent_of(setup.namespace_token(), AgentKind::Asv)?;
    let params: AsvParams = setup.node_params("asv")?;
    let table = setup.parameter_table(&params, &[]);
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let rewards: RewardModel = setup.params.node("coordinator", "")?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    if !roster.contains(agent) {
        return Err(Error::Setup(format!(
            "{agent} is not in this fleet ({} ASVs)",
            roster.asvs
        )));
    }
    let loaded = world
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("{agent}: loading the map: {e}")))?;
    let georef = loaded.georef.clone();
    let bridge = params.bridge;
    let lockstep = setup.lockstep();
    let sim_time = setup.use_sim_time();
    let fleet: Vec<AgentId> = roster.agents().collect();
    let kin = world.kinematics();
    let horizon_s = kin.horizon_s(loaded.map.rows(), loaded.map.cols(), lockstep);
    let values = crate::ddqn_values(&params).map_err(|e| Error::Setup(format!("{agent}: {e}")))?;
    let mut core = AsvNode::new(
        loaded,
        roster,
        params,
        AsvConfig {
            agent,
            lockstep,
            seed: world.seed,
            kinematics: kin,
            horizon_s,
            rewards,
        },
    );
    if let Some(v) = values {
        core = core.with_values(v);
    }
    let map = core.map().map.clone();
    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();
    let outs = VehicleOut::new(&mut node, agent, bridge, georef.clone())?;
    let ins = VehicleIn::new(&mut node, agent, bridge)?;
    let tf = node.subscription(&topics::TF, None)?;
    let claims = ClaimsIn::new(&mut node, fleet, Some(agent))?;
    // The fleet's time, which poses are checked against.
    let time = FleetTime::subscribe(&mut node, lockstep, sim_time)?;
    let guidance = if core.guided() {
        Some((
            node.subscription(&guide_topic(GuideMap::Estimate), None)?,
            node.subscription(&guide_topic(GuideMap::Idleness), None)?,
        ))
    } else {
        None
    };
    let mut inputs = Inputs::new().serve(node.services(table, services::read_only)?);
    if let Some((e, i)) = &guidance {
        inputs.add_with_origin(e, |m, o| In::Guide(GuideMap::Estimate, m, o));
        inputs.add_with_origin(i, |m, o| In::Guide(GuideMap::Idleness, m, o));
    }
    inputs.add(&tf, In::Tf);
    claims.add_to(&mut inputs, In::Claim);
    time.add_to(&mut inputs, In::Time);
    ins.add_to(&mut inputs, In::Vehicle);
    // Free running, a guide map gone silent is read again from its publisher's history.
    let mut rereads = (guidance.is_some() && !lockstep).then(|| {
        LatestReadings::new([GuideMap::Estimate, GuideMap::Idleness].map(|m| (m, guide_topic(m))))
    });
    let clock = WallClock::new();
    let mut out = Vec::new();
    tracing::info!(node = %name, %agent, ?bridge, "planner ready");
    inputs.run(&setup.shutdown, |item| {
        // Which topic a refusal by the core is about.
        let from = match &item {
            Incoming::Msg(In::Tf(_)) => topics::TF.name,
            Incoming::Msg(In::Claim(a, _)) => claims.topic_of(*a),
            Incoming::Msg(In::Vehicle(m)) => ins.topic_of(m),
            Incoming::Msg(In::Time(_)) => topics::LOCKSTEP_TICK.name,
            Incoming::Msg(In::Guide(which, ..)) => guide_topic(*which).name,
            _ => "(clock)",
        };
        match item {
            Incoming::Msg(In::Tf(m)) => {
                let (poses, bad) = cv::poses_from_tf(&georef, &m);
                for r in bad {
                    rejects.refuse(&name, topics::TF.name, &r);
                }
                if !poses.is_empty() {
                    core.handle(AsvInput::Poses(&poses), &mut out);
                }
            }
            Incoming::Msg(In::Claim(a, m)) => match claims.convert(&georef, a, &m) {
                Ok(c) => core.handle(AsvInput::Claim(&c), &mut out),
                Err(r) => rejects.refuse(&name, from, &r),
            },
            Incoming::Msg(In::Vehicle(m)) => match ins.convert(&georef, agent, &m) {
                Ok(VehicleUpdate::Pose(p)) => {
                    outs.pose(&p);
                    core.handle(AsvInput::Poses(std::slice::from_ref(&p)), &mut out);
                }
                Ok(VehicleUpdate::Fix { stamp, at }) => {
                    core.handle(AsvInput::Fix { stamp, at }, &mut out)
                }
                Err((topic, r)) => rejects.refuse(&name, topic, &r),
            },
            Incoming::Msg(In::Time(m)) => match m.stamp() {
                Ok(t) => core.handle(AsvInput::Time(t), &mut out),
                Err(r) => rejects.refuse(&name, topics::LOCKSTEP_TICK.name, &r),
            },
            Incoming::Msg(In::Guide(which, img, origin)) => {
                if let Some(r) = rereads.as_mut() {
                    r.heard(which, origin, &name);
                }
                if let Err(r) = guide(&mut core, &map, which, &img, &mut out) {
                    rejects.refuse(&name, from, &r);
                }
            }
            Incoming::Undecodable { topic, error } => {
                rejects.reject(&name, &topic, "undecodable", &error)
            }
            Incoming::Tick => {}
        }
        if let Some(r) = rereads.as_mut() {
            r.reread(&mut node, &rejects, &name, |which, img| {
                if let Err(r) = guide(&mut core, &map, which, &img, &mut out) {
                    rejects.refuse(&name, guide_topic(which).name, &r);
                }
            });
        }
        if time.is_wall() {
            core.handle(AsvInput::Time(clock.now()), &mut out);
        }
        core.handle(AsvInput::Wall(clock.secs()), &mut out);
        for o in out.drain(..) {
            match o {
                AsvOutput::Goal(g) => outs.goal(&g),
                AsvOutput::Claim(c) => outs.claim(&c),
                AsvOutput::Pose(p) => outs.pose(&p),
                AsvOutput::Rejected(r) => rejects.refuse(&name, from, &r),
            }
        }
        ControlFlow::Continue(Duration::from_millis(100))
    })?;
    Ok(core)
}

/// The topic of guide map `which`.
fn guide_topic(which: GuideMap) -> Topic<Image> {
    match which {
        GuideMap::Estimate => topics::IMPORTANCE_ESTIMATE_IMAGE,
        GuideMap::Idleness => topics::ASV_IDLENESS_IMAGE,
    }
}

/// Hands guide map `which` to the core.
///
/// # Errors
/// An image that does not fit the map.
fn guide(
    core: &mut AsvNode,
    map: &GridMap,
    which: GuideMap,
    img: &Image,
    out: &mut Vec<AsvOutput>,
) -> Result<(), Reject> {
    let (stamp, field) = cv::field_from_image(map, img)?;
    core.handle(
        AsvInput::Guidance {
            map: which,
            stamp,
            field: &field,
        },
        out,
    );
    Ok(())
}
