//! The time check every node applies to vehicle poses before it believes them.
//!
//! A node keeps each vehicle's newest pose, so one pose stamped far in the future would
//! shadow every real pose after it. [`PoseGate`] compares stamps with the newest time the
//! node knows from the fleet (lockstep ticks, `/clock`, or the wall clock) and refuses those
//! further ahead than any action can take. Until the first time reference comes there is
//! nothing to compare with, so poses wait (a bounded number of messages), and are let through
//! in order once it does.
use crate::{Reject, RejectKind, Stamp, VehiclePose, MAX_EARLY};

/// Poses checked against the fleet's time.
#[derive(Clone, Debug)]
pub struct PoseGate {
    horizon_s: f64,
    now: Option<Stamp>,
    held: Vec<Vec<VehiclePose>>,
}

impl PoseGate {
    /// A gate that lets poses at most `horizon_s` ahead of the newest known time through.
    pub fn new(horizon_s: f64) -> PoseGate {
        PoseGate {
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

    /// The fleet's time moved to `now` (later times only). Returns the messages held while
    /// no time was known, in arrival order, to take in now.
    pub fn time(&mut self, now: Stamp) -> Vec<Vec<VehiclePose>> {
        self.now = Some(self.now.map_or(now, |n| n.max(now)));
        std::mem::take(&mut self.held)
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
            if self.held.len() >= MAX_EARLY {
                return Err(Reject::new(
                    RejectKind::Overflow,
                    format!("{MAX_EARLY} pose messages already wait for the fleet's time"),
                ));
            }
            self.held.push(poses.to_vec());
            return Ok(None);
        };
        let mut ok = Vec::with_capacity(poses.len());
        for p in poses {
            if p.stamp.secs_since(now) > self.horizon_s {
                refused.push(Reject::new(
                    RejectKind::Future,
                    format!(
                        "pose of {} stamped {} is more than {} s ahead of {now}",
                        p.agent, p.stamp, self.horizon_s
                    ),
                ));
            } else {
                ok.push(*p);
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
