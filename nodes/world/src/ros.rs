//! The `world_sim` node: the [`World`] core over DDS.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | out | `/clock` | `rosgraph_msgs/Clock` | clock |
//! | out | `/map` | `nav_msgs/OccupancyGrid` | map (latched) |
//! | out | `/world/ground_truth` | `std_msgs/Float32MultiArray` | map |
//! | out | `/world/event` | `hetpatrol_msgs/WorldEvent` | map |
//! | out | `/asv_k/pose`, `/drone_k/pose` | `geometry_msgs/PoseStamped` | sensor |
//! | out | `/asv_k/fix` | `sensor_msgs/NavSatFix` | sensor |
//! | out | `/asv_k/water_sample` | `hetpatrol_msgs/WaterSample` | sensor |
//! | out | `/drone_k/capture` | `hetpatrol_msgs/DroneSnapshot` (raw) | sensor |
//! | in | `/asv_k/command`, `/drone_k/command` | `AsvCommand`, `DroneCommand` | command |
//! | in | `/fleet/metrics` | `hetpatrol_msgs/FleetMetrics` | command (the lockstep barrier) |
//!
//! In simulation the world plays the vehicles' hardware: their autopilots' poses and fixes,
//! the ASVs' probes and the drones' raw cameras. A real vehicle publishes the same topics.
//!
//! Lockstep: the world publishes a state, then waits until every agent that owes a command
//! has sent one for *that* state (commands carry the state's stamp) and, with the barrier on,
//! until the coordinator has published the metrics of that state; only then does it run the
//! next event. So results do not depend on DDS latency, and the DDS fleet reproduces the
//! headless one event for event.
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_grid::{stream_seed, Cell, Georeference, GridMap, Heading, Sample};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::geometry_msgs::{Pose, PoseStamped, POSE_TOPIC};
use hetpatrol_msgs::hetpatrol_msgs::{
    AsvCommand as AsvCommandMsg, DroneCommand as DroneCommandMsg, DroneSnapshot, FleetMetrics,
    WaterSample, WorldEvent, CAPTURE_TOPIC, COMMAND_TOPIC, FLEET_METRICS_TOPIC, SNAPSHOT_TOPIC,
    WATER_SAMPLE_TOPIC, WORLD_EVENT_TOPIC,
};
use hetpatrol_msgs::nav_msgs::{OccupancyGrid, MAP_TOPIC};
use hetpatrol_msgs::rosgraph_msgs::{Clock, CLOCK_TOPIC};
use hetpatrol_msgs::sensor_msgs::{NavSatFix, NavSatStatus, FIX_TOPIC};
use hetpatrol_msgs::std_msgs::{Float32MultiArray, Header, GROUND_TRUTH_TOPIC};
use hetpatrol_msgs::topics::{asv_id, drone_id, vehicle_topic};
use hetpatrol_shell::convert::{self, Reject};
use hetpatrol_shell::ros2_client::{MessageInfo, Publisher, ReadError};
use hetpatrol_shell::{publish, qos, Error, NodeSetup};

use crate::{AsvCommand, Event, World, WorldParams};

pub use hetpatrol_shell::sim::ACTION_HOLD;

/// How a world run ends and how fast it goes.
#[derive(Clone, Debug)]
pub struct WorldConfig {
    /// Stop after the first event at or past this sim time.
    pub max_sim_time: Option<f64>,
    /// Stop after this many events.
    pub max_events: Option<u64>,
    /// Real-time factor: sim seconds per wall second; 0 = as fast as the fleet answers.
    pub rtf: f64,
    /// Wait for the coordinator's `/fleet/metrics` of each state before the next event.
    pub barrier: bool,
    /// After the last state, how long to wait for its metrics before leaving anyway.
    pub final_wait: Duration,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            max_sim_time: None,
            max_events: None,
            rtf: 0.0,
            barrier: true,
            final_wait: Duration::from_secs(10),
        }
    }
}

/// One event as the world ran it.
#[derive(Clone, Debug, PartialEq)]
pub struct EventRecord {
    /// 0-based event index.
    pub index: u64,
    /// Sim time at its end.
    pub time: f64,
    /// Whether the ASV fleet moved.
    pub asv_moved: bool,
    /// Every ASV's cell before it.
    pub asv_starts: Vec<Cell>,
    /// Every ASV's cell after it.
    pub asvs: Vec<Cell>,
    /// Every drone's cell after it.
    pub drones: Vec<Cell>,
    /// Which drones photographed.
    pub captured: Vec<bool>,
    /// Each ASV's samples (empty when the fleet did not move).
    pub samples: Vec<Vec<Sample>>,
}

impl EventRecord {
    /// The record of `event` in `world` (after `advance`).
    pub fn of(world: &World, event: &Event) -> EventRecord {
        let moved = event.asv_moved;
        EventRecord {
            asv_starts: if moved {
                event.asvs.iter().map(|r| r.start).collect()
            } else {
                world.asvs().to_vec()
            },
            index: event.index,
            time: event.time,
            asv_moved: event.asv_moved,
            asvs: world.asvs().to_vec(),
            drones: world.drones().to_vec(),
            captured: event.drones.iter().map(|d| d.captured).collect(),
            samples: event
                .asvs
                .iter()
                .map(|r| if moved { r.samples.clone() } else { Vec::new() })
                .collect(),
        }
    }
}

/// What a finished world run returns.
#[derive(Debug)]
pub struct WorldRun {
    /// Every event, in order.
    pub events: Vec<EventRecord>,
    /// The world after the last event.
    pub world: World,
}

/// The map and georeference every node derives from `world_sim`'s parameters.
///
/// # Errors
/// [`Error::Params`] or [`Error::Setup`].
pub fn fleet_map(setup: &NodeSetup) -> Result<(WorldParams, Arc<GridMap>, Georeference), Error> {
    let params: WorldParams = setup.params.node("world_sim", "")?;
    let map = convert::load_map(&params.map_file, params.cell_size_m)?;
    let georef = convert::georeference(&map, params.cell_size_m)?;
    Ok((params, map, georef))
}

/// An ASV command message into the core's command, checked against the topic's ASV and the
/// state being waited for.
///
/// # Errors
/// The first fault, as a [`Reject`].
pub fn asv_command_from_msg(
    msg: &AsvCommandMsg,
    agent_id: &str,
    state: Time,
) -> Result<AsvCommand, Reject> {
    let hold = msg.action == ACTION_HOLD;
    if hold {
        let mut m = msg.clone();
        m.action = 0;
        m.validate()?;
    } else {
        msg.validate()?;
    }
    if msg.agent_id != agent_id {
        return Err(Reject::UnknownAgent {
            expected: agent_id.to_owned(),
            found: msg.agent_id.clone(),
        });
    }
    if msg.header.stamp != state {
        return Err(Reject::Stale {
            expected: state,
            found: msg.header.stamp,
        });
    }
    Ok(AsvCommand {
        heading: if hold {
            None
        } else {
            Heading::from_action(msg.action)
        },
        promised_reward: msg.promised_reward,
    })
}

/// A core command as a message for `state`.
pub fn asv_command_msg(cmd: &AsvCommand, agent_id: &str, state: Time) -> AsvCommandMsg {
    AsvCommandMsg {
        header: Header::map(state),
        agent_id: agent_id.to_owned(),
        action: cmd.heading.map_or(ACTION_HOLD, Heading::action),
        promised_reward: cmd.promised_reward,
    }
}

/// A drone command message into a target cell, checked against the topic's drone, the map
/// and the state being waited for.
///
/// # Errors
/// The first fault, as a [`Reject`].
pub fn drone_target_from_msg(
    map: &GridMap,
    msg: &DroneCommandMsg,
    agent_id: &str,
    state: Time,
) -> Result<Cell, Reject> {
    msg.validate_in_grid(map.rows(), map.cols())?;
    if msg.agent_id != agent_id {
        return Err(Reject::UnknownAgent {
            expected: agent_id.to_owned(),
            found: msg.agent_id.clone(),
        });
    }
    let cell = Cell::new(msg.target_row, msg.target_col);
    if !map.is_water(cell) {
        return Err(Reject::NotWater(cell));
    }
    if msg.header.stamp != state {
        return Err(Reject::Stale {
            expected: state,
            found: msg.header.stamp,
        });
    }
    Ok(cell)
}

/// The state message after `event` (or the initial state when `event` is `None`).
pub fn world_event_msg(
    world: &World,
    event: Option<&Event>,
    stamp: Time,
    done: bool,
) -> WorldEvent {
    let asvs = world.asvs();
    let drones = world.drones();
    let mut msg = WorldEvent {
        header: Header::map(stamp),
        event_count: world.events(),
        sim_time: world.time(),
        asv_moved: false,
        asv_rows: asvs.iter().map(|c| c.row).collect(),
        asv_cols: asvs.iter().map(|c| c.col).collect(),
        asv_samples: vec![0; asvs.len()],
        sample_rows: Vec::new(),
        sample_cols: Vec::new(),
        asv_waiting: !done && (0..asvs.len()).any(|k| world.asv_waiting(k)),
        drone_rows: drones.iter().map(|c| c.row).collect(),
        drone_cols: drones.iter().map(|c| c.col).collect(),
        drone_captured: vec![false; drones.len()],
        drone_waiting: (0..drones.len())
            .map(|k| !done && world.drone_waiting(k))
            .collect(),
        done,
    };
    if let Some(ev) = event {
        msg.asv_moved = ev.asv_moved;
        if ev.asv_moved {
            for (k, r) in ev.asvs.iter().enumerate() {
                msg.asv_samples[k] = r.samples.len() as u32;
                msg.sample_rows.extend(r.samples.iter().map(|s| s.cell.row));
                msg.sample_cols.extend(r.samples.iter().map(|s| s.cell.col));
            }
        }
        for (k, d) in ev.drones.iter().enumerate() {
            msg.drone_captured[k] = d.captured;
        }
    }
    msg
}

enum Input {
    AsvCommand(usize, Result<(AsvCommandMsg, MessageInfo), ReadError>),
    DroneCommand(usize, Result<(DroneCommandMsg, MessageInfo), ReadError>),
    Metrics(Result<(FleetMetrics, MessageInfo), ReadError>),
    Tick,
}

struct AsvPubs {
    id: String,
    pose: Publisher<PoseStamped>,
    fix: Publisher<NavSatFix>,
    sample: Publisher<WaterSample>,
    sequence: u32,
    heading: Option<Heading>,
}

struct DronePubs {
    id: String,
    pose: Publisher<PoseStamped>,
    capture: Publisher<DroneSnapshot>,
    sequence: u32,
}

fn pose(georef: &Georeference, cell: Cell, heading: Option<Heading>, stamp: Time) -> PoseStamped {
    PoseStamped {
        header: Header::map(stamp),
        pose: Pose {
            position: convert::cell_point(georef, cell),
            orientation: convert::heading_orientation(heading.map_or((0, 1), Heading::delta)),
        },
    }
}

fn fix(georef: &Georeference, cell: Cell, stamp: Time) -> NavSatFix {
    let ll = georef.cell_to_latlon(cell);
    NavSatFix {
        header: Header::map(stamp),
        status: NavSatStatus {
            status: NavSatStatus::STATUS_FIX,
            service: NavSatStatus::SERVICE_GPS,
        },
        latitude: ll.lat,
        longitude: ll.lon,
        altitude: 0.0,
        position_covariance: [0.0; 9],
        position_covariance_type: NavSatFix::COVARIANCE_TYPE_UNKNOWN,
    }
}

/// Runs the world node until the configured end, or until shutdown.
///
/// # Errors
/// Setup failures, or DDS refusing to publish.
pub fn run(setup: &NodeSetup, cfg: &WorldConfig) -> Result<WorldRun, Error> {
    let (params, map, georef) = fleet_map(setup)?;
    let (mut world, notes) =
        World::new(map.clone(), &params).map_err(|e| Error::Setup(format!("world: {e}")))?;
    for n in notes {
        tracing::warn!("{n}");
    }
    let _ = stream_seed; // per-node seeds derive from params.seed in the planner nodes
    let mut node = setup.node()?;
    let rejects = node.rejects().clone();
    let node_name = node.name().to_owned();
    let n_asv = world.asvs().len();
    let n_drone = world.drones().len();

    let clock_pub = node.publisher::<Clock>(CLOCK_TOPIC, qos::clock())?;
    let map_pub = node.publisher::<OccupancyGrid>(MAP_TOPIC, qos::map())?;
    let truth_pub = node.publisher::<Float32MultiArray>(GROUND_TRUTH_TOPIC, qos::map())?;
    let event_pub = node.publisher::<WorldEvent>(WORLD_EVENT_TOPIC, qos::map())?;
    let topic = |id: &str, rel: &str| {
        vehicle_topic(id, rel).map_err(|e| Error::Setup(format!("topic name: {e}")))
    };
    let mut asv_pubs = Vec::with_capacity(n_asv);
    let mut asv_subs = Vec::with_capacity(n_asv);
    for k in 0..n_asv {
        let id = asv_id(k);
        asv_pubs.push(AsvPubs {
            pose: node.publisher(&topic(&id, POSE_TOPIC)?, qos::sensor())?,
            fix: node.publisher(&topic(&id, FIX_TOPIC)?, qos::sensor())?,
            sample: node.publisher(&topic(&id, WATER_SAMPLE_TOPIC)?, qos::sensor())?,
            sequence: 0,
            heading: None,
            id: id.clone(),
        });
        asv_subs
            .push(node.subscription::<AsvCommandMsg>(&topic(&id, COMMAND_TOPIC)?, qos::command())?);
    }
    let mut drone_pubs = Vec::with_capacity(n_drone);
    let mut drone_subs = Vec::with_capacity(n_drone);
    for k in 0..n_drone {
        let id = drone_id(k);
        drone_pubs.push(DronePubs {
            pose: node.publisher(&topic(&id, POSE_TOPIC)?, qos::sensor())?,
            capture: node.publisher(&topic(&id, CAPTURE_TOPIC)?, qos::sensor())?,
            sequence: 0,
            id: id.clone(),
        });
        drone_subs.push(
            node.subscription::<DroneCommandMsg>(&topic(&id, COMMAND_TOPIC)?, qos::command())?,
        );
    }
    let metrics_sub = node.subscription::<FleetMetrics>(FLEET_METRICS_TOPIC, qos::command())?;
    let _ = SNAPSHOT_TOPIC;

    let truth_changes = params.ground_truth.dynamic || params.ground_truth.peak_change > 0;
    publish(
        &map_pub,
        MAP_TOPIC,
        convert::map_grid(&map, &georef, Time::ZERO),
    )?;
    publish(
        &truth_pub,
        GROUND_TRUTH_TOPIC,
        convert::grid_array(&map, world.truth().values())?,
    )?;
    let mut state = Time::ZERO;
    for (k, p) in asv_pubs.iter().enumerate() {
        let c = world.asvs()[k];
        publish(&p.pose, POSE_TOPIC, pose(&georef, c, None, state))?;
        publish(&p.fix, FIX_TOPIC, fix(&georef, c, state))?;
    }
    for (k, p) in drone_pubs.iter().enumerate() {
        publish(
            &p.pose,
            POSE_TOPIC,
            pose(&georef, world.drones()[k], None, state),
        )?;
    }
    publish(&clock_pub, CLOCK_TOPIC, Clock { clock: state })?;
    publish(
        &event_pub,
        WORLD_EVENT_TOPIC,
        world_event_msg(&world, None, state, false),
    )?;
    tracing::info!(node = %node_name, asvs = n_asv, drones = n_drone, "world ready on {}×{} cells", map.rows(), map.cols());

    let mut streams: Vec<LocalBoxStream<'_, Input>> = Vec::new();
    for (k, s) in asv_subs.iter().enumerate() {
        streams.push(
            s.async_stream()
                .map(move |r| Input::AsvCommand(k, r))
                .boxed_local(),
        );
    }
    for (k, s) in drone_subs.iter().enumerate() {
        streams.push(
            s.async_stream()
                .map(move |r| Input::DroneCommand(k, r))
                .boxed_local(),
        );
    }
    streams.push(metrics_sub.async_stream().map(Input::Metrics).boxed_local());
    streams.push(
        smol::Timer::interval(Duration::from_millis(50))
            .map(|_| Input::Tick)
            .boxed_local(),
    );
    let mut inputs = select_all(streams);

    let mut event = Event::default();
    let mut records = Vec::new();
    let mut metrics_ok = !cfg.barrier;
    let mut done = false;
    let mut done_at: Option<Instant> = None;
    let start = Instant::now();
    let mut waiting_since = Instant::now();
    let mut warned = false;

    let result: Result<(), Error> = smol::block_on(async {
        while let Some(input) = inputs.next().await {
            match input {
                Input::AsvCommand(k, Ok((msg, _))) => {
                    let id = &asv_pubs[k].id;
                    let t = format!("/{id}/{COMMAND_TOPIC}");
                    match asv_command_from_msg(&msg, id, state) {
                        Ok(cmd) if !done => match world.command_asv(k, cmd) {
                            Ok(()) => asv_pubs[k].heading = cmd.heading.or(asv_pubs[k].heading),
                            Err(e) => rejects.reject(&node_name, &t, "refused", &e),
                        },
                        Ok(_) => {}
                        Err(Reject::Stale { .. }) => {} // an answer to an older state
                        Err(r) => rejects.reject(&node_name, &t, r.kind(), &r),
                    }
                }
                Input::DroneCommand(k, Ok((msg, _))) => {
                    let id = &drone_pubs[k].id;
                    let t = format!("/{id}/{COMMAND_TOPIC}");
                    match drone_target_from_msg(&map, &msg, id, state) {
                        Ok(target) if !done => {
                            if let Err(e) = world.command_drone(k, target) {
                                rejects.reject(&node_name, &t, "refused", &e);
                            }
                        }
                        Ok(_) => {}
                        Err(Reject::Stale { .. }) => {}
                        Err(r) => rejects.reject(&node_name, &t, r.kind(), &r),
                    }
                }
                Input::Metrics(Ok((m, _))) => {
                    if m.header.stamp == state {
                        metrics_ok = true;
                    }
                }
                Input::AsvCommand(_, Err(e))
                | Input::DroneCommand(_, Err(e))
                | Input::Metrics(Err(e)) => {
                    rejects.reject(&node_name, "(command)", "undecodable", &e);
                }
                Input::Tick => {
                    if setup.shutdown.requested() {
                        return Ok(());
                    }
                    if let Some(t) = done_at {
                        if t.elapsed() > cfg.final_wait {
                            tracing::warn!("no metrics for the last state; leaving anyway");
                            return Ok(());
                        }
                    }
                    if !warned && waiting_since.elapsed() > Duration::from_secs(10) {
                        warned = true;
                        tracing::warn!(
                            waiting_for = ?world.waiting_for(),
                            metrics = metrics_ok,
                            "the world is waiting (lockstep): is every node running?"
                        );
                    }
                }
            }
            if done {
                if metrics_ok {
                    return Ok(());
                }
                continue;
            }
            if !(metrics_ok && world.waiting_for().is_empty()) {
                continue;
            }
            world
                .advance(&mut event)
                .map_err(|e| Error::Setup(format!("advancing the world: {e}")))?;
            if cfg.rtf > 0.0 {
                let due = Duration::from_secs_f64(event.time / cfg.rtf);
                let now = start.elapsed();
                if due > now {
                    smol::Timer::after(due - now).await;
                }
            }
            state = convert::stamp(event.time);
            done = cfg.max_events.is_some_and(|m| world.events() >= m)
                || cfg.max_sim_time.is_some_and(|t| event.time >= t);
            records.push(EventRecord::of(&world, &event));
            if event.asv_moved {
                for (k, r) in event.asvs.iter().enumerate() {
                    let p = &mut asv_pubs[k];
                    for s in &r.samples {
                        let msg = WaterSample {
                            header: Header::map(state),
                            agent_id: p.id.clone(),
                            row: s.cell.row,
                            col: s.cell.col,
                            position: convert::cell_point(&georef, s.cell),
                            value: s.value,
                            sequence: p.sequence,
                        };
                        p.sequence = p.sequence.wrapping_add(1);
                        publish(&p.sample, WATER_SAMPLE_TOPIC, msg)?;
                    }
                    let c = world.asvs()[k];
                    publish(&p.pose, POSE_TOPIC, pose(&georef, c, p.heading, state))?;
                    publish(&p.fix, FIX_TOPIC, fix(&georef, c, state))?;
                }
            }
            for k in event.captured_drones() {
                let p = &mut drone_pubs[k];
                let d = &event.drones[k];
                let msg = convert::snapshot_msg(
                    &d.capture,
                    &p.id,
                    DroneSnapshot::NOISE_FILTER_NONE,
                    state,
                    p.sequence,
                );
                p.sequence = p.sequence.wrapping_add(1);
                publish(&p.capture, CAPTURE_TOPIC, msg)?;
                publish(&p.pose, POSE_TOPIC, pose(&georef, d.cell, None, state))?;
            }
            if truth_changes {
                publish(
                    &truth_pub,
                    GROUND_TRUTH_TOPIC,
                    convert::grid_array(&map, world.truth().values())?,
                )?;
            }
            publish(&clock_pub, CLOCK_TOPIC, Clock { clock: state })?;
            publish(
                &event_pub,
                WORLD_EVENT_TOPIC,
                world_event_msg(&world, Some(&event), state, done),
            )?;
            metrics_ok = !cfg.barrier;
            waiting_since = Instant::now();
            warned = false;
            if done {
                tracing::info!(
                    events = world.events(),
                    sim_time = event.time,
                    "world run complete"
                );
                done_at = Some(Instant::now());
                if metrics_ok {
                    return Ok(());
                }
            }
        }
        Ok(())
    });
    drop(inputs);
    result?;
    Ok(WorldRun {
        events: records,
        world,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_msgs::MsgError;

    fn cmd(action: u8, id: &str, stamp: Time) -> AsvCommandMsg {
        AsvCommandMsg {
            header: Header::map(stamp),
            agent_id: id.into(),
            action,
            promised_reward: 1.5,
        }
    }

    #[test]
    fn asv_commands_translate_and_bad_ones_are_rejected() {
        let t = Time { sec: 4, nanosec: 0 };
        let c = asv_command_from_msg(&cmd(3, "asv_1", t), "asv_1", t).unwrap();
        assert_eq!(c.heading, Heading::from_action(3));
        assert_eq!(c.promised_reward, 1.5);
        let hold = asv_command_from_msg(&cmd(ACTION_HOLD, "asv_1", t), "asv_1", t).unwrap();
        assert_eq!(hold.heading, None);
        assert_eq!(
            asv_command_msg(&hold, "asv_1", t),
            cmd(ACTION_HOLD, "asv_1", t)
        );
        assert_eq!(
            asv_command_from_msg(&cmd(9, "asv_1", t), "asv_1", t),
            Err(Reject::Malformed(MsgError::Action(9)))
        );
        assert_eq!(
            asv_command_from_msg(&cmd(3, "asv_7", t), "asv_1", t)
                .unwrap_err()
                .kind(),
            "unknown_agent"
        );
        assert_eq!(
            asv_command_from_msg(&cmd(3, "asv_1", Time::ZERO), "asv_1", t)
                .unwrap_err()
                .kind(),
            "stale"
        );
        let mut nan = cmd(3, "asv_1", t);
        nan.promised_reward = f64::NAN;
        assert_eq!(
            asv_command_from_msg(&nan, "asv_1", t).unwrap_err().kind(),
            "non_finite"
        );
    }

    #[test]
    fn drone_targets_must_be_water_on_the_map() {
        let map = GridMap::from_text("0 1\n1 1\n").unwrap();
        let m = |r, c| DroneCommandMsg {
            header: Header::map(Time::ZERO),
            agent_id: "drone_0".into(),
            target_row: r,
            target_col: c,
        };
        assert_eq!(
            drone_target_from_msg(&map, &m(1, 0), "drone_0", Time::ZERO),
            Ok(Cell::new(1, 0))
        );
        let kind = |msg: DroneCommandMsg| {
            drone_target_from_msg(&map, &msg, "drone_0", Time::ZERO)
                .unwrap_err()
                .kind()
        };
        assert_eq!(kind(m(0, 0)), "not_water");
        assert_eq!(kind(m(5, 0)), "off_map");
        assert_eq!(kind(m(-1, 0)), "off_map");
    }

    #[test]
    fn state_messages_describe_the_event() {
        let params = WorldParams {
            asv_starts: vec![[1, 1], [1, 3]],
            drone_starts: vec![[2, 2]],
            influence_side: 3,
            // A slow drone: the ASV fleet's move ends first.
            speed_ratio: 0.5,
            ..WorldParams::default()
        };
        let map = Arc::new(GridMap::from_text(&"1 1 1 1 1 1\n".repeat(5)).unwrap());
        let (mut w, _) = World::new(map, &params).unwrap();
        let init = world_event_msg(&w, None, Time::ZERO, false);
        assert!(init.asv_waiting);
        assert_eq!(init.drone_waiting, vec![true]);
        assert!(init.check().is_ok());
        for k in 0..2 {
            w.command_asv(
                k,
                AsvCommand {
                    heading: Heading::from_action(0),
                    promised_reward: 0.0,
                },
            )
            .unwrap();
        }
        w.command_drone(0, Cell::new(4, 5)).unwrap();
        let mut ev = Event::default();
        w.advance(&mut ev).unwrap();
        let msg = world_event_msg(&w, Some(&ev), convert::stamp(ev.time), false);
        assert!(msg.asv_moved);
        assert_eq!(msg.asv_samples, vec![2, 2]);
        assert_eq!(msg.sample_rows.len(), 4);
        assert!(msg.asv_waiting);
        assert_eq!(msg.drone_waiting, vec![false]);
        assert!(msg.check().is_ok());
        let rec = EventRecord::of(&w, &ev);
        assert_eq!(rec.samples.iter().map(Vec::len).sum::<usize>(), 4);
        assert_eq!(rec.asv_starts, vec![Cell::new(1, 1), Cell::new(1, 3)]);
    }
}
