//! The latched maps a free-running node plans on (a planner's estimate and idleness map),
//! read live and, when one falls silent, again from its publisher's history.
//!
//! Only the newest map counts, so a map stream needs no sequence bookkeeping, unlike the
//! samples and snapshots ([`crate::Recovery`]): what matters is that the newest map arrives.
//! Across a radio link that split and healed, a transient-local reader of RustDDS 0.15.1
//! now and then never delivers again (measured on `/tf`, see [`crate::qos`]), and a planner
//! behind such a reader would go on planning on the map it had before the split, without a
//! word. [`LatestReadings`] watches each map's silence ([`LatestWatch`]); a silent one gets a
//! fresh transient-local subscription, which asks the publisher for its latest map and
//! receives everything after, and stays until the live subscription flows again. Such a
//! reading also brings the node's own participant's copy of the last map it received (RustDDS
//! keeps one cache per topic and participant): by its [`hetpatrol_protocol::Origin`], that
//! copy is known as no news and not passed on. A map that stays silent through two readings
//! is reported, once, as a warning, and its return as info.
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Debug;
use std::time::Instant;

use hetpatrol_msgs::topics::Topic;
use hetpatrol_msgs::RosType;
use hetpatrol_protocol::{LatestWatch, Origin};
use serde::de::DeserializeOwned;

use crate::{Arrived, In, Rejects, RosNode};

/// The map streams of one node, keyed by `K`, and the subscriptions of their second
/// readings.
pub struct LatestReadings<K, T> {
    origin: Instant,
    watch: LatestWatch<K>,
    topics: BTreeMap<K, Topic<T>>,
    readings: BTreeMap<K, In<T>>,
    /// Readings made since each stream was last heard.
    readings_unheard: BTreeMap<K, u32>,
    warned: BTreeSet<K>,
}

impl<K, T> LatestReadings<K, T>
where
    K: Ord + Copy + Debug,
    T: RosType + DeserializeOwned + 'static,
{
    /// Watches the global map `topics`, from now, as if each had just been heard.
    pub fn new(topics: impl IntoIterator<Item = (K, Topic<T>)>) -> LatestReadings<K, T> {
        let topics: BTreeMap<K, Topic<T>> = topics.into_iter().collect();
        LatestReadings {
            origin: Instant::now(),
            watch: LatestWatch::new(topics.keys().copied(), 0.0),
            topics,
            readings: BTreeMap::new(),
            readings_unheard: BTreeMap::new(),
            warned: BTreeSet::new(),
        }
    }

    fn now(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    /// A map of stream `key` from `origin` arrived on the live subscription. One newer than
    /// any heard from its publisher shows the stream flows: its second reading, if any, ends.
    pub fn heard(&mut self, key: K, origin: Origin, node_name: &str) {
        if self.flows(key, origin, node_name) && self.readings.remove(&key).is_some() {
            tracing::debug!(?key, "the live map flows again: its second reading ends");
        }
    }

    /// Whether the map from `origin` is news; if so, the stream flows.
    fn flows(&mut self, key: K, origin: Origin, node_name: &str) -> bool {
        let silent_s = self.watch.silent_s(key);
        if !self.watch.heard(key, origin, self.now()) {
            return false;
        }
        self.readings_unheard.remove(&key);
        if self.warned.remove(&key) {
            tracing::info!(
                node = node_name,
                topic = self.topics[&key].name,
                silent_s = format!("{silent_s:.1}"),
                "the map flows again"
            );
        }
        true
    }

    /// Reads again each map stream that has gone silent, where discovery knows a durable
    /// publisher of it, and hands every map its reading brings that the node has not heard
    /// to `take`; one that does not decode is counted in `rejects` for `node_name`. Call it on
    /// every turn of a free-running node's loop.
    pub fn reread(
        &mut self,
        node: &mut RosNode,
        rejects: &Rejects,
        node_name: &str,
        mut take: impl FnMut(K, T),
    ) {
        let now = self.now();
        for key in self.watch.due(now) {
            let topic = self.topics[&key];
            let unheard = self.readings_unheard.entry(key).or_insert(0);
            *unheard += 1;
            if *unheard >= 2 && self.warned.insert(key) {
                tracing::warn!(
                    node = node_name,
                    topic = topic.name,
                    silent_s = format!("{:.1}", self.watch.silent_s(key)),
                    "no map for a while, not even from its publisher's history: planning on the last one"
                );
            }
            match node.history_if_kept(&topic, None) {
                Ok(Some(r)) => {
                    tracing::debug!(
                        topic = topic.name,
                        "silent: reading its publisher's history again"
                    );
                    self.readings.insert(key, r);
                }
                Ok(None) => {}
                Err(e) => tracing::warn!(topic = topic.name, "cannot read a map again: {e}"),
            }
        }
        let mut got: Vec<Arrived<T>> = Vec::new();
        let mut brought = Vec::new();
        for (&key, reading) in &self.readings {
            got.clear();
            if !reading.take_arrived(&mut got) {
                continue;
            }
            for m in got.drain(..) {
                match m {
                    Ok((m, o)) => brought.push((key, m, o)),
                    Err(e) => rejects.reject(node_name, reading.topic(), "undecodable", &e),
                }
            }
        }
        for (key, m, origin) in brought {
            let reading = self.readings_unheard.contains_key(&key);
            if self.flows(key, origin, node_name) {
                if reading {
                    tracing::info!(
                        node = node_name,
                        topic = self.topics[&key].name,
                        "read again from its publisher's history: a map the live subscription had not brought"
                    );
                }
                take(key, m);
            }
        }
    }
}
