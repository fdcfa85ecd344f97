//! The part of every planner node that is about its vehicle, not its plan: where the vehicle
//! is, when it is due for a new goal, the claim and its heartbeat, and a bridged
//! autopilot's fixes.
//!
//! A vehicle is due when it has no goal yet; when its pose is in the goal cell and the
//! action's expected time has passed since the goal was set; or when `timeout_factor` times
//! that time has passed (blocked, or slower than planned). In lockstep the factor is 1: a
//! simulated action always takes exactly its time, so the planner decides at every action's
//! end, as the thesis's fleet does.
use hetpatrol_grid::{Georeference, LatLon};
use hetpatrol_params::Invalid;

use crate::{AgentId, Claim, Goal, Reject, RejectKind, Stamp, VehiclePose};

/// Stamps are whole nanoseconds: due times allow for the rounding of both ends.
const DUE_TOLERANCE_S: f64 = 1e-6;

/// A vehicle as its planner sees it.
#[derive(Clone, Debug)]
pub struct Helm {
    agent: AgentId,
    timeout_factor: f64,
    heartbeat_s: f64,
    own: Option<VehiclePose>,
    goal: Option<(Goal, f64)>,
    claim: Option<Claim>,
    last_heartbeat: f64,
    wall: f64,
}

impl Helm {
    /// The helm of `agent`: `timeout_factor` is 1 in lockstep.
    pub fn new(agent: AgentId, timeout_factor: f64, heartbeat_s: f64) -> Helm {
        Helm {
            agent,
            timeout_factor,
            heartbeat_s,
            own: None,
            goal: None,
            claim: None,
            last_heartbeat: f64::NEG_INFINITY,
            wall: 0.0,
        }
    }

    /// Checks a planner's `heartbeat_s` and `goal_timeout_factor` parameters.
    ///
    /// # Errors
    /// The parameter at fault.
    pub fn check_params(heartbeat_s: f64, goal_timeout_factor: f64) -> Result<(), Invalid> {
        if !heartbeat_s.is_finite() || heartbeat_s <= 0.0 {
            return Err(Invalid::new(
                "heartbeat_s",
                heartbeat_s,
                "must be a positive number of seconds",
            ));
        }
        if !goal_timeout_factor.is_finite() || goal_timeout_factor < 1.0 {
            return Err(Invalid::new(
                "goal_timeout_factor",
                goal_timeout_factor,
                "must be at least 1",
            ));
        }
        Ok(())
    }

    /// Forgets the vehicle's state (a new episode).
    pub fn reset(&mut self) {
        self.own = None;
        self.goal = None;
        self.claim = None;
    }

    /// The vehicle.
    pub fn agent(&self) -> AgentId {
        self.agent
    }

    /// Its last pose.
    pub fn pose(&self) -> Option<VehiclePose> {
        self.own
    }

    /// Its current goal.
    pub fn goal(&self) -> Option<Goal> {
        self.goal.map(|g| g.0)
    }

    /// Takes the vehicle's pose `p`; returns whether the vehicle is now due for a new goal.
    /// An older pose than the last one is ignored (not due).
    pub fn pose_in(&mut self, p: VehiclePose) -> bool {
        if self.own.is_some_and(|o| p.stamp < o.stamp) {
            return false;
        }
        self.own = Some(p);
        let Some((g, expected)) = self.goal else {
            return true;
        };
        if p.stamp <= g.stamp {
            return false;
        }
        let elapsed = p.stamp.secs_since(g.stamp);
        (p.cell == g.cell && elapsed >= expected - DUE_TOLERANCE_S)
            || elapsed >= expected * self.timeout_factor - DUE_TOLERANCE_S
    }

    /// Records a decision for the last pose: the goal `cell`, expected to take `expected_s`,
    /// promising `score`. Returns the goal and its claim, to publish.
    pub fn decide(
        &mut self,
        cell: hetpatrol_grid::Cell,
        expected_s: f64,
        score: f64,
    ) -> (Goal, Claim) {
        let stamp = self.own.map_or(Stamp::ZERO, |p| p.stamp);
        let goal = Goal {
            agent: self.agent,
            stamp,
            cell,
        };
        let claim = Claim {
            agent: self.agent,
            stamp,
            cell,
            score,
        };
        self.goal = Some((goal, expected_s));
        self.claim = Some(claim);
        self.last_heartbeat = self.wall;
        (goal, claim)
    }

    /// The wall clock moved on (seconds since start): the last claim to re-send, when a
    /// heartbeat is due. Nothing before the first decision.
    pub fn wall(&mut self, t: f64) -> Option<Claim> {
        self.wall = self.wall.max(t);
        let c = self.claim?;
        if self.wall - self.last_heartbeat >= self.heartbeat_s {
            self.last_heartbeat = self.wall;
            Some(c)
        } else {
            None
        }
    }

    /// A bridged autopilot's fix as the vehicle's pose, heading from the last pose when it
    /// moved more than half a metre.
    ///
    /// # Errors
    /// [`RejectKind::NoFix`] for an invalid position, [`RejectKind::OffMap`] off the grid.
    pub fn fix(
        &self,
        georef: &Georeference,
        stamp: Stamp,
        at: LatLon,
    ) -> Result<VehiclePose, Reject> {
        if !at.is_valid() {
            return Err(Reject::new(
                RejectKind::NoFix,
                format!("fix of {} at {at:?} is no position", self.agent),
            ));
        }
        let position = georef.latlon_to_enu(at);
        let cell = georef.enu_to_cell(position).ok_or_else(|| {
            Reject::new(
                RejectKind::OffMap,
                format!(
                    "fix of {} at {:.6}, {:.6} is off the map",
                    self.agent, at.lat, at.lon
                ),
            )
        })?;
        let yaw = self.own.map_or(0.0, |o| {
            let (dx, dy) = (position.x - o.position.x, position.y - o.position.y);
            if dx.hypot(dy) > 0.5 {
                dy.atan2(dx)
            } else {
                o.yaw
            }
        });
        Ok(VehiclePose {
            agent: self.agent,
            stamp,
            cell,
            position,
            yaw,
        })
    }
}

#[cfg(test)]
mod tests {
    use hetpatrol_grid::{Cell, Enu};

    use super::*;

    fn pose(t: f64, r: i32, c: i32) -> VehiclePose {
        VehiclePose {
            agent: AgentId::asv(0),
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(r, c),
            position: Enu { x: 0.0, y: 0.0 },
            yaw: 0.0,
        }
    }

    #[test]
    fn due_without_a_goal_at_the_goal_after_its_time_or_after_the_timeout() {
        let mut h = Helm::new(AgentId::asv(0), 3.0, 1.0);
        assert!(h.pose_in(pose(0.0, 1, 1)), "no goal yet");
        let (g, c) = h.decide(Cell::new(1, 3), 10.0, 2.5);
        assert_eq!((g.stamp, g.cell), (Stamp::ZERO, Cell::new(1, 3)));
        assert_eq!(c.score, 2.5);
        assert!(!h.pose_in(pose(4.0, 1, 2)), "on its way");
        assert!(
            !h.pose_in(pose(8.0, 1, 3)),
            "there early: the move is not over"
        );
        assert!(
            h.pose_in(pose(10.0, 1, 3)),
            "there, and the move's time is up"
        );
        h.decide(Cell::new(5, 5), 10.0, 0.0);
        assert!(!h.pose_in(pose(25.0, 2, 3)), "late, but not 3 times late");
        assert!(
            h.pose_in(pose(40.0, 2, 3)),
            "3 times the expected time: give up"
        );
        assert!(
            !h.pose_in(pose(30.0, 2, 3)),
            "an older pose changes nothing"
        );
    }

    #[test]
    fn the_claim_is_the_heartbeat() {
        let mut h = Helm::new(AgentId::asv(0), 1.0, 1.0);
        assert_eq!(h.wall(5.0), None, "nothing to repeat before a decision");
        h.pose_in(pose(0.0, 1, 1));
        h.wall(6.0);
        h.decide(Cell::new(1, 2), 10.0, 0.0);
        assert_eq!(h.wall(6.5), None);
        assert!(h.wall(7.0).is_some(), "a second after the decision");
        assert_eq!(h.wall(7.5), None);
    }
}
