//! Exactly-once intake of per-agent sequenced data (samples, snapshots).
//!
//! Every water sample and snapshot carries its agent's sequence number. [`Intake`] admits
//! each `(agent, sequence)` once, refuses repeats as [`RejectKind::Duplicate`], and counts
//! how many of each agent's messages are in without a gap, which is what the lockstep
//! [`Watermarks`] are compared with. A vehicle that restarts and counts from 0 again is
//! recognised by a newer stamp and followed from its new sequence.
use std::collections::{BTreeMap, BTreeSet};

use crate::{AgentId, Reject, RejectKind, Stamp, Watermarks};

/// Messages ahead of a gap kept per agent before the gap is declared lost.
pub const MAX_AHEAD: usize = 4096;

/// Reports a node holds while it has no time reference yet (no tick, no clock), before their
/// stamps can be checked; beyond this many, more are refused as `overflow`.
pub const MAX_EARLY: usize = 4096;

#[derive(Clone, Debug, Default)]
struct Track {
    /// Sequences below `next` are all in, but for the `holes`.
    next: u32,
    /// Sequences in beyond a gap.
    ahead: BTreeSet<u32>,
    /// Ranges `start..end` below `next` never received but no longer waited for (a late
    /// joiner's past): still admitted if they come.
    holes: BTreeMap<u32, u32>,
    /// The newest stamp admitted.
    newest: Stamp,
}

impl Track {
    /// Removes `seq` from the holes; whether it was in one.
    fn fill(&mut self, seq: u32) -> bool {
        let Some((&start, &end)) = self.holes.range(..=seq).next_back() else {
            return false;
        };
        if seq >= end {
            return false;
        }
        self.holes.remove(&start);
        if start < seq {
            self.holes.insert(start, seq);
        }
        if seq + 1 < end {
            self.holes.insert(seq + 1, end);
        }
        true
    }
}

/// Per-agent exactly-once bookkeeping, and in lockstep the newest state the world announced.
#[derive(Clone, Debug, Default)]
pub struct Intake {
    tracks: BTreeMap<AgentId, Track>,
    lost: u64,
    restarts: u64,
    /// The newest state announced and not yet taken.
    pending: Option<Watermarks>,
    /// The newest state taken: a tick of it or of an older one is a repeat.
    done: Option<Stamp>,
    seen_tick: bool,
}

impl Intake {
    /// An empty intake.
    pub fn new() -> Intake {
        Intake::default()
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.lost = 0;
        self.restarts = 0;
        self.pending = None;
        self.done = None;
        self.seen_tick = false;
    }

    /// Takes the tick of a state: it becomes the pending state when it is newer than the one
    /// pending and than the last one taken (the world repeats a tick while it waits, and a
    /// state must not be taken twice). A node that starts with the fleet sees the initial
    /// state first (no data yet); one whose first tick already counts data joined late or
    /// restarted: what came before can never all arrive, so it is not waited for
    /// ([`Intake::adopt_floor`]).
    pub fn tick(&mut self, w: &Watermarks) {
        if self.done.is_some_and(|d| w.stamp <= d) {
            return;
        }
        if !self.seen_tick {
            self.seen_tick = true;
            if w.next.iter().any(|&(_, n)| n > 0) {
                self.adopt_floor(w);
            }
        }
        if self.pending.as_ref().is_none_or(|p| w.stamp > p.stamp) {
            self.pending = Some(w.clone());
        }
    }

    /// The newest state taken (complete, or taken in by other means), if any.
    pub fn last_taken(&self) -> Option<Stamp> {
        self.done
    }

    /// The pending state, if any.
    pub fn pending(&self) -> Option<&Watermarks> {
        self.pending.as_ref()
    }

    /// The pending state once all its data is in; it is no longer pending after.
    pub fn take_complete(&mut self) -> Option<Watermarks> {
        if self.pending.as_ref().is_some_and(|w| self.reaches(w)) {
            self.done = self.pending.as_ref().map(|w| w.stamp);
            self.pending.take()
        } else {
            None
        }
    }

    /// Drops the pending state (it was taken in by other means).
    pub fn clear_pending(&mut self) {
        if let Some(w) = self.pending.take() {
            self.done = Some(w.stamp);
        }
    }

    /// Admits `(agent, sequence)` stamped `stamp`.
    ///
    /// # Errors
    /// [`RejectKind::Duplicate`] when that message is already in.
    pub fn admit(&mut self, agent: AgentId, sequence: u32, stamp: Stamp) -> Result<(), Reject> {
        let t = self.tracks.entry(agent).or_default();
        if sequence < t.next && t.fill(sequence) {
            // Given up for, and here after all.
            t.newest = t.newest.max(stamp);
            self.lost = self.lost.saturating_sub(1);
            return Ok(());
        }
        if sequence < t.next || t.ahead.contains(&sequence) {
            if stamp <= t.newest {
                return Err(Reject::new(
                    RejectKind::Duplicate,
                    format!("{agent} sequence {sequence} (stamp {stamp}) is already in"),
                ));
            }
            // An old sequence with a newer stamp: the vehicle counts from the start again
            // (a reboot), not a repeat.
            *t = Track::default();
            self.restarts += 1;
        }
        t.newest = t.newest.max(stamp);
        if sequence == t.next {
            t.next += 1;
            while t.ahead.remove(&t.next) {
                t.next += 1;
            }
        } else {
            t.ahead.insert(sequence);
            if t.ahead.len() > MAX_AHEAD {
                // Give the gap up: count what was skipped, go on from the oldest held.
                if let Some(&first) = t.ahead.iter().next() {
                    self.lost += u64::from(first - t.next);
                    t.next = first;
                    while t.ahead.remove(&t.next) {
                        t.next += 1;
                    }
                }
            }
        }
        Ok(())
    }

    /// How many of `agent`'s messages are in without a gap from its first (`0`).
    pub fn next(&self, agent: AgentId) -> u32 {
        self.tracks.get(&agent).map_or(0, |t| t.next)
    }

    /// How many distinct messages of `agent` were admitted: the gapless prefix less its
    /// holes, plus those in beyond a gap.
    pub fn admitted(&self, agent: AgentId) -> u64 {
        self.tracks.get(&agent).map_or(0, |t| {
            let holes: u64 = t.holes.iter().map(|(s, e)| u64::from(e - s)).sum();
            u64::from(t.next) - holes + t.ahead.len() as u64
        })
    }

    /// Every agent heard from.
    pub fn agents(&self) -> impl Iterator<Item = AgentId> + '_ {
        self.tracks.keys().copied()
    }

    /// Whether every watermark is reached.
    pub fn reaches(&self, w: &Watermarks) -> bool {
        w.next.iter().all(|&(a, n)| self.next(a) >= n)
    }

    /// The agents whose watermark is not reached yet, with (have, want).
    pub fn missing(&self, w: &Watermarks) -> Vec<(AgentId, u32, u32)> {
        w.next
            .iter()
            .filter(|&&(a, n)| self.next(a) < n)
            .map(|&(a, n)| (a, self.next(a), n))
            .collect()
    }

    /// Takes the watermarks as reached without marking anything received: a node that
    /// (re)started after the fleet did cannot receive what was published before it joined,
    /// so it must not wait for it, while whatever of it does still arrive (a latched history)
    /// is admitted as usual. Returns how many messages that gives up.
    pub fn adopt_floor(&mut self, w: &Watermarks) -> u64 {
        let mut given_up = 0;
        for &(a, n) in &w.next {
            let t = self.tracks.entry(a).or_default();
            if t.next >= n {
                continue;
            }
            let mut start = t.next;
            while start < n {
                let end = t.ahead.range(start..n).next().copied().unwrap_or(n);
                if start < end {
                    t.holes.insert(start, end);
                    given_up += u64::from(end - start);
                }
                t.ahead.remove(&end);
                start = end + 1;
            }
            t.next = n;
            while t.ahead.remove(&t.next) {
                t.next += 1;
            }
        }
        self.lost += given_up;
        given_up
    }

    /// Messages skipped for good: gaps that stayed open too long, or data from before a
    /// (re)start.
    pub fn lost(&self) -> u64 {
        self.lost
    }

    /// Streams that restarted from an earlier sequence with newer stamps.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(n: i64) -> Stamp {
        Stamp::from_nanos(n)
    }

    #[test]
    fn a_repeated_tick_of_a_taken_state_is_not_pending_again() {
        let a = AgentId::asv(0);
        let mut i = Intake::new();
        let w0 = Watermarks {
            stamp: s(0),
            next: vec![(a, 0)],
        };
        i.tick(&w0);
        assert_eq!(i.take_complete(), Some(w0.clone()));
        // The world repeats state 0 while it waits: nothing to take again.
        i.tick(&w0);
        assert_eq!(i.pending(), None);
        let w1 = Watermarks {
            stamp: s(5),
            next: vec![(a, 1)],
        };
        i.tick(&w1);
        i.clear_pending();
        i.tick(&w1);
        i.tick(&w0);
        assert_eq!(
            i.pending(),
            None,
            "neither the one cleared nor an older one"
        );
        let w2 = Watermarks {
            stamp: s(9),
            next: vec![(a, 1)],
        };
        i.tick(&w2);
        assert_eq!(i.pending(), Some(&w2));
        i.clear();
        i.tick(&w0);
        assert_eq!(i.pending(), Some(&w0), "a cleared intake starts over");
    }

    #[test]
    fn admits_each_message_once_in_any_order() {
        let a = AgentId::asv(0);
        let mut i = Intake::new();
        i.admit(a, 2, s(1)).unwrap();
        i.admit(a, 0, s(1)).unwrap();
        assert_eq!(i.next(a), 1, "1 is missing");
        assert_eq!(i.admit(a, 2, s(1)).unwrap_err().kind, RejectKind::Duplicate);
        assert_eq!(i.admitted(a), 2, "0 and 2");
        i.admit(a, 1, s(1)).unwrap();
        assert_eq!(i.next(a), 3);
        assert_eq!(i.admitted(a), 3);
        assert_eq!(i.admit(a, 0, s(1)).unwrap_err().kind, RejectKind::Duplicate);
        let w = Watermarks {
            stamp: s(1),
            next: vec![(a, 3), (AgentId::drone(0), 1)],
        };
        assert!(!i.reaches(&w));
        assert_eq!(i.missing(&w), vec![(AgentId::drone(0), 0, 1)]);
        i.admit(AgentId::drone(0), 0, s(1)).unwrap();
        assert!(i.reaches(&w));
    }

    #[test]
    fn a_restarted_vehicle_is_followed_not_refused() {
        let a = AgentId::asv(1);
        let mut i = Intake::new();
        for k in 0..5 {
            i.admit(a, k, s(10 + i64::from(k))).unwrap();
        }
        // Reboot: counts from 0 again, later stamps.
        i.admit(a, 0, s(100)).unwrap();
        i.admit(a, 1, s(101)).unwrap();
        assert_eq!(i.restarts(), 1);
        assert_eq!(i.next(a), 2);
        // An old repeat (older stamp) is still a duplicate.
        assert_eq!(
            i.admit(a, 1, s(11)).unwrap_err().kind,
            RejectKind::Duplicate
        );
    }

    #[test]
    fn a_late_joiner_does_not_wait_for_what_it_missed() {
        let a = AgentId::asv(0);
        let mut i = Intake::new();
        // Joins when 10 samples are out; the latched history brings 8 and 9 only.
        i.admit(a, 8, s(8)).unwrap();
        let w = Watermarks {
            stamp: s(9),
            next: vec![(a, 10)],
        };
        assert_eq!(i.adopt_floor(&w), 9, "0..=7 and 9 given up");
        assert!(i.reaches(&w));
        i.admit(a, 9, s(9)).unwrap();
        // The next state's samples are waited for as usual.
        let w2 = Watermarks {
            stamp: s(11),
            next: vec![(a, 12)],
        };
        assert!(!i.reaches(&w2));
        i.admit(a, 10, s(11)).unwrap();
        assert!(!i.reaches(&w2));
        i.admit(a, 11, s(11)).unwrap();
        assert!(i.reaches(&w2));
        // Something from before it joined still comes in once, not twice.
        i.admit(a, 3, s(3)).unwrap();
        assert_eq!(i.admit(a, 3, s(3)).unwrap_err().kind, RejectKind::Duplicate);
        assert_eq!(i.admit(a, 8, s(8)).unwrap_err().kind, RejectKind::Duplicate);
    }

    #[test]
    fn the_newest_ticked_state_is_pending_until_its_data_is_in() {
        let a = AgentId::asv(0);
        let mut i = Intake::new();
        let w = |t: i64, n: u32| Watermarks {
            stamp: s(t),
            next: vec![(a, n)],
        };
        // The initial state: nothing to wait for, complete at once.
        i.tick(&w(0, 0));
        assert_eq!(i.take_complete(), Some(w(0, 0)));
        assert_eq!(i.take_complete(), None, "taken");
        i.tick(&w(5, 2));
        i.tick(&w(3, 1));
        assert_eq!(
            i.pending(),
            Some(&w(5, 2)),
            "an older tick does not replace a newer"
        );
        i.admit(a, 0, s(5)).unwrap();
        assert_eq!(i.take_complete(), None, "one of two samples");
        i.admit(a, 1, s(5)).unwrap();
        assert_eq!(i.take_complete(), Some(w(5, 2)));
        assert_eq!(
            i.lost(),
            0,
            "a node that saw the start waits for everything"
        );
    }

    #[test]
    fn a_first_tick_with_data_counted_floors_the_intake() {
        let a = AgentId::asv(0);
        let mut i = Intake::new();
        i.tick(&Watermarks {
            stamp: s(40),
            next: vec![(a, 10)],
        });
        assert_eq!(
            i.lost(),
            10,
            "joined late: the 10 before it are not waited for"
        );
        assert!(i.take_complete().is_some());
    }
}
