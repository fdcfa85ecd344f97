/*!
A free-running node that starts late or restarts takes in what our own publishers still hold
of the vehicles' samples and snapshots (the sensor class is transient local, 1000 deep), so
that its maps carry on instead of starting from an empty lake.

The history arrives on subscriptions of its own ([`RosNode::history`]), while the live
subscriptions already run: a message published meanwhile comes on both. The intake refuses
the second copy as a duplicate; [`Recovery::forgive`] tells those repeats from real ones,
which are counted.

Afterwards the same [`Recovery`] watches each vehicle's live stream ([`StreamWatch`];
[`Recovery::heard`] tells it of each live message). Under load, across a lossy link, RustDDS
0.15.1 now and then leaves a reliable stream stalled for good; and a volatile live
subscription never gets what a restarted world or vehicle wrote before it matched. A stream
silent for several of its own intervals, or whose publisher's count skips, is read again from
its publisher's history on a subscription of its own ([`Recovery::reread`]), which then
stays until the live one delivers something newer. Only what the node has not heard from
that publisher goes on to the core, and the live copies of what the second reading gave first
are forgiven. A publisher without a history (a real vehicle's volatile one) is not read
again: there is nothing to read.
*/
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hetpatrol_grid::{Georeference, GridMap};
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
use hetpatrol_msgs::topics::{self, Topic};
use hetpatrol_protocol::{AgentId, AgentKind, Origin, Reject, RejectKind, Report, StreamWatch};

use crate::{convert as cv, Arrived, Error, In, Rejects, RosNode};

/// The least time discovery gets to match the publishers before the history is taken (it
/// gets more until it knows a durable publisher of each topic: [`RosNode::recover_history`]).
pub const HISTORY_SETTLE: Duration = Duration::from_millis(700);

/// What came back from the history, and the watch on the live streams after it.
#[derive(Default)]
pub struct Recovery {
    /// How many messages came at the start.
    pub messages: usize,
    streams: Option<Streams>,
}

/// The live streams' silence and gaps, and the subscriptions of their second readings.
struct Streams {
    origin: Instant,
    samples: StreamWatch,
    snapshots: StreamWatch,
    sample_readers: BTreeMap<AgentId, In<WaterSample>>,
    snapshot_readers: BTreeMap<AgentId, In<DroneSnapshot>>,
}

impl Streams {
    fn watch(&mut self, agent: AgentId) -> &mut StreamWatch {
        match agent.kind {
            AgentKind::Asv => &mut self.samples,
            AgentKind::Drone => &mut self.snapshots,
        }
    }

    fn now(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }
}

impl Recovery {
    /// Takes in the history of the samples of `asvs` and the snapshots of `drones`, handing
    /// each report to `take` in the order each publisher sent them; messages that do not
    /// convert are counted in `rejects` for `node_name`.
    ///
    /// # Errors
    /// [`Error::Dds`].
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        node: &mut RosNode,
        georef: &Georeference,
        map: &GridMap,
        asvs: &[AgentId],
        drones: &[AgentId],
        rejects: &Rejects,
        node_name: &str,
        mut take: impl FnMut(Report),
    ) -> Result<Recovery, Error> {
        let mut streams = Streams {
            origin: Instant::now(),
            samples: StreamWatch::new(asvs.iter().copied(), 0.0),
            snapshots: StreamWatch::new(drones.iter().copied(), 0.0),
            sample_readers: BTreeMap::new(),
            snapshot_readers: BTreeMap::new(),
        };
        let undecodable = |e: String| Reject::new(RejectKind::Undecodable, e);
        let mut messages =
            node.recover_history(&topics::WATER_SAMPLE, asvs, HISTORY_SETTLE, |a, m| match m
                .map_err(undecodable)
                .and_then(|(m, o)| Ok((cv::sample_from_msg(georef, &m, a, |_| None)?, o)))
            {
                Ok((s, o)) => {
                    streams.samples.delivered(a, o);
                    take(Report::Sample(s));
                }
                Err(r) => rejects.refuse(
                    node_name,
                    &format!("/{a}/{}", topics::WATER_SAMPLE.name),
                    &r,
                ),
            })?;
        messages +=
            node.recover_history(&topics::SNAPSHOT, drones, Duration::ZERO, |a, m| {
                match m
                    .map_err(undecodable)
                    .and_then(|(m, o)| Ok((cv::snapshot_from_msg(map, &m, a)?, o)))
                {
                    Ok((s, o)) => {
                        streams.snapshots.delivered(a, o);
                        take(Report::Snapshot(s));
                    }
                    Err(r) => {
                        rejects.refuse(node_name, &format!("/{a}/{}", topics::SNAPSHOT.name), &r)
                    }
                }
            })?;
        if messages > 0 {
            tracing::info!(
                node = node_name,
                messages,
                "recovered the data published before this start"
            );
        }
        Ok(Recovery {
            messages,
            streams: Some(streams),
        })
    }

    /// Whether a live message of `agent` from `origin` that the core refused as a duplicate
    /// is the copy of one the history or a second reading already gave, not a fault to
    /// count.
    pub fn forgive(&mut self, agent: AgentId, origin: Origin) -> bool {
        self.streams
            .as_mut()
            .is_some_and(|s| s.watch(agent).forgive(agent, origin))
    }

    /// A live message of `agent`'s sample or snapshot stream from `origin` arrived (whether
    /// or not it converts: the stream flows). One newer than anything heard from its
    /// publisher, without a gap, shows the live subscription flows again, and the second
    /// reading's subscription is dropped.
    pub fn heard(&mut self, agent: AgentId, origin: Origin) {
        let Some(s) = self.streams.as_mut() else {
            return;
        };
        let now = s.now();
        if s.watch(agent).heard(agent, origin, now) {
            let dropped = s.sample_readers.remove(&agent).is_some()
                || s.snapshot_readers.remove(&agent).is_some();
            if dropped {
                tracing::debug!(%agent, "the live stream flows again: its second reading ends");
            }
        }
    }

    /// Reads again, from its publisher's history, each stream that has gone silent or
    /// skipped, and hands what the node had not heard from that publisher to `take`, in the
    /// order the publisher sent it; of those, messages that do not convert are counted in
    /// `rejects` for `node_name` (one that does not decode has no origin to place it: the
    /// live subscription counts it). Call it on every turn of a free-running node's loop (it
    /// does nothing after [`Recovery::default`]). A subscription that cannot be made is
    /// logged, and tried again at the stream's next turn.
    #[allow(clippy::too_many_arguments)]
    pub fn reread(
        &mut self,
        node: &mut RosNode,
        georef: &Georeference,
        map: &GridMap,
        rejects: &Rejects,
        node_name: &str,
        mut take: impl FnMut(Report),
    ) {
        let Some(s) = self.streams.as_mut() else {
            return;
        };
        let now = s.now();
        let due = s.samples.due(now);
        open_due(node, &topics::WATER_SAMPLE, &due, &mut s.sample_readers);
        let due = s.snapshots.due(now);
        open_due(node, &topics::SNAPSHOT, &due, &mut s.snapshot_readers);
        let origin = s.origin;
        take_new(
            &s.sample_readers,
            &mut s.samples,
            origin,
            rejects,
            node_name,
            |a, m| cv::sample_from_msg(georef, &m, a, |_| None).map(Report::Sample),
        )
        .into_iter()
        .for_each(&mut take);
        take_new(
            &s.snapshot_readers,
            &mut s.snapshots,
            origin,
            rejects,
            node_name,
            |a, m| cv::snapshot_from_msg(map, &m, a).map(Report::Snapshot),
        )
        .into_iter()
        .for_each(&mut take);
    }
}

/// Opens a history subscription for each of the `due` streams of `topic` whose publisher
/// keeps one, replacing the stream's earlier one.
fn open_due<T>(
    node: &mut RosNode,
    topic: &Topic<T>,
    due: &[AgentId],
    readers: &mut BTreeMap<AgentId, In<T>>,
) where
    T: hetpatrol_msgs::RosType + serde::de::DeserializeOwned + 'static,
{
    for &a in due {
        match node.history_if_kept(topic, Some(&a.to_string())) {
            Ok(Some(r)) => {
                tracing::debug!(
                    topic = r.topic(),
                    "silent or skipping: reading its publisher's history again"
                );
                readers.insert(a, r);
            }
            Ok(None) => {}
            Err(e) => tracing::warn!(%a, "cannot read a stream again: {e}"),
        }
    }
}

/// What the second readings' subscriptions in `readers` have brought that the node has not
/// heard yet, converted by `convert`.
fn take_new<T, R>(
    readers: &BTreeMap<AgentId, In<T>>,
    watch: &mut StreamWatch,
    origin: Instant,
    rejects: &Rejects,
    node_name: &str,
    convert: impl Fn(AgentId, T) -> Result<R, Reject>,
) -> Vec<R>
where
    T: serde::de::DeserializeOwned + 'static,
{
    let mut new = Vec::new();
    let mut got: Vec<Arrived<T>> = Vec::new();
    for (&a, reader) in readers {
        got.clear();
        if !reader.take_arrived(&mut got) {
            continue;
        }
        let before = new.len();
        let now = origin.elapsed().as_secs_f64();
        for m in got.drain(..) {
            match m {
                Ok((m, o)) if watch.reread(a, o, now) => match convert(a, m) {
                    Ok(r) => new.push(r),
                    Err(r) => rejects.refuse(node_name, reader.topic(), &r),
                },
                Ok(_) => {}
                Err(e) => tracing::debug!(
                    topic = reader.topic(),
                    "a second reading's message does not decode: {e}"
                ),
            }
        }
        // Across a lossy link the live subscription may only be slower than the new one; a
        // stalled one never catches up, and its stream is read again at every silence.
        if new.len() > before {
            tracing::info!(
                node = node_name,
                topic = reader.topic(),
                messages = new.len() - before,
                "read again from its publisher's history: messages the live subscription had not brought (yet)"
            );
        }
    }
    new
}
