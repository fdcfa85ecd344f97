//! The `world_sim` node: the [`WorldNode`] handler over DDS.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | out | `/clock` | `rosgraph_msgs/Clock` (sim time only) | clock |
//! | out | `/map`, `/map/datum` | `nav_msgs/OccupancyGrid`, `hetpatrol_msgs/MapDatum` | map (latched) |
//! | out | `/world/ground_truth` | `std_msgs/Float32MultiArray` | map |
//! | out | `/lockstep/tick` | `hetpatrol_msgs/LockstepTick` (lockstep only) | map |
//! | out | `/tf` | `tf2_msgs/TFMessage`: `map → <vehicle>/base_link` of the simulated vehicles | tf |
//! | out | `<vehicle>/pose`, `<vehicle>/fix` | `geometry_msgs/PoseStamped`, `sensor_msgs/NavSatFix` | sensor |
//! | out | `/asv_k/water_sample` | `hetpatrol_msgs/WaterSample` | sensor |
//! | out | `/drone_k/capture` | `hetpatrol_msgs/DroneSnapshot` (raw) | sensor |
//! | in | `<vehicle>/goal` | `geometry_msgs/PoseStamped` (map) | command |
//! | in | `/<vehicle>/claim` of every vehicle | `hetpatrol_msgs/GoalClaim` | command |
//! | in | `/importance_estimate/image`, `/idleness/total/image` | `sensor_msgs/Image` (their stamps: lockstep) | map |
//! | in | `/tf` | the external vehicles' poses (obstacles) | tf |
//!
//! In simulation the world plays the vehicles' hardware: their autopilots' poses and fixes,
//! the ASVs' probes and the drones' raw cameras; a real vehicle publishes the same topics
//! and the world leaves it alone (`external_vehicles`). With `lockstep` the world advances
//! only when every output owed for the current state has arrived; with sim time and no
//! lockstep it runs at `real_time_factor`; with wall time (`use_sim_time: false`), in real
//! time.
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use hetpatrol_msgs::geometry_msgs::PoseStamped;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, GoalClaim, WaterSample};
use hetpatrol_msgs::rosgraph_msgs::Clock;
use hetpatrol_msgs::sensor_msgs::{Image, NavSatFix};
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::{AgentId, AgentKind, Reject};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::services;
use hetpatrol_shell::{ClaimsIn, Error, Incoming, Inputs, NodeSetup, Out, WallClock};

use crate::{TimeBase, WorldConfig, WorldInput, WorldNode, WorldOutput, WorldParams};

enum In {
    Goal(AgentId, PoseStamped),
    Claim(AgentId, GoalClaim),
    Estimate(Image),
    Idleness(Image),
    Tf(TFMessage),
}

struct Vehicle {
    pose: Out<PoseStamped>,
    fix: Out<NavSatFix>,
    sample: Option<Out<WaterSample>>,
    capture: Option<Out<DroneSnapshot>>,
}

/// The world's run configuration from its parameters and the node's time mode.
pub fn config(setup: &NodeSetup, params: &WorldParams, clock: &WallClock) -> WorldConfig {
    let sim = setup.use_sim_time();
    WorldConfig {
        lockstep: setup.lockstep(),
        time: if sim {
            TimeBase::Sim
        } else {
            TimeBase::Wall {
                epoch: clock.epoch(),
            }
        },
        rtf: params.pace(sim),
        max_events: (params.max_events > 0).then_some(params.max_events),
        max_sim_time_s: (params.duration_s > 0.0).then_some(params.duration_s),
        wait_for_estimate: true,
        wait_for_idleness: true,
    }
}

/// Runs the world node until the run's end or shutdown; returns the world as it ended.
///
/// # Errors
/// Parameters out of range, a map that does not load, DDS refusing to create an entity.
pub fn run(setup: &NodeSetup) -> Result<WorldNode, Error> {
    let params: WorldParams = setup.node_params("world_sim")?;
    let table = setup.parameter_table(&params, &[]);
    let loaded = params
        .map_source()
        .load()
        .map_err(|e| Error::Setup(format!("world_sim: loading the map: {e}")))?;
    let clock = WallClock::new();
    let cfg = config(setup, &params, &clock);
    let (mut core, notes) = WorldNode::new(loaded, &params, cfg.clone())
        .map_err(|e| Error::Setup(format!("world_sim: {e}")))?;
    for n in notes {
        tracing::warn!("{n}");
    }
    let roster = core.roster().clone();
    let mut node = setup.node()?;
    let name = node.name().to_owned();
    let rejects = node.rejects().clone();

    let clock_pub = node.publisher(&topics::CLOCK, None)?;
    let map_pub = node.publisher(&topics::MAP, None)?;
    let datum_pub = node.publisher(&topics::MAP_DATUM, None)?;
    let truth_pub = node.publisher(&topics::GROUND_TRUTH, None)?;
    let tick_pub = node.publisher(&topics::LOCKSTEP_TICK, None)?;
    let tf_pub = node.publisher(&topics::TF, None)?;
    let mut vehicles = BTreeMap::new();
    let mut goal_subs = Vec::new();
    for a in roster.agents().filter(|&a| roster.is_simulated(a)) {
        let id = a.to_string();
        let v = Vehicle {
            pose: node.publisher(&topics::POSE, Some(&id))?,
            fix: node.publisher(&topics::FIX, Some(&id))?,
            sample: match a.kind {
                AgentKind::Asv => Some(node.publisher(&topics::WATER_SAMPLE, Some(&id))?),
                AgentKind::Drone => None,
            },
            capture: match a.kind {
                AgentKind::Drone => Some(node.publisher(&topics::CAPTURE, Some(&id))?),
                AgentKind::Asv => None,
            },
        };
        vehicles.insert(a, v);
        goal_subs.push((a, node.subscription(&topics::GOAL, Some(&id))?));
    }
    let claims = ClaimsIn::new(&mut node, roster.agents(), None)?;
    let estimates = node.subscription(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)?;
    let idleness = node.subscription(&topics::TOTAL_IDLENESS_IMAGE, None)?;
    let tf = node.subscription(&topics::TF, None)?;

    let mut inputs = Inputs::new().serve(node.services(table, services::read_only)?);
    for (a, s) in &goal_subs {
        let a = *a;
        inputs.add(s, move |m| In::Goal(a, m));
    }
    claims.add_to(&mut inputs, In::Claim);
    inputs.add(&estimates, In::Estimate);
    inputs.add(&idleness, In::Idleness);
    inputs.add(&tf, In::Tf);

    let georef = core.georef().clone();
    let mut out = Vec::new();
    let mut last_progress = Instant::now();
    let mut last_repeat = last_progress;
    let mut warned = false;
    tracing::info!(node = %name, asvs = roster.asvs, drones = roster.drones, lockstep = cfg.lockstep, "world ready on {}×{} cells", core.map().rows(), core.map().cols());
    core.start(&mut out);
    let refuse = |topic: &str, r: &Reject| rejects.refuse(&name, topic, r);
    let mut finished = false;
    // `from`: the topic whose message the outputs answer, for the core's refusals.
    let mut announced = Announced::default();
    let publish = |core: &WorldNode,
                   out: &mut Vec<WorldOutput>,
                   finished: &mut bool,
                   announced: &mut Announced,
                   from: &str| {
        // Each vehicle's own pose and fix go out last: the fleet waits on /tf, the samples
        // and the tick, nobody on these.
        let mut own_topics = Vec::new();
        for o in out.drain(..) {
            match o {
                WorldOutput::Map => {
                    map_pub.publish(cv::map_grid(core.map(), core.georef(), core.stamp()));
                    datum_pub.publish(cv::datum_msg(core.map(), core.georef(), core.stamp()));
                }
                WorldOutput::Truth(_) => {
                    truth_pub.publish(cv::grid_array(core.map(), core.truth()));
                }
                WorldOutput::Clock(s) => {
                    clock_pub.publish(Clock {
                        clock: cv::time_of(s),
                    });
                    announced.clock = Some(s);
                }
                WorldOutput::Poses { poses, .. } => {
                    tf_pub.publish(cv::tf_msg(&poses));
                    for p in &poses {
                        announced.poses.insert(p.agent, *p);
                    }
                    own_topics.extend(poses);
                }
                WorldOutput::Sample(s) => {
                    if let Some(p) = vehicles.get(&s.agent).and_then(|v| v.sample.as_ref()) {
                        p.publish(cv::sample_msg(core.georef(), &s));
                    }
                }
                WorldOutput::Capture(c) => {
                    if let Some(p) = vehicles.get(&c.agent).and_then(|v| v.capture.as_ref()) {
                        p.publish(cv::snapshot_msg(&c));
                    }
                }
                WorldOutput::Tick(w) => {
                    tick_pub.publish(cv::tick_msg(&w));
                    announced.tick = Some(w);
                }
                WorldOutput::Offline(a) => {
                    tracing::warn!("{a}'s planner is silent: {a} is offline")
                }
                WorldOutput::Online(a) => tracing::info!("{a} is back online"),
                WorldOutput::Notice(n) => tracing::warn!("{n}"),
                WorldOutput::Rejected(r) => refuse(from, &r),
                WorldOutput::Done(s) => {
                    tracing::info!(events = core.world().events(), stamp = %s, "world run complete");
                    *finished = true;
                }
            }
        }
        for p in &own_topics {
            if let Some(v) = vehicles.get(&p.agent) {
                v.pose.publish(cv::pose_msg(p));
                v.fix.publish(cv::fix_msg(core.georef(), p));
            }
        }
    };
    publish(&core, &mut out, &mut finished, &mut announced, "(start)");
    let goal_topics: BTreeMap<AgentId, String> = goal_subs
        .iter()
        .map(|(a, s)| (*a, s.topic().to_owned()))
        .collect();
    inputs.run(&setup.shutdown, |item| {
        let before = core.world().events();
        let from = match &item {
            Incoming::Msg(In::Goal(a, _)) => {
                goal_topics.get(a).map_or(topics::GOAL.name, String::as_str)
            }
            Incoming::Msg(In::Claim(a, _)) => claims.topic_of(*a),
            Incoming::Msg(In::Estimate(_)) => topics::IMPORTANCE_ESTIMATE_IMAGE.name,
            Incoming::Msg(In::Idleness(_)) => topics::TOTAL_IDLENESS_IMAGE.name,
            Incoming::Msg(In::Tf(_)) => topics::TF.name,
            Incoming::Undecodable { .. } | Incoming::Tick => "(clock)",
        };
        match item {
            Incoming::Msg(In::Goal(a, m)) => match cv::goal_from_msg(&georef, a, &m) {
                Ok(g) => core.handle(WorldInput::Goal(g), &mut out),
                Err(r) => refuse(from, &r),
            },
            Incoming::Msg(In::Claim(a, m)) => match claims.convert(&georef, a, &m) {
                Ok(c) => core.handle(WorldInput::Claim(c), &mut out),
                Err(r) => refuse(from, &r),
            },
            Incoming::Msg(In::Estimate(img)) => match cv::field_from_image(core.map(), &img) {
                Ok((s, _)) => core.handle(WorldInput::Estimate(s), &mut out),
                Err(r) => refuse(topics::IMPORTANCE_ESTIMATE_IMAGE.name, &r),
            },
            Incoming::Msg(In::Idleness(img)) => match cv::field_from_image(core.map(), &img) {
                Ok((s, _)) => core.handle(WorldInput::Idleness(s), &mut out),
                Err(r) => refuse(topics::TOTAL_IDLENESS_IMAGE.name, &r),
            },
            Incoming::Msg(In::Tf(m)) => {
                let (poses, bad) = cv::poses_from_tf(&georef, &m);
                for r in bad {
                    refuse(topics::TF.name, &r);
                }
                for p in poses {
                    if roster.contains(p.agent) && !roster.is_simulated(p.agent) {
                        core.handle(WorldInput::ExternalPose(p), &mut out);
                    }
                }
            }
            Incoming::Undecodable { topic, error } => {
                rejects.reject(&name, &topic, "undecodable", &error);
            }
            Incoming::Tick => {}
        }
        publish(&core, &mut out, &mut finished, &mut announced, from);
        core.handle(WorldInput::Wall(clock.secs()), &mut out);
        core.handle(WorldInput::Advance, &mut out);
        publish(&core, &mut out, &mut finished, &mut announced, "(clock)");
        if core.world().events() != before {
            last_progress = Instant::now();
            last_repeat = last_progress;
            warned = false;
        } else if cfg.lockstep && last_repeat.elapsed() >= REPEAT_AFTER {
            // A late joiner can miss the latched history of a state (the DDS history of a
            // writer that matched it late); the state is announced again, unchanged, and every
            // receiver takes a repeat as nothing new.
            last_repeat = Instant::now();
            tracing::info!("state {} announced again: {}", core.stamp(), core.waiting());
            let mut again = Vec::new();
            if let Some(w) = &announced.tick {
                again.push(WorldOutput::Tick(w.clone()));
            }
            if !announced.poses.is_empty() {
                again.push(WorldOutput::Poses {
                    stamp: core.stamp(),
                    poses: announced.poses.values().copied().collect(),
                });
            }
            again.extend(announced.clock.map(WorldOutput::Clock));
            publish(&core, &mut again, &mut finished, &mut announced, "(repeat)");
        }
        if core.world().events() == before
            && cfg.lockstep
            && !warned
            && last_progress.elapsed() > Duration::from_secs(10)
        {
            warned = true;
            tracing::warn!(
                "the world is waiting (lockstep): {}; is every node running?",
                core.waiting()
            );
        }
        if finished {
            return ControlFlow::Break(());
        }
        let wait = core.wake_at().map_or(Duration::from_millis(50), |t| {
            Duration::from_secs_f64((t - clock.secs()).clamp(0.0, 0.05))
        });
        ControlFlow::Continue(wait)
    })?;
    if finished {
        // The participant outlives the run by a moment: a reliable reader that lost a datagram
        // of the last states (a busy subscriber's full socket) can still have it repaired.
        let t0 = Instant::now();
        while t0.elapsed() < END_LINGER && !setup.shutdown.requested() {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    Ok(core)
}

/// What the world last published of its state: a lockstep world that waits this long
/// publishes it again.
#[derive(Default)]
struct Announced {
    tick: Option<hetpatrol_protocol::Watermarks>,
    clock: Option<hetpatrol_protocol::Stamp>,
    poses: BTreeMap<AgentId, hetpatrol_protocol::VehiclePose>,
}

/// How long a lockstep world waits on a state before it announces the state again.
const REPEAT_AFTER: Duration = Duration::from_secs(2);

/// How long the world's participant stays after the run's end.
const END_LINGER: Duration = Duration::from_secs(1);
