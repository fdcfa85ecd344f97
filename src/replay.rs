//! `hetpatrol replay`: a recorded mission played again to a fresh estimator and coordinator.
//!
//! The recording's inputs to those two nodes (water samples, drone snapshots, poses, the
//! clock or the lockstep ticks, the truth, claims) are published again over DDS by a
//! `mission_player` node, with their recorded types and QoS classes; the nodes are the same
//! `estimator` and `coordinator` a launch runs, and nothing of what they published in the
//! recording is played. So the replay is the live protocol end to end, with a file instead of
//! the world and the vehicles, and a real vehicle's mission replays as a simulated one does.
//!
//! * A lockstep recording (it has `/lockstep/tick`) is played as fast as the nodes answer:
//!   each tick is a barrier, published once the estimate and the idleness of the tick before
//!   are out, as the world itself waits for them. The nodes then compute exactly what they
//!   computed live, so the replay's final estimate is the live run's.
//! * Any other recording is played at its recorded pace (`--rate` times it). One without
//!   `/clock` (a wall-time launch, a real mission) gets the recording's own time on `/clock`
//!   as it plays, and the nodes run on it (`use_sim_time`), so a faster replay ages the maps
//!   by recorded seconds, not by the replay's.
//!
//! The params must describe the recorded fleet (its map and vehicles), as for the launch that
//! made it. The outputs are the launch's: an end-of-run PNG, the metrics CSV, and with `--out`
//! a new MCAP of the replay.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use hetpatrol_coordinator::CoordinatorNode;
use hetpatrol_estimator::EstimatorNode;
use hetpatrol_monitor::MonitorNode;
use hetpatrol_msgs::hetpatrol_msgs::LockstepTick;
use hetpatrol_msgs::rosgraph_msgs::Clock;
use hetpatrol_msgs::topics::{self, Topic};
use hetpatrol_msgs::RosType;
use hetpatrol_protocol::Stamp;
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::{wire, Discovery, NodeSetup, Out, RosNode, Shutdown};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::launch::{spawn_hub, spawn_monitor, Finished, LaunchPlan};

/// `hetpatrol replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The recording (`hetpatrol launch --record`, `hetpatrol record`, or any MCAP of the
    /// suite's topics in CDR).
    pub recording: PathBuf,
    /// The fleet and its domain.
    #[command(flatten)]
    pub fleet: crate::record::FleetArgs,
    /// Playing speed of a recording without lockstep: recorded seconds per wall second. A
    /// wall-time recording (no /clock) plays its own time on /clock, so the nodes age their
    /// maps by recorded seconds at any rate. A sim-time recording plays its recorded /clock:
    /// faster than the nodes keep up with, its metrics end early (the closing data count shows
    /// what the estimator left out).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// PNG of the replay's end.
    #[arg(long, default_value = "hetpatrol_replay.png")]
    pub png: PathBuf,
    /// CSV of the replay's fleet metrics.
    #[arg(long, default_value = "hetpatrol_replay.csv")]
    pub csv: PathBuf,
    /// Also record the replay (what was played and what the nodes made of it) to this MCAP.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
}

/// One recorded message to play.
#[derive(Clone, Debug)]
pub struct Played {
    /// When it was recorded, ns.
    pub log_time: u64,
    /// Its topic.
    pub topic: String,
    /// Its CDR payload.
    pub cdr: Vec<u8>,
}

/// What a replay ends with.
pub struct Replayed {
    /// The estimator as it ended.
    pub estimator: EstimatorNode,
    /// The coordinator as it ended.
    pub coordinator: CoordinatorNode,
    /// What the monitor saw.
    pub monitor: MonitorNode,
    /// Messages played.
    pub played: usize,
    /// Recorded messages left out: the nodes' own outputs, and topics the suite does not
    /// know.
    pub skipped: usize,
}

/// Publishes recorded payloads of one topic, decoded as its type first, so a corrupt one is
/// refused here, not sent.
trait Player {
    fn play(&self, cdr: &[u8]) -> Result<(), String>;
}

struct Typed<T: Serialize>(Out<T>);

impl<T: Serialize + DeserializeOwned + std::fmt::Debug> Player for Typed<T> {
    fn play(&self, cdr: &[u8]) -> Result<(), String> {
        let m: T = wire::decode(cdr).map_err(|e| e.to_string())?;
        self.0.publish(m);
        Ok(())
    }
}

fn player<T: RosType + Serialize + DeserializeOwned + std::fmt::Debug + 'static>(
    node: &mut RosNode,
    players: &mut BTreeMap<String, Box<dyn Player>>,
    topic: &Topic<T>,
    agents: &[String],
) -> Result<(), hetpatrol_shell::Error> {
    for agent in topic.scope.instances(agents) {
        let out = node.publisher(topic, agent)?;
        players.insert(out.topic().to_owned(), Box::new(Typed(out)));
    }
    Ok(())
}

/// The inputs of the estimator and the coordinator: every topic the world and the vehicles
/// publish. The nodes' own outputs are not played: they are what the replay makes again.
macro_rules! played {
    ($($t:ident),+ $(,)?) => {
        fn players(
            node: &mut RosNode,
            agents: &[String],
        ) -> Result<BTreeMap<String, Box<dyn Player>>, hetpatrol_shell::Error> {
            let mut players = BTreeMap::new();
            $(player(node, &mut players, &topics::$t, agents)?;)+
            Ok(players)
        }
    };
}

played!(
    CLOCK,
    MAP,
    MAP_DATUM,
    GROUND_TRUTH,
    LOCKSTEP_TICK,
    TF,
    CLAIM,
    POSE,
    FIX,
    WATER_SAMPLE,
    CAPTURE,
    SNAPSHOT,
    GOAL,
    GOAL_FIX,
);

/// Every message of the MCAP file at `path`, in log-time order (CDR channels only).
///
/// # Errors
/// A file that cannot be read or is not MCAP.
pub fn read(path: &Path) -> Result<Vec<Played>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!(
            "{} is not an MCAP file (it does not start with the MCAP magic)",
            path.display()
        );
    }
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?
    {
        let m = m.with_context(|| format!("a corrupt record in {}", path.display()))?;
        if m.channel.message_encoding != "cdr" {
            continue;
        }
        out.push(Played {
            log_time: m.log_time,
            topic: m.channel.topic.clone(),
            cdr: m.data.into_owned(),
        });
    }
    // Stable: messages logged at one instant keep the order they were written in.
    out.sort_by_key(|p| p.log_time);
    Ok(out)
}

/// The latest stamps the played-to nodes published for a state.
struct Answers {
    estimate: hetpatrol_shell::In<hetpatrol_msgs::sensor_msgs::Image>,
    idleness: hetpatrol_shell::In<hetpatrol_msgs::sensor_msgs::Image>,
    latest: (Option<Stamp>, Option<Stamp>),
}

impl Answers {
    fn take(&mut self) {
        while let Ok(Some((m, _))) = self.estimate.inner().take() {
            self.latest.0 = Some(cv::stamp_of(m.header.stamp));
        }
        while let Ok(Some((m, _))) = self.idleness.inner().take() {
            self.latest.1 = Some(cv::stamp_of(m.header.stamp));
        }
    }

    /// Waits until both answered `stamp`.
    fn wait(&mut self, stamp: Stamp, limit: Duration, stop: &Shutdown) -> Result<()> {
        let t0 = Instant::now();
        loop {
            self.take();
            let answered = |s: Option<Stamp>| s.is_some_and(|s| s >= stamp);
            if answered(self.latest.0) && answered(self.latest.1) {
                return Ok(());
            }
            if stop.requested() {
                bail!("stopped");
            }
            if t0.elapsed() >= limit {
                bail!(
                    "no estimate and idleness for the state at {stamp} within {limit:?} (estimate at {:?}, idleness at {:?}): do the params match the recorded fleet?",
                    self.latest.0,
                    self.latest.1
                );
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Plays `messages` to a fresh estimator and coordinator of `plan` on `discovery` (and a
/// recorder into `out`); their final states.
///
/// # Errors
/// Params that do not fit the recording, a node that fails, a lockstep state never answered.
pub fn replay(
    plan: &LaunchPlan,
    messages: &[Played],
    discovery: Discovery,
    rate: f64,
    out: Option<&Path>,
) -> Result<Replayed> {
    let lockstep_file = messages
        .iter()
        .any(|m| m.topic == topics::LOCKSTEP_TICK.name);
    let lockstep = plan.file.lockstep("estimator", "/");
    if lockstep_file != lockstep {
        bail!(
            "the recording {} lockstep ticks but the params run the estimator {}: give the params of the recorded launch",
            if lockstep_file { "has" } else { "has no" },
            if lockstep { "in lockstep" } else { "free running" }
        );
    }
    if !(rate.is_finite() && rate > 0.0) {
        bail!("--rate must be > 0");
    }
    // A wall-time recording (a real mission, or `launch --wall-time`) has no /clock: the
    // player then plays the recording's own time on /clock, and the replayed nodes follow it,
    // so they age their maps by recorded seconds at any `--rate`, not by the replay's.
    let synthetic_clock = !lockstep && !messages.iter().any(|m| m.topic == topics::CLOCK.name);
    let mut plan = plan.clone();
    if synthetic_clock {
        plan.file.apply_override("use_sim_time:=true")?;
    }
    let plan = &plan;
    let recorder = out
        .map(|p| crate::record::Recorder::start(&plan.file, discovery, p))
        .transpose()?;
    let stop = Shutdown::new();
    let (seen, monitor) = spawn_monitor(plan, discovery, &stop, true)?;
    let mut nodes = Vec::new();
    for name in ["estimator", "coordinator"] {
        let setup = NodeSetup::new(discovery, plan.file.clone(), "/", name, stop.clone())?;
        nodes.push(spawn_hub(setup)?);
    }
    let pace = if lockstep {
        Pace::Lockstep
    } else {
        Pace::Recorded {
            rate,
            synthetic_clock,
        }
    };
    let played = play(plan, messages, discovery, pace, &stop);
    if let Ok((_, _, Some(last))) = &played {
        // The metrics of the last state follow its idleness map: the CSV must hold them.
        crate::launch::await_final_metrics(&seen, *last, Duration::from_secs(5));
    }
    stop.request();
    let (mut estimator, mut coordinator) = (None, None);
    for h in nodes {
        match h.join() {
            Ok(Ok(Finished::Estimator(e))) => estimator = Some(*e),
            Ok(Ok(Finished::Coordinator(c))) => coordinator = Some(*c),
            Ok(Ok(_)) => {}
            Ok(Err(e)) => tracing::warn!("a replayed node stopped: {e}"),
            Err(_) => tracing::warn!("a replayed node panicked"),
        }
    }
    let _ = monitor.join();
    if let Some(r) = recorder {
        r.finish()?;
    }
    let (played, skipped, _) = played?;
    let monitor = std::mem::take(&mut *seen.lock().unwrap_or_else(|p| p.into_inner()));
    match (estimator, coordinator) {
        (Some(estimator), Some(coordinator)) => Ok(Replayed {
            estimator,
            coordinator,
            monitor,
            played,
            skipped,
        }),
        _ => bail!("the estimator or the coordinator stopped during the replay"),
    }
}

/// How the player paces a recording.
#[derive(Clone, Copy, Debug)]
enum Pace {
    /// State by state, each tick a barrier.
    Lockstep,
    /// At the recorded pace, `rate` times it; with `synthetic_clock`, the recording's time is
    /// published on /clock as it plays.
    Recorded { rate: f64, synthetic_clock: bool },
}

/// The longest the player waits for the nodes it plays to before it starts.
const NODES_START_LIMIT: Duration = Duration::from_secs(20);

/// How often the synthetic /clock ticks between messages, in wall time.
const CLOCK_TICK: Duration = Duration::from_millis(20);

/// The player's part: publishes the messages, ticks as barriers; (played, skipped, the last
/// lockstep state).
fn play(
    plan: &LaunchPlan,
    messages: &[Played],
    discovery: Discovery,
    pace: Pace,
    stop: &Shutdown,
) -> Result<(usize, usize, Option<Stamp>)> {
    let setup = NodeSetup::new(
        discovery,
        plan.file.clone(),
        "/",
        "mission_player",
        stop.clone(),
    )?;
    let mut node = setup.node()?;
    let agents: Vec<String> = plan.roster.agents().map(|a| a.to_string()).collect();
    let players = players(&mut node, &agents)?;
    let clock = match pace {
        Pace::Recorded {
            synthetic_clock: true,
            ..
        } => Some(node.publisher(&topics::CLOCK, None)?),
        _ => None,
    };
    let mut answers = Answers {
        estimate: node.subscription(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)?,
        idleness: node.subscription(&topics::TOTAL_IDLENESS_IMAGE, None)?,
        latest: (None, None),
    };
    // The first message waits for both nodes to run: each reports on /diagnostics from its
    // loop, once its subscriptions are up and what our publishers held is taken in. Played
    // earlier, a free-running recording's reports queue up while its /clock (keep last 1)
    // runs ahead, and the nodes refuse them as from the future.
    let diagnostics = node.subscription(&topics::DIAGNOSTICS, None)?;
    let t0 = Instant::now();
    let mut running = std::collections::BTreeSet::new();
    while running.len() < 2 || t0.elapsed() < hetpatrol_shell::HISTORY_SETTLE {
        if stop.requested() {
            bail!("stopped");
        }
        while let Ok(Some((d, _))) = diagnostics.inner().take() {
            for s in d.status {
                if ["/estimator", "/coordinator"].contains(&s.hardware_id.as_str()) {
                    running.insert(s.hardware_id);
                }
            }
        }
        if t0.elapsed() >= NODES_START_LIMIT {
            tracing::warn!(
                "only {running:?} of the estimator and coordinator reported within {NODES_START_LIMIT:?}: playing anyway"
            );
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(diagnostics);
    let (mut played, mut skipped) = (0, 0);
    let mut send = |m: &Played| match players.get(&m.topic).map(|p| p.play(&m.cdr)) {
        Some(Ok(())) => played += 1,
        Some(Err(e)) => {
            node.rejects()
                .reject("mission_player", &m.topic, "undecodable", &e);
            skipped += 1;
        }
        None => skipped += 1,
    };
    let mut last = None;
    if let Pace::Lockstep = pace {
        let limit = Duration::from_secs(30);
        let (states, after) = schedule(messages)?;
        last = states.last().map(|s| s.stamp);
        for state in &states {
            for &j in &state.messages {
                if stop.requested() {
                    bail!("stopped");
                }
                send(&messages[j]);
            }
            send(&messages[state.tick]);
            answers.wait(state.stamp, limit, stop)?;
        }
        for &j in &after {
            send(&messages[j]);
        }
    } else if let Pace::Recorded { rate, .. } = pace {
        let t0 = Instant::now();
        let first = messages.first().map_or(0, |m| m.log_time);
        // The recording's time `wall` into the replay, and its /clock (never backwards).
        let recorded_at =
            |wall: Duration| first.saturating_add(wall.mul_f64(rate).as_nanos() as u64);
        let mut shown = 0u64;
        // Shows `at` on the clock unless it shows later; what it shows.
        let mut tick = |at: u64| -> u64 {
            if let Some(c) = &clock {
                if at > shown {
                    shown = at;
                    c.publish(Clock {
                        clock: cv::time_of(Stamp::from_nanos(
                            i64::try_from(at).unwrap_or(i64::MAX),
                        )),
                    });
                }
            }
            shown
        };
        for m in messages {
            if stop.requested() {
                bail!("stopped");
            }
            let due = Duration::from_nanos(m.log_time.saturating_sub(first)).div_f64(rate);
            while let Some(wait) = due.checked_sub(t0.elapsed()) {
                if wait.is_zero() {
                    break;
                }
                std::thread::sleep(wait.min(CLOCK_TICK));
                tick(recorded_at(t0.elapsed()).min(m.log_time));
            }
            // A message goes out with the time it was logged at already on the clock, as
            // the recorder saw it after it was stamped.
            tick(m.log_time);
            send(m);
        }
        // The last estimate is due one period after the last input: on a synthetic clock
        // that is recorded time, which goes on to 2 s past the last message and stops there.
        if clock.is_some() {
            let last = messages.last().map_or(first, |m| m.log_time);
            let end = last.saturating_add(2_000_000_000);
            loop {
                std::thread::sleep(CLOCK_TICK);
                if tick(recorded_at(t0.elapsed()).min(end)) >= end {
                    break;
                }
            }
            std::thread::sleep(Duration::from_secs(1));
        } else {
            std::thread::sleep(Duration::from_secs(2));
        }
    }
    tracing::info!(played, skipped, "replay played");
    Ok((played, skipped, last))
}

/// One lockstep state of a recording: its tick, and the messages that belong to it.
#[derive(Debug, PartialEq)]
struct State {
    /// Index of its tick.
    tick: usize,
    /// Its stamp.
    stamp: Stamp,
    /// Indices of its messages, in log order.
    messages: Vec<usize>,
}

/// Sorts a lockstep recording into its states, and the messages after the last one.
///
/// The recorder's subscriptions are separate readers, so its log interleaves the world's
/// states a little: a sample of one state may be logged after the next state's tick, a pose
/// of the next state before this one's. Each message therefore goes to the state it belongs
/// to: a water sample or snapshot to the first state whose tick counts its sequence; a pose,
/// transform or claim to the last state stamped at or before it; anything else (the clock,
/// the map, the truth) to the state whose tick follows it in the log.
fn schedule(messages: &[Played]) -> Result<(Vec<State>, Vec<usize>)> {
    let mut ticks = Vec::new();
    for (i, m) in messages.iter().enumerate() {
        if m.topic == topics::LOCKSTEP_TICK.name {
            let t: LockstepTick = wire::decode(&m.cdr)
                .map_err(|e| anyhow!("a recorded lockstep tick does not decode: {e}"))?;
            ticks.push((i, cv::stamp_of(t.header.stamp), t));
        }
    }
    ticks.sort_by_key(|(_, s, _)| *s);
    let mut states: Vec<State> = ticks
        .iter()
        .map(|(i, s, _)| State {
            tick: *i,
            stamp: *s,
            messages: Vec::new(),
        })
        .collect();
    let mut after = Vec::new();
    for (j, m) in messages.iter().enumerate() {
        if m.topic == topics::LOCKSTEP_TICK.name {
            continue;
        }
        let k = match due(m) {
            Some(Due::Data(agent, seq)) => ticks.iter().position(|(_, _, t)| {
                t.agent_ids
                    .iter()
                    .zip(&t.next_sequence)
                    .any(|(a, &next)| *a == agent && seq < next)
            }),
            Some(Due::Stamped(s)) => {
                Some(ticks.iter().rposition(|(_, ts, _)| *ts <= s).unwrap_or(0))
            }
            None => ticks.iter().position(|(i, _, _)| *i > j),
        };
        match k.and_then(|k| states.get_mut(k)) {
            Some(state) => state.messages.push(j),
            None => after.push(j),
        }
    }
    Ok((states, after))
}

/// Which state a recorded message belongs to.
enum Due {
    /// A vehicle's data message: its agent and sequence, which the ticks count.
    Data(String, u32),
    /// A stamped message (poses, transforms, claims): its stamp.
    Stamped(Stamp),
}

/// A vehicle's data message (a water sample or a snapshot): its agent and sequence.
fn data_of(m: &Played) -> Option<(String, u32)> {
    use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
    let name = m.topic.as_str();
    if name.ends_with(topics::WATER_SAMPLE.name) {
        let s: WaterSample = wire::decode(&m.cdr).ok()?;
        Some((s.agent_id, s.sequence))
    } else if name.ends_with(topics::SNAPSHOT.name) {
        let s: DroneSnapshot = wire::decode(&m.cdr).ok()?;
        Some((s.agent_id, s.sequence))
    } else {
        None
    }
}

fn due(m: &Played) -> Option<Due> {
    use hetpatrol_msgs::hetpatrol_msgs::GoalClaim;
    use hetpatrol_msgs::tf2_msgs::TFMessage;
    let name = m.topic.as_str();
    if let Some((agent, seq)) = data_of(m) {
        Some(Due::Data(agent, seq))
    } else if name == topics::TF.name {
        let tf: TFMessage = wire::decode(&m.cdr).ok()?;
        tf.transforms
            .iter()
            .map(|t| cv::stamp_of(t.header.stamp))
            .max()
            .map(Due::Stamped)
    } else if name.rsplit('/').next() == Some(topics::CLAIM.name) {
        let c: GoalClaim = wire::decode(&m.cdr).ok()?;
        Some(Due::Stamped(cv::stamp_of(c.header.stamp)))
    } else {
        None
    }
}

/// One vehicle's data (water samples or snapshots): the distinct sequence numbers the
/// recording holds, and how many of them the replayed estimator admitted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DataAccount {
    /// The vehicle.
    pub agent: String,
    /// Distinct messages recorded.
    pub recorded: u64,
    /// Messages the replayed estimator admitted.
    pub admitted: u64,
}

/// Each recorded vehicle's data against what `estimator` admitted: a replay that leaves
/// data out says so, since its estimate then is not the mission's.
pub fn account(messages: &[Played], estimator: &EstimatorNode) -> Vec<DataAccount> {
    let mut recorded: BTreeMap<String, std::collections::BTreeSet<u32>> = BTreeMap::new();
    for (agent, seq) in messages.iter().filter_map(data_of) {
        recorded.entry(agent).or_default().insert(seq);
    }
    recorded
        .into_iter()
        .map(|(agent, seqs)| {
            let admitted = hetpatrol_protocol::AgentId::parse(&agent)
                .map_or(0, |a| estimator.intake().admitted(a));
            DataAccount {
                agent,
                recorded: seqs.len() as u64,
                admitted,
            }
        })
        .collect()
}

/// `hetpatrol replay`.
///
/// # Errors
/// As [`replay`], and outputs that cannot be written.
pub fn run(a: ReplayArgs) -> Result<ExitCode> {
    hetpatrol_shell::quiet_dds_logs();
    let plan = a.fleet.plan()?;
    let d = a.fleet.discovery()?;
    let messages = read(&a.recording)?;
    let t0 = Instant::now();
    let r = replay(&plan, &messages, d, a.rate, a.out.as_deref())?;
    let wall = t0.elapsed().as_secs_f64();
    tracing::info!(
        played = r.played,
        skipped = r.skipped,
        "replayed {}",
        a.recording.display()
    );
    let accounts = account(&messages, &r.estimator);
    let (recorded, admitted) = accounts
        .iter()
        .fold((0, 0), |(r, m), a| (r + a.recorded, m + a.admitted));
    for a in accounts.iter().filter(|a| a.admitted < a.recorded) {
        tracing::warn!(
            agent = %a.agent,
            recorded = a.recorded,
            admitted = a.admitted,
            "the replayed estimator left out some of this vehicle's recorded data"
        );
    }
    println!(
        "samples and snapshots: {recorded} recorded, {admitted} admitted by the replayed estimator"
    );
    let name = a.recording.file_name().map_or_else(
        || a.recording.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    crate::launch::write_outputs(
        &plan,
        (&format!("replay of {name}"), &a.png, &a.csv),
        Some(&r.estimator),
        None,
        &r.monitor,
        wall,
    )?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_msgs::builtin_interfaces::Time;
    use hetpatrol_msgs::geometry_msgs::TransformStamped;
    use hetpatrol_msgs::hetpatrol_msgs::WaterSample;
    use hetpatrol_msgs::std_msgs::Header;
    use hetpatrol_msgs::tf2_msgs::TFMessage;

    fn msg<T: Serialize>(topic: &str, m: &T) -> Played {
        Played {
            log_time: 0,
            topic: topic.to_owned(),
            cdr: wire::encode(m),
        }
    }

    fn header(sec: i32) -> Header {
        Header {
            stamp: Time { sec, nanosec: 0 },
            frame_id: "map".to_owned(),
        }
    }

    fn tick(sec: i32, next: u32) -> Played {
        msg(
            topics::LOCKSTEP_TICK.name,
            &LockstepTick {
                header: header(sec),
                agent_ids: vec!["asv_0".to_owned()],
                next_sequence: vec![next],
            },
        )
    }

    fn sample(seq: u32) -> Played {
        msg(
            "/asv_0/water_sample",
            &WaterSample {
                agent_id: "asv_0".to_owned(),
                sequence: seq,
                ..WaterSample::default()
            },
        )
    }

    #[test]
    fn each_message_goes_to_the_state_it_belongs_to() {
        let tf = msg(
            topics::TF.name,
            &TFMessage {
                transforms: vec![TransformStamped {
                    header: header(10),
                    ..TransformStamped::default()
                }],
            },
        );
        let log = vec![
            msg(
                topics::MAP_DATUM.name,
                &hetpatrol_msgs::hetpatrol_msgs::MapDatum::default(),
            ),
            tick(0, 1),
            tf,        // state 1's poses, logged before state 0's last sample
            sample(0), // state 0's, logged after its tick
            tick(10, 2),
            sample(1), // state 1's, after its tick
            msg(
                topics::CLOCK.name,
                &hetpatrol_msgs::rosgraph_msgs::Clock::default(),
            ),
            sample(2), // counted by no tick
        ];
        let (states, after) = schedule(&log).unwrap();
        assert_eq!(
            states,
            vec![
                State {
                    tick: 1,
                    stamp: Stamp::ZERO,
                    messages: vec![0, 3]
                },
                State {
                    tick: 4,
                    stamp: Stamp::from_secs_f64(10.0),
                    messages: vec![2, 5]
                },
            ]
        );
        assert_eq!(after, vec![6, 7]);
    }
}
