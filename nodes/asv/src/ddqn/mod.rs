//! The learned ASV planner: a dueling double DQN's action values over egocentric windows,
//! in the same consensus as the other guided planners.
//!
//! The network is not part of this core: it comes in as [`ActionValues`], so the core stays
//! free of libtorch and of I/O. With the `ddqn` feature, [`network`] holds the tch network,
//! its weights file and the cache of its outputs; `hetpatrol train-planner` trains it.
//!
//! A decision ([`Ddqn::plan_path`]):
//!
//! 1. observe the state from the vehicle ([`observe`]): cells the vehicles before it in the
//!    consensus claimed read as visited, their goals as vehicles;
//! 2. mask the headings ([`allowed`]): safe (water, not into a vehicle or a goal) and not
//!    back where the vehicle came from;
//! 3. take the allowed heading of highest value. Its move's end is the goal, and the disk
//!    there is what the vehicle claims.
//!
//! "Optimists first" orders the fleet by the best allowed value alone.
use std::fmt;
use std::sync::Arc;

use hetpatrol_grid::{Cell, Heading};

use crate::walk::move_end;
use crate::{Claimed, PathPlanner, Plan, Scene};

#[cfg(feature = "ddqn")]
pub mod network;
mod observation;

pub use observation::{
    allowed, observe, Observation, Tracks, CHANNELS, FAR, HEADINGS, LAYERS, WINDOW,
};

/// A learned action-value function: the network a planner asks, or the trainer's exploring
/// stand-in for it.
pub trait ActionValues: Send + Sync {
    /// The value of each heading ([`Heading::ALL`] order) in `observation`; `None` when the
    /// values cannot be had (the vehicle then holds).
    fn values(&self, observation: &Observation) -> Option<[f32; HEADINGS]>;
}

/// Why a decision was made: what the network saw, could choose and chose.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// What it saw.
    pub observation: Observation,
    /// The headings it could take.
    pub allowed: [bool; HEADINGS],
    /// The heading taken, an index into [`Heading::ALL`].
    pub action: u8,
    /// The values it was given.
    pub values: [f32; HEADINGS],
}

/// The learned planner.
#[derive(Clone)]
pub struct Ddqn {
    values: Arc<dyn ActionValues>,
}

impl fmt::Debug for Ddqn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ddqn").finish_non_exhaustive()
    }
}

/// Two planners are equal when they ask the same values.
impl PartialEq for Ddqn {
    fn eq(&self, other: &Ddqn) -> bool {
        Arc::ptr_eq(&self.values, &other.values)
    }
}

impl Ddqn {
    /// A planner asking `values`.
    pub fn new(values: Arc<dyn ActionValues>) -> Ddqn {
        Ddqn { values }
    }

    /// The decision at `from`, `None` when no heading is allowed or the values are missing.
    pub fn decide(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Decision> {
        let allowed = allowed(scene, from, blocked);
        if !allowed.contains(&true) {
            return None;
        }
        let observation = observe(scene, from, claimed, blocked);
        let values = self.values.values(&observation)?;
        let action = best(&values, &allowed)?;
        Some(Decision {
            observation,
            allowed,
            action,
            values,
        })
    }
}

/// The allowed action of highest finite value; ties go to the first in [`Heading::ALL`].
pub fn best(values: &[f32; HEADINGS], allowed: &[bool; HEADINGS]) -> Option<u8> {
    let mut top: Option<(u8, f32)> = None;
    for (k, (&v, &a)) in values.iter().zip(allowed).enumerate() {
        if a && v.is_finite() && top.is_none_or(|(_, t)| v > t) {
            top = Some((k as u8, v));
        }
    }
    top.map(|(k, _)| k)
}

impl PathPlanner for Ddqn {
    fn plan_path(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        let d = self.decide(scene, from, claimed, blocked)?;
        let h = Heading::ALL[usize::from(d.action)];
        let goal = move_end(scene.map, from, h, scene.movement_length, blocked)?;
        Some(Plan {
            goal,
            score: f64::from(d.values[usize::from(d.action)]),
            ends: vec![goal],
            decision: Some(Box::new(d)),
        })
    }

    /// The best allowed value alone.
    fn optimism(&self, scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> f64 {
        let nobody = Claimed::new(scene.idleness.len());
        self.decide(scene, from, &nobody, blocked)
            .map_or(f64::NEG_INFINITY, |d| {
                f64::from(d.values[usize::from(d.action)])
            })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::testing::{open, scene};
    use hetpatrol_grid::Disk;
    use hetpatrol_protocol::AgentId;
    use std::collections::BTreeMap;

    /// Values that prefer heading `k`, whatever is seen.
    struct Prefers(usize);
    impl ActionValues for Prefers {
        fn values(&self, _: &Observation) -> Option<[f32; HEADINGS]> {
            let mut v = [0.0; HEADINGS];
            v[self.0] = 1.0;
            Some(v)
        }
    }

    /// Values that prefer the heading towards the most idle near pixel in the window.
    struct Idlest;
    impl ActionValues for Idlest {
        fn values(&self, o: &Observation) -> Option<[f32; HEADINGS]> {
            let plane = WINDOW * WINDOW;
            let mut v = [0.0; HEADINGS];
            for (k, h) in Heading::ALL.into_iter().enumerate() {
                let (dr, dc) = h.delta();
                let p = ((16 + 2 * dr) as usize) * WINDOW + (16 + 2 * dc) as usize;
                v[k] = o.0[plane + p];
            }
            Some(v)
        }
    }

    #[test]
    fn the_best_allowed_value_wins_and_nan_is_never_chosen() {
        let v = [0.5, f32::NAN, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0];
        let a = [true, true, true, false, true, true, true, true];
        assert_eq!(best(&v, &a), Some(2));
        assert_eq!(best(&[f32::NAN; 8], &[true; 8]), None);
        assert_eq!(best(&v, &[false; 8]), None);
    }

    #[test]
    fn a_masked_favourite_gives_way_and_the_goal_is_its_moves_end() {
        // Heading 2 (east) preferred; at the east shore it is masked and the next best,
        // heading 0 (all values equal there), is taken.
        let map = open(10);
        let disk = Disk::new(1.0).unwrap();
        let (importance, idleness) = (vec![0.0f32; 100], vec![1.0f32; 100]);
        let s = scene(&map, &importance, &idleness, &disk);
        let east = Heading::ALL
            .iter()
            .position(|h| h.delta() == (0, 1))
            .unwrap();
        let p = Ddqn::new(Arc::new(Prefers(east)));
        let plan = p
            .plan_path(&s, Cell::new(5, 5), &Claimed::new(100), &[])
            .unwrap();
        assert_eq!(plan.goal, Cell::new(5, 7));
        assert_eq!(plan.decision.as_ref().unwrap().action as usize, east);
        let plan = p
            .plan_path(&s, Cell::new(5, 9), &Claimed::new(100), &[])
            .unwrap();
        assert_ne!(plan.decision.as_ref().unwrap().action as usize, east);
        assert!(map.is_water(plan.goal));
    }

    #[test]
    fn later_vehicles_see_what_earlier_ones_claimed() {
        // Idle water only at (3, 6) and (3, 7). asv_0 at (5, 4) reaches (3, 6) going
        // north-east; asv_1 at (5, 9) reaches (3, 7) going north-west. Both expect 1 alone,
        // so asv_0 decides first and claims its radius-1 disk around (3, 6), which holds
        // (3, 7): asv_1 then sees no idle water and does not go there.
        let map = open(11);
        let disk = Disk::new(1.0).unwrap();
        let importance = vec![0.0f32; 121];
        let mut idleness = vec![0.0f32; 121];
        idleness[3 * 11 + 6] = 1.0;
        idleness[3 * 11 + 7] = 1.0;
        let s = scene(&map, &importance, &idleness, &disk);
        let fleet: BTreeMap<AgentId, Cell> = [
            (AgentId::asv(0), Cell::new(5, 4)),
            (AgentId::asv(1), Cell::new(5, 9)),
        ]
        .into();
        let p = Ddqn::new(Arc::new(Idlest));
        let alone = p
            .plan_path(&s, Cell::new(5, 9), &Claimed::new(121), &[Cell::new(5, 4)])
            .unwrap();
        assert_eq!(alone.goal, Cell::new(3, 7));
        let plans = p.consensus(&s, &fleet, &[AgentId::asv(0), AgentId::asv(1)], &[]);
        let (g0, g1) = (plans[&AgentId::asv(0)].goal, plans[&AgentId::asv(1)].goal);
        assert_eq!(g0, Cell::new(3, 6));
        assert_ne!(g1, Cell::new(3, 7), "asv_1 follows into asv_0's claim");
    }
}
