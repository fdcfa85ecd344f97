//! The time check every node applies to stamped reports before it believes them.
//!
//! A node keeps each vehicle's newest pose and each cell's newest value, so one report stamped
//! far in the future would shadow every real one after it. [`TimeGate`] compares stamps with
//! the newest time the node knows from the fleet (lockstep ticks, `/clock`, or the wall clock)
//! and refuses those further ahead than any action can take. Until the first time reference
//! comes there is nothing to compare with, so reports wait (a bounded number), and are let
//! through in order once it does. [`PoseGate`] is the planners' use of it.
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
    now: Option<Stamp>,
    held: Vec<T>,
}

impl<T> TimeGate<T> {
    /// A gate that lets stamps at most `horizon_s` ahead of the newest known time through.
    pub fn new(horizon_s: f64) -> TimeGate<T> {
        TimeGate {
            horizon_s,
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

    /// What was held, in arrival order, once a time is known (nothing before).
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
    /// known (hold it), `Ok(true)` within the horizon.
    ///
    /// # Errors
    /// [`RejectKind::Future`] beyond the horizon.
    pub fn ready(&self, stamp: Stamp) -> Result<bool, Reject> {
        match self.now {
            Some(now) => check_ahead(stamp, now, self.horizon_s).map(|()| true),
            None => Ok(false),
        }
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

    fn pose(t: f64) -> VehiclePose {
        VehiclePose {
            agent: AgentId::asv(0),
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(1, 1),
            position: Enu { x: 0.0, y: 0.0 },
            yaw: 0.0,
        }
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
