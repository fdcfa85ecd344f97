//! The `drone_camera` node: one per drone, in namespace `/drone_k`: the camera's noise filter
//! and the flight planner ([`DroneNode`]) over DDS.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `capture` (`/drone_k/capture`) | `hetpatrol_msgs/DroneSnapshot` (raw) | sensor |
//! | in | `/tf` | `tf2_msgs/TFMessage`: the drone's pose (with `bridge: sim`) | tf |
//! | in | `pose`, `fix`, `mavros/global_position/global` | a bridged drone's pose (see [`hetpatrol_shell::VehicleIn`]) | sensor |
//! | in | `/lockstep/tick` (lockstep), `/clock` (sim time without lockstep) | the fleet's time, which poses are checked against (else the wall clock) | map, clock |
//! | in | `/importance_estimate/image`, `/idleness/total/image`, `/<vehicle>/claim` of every other vehicle (guided planner; free running, a silent map is read again from its publisher's history: `LatestReadings`) | `sensor_msgs/Image` (32FC1, stamped with their state), `hetpatrol_msgs/GoalClaim` | map, command |
//! | out | `snapshot` (`/drone_k/snapshot`) | `hetpatrol_msgs/DroneSnapshot` (filtered, canonical filter name) | sensor |
//! | out | `goal`, `goal/fix`, `claim` | the next photo position | command |
//!
//! Each raw capture is filtered and republished with the same stamp and sequence; the
//! planner's random stream is `stream_seed(seed, "drone", k)`.
use std::ops::ControlFlow;
use std::time::Duration;

use hetpatrol_grid::GridMap;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, GoalClaim};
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

use crate::{DroneConfig, DroneInput, DroneNode, DroneOutput, DroneParams};

enum In {
    Capture(DroneSnapshot),
    Tf(TFMessage),
    Vehicle(VehicleMsg),
    Time(TimeMsg),
    /// A guidance map's image.
    Guide(GuideMap, Image, Origin),
    Claim(AgentId, GoalClaim),
}

/// Runs drone node `k` (from its namespace) until shutdown.
///
/// # Errors
/// Setup failures.
pub fn run(setup: &NodeSetup) -> Result<(), Error> {
    let agent = hetpatrol_protocol::AgentId::parse(setup.namespace_token())
        .ok()
        .filter(|a| a.kind == AgentKind::Drone)
        .ok_or_else(|| {
            Error::Args(format!(
                "a drone node runs in namespace /drone_<k>, not {:?}",
                setup.namespace_token()
            ))
        })?;
    let params: DroneParams = setup.node_params("drone_camera")?;
    let table = setup.parameter_table(&params, &[]);
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    if !roster.contains(agent) {
        return Err(Error::Setup(format!(
            "{agent} is not in this fleet ({} drones)",
            roster.drones
        )));
    }
    let loaded = world
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("{agent}: loading the map: {e}")))?;
    let georef = loaded.georef.clone();
    let map = loaded.map.clone();
    let bridge = params.bridge;
    let lockstep = setup.lockstep();
    let sim_time = setup.use_sim_time();
    let fleet: Vec<AgentId> = roster.agents().collect();
    let kin = world.kinematics();
    let horizon_s = kin.horizon_s(map.rows(), map.cols(), lockstep);
    let mut core = DroneNode::new(
        loaded,
        roster,
        &params,
        DroneConfig {
            agent,
            lockstep,
            seed: world.seed,
            kinematics: kin,
            horizon_s,
            side: world.influence_side,
            rewards: setup.params.node::<RewardModel>("coordinator", "")?,
        },
    );
    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();
    let id = agent.to_string();
    let snapshots = node.publisher(&topics::SNAPSHOT, Some(&id))?;
    let outs = VehicleOut::new(&mut node, agent, bridge, georef.clone())?;
    let ins = VehicleIn::new(&mut node, agent, bridge)?;
    let captures = node.subscription(&topics::CAPTURE, Some(&id))?;
    let tf = node.subscription(&topics::TF, None)?;
    // The fleet's time, which poses are checked against.
    let time = FleetTime::subscribe(&mut node, lockstep, sim_time)?;
    let guidance = if core.guided() {
        Some((
            node.subscription(&guide_topic(GuideMap::Estimate), None)?,
            node.subscription(&guide_topic(GuideMap::Idleness), None)?,
            ClaimsIn::new(&mut node, fleet, Some(agent))?,
        ))
    } else {
        None
    };
    let mut inputs = Inputs::new().serve(node.services(table, services::read_only)?);
    if let Some((e, i, c)) = &guidance {
        inputs.add_with_origin(e, |m, o| In::Guide(GuideMap::Estimate, m, o));
        inputs.add_with_origin(i, |m, o| In::Guide(GuideMap::Idleness, m, o));
        c.add_to(&mut inputs, In::Claim);
    }
    inputs.add(&captures, In::Capture);
    inputs.add(&tf, In::Tf);
    time.add_to(&mut inputs, In::Time);
    ins.add_to(&mut inputs, In::Vehicle);
    // Free running, a guide map gone silent is read again from its publisher's history.
    let mut rereads = (guidance.is_some() && !lockstep).then(|| {
        LatestReadings::new([GuideMap::Estimate, GuideMap::Idleness].map(|m| (m, guide_topic(m))))
    });
    let clock = WallClock::new();
    let mut out = Vec::new();
    tracing::info!(node = %name, %agent, camera = core.camera().filter().name(), "drone camera ready");
    inputs.run(&setup.shutdown, |item| {
        // Which topic a refusal by the core is about.
        let from = match &item {
            Incoming::Msg(In::Guide(which, ..)) => guide_topic(*which).name,
            Incoming::Msg(In::Claim(a, _)) => guidance
                .as_ref()
                .map_or(topics::CLAIM.name, |(_, _, c)| c.topic_of(*a)),
            Incoming::Msg(In::Tf(_)) => topics::TF.name,
            Incoming::Msg(In::Vehicle(m)) => ins.topic_of(m),
            _ => captures.topic(),
        };
        match item {
            Incoming::Msg(In::Capture(m)) => match cv::snapshot_from_msg(&map, &m, agent) {
                Ok(c) => core.handle(DroneInput::Capture(&c), &mut out),
                Err(r) => rejects.refuse(&name, captures.topic(), &r),
            },
            Incoming::Msg(In::Tf(m)) => {
                let (poses, bad) = cv::poses_from_tf(&georef, &m);
                for r in bad {
                    rejects.refuse(&name, topics::TF.name, &r);
                }
                if poses.iter().any(|p| p.agent == agent) {
                    core.handle(DroneInput::Poses(&poses), &mut out);
                }
            }
            Incoming::Msg(In::Vehicle(m)) => match ins.convert(&georef, agent, &m) {
                Ok(VehicleUpdate::Pose(p)) => {
                    outs.pose(&p);
                    core.handle(DroneInput::Poses(std::slice::from_ref(&p)), &mut out);
                }
                Ok(VehicleUpdate::Fix { stamp, at }) => {
                    core.handle(DroneInput::Fix { stamp, at }, &mut out)
                }
                Err((topic, r)) => rejects.refuse(&name, topic, &r),
            },
            Incoming::Msg(In::Time(m)) => match m.stamp() {
                Ok(t) => core.handle(DroneInput::Time(t), &mut out),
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
            Incoming::Msg(In::Claim(a, m)) => {
                // Claims come only to a guided planner, which has the subscriptions.
                if let Some((_, _, claims)) = &guidance {
                    match claims.convert(&georef, a, &m) {
                        Ok(c) => core.handle(DroneInput::Claim(&c), &mut out),
                        Err(r) => rejects.refuse(&name, from, &r),
                    }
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
            core.handle(DroneInput::Time(clock.now()), &mut out);
        }
        core.handle(DroneInput::Wall(clock.secs()), &mut out);
        for o in out.drain(..) {
            match o {
                DroneOutput::Snapshot(s) => {
                    snapshots.publish(cv::snapshot_msg(&s));
                }
                DroneOutput::Goal(g) => outs.goal(&g),
                DroneOutput::Claim(c) => outs.claim(&c),
                DroneOutput::Pose(p) => outs.pose(&p),
                DroneOutput::Rejected(r) => rejects.refuse(&name, from, &r),
            }
        }
        ControlFlow::Continue(Duration::from_millis(100))
    })?;
    Ok(())
}

/// The topic of guide map `which`.
fn guide_topic(which: GuideMap) -> Topic<Image> {
    match which {
        GuideMap::Estimate => topics::IMPORTANCE_ESTIMATE_IMAGE,
        GuideMap::Idleness => topics::TOTAL_IDLENESS_IMAGE,
    }
}

/// Hands guide map `which` to the core.
///
/// # Errors
/// An image that does not fit the map.
fn guide(
    core: &mut DroneNode,
    map: &GridMap,
    which: GuideMap,
    img: &Image,
    out: &mut Vec<DroneOutput>,
) -> Result<(), Reject> {
    let (stamp, field) = cv::field_from_image(map, img)?;
    core.handle(
        DroneInput::Guidance {
            map: which,
            stamp,
            field: &field,
        },
        out,
    );
    Ok(())
}
