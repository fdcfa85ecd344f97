//! The guided fleet's consensus: vehicles that decide in the same state plan one after the
//! other, "optimists first", each seeing the paths of those before it as already visited.
//!
//! Every ASV node runs the same consensus from the same state (one TF message, the same
//! estimate and idleness maps) and keeps its own part, so the fleet agrees without another
//! round of messages, and two vehicles never target one cell.
use std::collections::BTreeMap;

use hetpatrol_grid::Cell;
use hetpatrol_protocol::AgentId;

use crate::{Claimed, Plan, Scene};

/// A planner of one vehicle's path against the cells others claimed, that can take part in
/// the fleet's consensus.
pub trait PathPlanner {
    /// The path from `from`, with `claimed` cells already reset by others and `blocked`
    /// cells (the other vehicles and their goals) out of reach of the first move; `None` when
    /// no first move can be made.
    fn plan_path(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan>;

    /// How much the vehicle at `from` expects on its own: the consensus order, highest first.
    fn optimism(&self, scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> f64;

    /// The consensus plan of the `due` vehicles of `fleet` (every ASV's cell): in order of
    /// [`PathPlanner::optimism`], highest first (equal ones in vehicle order, so every planner
    /// agrees), each seeing the earlier paths as claimed and the earlier goals as blocked,
    /// besides the other vehicles' cells and the `taken` goals of vehicles not deciding now.
    /// A vehicle that cannot move holds (its plan's goal is its own cell, score 0).
    fn consensus(
        &self,
        scene: &Scene<'_>,
        fleet: &BTreeMap<AgentId, Cell>,
        due: &[AgentId],
        taken: &[Cell],
    ) -> BTreeMap<AgentId, Plan> {
        let blocked_for = |a: AgentId, extra: &[Cell]| -> Vec<Cell> {
            fleet
                .iter()
                .filter(|&(&b, _)| b != a)
                .map(|(_, &c)| c)
                .chain(taken.iter().copied())
                .chain(extra.iter().copied())
                .collect()
        };
        let mut order: Vec<(f64, AgentId)> = due
            .iter()
            .filter_map(|&a| {
                let from = *fleet.get(&a)?;
                Some((self.optimism(scene, from, &blocked_for(a, &[])), a))
            })
            .collect();
        order.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let mut claimed = Claimed::new(scene.idleness.len());
        let mut goals = Vec::new();
        let mut plans = BTreeMap::new();
        for (_, a) in order {
            let Some(&from) = fleet.get(&a) else {
                continue;
            };
            let plan = self
                .plan_path(scene, from, &claimed, &blocked_for(a, &goals))
                .unwrap_or(Plan {
                    goal: from,
                    score: 0.0,
                    ends: Vec::new(),
                    decision: None,
                });
            claimed.add(scene, &plan);
            goals.push(plan.goal);
            plans.insert(a, plan);
        }
        plans
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ddqn::HEADINGS;
    use crate::testing::{open, scene};
    use crate::{ActionValues, Ddqn, Greedy, GuidedPlanner, Mcts, Observation};
    use hetpatrol_grid::Disk;
    use proptest::prelude::*;

    /// Values scrambled from what is seen: any network's, as far as safety goes.
    struct Scrambled(u64);
    impl ActionValues for Scrambled {
        fn values(&self, o: &Observation) -> Option<[f32; HEADINGS]> {
            let mut h = o.fingerprint() ^ self.0;
            Some(std::array::from_fn(|_| {
                h = h.wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(17);
                (h >> 40) as f32
            }))
        }
    }

    proptest! {
        /// Every guided planner's consensus on random maps and fleets: as many plans as
        /// vehicles, goals on water, distinct, never another vehicle's cell, and the same
        /// plans when run again (every node must compute the same consensus).
        #[test]
        fn consensus_goals_are_water_distinct_free_and_reproducible(
            seed in 0u64..500,
            n in 1usize..6,
        ) {
            use rand::{Rng, SeedableRng};
            let map = open(10);
            let disk = Disk::new(2.0).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let cells = map.rows() * map.cols();
            let importance: Vec<f32> = (0..cells).map(|_| rng.gen_range(0.0..1.0)).collect();
            let idleness: Vec<f32> = (0..cells).map(|_| rng.gen_range(0.0..1.0)).collect();
            let s = scene(&map, &importance, &idleness, &disk);
            let mut fleet = BTreeMap::new();
            while fleet.len() < n {
                let c = Cell::new(rng.gen_range(0..10), rng.gen_range(0..10));
                if !fleet.values().any(|&o| o == c) {
                    fleet.insert(AgentId::asv(fleet.len() as u32), c);
                }
            }
            let due: Vec<AgentId> = fleet.keys().copied().collect();
            for planner in [
                GuidedPlanner::Greedy(Greedy::new(2)),
                GuidedPlanner::Mcts(Mcts::new(12, 30)),
                GuidedPlanner::Ddqn(Ddqn::new(std::sync::Arc::new(Scrambled(seed)))),
            ] {
                let plans = planner.consensus(&s, &fleet, &due, &[]);
                prop_assert_eq!(&plans, &planner.consensus(&s, &fleet, &due, &[]));
                prop_assert_eq!(plans.len(), n);
                let mut goals: Vec<Cell> = plans.values().map(|p| p.goal).collect();
                for (a, p) in &plans {
                    prop_assert!(map.is_water(p.goal));
                    for (b, &c) in &fleet {
                        if b != a {
                            prop_assert_ne!(p.goal, c, "{:?} targets another vehicle's cell", planner);
                        }
                    }
                }
                goals.sort();
                goals.dedup();
                prop_assert_eq!(goals.len(), n, "{:?}: two vehicles target one cell", planner);
            }
        }
    }
}
