//! The time check every node applies to stamped reports before it believes them.
//!
//! A node keeps each vehicle's newest pose and each cell's newest value, so one report stamped
//! far in the future would shadow every real one after it. [`TimeGate`] compares stamps with
//! the newest time the node knows from the fleet (lockstep ticks, `/clock`, or the wall clock)
//! and refuses those further ahead than any action can take. Until the first time reference
//! comes there is nothing to compare with, so reports wait (a bounded number), and are let
//! through in order once it does. [`PoseGate`] is the planners' use of it.
//!
//! Free running, a report can also reach a node before the `/clock` that covers it: the
//! clock travels on a topic of its own, and at 100× real time the 5 s horizon is 50 ms of
//! delivery skew. A gate made [`TimeGate::waiting`] holds such a report, up to `wait_s` beyond
//! the horizon, until the clock catches up, instead of refusing good data.
use crate::{Reject, RejectKind, Stamp, VehiclePose, MAX_EARLY};

/// Checks that `stamp` is at most `horizon_s` ahead of `newest`, the newest time the node
/// knows.
///
/// # Errors
/// [`RejectKind::Future`] naming both.
pub fn check_ahead(stamp: Stamp, newest: Stamp, horizon_s: f64) -> Result<(), Reject> {
    if stamp.secs_since(newest) > horizon_s {
        Err(Reject::new(
            RejectKind::Future,
            format!("stamp {stamp} is more than {horizon_s} s ahead of {newest}"),
        ))
    } else {
        Ok(())
    }
}

/// The newest time a node knows from the fleet (lockstep ticks, `/clock`, or the wall clock),
/// and the reports that wait for the first one.
///
/// Every node that keeps state from stamped reports checks their stamps here: too far ahead
/// is refused (`check_ahead`), and before any time is known a report is held (at most
/// [`MAX_EARLY`]) instead of being believed unchecked.
#[derive(Clone, Debug)]
pub struct TimeGate<T> {
    horizon_s: f64,
    wait_s: f64,
    now: Option<Stamp>,
    held: Vec<T>,
}

impl<T> TimeGate<T> {
    /// A gate that lets stamps at most `horizon_s` ahead of the newest known time through.
    pub fn new(horizon_s: f64) -> TimeGate<T> {
        TimeGate::waiting(horizon_s, 0.0)
    }

    /// A gate that also holds stamps up to `wait_s` beyond the horizon until the time
    /// catches up with them (free running), refusing only those further ahead.
    pub fn waiting(horizon_s: f64, wait_s: f64) -> TimeGate<T> {
        TimeGate {
            horizon_s,
            wait_s: wait_s.max(0.0),
            now: None,
            held: Vec::new(),
        }
    }

    /// Forgets the time and anything held (a new episode).
    pub fn reset(&mut self) {
        self.now = None;
        self.held.clear();
    }

    /// The newest time known, if any.
    pub fn now(&self) -> Option<Stamp> {
        self.now
    }

    /// The fleet's time moved to `now` (later times only).
    pub fn advance(&mut self, now: Stamp) {
        self.now = Some(self.now.map_or(now, |n| n.max(now)));
    }

    /// What was held, in arrival order, once a time is known (nothing before). A report
    /// still ahead of the time goes back through [`TimeGate::ready`] and is held again.
    pub fn take_held(&mut self) -> Vec<T> {
        if self.now.is_some() {
            std::mem::take(&mut self.held)
        } else {
            Vec::new()
        }
    }

    /// [`TimeGate::advance`], then [`TimeGate::take_held`].
    pub fn time(&mut self, now: Stamp) -> Vec<T> {
        self.advance(now);
        self.take_held()
    }

    /// Whether a report stamped `stamp` can be taken in now: `Ok(false)` while no time is
    /// known, or while it is ahead by less than the horizon and the wait (hold it), `Ok(true)`
    /// within the horizon.
    ///
    /// # Errors
    /// [`RejectKind::Future`] beyond the horizon and the wait.
    pub fn ready(&self, stamp: Stamp) -> Result<bool, Reject> {
        let Some(now) = self.now else {
            return Ok(false);
        };
        if stamp.secs_since(now) <= self.horizon_s {
            return Ok(true);
        }
        check_ahead(stamp, now, self.horizon_s + self.wait_s).map(|()| false)
    }

    /// Holds `report` until a time is known.
    ///
    /// # Errors
    /// [`RejectKind::Overflow`] when [`MAX_EARLY`] are already held.
    pub fn hold(&mut self, report: T) -> Result<(), Reject> {
        if self.held.len() >= MAX_EARLY {
            return Err(Reject::new(
                RejectKind::Overflow,
                format!("{MAX_EARLY} reports already wait for the fleet's time"),
            ));
        }
        self.held.push(report);
        Ok(())
    }

    /// [`TimeGate::hold`], refusing a report that one already held is the `same` as: the
    /// same message twice before the time is known (a repeat, or a restarted node's copy of
    /// it from a publisher's history beside the live one). Refused here, as it arrives, the
    /// repeat is told from the report it came with, not from the clock that released both.
    ///
    /// # Errors
    /// [`RejectKind::Duplicate`] for a report already held; as [`TimeGate::hold`].
    pub fn hold_once(&mut self, report: T, same: impl Fn(&T, &T) -> bool) -> Result<(), Reject> {
        if self.held.iter().any(|h| same(h, &report)) {
            return Err(Reject::new(
                RejectKind::Duplicate,
                "the same report already waits for the fleet's time",
            ));
        }
        self.hold(report)
    }
}

/// The planners' gate: whole pose messages wait, and each pose is checked on its own.
pub type PoseGate = TimeGate<Vec<VehiclePose>>;

impl PoseGate {
    /// Sorts one message's poses: `Ok(Some(poses))` to take in now (those not too far ahead),
    /// with a refusal for each that is; `Ok(None)` when the message is held for want of a
    /// time.
    ///
    /// # Errors
    /// [`RejectKind::Overflow`] when [`MAX_EARLY`] messages are already held.
    pub fn admit(
        &mut self,
        poses: &[VehiclePose],
        refused: &mut Vec<Reject>,
    ) -> Result<Option<Vec<VehiclePose>>, Reject> {
        if self.now.is_none() {
            self.hold(poses.to_vec())?;
            return Ok(None);
        }
        let mut ok = Vec::with_capacity(poses.len());
        for p in poses {
            match self.ready(p.stamp) {
                Ok(_) => ok.push(*p),
                Err(r) => refused.push(Reject::new(
                    r.kind,
                    format!("pose of {}: {}", p.agent, r.reason),
                )),
            }
        }
        Ok(Some(ok))
    }
}

#[cfg(test)]
mod tests {
    use hetpatrol_grid::{Cell, Enu};

    use super::*;
    use crate::AgentId;

    #[test]
    fn a_report_held_twice_is_refused_the_second_time() {
        let mut g: TimeGate<(u32, u32)> = TimeGate::new(5.0);
        let same = |a: &(u32, u32), b: &(u32, u32)| a == b;
        assert!(g.hold_once((0, 1), same).is_ok());
        assert!(g.hold_once((0, 2), same).is_ok());
        assert_eq!(
            g.hold_once((0, 1), same).unwrap_err().kind,
            RejectKind::Duplicate
        );
        g.advance(Stamp::from_secs_f64(1.0));
        assert_eq!(
            g.take_held(),
            vec![(0, 1), (0, 2)],
            "one copy each, in order"
        );
    }

    fn pose(t: f64) -> VehiclePose {
        VehiclePose {
            agent: AgentId::asv(0),
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(1, 1),
            position: Enu { x: 0.0, y: 0.0 },
            yaw: 0.0,
        }
    }

    /// Horizon 5 s, wait 60 s, time 100 s: 104 s is taken in, 110 s waits until the time
    /// reaches 105 s, 170 s is refused (beyond 100 + 5 + 60).
    #[test]
    fn a_waiting_gate_holds_reports_until_the_time_catches_up() {
        let at = Stamp::from_secs_f64;
        let mut g: TimeGate<f64> = TimeGate::waiting(5.0, 60.0);
        g.advance(at(100.0));
        assert_eq!(g.ready(at(104.0)), Ok(true));
        assert_eq!(g.ready(at(110.0)), Ok(false));
        assert_eq!(
            g.ready(at(170.0)).map_err(|r| r.kind),
            Err(RejectKind::Future)
        );
        g.hold(110.0).unwrap();
        g.advance(at(104.0));
        let again = g.take_held();
        assert_eq!(again, vec![110.0]);
        assert_eq!(
            g.ready(at(110.0)),
            Ok(false),
            "still ahead at 104 s: held again"
        );
        g.advance(at(105.0));
        assert_eq!(g.ready(at(110.0)), Ok(true));
        // A fleet at 100× real time whose clock reached this node 1.1 s of wall time late:
        // 111 s ahead is within its wait (3 wall seconds, 300 sim seconds), not at 1×.
        let mut fast: TimeGate<f64> = TimeGate::waiting(5.0, crate::data_wait_s(false, 100.0));
        fast.advance(at(100.0));
        assert_eq!(fast.ready(at(211.0)), Ok(false));
        assert_eq!(
            fast.ready(at(406.0)).map_err(|r| r.kind),
            Err(RejectKind::Future)
        );
        let mut slow: TimeGate<f64> = TimeGate::waiting(5.0, crate::data_wait_s(false, 1.0));
        slow.advance(at(100.0));
        assert_eq!(
            slow.ready(at(211.0)).map_err(|r| r.kind),
            Err(RejectKind::Future)
        );
        assert_eq!(crate::data_wait_s(true, 100.0), 0.0, "lockstep never waits");
        assert_eq!(crate::data_wait_s(false, f64::NAN), 60.0);
        // Without a wait, the same report is refused at once.
        let mut strict: TimeGate<f64> = TimeGate::new(5.0);
        strict.advance(at(100.0));
        assert_eq!(
            strict.ready(at(110.0)).map_err(|r| r.kind),
            Err(RejectKind::Future)
        );
    }

    #[test]
    fn poses_wait_for_a_time_then_far_future_ones_are_refused() {
        let mut g = PoseGate::new(100.0);
        let mut refused = Vec::new();
        assert_eq!(g.admit(&[pose(1e9)], &mut refused).ok(), Some(None), "held");
        assert_eq!(g.admit(&[pose(5.0)], &mut refused).ok(), Some(None), "held");
        let held = g.time(Stamp::from_secs_f64(10.0));
        assert_eq!(
            held,
            vec![vec![pose(1e9)], vec![pose(5.0)]],
            "in arrival order"
        );
        // Released, they go through the same check.
        let first = g.admit(&held[0], &mut refused).ok().flatten();
        assert_eq!(first, Some(vec![]));
        assert_eq!(refused.len(), 1);
        assert_eq!(refused[0].kind, RejectKind::Future);
        // 100 s ahead is fine, 100.001 s is not.
        refused.clear();
        let ok = g
            .admit(&[pose(110.0), pose(110.001)], &mut refused)
            .ok()
            .flatten();
        assert_eq!(ok, Some(vec![pose(110.0)]));
        assert_eq!(refused.len(), 1);
        // Time never goes back.
        g.time(Stamp::from_secs_f64(3.0));
        assert_eq!(g.now(), Some(Stamp::from_secs_f64(10.0)));
    }

    #[test]
    fn held_messages_are_bounded() {
        let mut g = PoseGate::new(1.0);
        let mut refused = Vec::new();
        for _ in 0..MAX_EARLY {
            assert!(g.admit(&[pose(0.0)], &mut refused).is_ok());
        }
        let e = g.admit(&[pose(0.0)], &mut refused).expect_err("full");
        assert_eq!(e.kind, RejectKind::Overflow);
    }
}
