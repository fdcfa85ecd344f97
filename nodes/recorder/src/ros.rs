//! The `fleet_recorder` node: every topic of the suite ([`hetpatrol_msgs::topics::ALL`]) for
//! the fleet of its params file, global ones once and vehicle ones per vehicle, into a
//! [`Recording`].
//!
//! Each subscription takes its topic's QoS class, so latched maps arrive on joining and sensor
//! data matches real vehicles' volatile publishers too. A latched topic (the map class: maps,
//! estimates, metrics, ticks) keeps only its newest message on the writer, so a recorder that
//! joins late, or falls behind, gets the newest of those rather than every one; sensor data,
//! poses and transforms are kept deep enough to arrive in full. The node polls its subscriptions every
//! few milliseconds and writes what came; on shutdown it takes what is still arriving for a
//! moment, then writes the file's summary.
use std::path::Path;
use std::time::{Duration, Instant};

use hetpatrol_msgs::topics::{self, Topic, TopicSpec};
use hetpatrol_msgs::RosType;
use hetpatrol_shell::ros2_client::qos::History;
use hetpatrol_shell::{wall_stamp, wire, Error, In, NodeSetup, Rejects, RosNode};
use hetpatrol_world::WorldParams;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::{Counts, RecordError, Recording};

/// The reader history of every subscription of the recorder.
pub const READER_DEPTH: usize = 1000;

/// How long the recorder keeps taking messages after shutdown is asked for.
pub const DRAIN: Duration = Duration::from_millis(500);

type File = std::io::BufWriter<std::fs::File>;

/// One subscription, written as it is taken.
trait Tap {
    /// Takes and records everything waiting; how many were recorded.
    fn drain(&self, rec: &mut Recording<File>, rejects: &Rejects) -> Result<usize, RecordError>;
}

struct Typed<T> {
    sub: In<T>,
    type_name: String,
}

impl<T: Serialize + DeserializeOwned + 'static> Tap for Typed<T> {
    fn drain(&self, rec: &mut Recording<File>, rejects: &Rejects) -> Result<usize, RecordError> {
        let mut n = 0;
        loop {
            match self.sub.inner().take() {
                Ok(Some((m, info))) => {
                    let log = u64::try_from(wall_stamp().nanos()).unwrap_or(0);
                    let publish = info
                        .source_timestamp()
                        .and_then(|t| u64::try_from(t.to_nanos()).ok())
                        .unwrap_or(log);
                    rec.write(
                        self.sub.topic(),
                        &self.type_name,
                        log,
                        publish,
                        &wire::encode(&m),
                    )?;
                    n += 1;
                }
                Ok(None) => return Ok(n),
                Err(e) => rejects.reject("fleet_recorder", self.sub.topic(), "undecodable", &e),
            }
        }
    }
}

fn tap<T: RosType + Serialize + DeserializeOwned + 'static>(
    node: &mut RosNode,
    taps: &mut Vec<Box<dyn Tap>>,
    topic: &Topic<T>,
    agents: &[String],
) -> Result<(), Error> {
    for agent in topic.scope.instances(agents) {
        // A deep reader history (not part of QoS matching): latched topics keep one message
        // on the writer, and a reader of depth one would lose all but the newest of those
        // that arrive between two polls.
        let qos = hetpatrol_shell::qos::subscription(topic.qos, node.lockstep()).history(
            History::KeepLast {
                depth: READER_DEPTH,
            },
        );
        taps.push(Box::new(Typed {
            sub: node.subscription_with(topic, agent, qos)?,
            type_name: T::type_name(),
        }));
    }
    Ok(())
}

/// Lists the recorded topics once, for the subscriptions and for the check that they are
/// every topic of the suite.
macro_rules! recorded {
    ($($t:ident),+ $(,)?) => {
        /// The topics the recorder subscribes to.
        pub const RECORDED: &[TopicSpec] = &[$(topics::$t.spec()),+];

        fn subscribe_all(node: &mut RosNode, agents: &[String]) -> Result<Vec<Box<dyn Tap>>, Error> {
            let mut taps = Vec::new();
            $(tap(node, &mut taps, &topics::$t, agents)?;)+
            Ok(taps)
        }
    };
}

recorded!(
    CLOCK,
    MAP,
    MAP_DATUM,
    GROUND_TRUTH,
    LOCKSTEP_TICK,
    TF,
    IMPORTANCE_ESTIMATE,
    IMPORTANCE_ESTIMATE_STDDEV,
    IMPORTANCE_ESTIMATE_GRID,
    IMPORTANCE_ESTIMATE_IMAGE,
    ASV_IDLENESS,
    TOTAL_IDLENESS,
    ASV_IDLENESS_IMAGE,
    TOTAL_IDLENESS_IMAGE,
    ASV_IDLENESS_GRID,
    TOTAL_IDLENESS_GRID,
    FLEET_METRICS,
    CLAIM,
    DIAGNOSTICS,
    MARKERS,
    POSE,
    FIX,
    WATER_SAMPLE,
    CAPTURE,
    SNAPSHOT,
    GOAL,
    GOAL_FIX,
    PATH,
    REWARD,
    MAVROS_GLOBAL_POSITION,
    MAVROS_SETPOINT_GLOBAL,
);

/// Records the fleet of `setup`'s params into `path` until shutdown (or `duration`, when
/// given); the messages recorded per topic.
///
/// # Errors
/// Setup failures, a file that cannot be written.
pub fn run(setup: &NodeSetup, path: &Path, duration: Option<Duration>) -> Result<Counts, Error> {
    let world: WorldParams = setup.params.node("world_sim", "")?;
    let roster = world.roster().map_err(|e| Error::Setup(e.to_string()))?;
    let agents: Vec<String> = roster.agents().map(|a| a.to_string()).collect();
    let fail = |e: RecordError| Error::Setup(format!("recording {}: {e}", path.display()));
    let mut rec = Recording::create(path).map_err(fail)?;
    let mut node = setup.node()?;
    let rejects = node.rejects().clone();
    let taps = subscribe_all(&mut node, &agents)?;
    tracing::info!(file = %path.display(), subscriptions = taps.len(), "recording");
    let t0 = Instant::now();
    let mut stop: Option<Instant> = None;
    let mut health = hetpatrol_shell::health::Watch::new();
    loop {
        let mut got = 0;
        for t in &taps {
            got += t.drain(&mut rec, &rejects).map_err(fail)?;
        }
        let asked = setup.shutdown.requested() || duration.is_some_and(|d| t0.elapsed() >= d);
        if asked && stop.is_none() {
            stop = Some(Instant::now());
        }
        if stop.is_some_and(|s| s.elapsed() >= DRAIN) {
            break;
        }
        if let Err(lost) = health.check() {
            // What was recorded stays readable: the file is closed before the node stops.
            let counts = rec.finish().map_err(fail)?;
            tracing::error!(file = %path.display(), messages = counts.values().sum::<u64>(), "recording closed: {lost}");
            return Err(lost);
        }
        if got == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let counts = rec.finish().map_err(fail)?;
    let total: u64 = counts.values().sum();
    tracing::info!(file = %path.display(), messages = total, topics = counts.len(), "recording written");
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_every_topic_of_the_suite() {
        let names = |specs: &[TopicSpec]| {
            let mut v: Vec<(&str, topics::Scope)> =
                specs.iter().map(|s| (s.name, s.scope)).collect();
            v.sort_by_key(|(n, _)| *n);
            v
        };
        assert_eq!(names(RECORDED), names(topics::ALL));
    }
}
