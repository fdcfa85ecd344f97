//! When a vehicle's reliable data stream (or a latched map) counts as stalled or broken, and
//! which of the messages a second reading of the publisher's history brings the node still
//! lacks.
//!
//! Under load, across a lossy link, RustDDS 0.15.1 now and then leaves a reliable stream
//! stalled for good: the reader stops receiving one publisher's samples while the same two
//! participants go on exchanging every other topic. A reliable reader that is stuck never
//! says so, so the node watches each stream itself ([`StreamWatch`]), by the [`Origin`] of
//! every message: the publisher's GUID and its own count of what it wrote (the DDS sequence
//! number, from 1), which a reliable reader receives in order and without a gap.
//!
//! A stream is due for a second reading when
//! * it has been silent for [`SILENT_INTERVALS`] of its own mean interval, and at least
//!   [`SILENT_MIN_S`] — nothing tells a stuck stream from a vehicle that stopped sampling, so
//!   a reading that yields nothing new waits twice as long before the next one, up to
//!   [`REREAD_BACKOFF_MAX_S`]; or
//! * a live message skips some of its publisher's count: a publisher the node has not heard
//!   before whose first message is not its first (a vehicle or world that restarted and wrote
//!   before the live subscription matched it — a volatile subscription never gets those), or
//!   a known one that jumps.
//!
//! The second reading is a fresh subscription that asks the publisher for its history (the
//! sensor class keeps 1,000 samples), which a new reader gets whatever state the stuck one is
//! in. Of what it brings, only what the node has not heard from that publisher goes on to the
//! core ([`StreamWatch::reread`]); the counts are the publisher's own, so a restarted
//! vehicle's new run is told from its old one even where the vehicle's own sequence numbers
//! repeat. The live subscription may wake up later and bring what the second reading gave
//! first: those copies are forgiven ([`StreamWatch::forgive`]), not counted as a publisher's
//! fault, and so are the live copies of what the history taken at the node's start gave.
//!
//! A latched map of the fleet (the estimate, an idleness map) needs less: only its newest
//! message counts, so [`LatestWatch`] watches its silence alone, by the same rule and
//! backoff, and takes a message as news only when it is newer than any heard from its
//! publisher.
//!
//! Silence is measured on the node's [`AwakeClock`], so a node that was itself frozen does
//! not read every stream again on waking.
use std::collections::BTreeMap;

use crate::{AgentId, AwakeClock};

/// The least silence, in seconds of the node's running time, after which a stream is read
/// again.
pub const SILENT_MIN_S: f64 = 3.0;
/// How many of its own mean intervals a stream may be silent before it is read again: a
/// vehicle sampling once a minute is not stalled after three seconds.
pub const SILENT_INTERVALS: f64 = 4.0;
/// The longest wait between two readings of a stream that stays silent.
pub const REREAD_BACKOFF_MAX_S: f64 = 60.0;
/// Weight of the newest interval in a stream's mean interval.
const INTERVAL_WEIGHT: f64 = 0.2;
/// Publishers remembered per stream: one per restart of the vehicle, the least recently
/// heard forgotten first.
const PUBLISHERS_KEPT: usize = 8;

/// Runs of numbers kept per publisher, apart where messages never came.
const RUNS_KEPT: usize = 64;

/// Where a message came from: its publisher's GUID, and the publisher's own count of the
/// messages it wrote (the DDS sequence number: 1 for its first).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Origin {
    /// The publisher's GUID.
    pub publisher: [u8; 16],
    /// The message's number in the publisher's count, from 1.
    pub number: i64,
}

/// What the node has had of one publisher of a stream.
#[derive(Clone, Debug)]
struct Publisher {
    guid: [u8; 16],
    /// The numbers heard, on any subscription.
    numbers: Runs,
    /// The numbers the start's history or a second reading delivered.
    recovered: Runs,
    /// When this publisher was last heard (awake time), for forgetting the oldest.
    heard: f64,
}

/// How long one stream has been silent, its mean interval, and when it may next be read
/// again.
#[derive(Clone, Debug)]
struct Silence {
    /// When something new was last heard (awake time).
    heard: f64,
    /// Mean interval between new messages, once two have come.
    interval: Option<f64>,
    /// No second reading before this (awake time).
    retry_at: f64,
    /// The wait after the next reading.
    backoff: f64,
}

impl Silence {
    /// A stream watched from `t` as if just heard.
    fn new(t: f64) -> Silence {
        Silence {
            heard: t,
            interval: None,
            retry_at: t,
            backoff: SILENT_MIN_S,
        }
    }

    /// A new message at `t` closes an interval of the stream, unless it is the stream's
    /// `first`: that says nothing of the interval, the stream's start is not known.
    fn interval_ends(&mut self, t: f64, first: bool) {
        let gap = t - self.heard;
        if !first {
            self.interval = Some(match self.interval {
                Some(i) => (1.0 - INTERVAL_WEIGHT) * i + INTERVAL_WEIGHT * gap,
                None => gap,
            });
        }
        self.heard = t;
    }

    /// The stream flows again at `t`: its next reading waits for a whole threshold of
    /// silence, with the shortest backoff.
    fn revived(&mut self, t: f64) {
        self.retry_at = t;
        self.backoff = SILENT_MIN_S;
    }

    /// Whether the stream is due for a reading at `t`, silent long enough or `forced` (a
    /// gap), once the backoff of the last reading has passed; a reading now doubles the next
    /// backoff.
    fn due(&mut self, t: f64, forced: bool) -> bool {
        let threshold = self
            .interval
            .map_or(SILENT_MIN_S, |i| (SILENT_INTERVALS * i).max(SILENT_MIN_S));
        if (forced || t - self.heard >= threshold) && t >= self.retry_at {
            self.retry_at = t + self.backoff;
            self.backoff = (2.0 * self.backoff).min(REREAD_BACKOFF_MAX_S);
            true
        } else {
            false
        }
    }
}

/// One vehicle's stream.
#[derive(Clone, Debug)]
struct Stream {
    silence: Silence,
    publishers: Vec<Publisher>,
    /// Whether anything was heard, live or recovered.
    heard_any: bool,
    /// A live message skipped part of its publisher's count.
    gap: bool,
}

/// The silence and the gaps of each vehicle's stream of one topic, in a free-running node.
#[derive(Clone, Debug, Default)]
pub struct StreamWatch {
    clock: AwakeClock,
    streams: BTreeMap<AgentId, Stream>,
}

impl StreamWatch {
    /// Watches the streams of `agents` from wall time `now_s` (seconds), as if each had just
    /// been heard: a vehicle that never publishes is read again after [`SILENT_MIN_S`], then
    /// less and less often.
    pub fn new(agents: impl IntoIterator<Item = AgentId>, now_s: f64) -> StreamWatch {
        let mut clock = AwakeClock::default();
        let t = clock.tick(now_s);
        let streams = agents
            .into_iter()
            .map(|a| {
                (
                    a,
                    Stream {
                        silence: Silence::new(t),
                        publishers: Vec::new(),
                        heard_any: false,
                        gap: false,
                    },
                )
            })
            .collect();
        StreamWatch { clock, streams }
    }

    /// A message of `agent`'s stream from `origin` arrived on the live subscription at wall
    /// time `now_s`. Returns whether it is newer than anything heard from its publisher and
    /// follows on without a gap: the live subscription flows and is not behind a second
    /// reading. A message that skips part of its publisher's count makes the stream due at
    /// once (after the backoff of a reading just made). Agents not watched are ignored.
    pub fn heard(&mut self, agent: AgentId, origin: Origin, now_s: f64) -> bool {
        let t = self.clock.tick(now_s);
        let Some(s) = self.streams.get_mut(&agent) else {
            return false;
        };
        let first = !s.heard_any;
        let (newer, gap) = match s.publisher(origin.publisher) {
            Some(p) => {
                let highest = p.numbers.highest();
                (origin.number > highest, origin.number > highest + 1)
            }
            None => (true, origin.number > 1),
        };
        s.record(origin, t, false);
        if newer {
            s.silence.interval_ends(t, first);
        }
        if gap {
            s.gap = true;
        } else if newer {
            s.silence.revived(t);
        }
        newer && !gap
    }

    /// `agent`'s message from `origin` was delivered by the history the node took at its
    /// start: a second reading skips it, and its live copy is forgiven.
    pub fn delivered(&mut self, agent: AgentId, origin: Origin) {
        let t = self.clock.now();
        if let Some(s) = self.streams.get_mut(&agent) {
            s.record(origin, t, true);
        }
    }

    /// The streams due for a second reading at wall time `now_s`; each is not due again before
    /// its backoff has passed, which doubles at every reading until the stream is heard again.
    pub fn due(&mut self, now_s: f64) -> Vec<AgentId> {
        let t = self.clock.tick(now_s);
        let mut due = Vec::new();
        for (a, s) in &mut self.streams {
            if s.silence.due(t, s.gap) {
                due.push(*a);
                s.gap = false;
            }
        }
        due
    }

    /// A message of `agent`'s stream from `origin` came from a second reading at wall time
    /// `now_s`: whether the node has not heard it yet, so that it goes on to the core. One
    /// that is new also shows the stream flows, on the reading's subscription.
    pub fn reread(&mut self, agent: AgentId, origin: Origin, now_s: f64) -> bool {
        let t = self.clock.tick(now_s);
        let Some(s) = self.streams.get_mut(&agent) else {
            return false;
        };
        let new = s
            .publisher(origin.publisher)
            .is_none_or(|p| !p.numbers.has(origin.number));
        if new {
            s.record(origin, t, true);
            s.silence.heard = t;
            s.silence.revived(t);
        }
        new
    }

    /// Whether a live message from `origin` that the core refused as a repeat is the copy of
    /// one the start's history or a second reading delivered first, not a publisher's fault
    /// to count.
    pub fn forgive(&self, agent: AgentId, origin: Origin) -> bool {
        self.streams
            .get(&agent)
            .and_then(|s| s.publishers.iter().find(|p| p.guid == origin.publisher))
            .is_some_and(|p| p.recovered.has(origin.number))
    }
}

/// The silence of streams where only the newest message counts (a latched map of the fleet:
/// each replaces the last, and a reader may skip some by design), keyed by `K`, in a
/// free-running node. A stream is due for a second reading after the same silence as a
/// [`StreamWatch`] stream, with the same backoff; a skipped count is no reason. Only a
/// message newer than any heard from its publisher breaks the silence: a second reading
/// also brings the copy of the last map that the node's own participant still holds, which
/// says nothing of whether the publisher is heard.
#[derive(Clone, Debug)]
pub struct LatestWatch<K> {
    clock: AwakeClock,
    streams: BTreeMap<K, Latest>,
}

/// One stream of a [`LatestWatch`].
#[derive(Clone, Debug)]
struct Latest {
    silence: Silence,
    /// The highest number heard of each of the latest publishers.
    publishers: Vec<([u8; 16], i64)>,
}

impl<K: Ord + Copy> LatestWatch<K> {
    /// Watches the streams `keys` from wall time `now_s` (seconds), as if each had just been
    /// heard.
    pub fn new(keys: impl IntoIterator<Item = K>, now_s: f64) -> LatestWatch<K> {
        let mut clock = AwakeClock::default();
        let t = clock.tick(now_s);
        let streams = keys
            .into_iter()
            .map(|k| {
                (
                    k,
                    Latest {
                        silence: Silence::new(t),
                        publishers: Vec::new(),
                    },
                )
            })
            .collect();
        LatestWatch { clock, streams }
    }

    /// A message of stream `key` from `origin` arrived at wall time `now_s`, on any
    /// subscription. Returns whether it is newer than anything heard from its publisher:
    /// then the stream flows. Keys not watched are ignored.
    pub fn heard(&mut self, key: K, origin: Origin, now_s: f64) -> bool {
        let t = self.clock.tick(now_s);
        let Some(s) = self.streams.get_mut(&key) else {
            return false;
        };
        let first = s.publishers.is_empty();
        match s
            .publishers
            .iter_mut()
            .find(|(guid, _)| *guid == origin.publisher)
        {
            Some((_, highest)) if *highest >= origin.number => return false,
            Some((_, highest)) => *highest = origin.number,
            None => {
                if s.publishers.len() >= PUBLISHERS_KEPT {
                    s.publishers.remove(0);
                }
                s.publishers.push((origin.publisher, origin.number));
            }
        }
        s.silence.interval_ends(t, first);
        s.silence.revived(t);
        true
    }

    /// The streams due for a second reading at wall time `now_s`; each is not due again
    /// before its backoff has passed, which doubles at every reading until it is heard again.
    pub fn due(&mut self, now_s: f64) -> Vec<K> {
        let t = self.clock.tick(now_s);
        self.streams
            .iter_mut()
            .filter_map(|(k, s)| s.silence.due(t, false).then_some(*k))
            .collect()
    }

    /// Seconds of the node's running time since stream `key` last brought something new
    /// (since the watch began, if never), as of the latest call.
    pub fn silent_s(&self, key: K) -> f64 {
        self.streams
            .get(&key)
            .map_or(0.0, |s| self.clock.now() - s.silence.heard)
    }
}

/// A set of message numbers, as sorted, disjoint inclusive runs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
struct Runs(Vec<(i64, i64)>);

impl Runs {
    /// The highest number in the set (0 when empty: numbers start at 1).
    fn highest(&self) -> i64 {
        self.0.last().map_or(0, |r| r.1)
    }

    /// Whether `n` is in the set.
    fn has(&self, n: i64) -> bool {
        let k = self.0.partition_point(|r| r.1 < n);
        self.0.get(k).is_some_and(|r| r.0 <= n)
    }

    /// Adds `n`. Beyond [`RUNS_KEPT`] runs (numbers never heard between them) the oldest
    /// goes, which a reading would then pass to the core again: the core refuses what it
    /// has.
    fn insert(&mut self, n: i64) {
        let runs = &mut self.0;
        let k = runs.partition_point(|r| r.1 < n - 1);
        match runs.get_mut(k) {
            Some(r) if r.0 <= n + 1 => {
                r.0 = r.0.min(n);
                r.1 = r.1.max(n);
                // Filling the one hole between two runs joins them.
                if let Some(&(start, end)) = runs.get(k + 1) {
                    if start <= runs[k].1 + 1 {
                        runs[k].1 = runs[k].1.max(end);
                        runs.remove(k + 1);
                    }
                }
            }
            _ => runs.insert(k, (n, n)),
        }
        if runs.len() > RUNS_KEPT {
            runs.remove(0);
        }
    }
}

impl Stream {
    fn publisher(&self, guid: [u8; 16]) -> Option<&Publisher> {
        self.publishers.iter().find(|p| p.guid == guid)
    }

    /// Notes `origin` as heard at `t`, by a recovery (the start's history, a second
    /// reading) or live.
    fn record(&mut self, origin: Origin, t: f64, recovered: bool) {
        let k = match self
            .publishers
            .iter()
            .position(|p| p.guid == origin.publisher)
        {
            Some(k) => k,
            None => {
                if self.publishers.len() >= PUBLISHERS_KEPT {
                    let oldest = (0..self.publishers.len())
                        .min_by(|&i, &j| {
                            self.publishers[i]
                                .heard
                                .total_cmp(&self.publishers[j].heard)
                        })
                        .unwrap_or(0);
                    self.publishers.swap_remove(oldest);
                }
                self.publishers.push(Publisher {
                    guid: origin.publisher,
                    numbers: Runs::default(),
                    recovered: Runs::default(),
                    heard: t,
                });
                self.publishers.len() - 1
            }
        };
        self.heard_any = true;
        let p = &mut self.publishers[k];
        p.numbers.insert(origin.number);
        p.heard = t;
        if recovered {
            p.recovered.insert(origin.number);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn asv(k: u32) -> AgentId {
        AgentId::asv(k)
    }

    /// Message `number` of publisher `p`.
    fn o(p: u8, number: i64) -> Origin {
        Origin {
            publisher: [p; 16],
            number,
        }
    }

    /// Steps the wall clock from `from` to `to` seconds in 50 ms ticks, as a node loop does
    /// (a longer step would count as a stall of the node itself), and returns the times at
    /// which `asv(0)` was due.
    fn due_times(w: &mut StreamWatch, from: f64, to: f64) -> Vec<f64> {
        let ticks = (from * 20.0).round() as i64..=(to * 20.0).round() as i64;
        ticks
            .map(|k| k as f64 / 20.0)
            .filter(|&t| w.due(t).contains(&asv(0)))
            .collect()
    }

    /// Whether each time is `expected`'s to one tick: the awake clock sums the ticks' steps,
    /// so a due time may fall one tick late.
    fn at(times: &[f64], expected: &[f64]) -> bool {
        times.len() == expected.len()
            && times
                .iter()
                .zip(expected)
                .all(|(t, e)| (t - e).abs() < 0.051)
    }

    #[test]
    fn a_silent_stream_is_read_again_with_a_doubling_backoff() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        // Never heard: due at 3 s, then 3 s, 6 s, 12 s, 24 s later.
        assert!(at(
            &due_times(&mut w, 0.0, 50.0),
            &[3.0, 6.0, 12.0, 24.0, 48.0]
        ));
    }

    #[test]
    fn the_backoff_stops_at_its_cap() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        let times = due_times(&mut w, 0.0, 400.0);
        assert!(
            at(&times[..6], &[3.0, 6.0, 12.0, 24.0, 48.0, 96.0]),
            "{times:?}"
        );
        for pair in times[5..].windows(2) {
            assert!(
                (pair[1] - pair[0] - REREAD_BACKOFF_MAX_S).abs() < 0.051,
                "{pair:?}"
            );
        }
        assert_eq!(times.len(), 6 + 5, "96 s, then every 60 s to 396 s");
    }

    #[test]
    fn hearing_the_stream_resets_its_threshold_and_backoff() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        assert!(at(&due_times(&mut w, 0.0, 7.0), &[3.0, 6.0]));
        assert!(w.heard(asv(0), o(1, 1), 7.0));
        // Heard once at 7 s, no interval known yet: due 3 s later, then 3 s after that.
        assert!(at(&due_times(&mut w, 7.05, 13.5), &[10.0, 13.0]));
    }

    #[test]
    fn the_threshold_follows_the_streams_own_interval() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        // A vehicle that samples every 10 s. Its first two samples teach the interval
        // (until then the 3 s floor applies, and it is read again meanwhile).
        assert!(w.heard(asv(0), o(1, 1), 0.0));
        due_times(&mut w, 0.05, 10.0);
        assert!(w.heard(asv(0), o(1, 2), 10.0));
        for n in 3..=20 {
            let t = (n - 1) as f64 * 10.0;
            assert!(
                due_times(&mut w, t - 9.95, t - 0.05).is_empty(),
                "before {t}"
            );
            assert!(w.heard(asv(0), o(1, n), t));
        }
        // The last at 190 s: due four intervals later, not before.
        assert!(at(&due_times(&mut w, 190.05, 231.0), &[230.0]));
    }

    #[test]
    fn a_stall_of_the_node_itself_does_not_make_its_streams_silent() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        assert!(w.heard(asv(0), o(1, 1), 1.0));
        // The process was frozen from 1 s to 30 s: that counts as one second of silence.
        assert!(w.due(30.0).is_empty());
        assert!(at(&due_times(&mut w, 30.05, 33.0), &[32.0]));
    }

    #[test]
    fn a_second_reading_passes_only_what_was_not_heard_and_forgives_its_live_copies() {
        let mut w = StreamWatch::new([asv(0), asv(1)], 0.0);
        for n in 1..=9 {
            assert!(w.heard(asv(0), o(1, n), 0.1 * n as f64));
        }
        // The history holds 1..=29; the live subscription stalled after 9.
        let new: Vec<i64> = (1..=29)
            .filter(|&n| w.reread(asv(0), o(1, n), 1.0))
            .collect();
        assert_eq!(new, (10..=29).collect::<Vec<_>>());
        // The live subscription wakes up and brings 10..: copies of what the reading gave.
        for n in 10..=29 {
            assert!(!w.heard(asv(0), o(1, n), 1.1), "{n} is no news");
            assert!(w.forgive(asv(0), o(1, n)), "{n}");
        }
        assert!(
            !w.forgive(asv(0), o(1, 9)),
            "heard live first: a repeat of it is a fault"
        );
        assert!(!w.forgive(asv(0), o(1, 30)), "not delivered by a reading");
        assert!(!w.forgive(asv(0), o(2, 10)), "another publisher");
        assert!(
            !w.forgive(asv(1), o(1, 10)),
            "another stream, never re-read"
        );
        // Read once more: everything is old.
        assert!((1..=29).all(|n| !w.reread(asv(0), o(1, n), 1.5)));
        assert!(!w.reread(AgentId::drone(0), o(1, 1), 1.5), "not watched");
    }

    #[test]
    fn what_the_start_took_is_not_passed_again_and_its_live_copies_are_forgiven() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        for n in 1..=6 {
            w.delivered(asv(0), o(1, n));
        }
        // The live subscription was made before the history was read: it overlaps it.
        assert!(
            !w.heard(asv(0), o(1, 5), 0.1),
            "older than the start's history"
        );
        assert!(w.forgive(asv(0), o(1, 5)));
        assert!(w.heard(asv(0), o(1, 7), 0.2));
        assert!(!w.forgive(asv(0), o(1, 7)));
        assert!(!(1..=7).any(|n| w.reread(asv(0), o(1, n), 0.4)));
        assert!(w.reread(asv(0), o(1, 8), 0.5));
        assert!(
            !w.heard(asv(0), o(1, 8), 0.6),
            "the live copy of the reading's 8"
        );
        assert!(w.heard(asv(0), o(1, 9), 0.7));
        assert!(!w.heard(AgentId::drone(0), o(1, 1), 0.8), "not watched");
        assert!(w.due(0.8).is_empty(), "no gap anywhere");
    }

    #[test]
    fn a_stream_the_second_reading_revives_is_not_due_again() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        assert!(w.heard(asv(0), o(1, 1), 0.5));
        assert!(at(&due_times(&mut w, 0.55, 3.5), &[3.5]));
        // The reading's subscription then delivers a message a second.
        for n in 2..=11 {
            let t = 2.0 + n as f64;
            assert!(due_times(&mut w, t - 0.95, t).is_empty(), "at {t}");
            assert!(w.reread(asv(0), o(1, n), t));
        }
        // Silent again after the last, at 13 s: due a whole threshold later.
        assert!(at(&due_times(&mut w, 13.05, 16.5), &[16.0]));
    }

    #[test]
    fn a_publisher_whose_first_messages_were_missed_makes_its_stream_due_at_once() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        for n in 1..=5 {
            assert!(w.heard(asv(0), o(1, n), 0.1 * n as f64));
        }
        // The vehicle restarts as a new publisher; the live subscription matches it only
        // after it wrote 1..=5, and its first live message is 6.
        assert!(
            !w.heard(asv(0), o(2, 6), 0.7),
            "a gap is not a stream that flows"
        );
        assert_eq!(
            w.due(0.75),
            vec![asv(0)],
            "due at once, not after 3 s of silence"
        );
        assert!(w.due(0.8).is_empty());
        // The reading brings the new publisher's history: all of it is news, though the old
        // publisher's 1..=5 had the same numbers.
        let new: Vec<i64> = (1..=8)
            .filter(|&n| w.reread(asv(0), o(2, n), 0.9))
            .collect();
        assert_eq!(new, vec![1, 2, 3, 4, 5, 7, 8]);
        assert!(w.heard(asv(0), o(2, 9), 1.0));
        assert!(w.forgive(asv(0), o(2, 7)) && !w.forgive(asv(0), o(2, 6)));
    }

    #[test]
    fn a_publisher_heard_from_its_first_message_or_without_a_jump_is_not_due() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        assert!(w.heard(asv(0), o(1, 1), 0.1));
        assert!(w.heard(asv(0), o(1, 2), 0.2));
        // A restart caught from its first message.
        assert!(w.heard(asv(0), o(2, 1), 0.3));
        assert!(w.heard(asv(0), o(2, 2), 0.4));
        assert!(w.due(0.45).is_empty());
        // A known publisher that jumps from 2 to 5: 3 and 4 never came.
        assert!(!w.heard(asv(0), o(2, 5), 0.5));
        assert_eq!(w.due(0.55), vec![asv(0)]);
    }

    #[test]
    fn gaps_straight_after_a_reading_wait_out_its_backoff() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        assert!(w.heard(asv(0), o(1, 1), 0.0));
        // Every live message jumps (its publisher writes what this node's reader never
        // gets): readings at 0.1 s, then after 3 s, then 6 s — not at every message.
        let mut times = Vec::new();
        for k in 1..=200 {
            let t = 0.05 * k as f64;
            assert!(!w.heard(asv(0), o(1, 2 * k as i64 + 1), t));
            if !w.due(t).is_empty() {
                times.push(t);
            }
        }
        assert!(at(&times, &[0.05, 3.05, 9.05]), "{times:?}");
    }

    /// Steps a latest-value watch's wall clock as [`due_times`] does, for its key 0.
    fn latest_due_times(w: &mut LatestWatch<u8>, from: f64, to: f64) -> Vec<f64> {
        let ticks = (from * 20.0).round() as i64..=(to * 20.0).round() as i64;
        ticks
            .map(|k| k as f64 / 20.0)
            .filter(|&t| w.due(t).contains(&0))
            .collect()
    }

    #[test]
    fn a_latest_value_stream_is_read_again_when_silent_and_not_while_it_flows() {
        let mut w = LatestWatch::new([0u8, 1], 0.0);
        // A map every second for 10 s: never due, whatever the other stream does.
        for k in 0..=10 {
            let t = f64::from(k);
            assert!(w.heard(0, o(1, i64::from(k) + 1), t));
            assert!(latest_due_times(&mut w, t + 0.05, t + 0.95).is_empty());
        }
        assert!(w.silent_s(0) < 1.0);
        // Then silence: due four intervals after the last (the 3 s floor is less), then
        // with the doubling backoff.
        assert!(at(
            &latest_due_times(&mut w, 11.0, 40.0),
            &[14.0, 17.0, 23.0, 35.0]
        ));
        assert!((w.silent_s(0) - 30.0).abs() < 0.1);
        // Heard again: the backoff starts over, and the 30 s gap weighs in the mean interval
        // (0.8 × 1 s + 0.2 × 30 s = 6.8 s), so the next reading waits 4 × 6.8 s.
        assert!(w.heard(0, o(1, 40), 40.0));
        assert!(at(&latest_due_times(&mut w, 40.05, 70.0), &[67.2]));
        // A key not watched is ignored.
        assert!(!w.heard(7, o(1, 1), 71.0));
        assert_eq!(w.silent_s(7), 0.0);
    }

    #[test]
    fn a_copy_of_a_map_already_heard_does_not_break_the_silence() {
        let mut w = LatestWatch::new([0u8], 0.0);
        assert!(w.heard(0, o(1, 5), 0.0));
        // A second reading at 3 s brings the last map again (the participant's own copy),
        // and an older one: neither is news, so the stream stays due on schedule.
        assert!(at(&latest_due_times(&mut w, 0.05, 3.0), &[3.0]));
        assert!(!w.heard(0, o(1, 5), 3.05));
        assert!(!w.heard(0, o(1, 4), 3.1));
        assert!(at(&latest_due_times(&mut w, 3.15, 6.5), &[6.0]));
        assert!((w.silent_s(0) - 6.5).abs() < 0.1);
        // A restarted publisher's first map is news, whatever its number.
        assert!(w.heard(0, o(2, 1), 6.5));
        assert!(w.silent_s(0) < 0.1);
    }

    #[test]
    fn numbers_are_kept_as_runs() {
        let mut r = Runs::default();
        for n in [5, 1, 2, 9, 3, 7, 8, 3] {
            r.insert(n);
        }
        assert_eq!(r.0, vec![(1, 3), (5, 5), (7, 9)]);
        r.insert(4);
        assert_eq!(r.0, vec![(1, 5), (7, 9)]);
        r.insert(6);
        assert_eq!(r.0, vec![(1, 9)]);
        assert!(r.has(1) && r.has(9) && !r.has(0) && !r.has(10));
        assert_eq!(r.highest(), 9);
        for k in 0..100 {
            r.insert(20 + 2 * k);
        }
        assert_eq!(r.0.len(), RUNS_KEPT);
        assert!(!r.has(1), "the oldest runs go first");
        assert!(r.has(218) && !r.has(217));
    }

    #[test]
    fn a_stream_remembers_its_latest_publishers_only() {
        let mut w = StreamWatch::new([asv(0)], 0.0);
        for p in 0..=PUBLISHERS_KEPT as u8 {
            w.delivered(asv(0), o(p, 1));
            w.heard(asv(0), o(p, 2), 0.1 * f64::from(p));
        }
        assert_eq!(w.streams[&asv(0)].publishers.len(), PUBLISHERS_KEPT);
        assert!(
            !w.forgive(asv(0), o(0, 1)),
            "the least recently heard is forgotten"
        );
        assert!(w.forgive(asv(0), o(PUBLISHERS_KEPT as u8, 1)));
    }
}
