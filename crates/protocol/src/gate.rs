//! The time check every node applies to vehicle poses before it believes them.
//!
//! A node keeps each vehicle's newest pose, so one pose stamped far in the future would
//! shadow every real pose after it. [`PoseGate`] compares stamps with the newest time the
//! node knows from the fleet (lockstep ticks, `/clock`, or the wall clock) and refuses those
//! further ahead than any action can take. Until the first time reference comes there is
//! nothing to compare with, so poses wait (a bounded number of messages), and are let through
//! in order once it does.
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

/// Reports a node holds while it has no time reference yet, in arrival order, at most
/// [`MAX_EARLY`].
#[derive(Clone, Debug)]
pub struct Early<T> {
    held: Vec<T>,
}

impl<T> Default for Early<T> {
    fn default() -> Self {
        Early { held: Vec::new() }
    }
}

impl<T> Early<T> {
    /// Holds `report`.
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

    /// Everything held, in arrival order; nothing is held after.
    pub fn take(&mut self) -> Vec<T> {
        std::mem::take(&mut self.held)
    }

    /// Drops everything held.
    pub fn clear(&mut self) {
        self.held.clear();
    }
}

/// Poses checked against the fleet's time.
#[derive(Clone, Debug)]
pub struct PoseGate {
    horizon_s: f64,
    now: Option<Stamp>,
    held: Early<Vec<VehiclePose>>,
}

impl PoseGate {
    /// A gate that lets poses at most `horizon_s` ahead of the newest known time through.
    pub fn new(horizon_s: f64) -> PoseGate {
        PoseGate {
            horizon_s,
            now: None,
            held: Early::default(),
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

    /// The fleet's time moved to `now` (later times only). Returns the messages held while
    /// no time was known, in arrival order, to take in now.
    pub fn time(&mut self, now: Stamp) -> Vec<Vec<VehiclePose>> {
        self.now = Some(self.now.map_or(now, |n| n.max(now)));
        self.held.take()
    }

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
        let Some(now) = self.now else {
            self.held.hold(poses.to_vec())?;
            return Ok(None);
        };
        let mut ok = Vec::with_capacity(poses.len());
        for p in poses {
            match check_ahead(p.stamp, now, self.horizon_s) {
                Ok(()) => ok.push(*p),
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
