/*!
A free-running node that starts late or restarts takes in what our own publishers still hold
of the vehicles' samples and snapshots (the sensor class is transient local, 1000 deep), so
that its maps carry on instead of starting from an empty lake.

The history arrives on subscriptions of its own ([`RosNode::history`]), while the live
subscriptions already run: a message published meanwhile comes on both. The intake refuses
the second copy as a duplicate; [`Recovery::forgive`] tells those repeats from real ones,
which are counted.
*/
use std::collections::BTreeSet;
use std::time::Duration;

use hetpatrol_grid::{Georeference, GridMap};
use hetpatrol_msgs::topics;
use hetpatrol_protocol::{AgentId, Reject, RejectKind, SampleReport, SnapshotReport};

use crate::{convert as cv, Error, Rejects, RosNode};

/// The least time discovery gets to match the publishers before the history is taken (it
/// gets more until it knows a durable publisher of each topic: [`RosNode::recover_history`]).
pub const HISTORY_SETTLE: Duration = Duration::from_millis(700);

/// One report from the history.
#[derive(Debug)]
pub enum Recovered {
    /// An ASV's water sample.
    Sample(SampleReport),
    /// A drone's filtered snapshot.
    Snapshot(SnapshotReport),
}

/// What came back from the history.
#[derive(Debug, Default)]
pub struct Recovery {
    seen: BTreeSet<(AgentId, u32)>,
    /// How many messages came.
    pub messages: usize,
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
        mut take: impl FnMut(Recovered),
    ) -> Result<Recovery, Error> {
        let mut seen = BTreeSet::new();
        let undecodable = |e: String| Reject::new(RejectKind::Undecodable, e);
        let mut messages =
            node.recover_history(&topics::WATER_SAMPLE, asvs, HISTORY_SETTLE, |a, m| match m
                .map_err(undecodable)
                .and_then(|m| cv::sample_from_msg(georef, &m, a, |_| None))
            {
                Ok(s) => {
                    seen.insert((s.agent, s.sequence));
                    take(Recovered::Sample(s));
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
                    .and_then(|m| cv::snapshot_from_msg(map, &m, a))
                {
                    Ok(s) => {
                        seen.insert((s.agent, s.sequence));
                        take(Recovered::Snapshot(s));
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
        Ok(Recovery { seen, messages })
    }

    /// Whether a duplicate of `(agent, sequence)` is the live copy of a message the history
    /// already gave (each is forgiven once), not a fault to count.
    pub fn forgive(&mut self, key: Option<(AgentId, u32)>) -> bool {
        key.is_some_and(|k| self.seen.remove(&k))
    }
}
