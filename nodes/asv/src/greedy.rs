//! The reward-greedy ASV planner with look-ahead, and the scene and plan types every guided
//! ASV planner shares.
//!
//! # Score
//!
//! A path is `horizon` moves of `movement_length` mini-moves each, one heading per move; all
//! `8^horizon` are scored. Each move ends in a cell `e_k` and is scored as the coordinator
//! pays it (thesis eq. 4, computed in `walk.rs`):
//! `Σ_{v ∈ disk(e_k)} w_k(v)·(ω̂(v) + λ)`, where `w_k` is the ASV idleness aged along the path:
//! every move adds τ (capped at 1) before paying, and the disk of every move's end drops to 0
//! after paying. A path's score is the sum over its moves; the vehicle's goal is the end of the
//! best path's first move. Cells that other vehicles claimed for their own move `j` count as
//! reset at move `j` (so they pay only what they age back afterwards): two vehicles never get
//! paid twice for one cell, which is what the redundancy `ρ_A` of eq. 4 shares out.
//!
//! A first move's mini-moves stop at land (the ASV stays at its last water cell, as the world
//! moves it); a move whose first mini-move is land or another ASV is not a move. The end of a
//! first move is never another vehicle's cell or goal.
//!
//! # Consensus
//!
//! In the fleet's consensus ([`PathPlanner::consensus`]) the greedy vehicles are ordered by
//! their best score alone, "optimists first".
use hetpatrol_grid::{Cell, Disk, GridMap, Heading};

use crate::walk::Walk;
use crate::{Decision, PathPlanner, Tracks};

/// What a plan is scored against: one state of the fleet.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a> {
    /// The map.
    pub map: &'a GridMap,
    /// The importance estimate ω̂, row-major.
    pub importance: &'a [f32],
    /// The ASV idleness `w_A` of the state, row-major.
    pub idleness: &'a [f32],
    /// The ASV influence disk.
    pub disk: &'a Disk,
    /// Idleness added per move (the forgetting factor τ).
    pub tau: f32,
    /// `min_information_importance` λ.
    pub lambda: f64,
    /// Mini-moves per move.
    pub movement_length: u32,
    /// The vehicles' last move ends, for the learned planner (the others do not read it).
    pub tracks: Option<&'a Tracks>,
}

/// A chosen path.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The end of the first move: the vehicle's goal.
    pub goal: Cell,
    /// The path's score (sum of the moves' eq. 4 rewards).
    pub score: f64,
    /// The end cell of every move of the path.
    pub ends: Vec<Cell>,
    /// What the learned planner saw and chose (the other planners leave it empty).
    pub decision: Option<Box<Decision>>,
}

/// The reward-greedy planner: exhaustive over the `8^horizon` heading sequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Greedy {
    horizon: u32,
}

/// Cells claimed by vehicles that planned earlier: the move (1-based) at which each is reset,
/// 0 where nobody claimed it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Claimed(Vec<u8>);

impl Claimed {
    /// Nothing claimed on a map of `cells` cells.
    pub fn new(cells: usize) -> Claimed {
        Claimed(vec![0; cells])
    }

    /// The move at which `index` is reset by someone else (0: never).
    pub fn at(&self, index: usize) -> u8 {
        self.0.get(index).copied().unwrap_or(0)
    }

    /// Claims every disk cell of `plan`'s moves.
    pub fn add(&mut self, scene: &Scene<'_>, plan: &Plan) {
        for (k, &e) in plan.ends.iter().enumerate() {
            let step = u8::try_from(k + 1).unwrap_or(u8::MAX);
            for i in scene.disk.water_indices(scene.map, e) {
                if let Some(s) = self.0.get_mut(i) {
                    if *s == 0 || step < *s {
                        *s = step;
                    }
                }
            }
        }
    }
}

struct Search<'s, 'a> {
    walk: Walk<'s, 'a>,
    horizon: u32,
    /// Move ends of the current path.
    ends: Vec<Cell>,
    best: Option<Plan>,
}

impl Search<'_, '_> {
    fn descend(&mut self, from: Cell, k: u8, score: f64, first_blocked: &[Cell]) {
        let mut moved = false;
        if u32::from(k) <= self.horizon {
            for h in Heading::ALL {
                let Some(end) = self.walk.step(from, h, k, first_blocked) else {
                    continue;
                };
                moved = true;
                let r = self.walk.reward(end, k);
                let mark = self.walk.mark();
                self.walk.visit(end, k);
                self.ends.push(end);
                self.descend(end, k + 1, score + r, first_blocked);
                self.ends.pop();
                self.walk.rewind_to(mark);
            }
        }
        if !moved && !self.ends.is_empty() {
            // The path ends here (horizon reached, or nowhere to go).
            if self.best.as_ref().is_none_or(|b| score > b.score) {
                self.best = Some(Plan {
                    goal: self.ends[0],
                    score,
                    ends: self.ends.clone(),
                    decision: None,
                });
            }
        }
    }
}

impl Greedy {
    /// A planner looking `horizon` moves ahead (at least 1).
    pub fn new(horizon: u32) -> Greedy {
        Greedy {
            horizon: horizon.max(1),
        }
    }

    /// Moves looked ahead.
    pub fn horizon(&self) -> u32 {
        self.horizon
    }

    /// The best path from `from`, with `claimed` cells already reset by others and `blocked`
    /// cells (the other vehicles and their goals) out of reach of the first move; `None` when
    /// no first move can be made (hold). Ties go to the first heading in [`Heading::ALL`]
    /// order.
    pub fn plan(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        let mut s = Search {
            walk: Walk::new(scene, claimed),
            horizon: self.horizon,
            ends: Vec::new(),
            best: None,
        };
        s.descend(from, 1, 0.0, blocked);
        s.best
    }
}

/// The greedy fleet orders its vehicles by their best score alone.
impl PathPlanner for Greedy {
    fn plan_path(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        self.plan(scene, from, claimed, blocked)
    }

    /// The best score alone.
    fn optimism(&self, scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> f64 {
        let nobody = Claimed::new(scene.idleness.len());
        self.plan(scene, from, &nobody, blocked)
            .map_or(0.0, |p| p.score)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::testing::{boxed_in, channel, scene};
    use hetpatrol_protocol::AgentId;
    use std::collections::BTreeMap;

    #[test]
    fn one_move_score_is_eq4_by_hand() {
        // A 1×7 channel; the ASV at column 0, disk radius 1 (the cell and its 4 neighbours,
        // only the row's cells are water). Moving east two mini-moves ends at column 2:
        // disk {1, 2, 3}. Idleness 0.5 everywhere, aged by τ = 0.01 before paying: 0.51.
        // ω̂ = [0, 0.2, 0.4, 0.6, 0, 0, 0], λ = 1:
        // r = 0.51·1.2 + 0.51·1.4 + 0.51·1.6 = 0.51 · 4.2 = 2.142.
        let (map, disk, importance, idleness) = channel();
        let s = scene(&map, &importance, &idleness, &disk);
        let p = Greedy::new(1)
            .plan(&s, Cell::new(0, 0), &Claimed::new(7), &[])
            .unwrap();
        assert_eq!(p.goal, Cell::new(0, 2));
        assert!((p.score - 2.142).abs() < 1e-6, "{}", p.score);
    }

    #[test]
    fn two_moves_age_and_reset_along_the_path() {
        // The same channel, horizon 2. East then east again: move 1 pays 2.142 (above); move 2
        // ends at column 4, disk {3, 4, 5}: cell 3 was reset by move 1 and aged once (0.01),
        // cells 4 and 5 aged twice (0.52): 0.01·1.6 + 0.52·1.0 + 0.52·1.0 = 1.056.
        // East then west (back to column 0, disk {0, 1}): 0.01·1.0 + 0.01·1.2 = 0.022.
        let (map, disk, importance, idleness) = channel();
        let s = scene(&map, &importance, &idleness, &disk);
        let p = Greedy::new(2)
            .plan(&s, Cell::new(0, 0), &Claimed::new(7), &[])
            .unwrap();
        assert_eq!(p.ends, vec![Cell::new(0, 2), Cell::new(0, 4)]);
        assert!((p.score - (2.142 + 1.056)).abs() < 1e-6, "{}", p.score);
    }

    #[test]
    fn claimed_cells_pay_only_what_they_aged_back() {
        let map = GridMap::from_text("1 1 1 1 1 1 1\n").unwrap();
        let disk = Disk::new(1.0).unwrap();
        let importance = [0.0; 7];
        let idleness = [1.0f32; 7];
        let s = scene(&map, &importance, &idleness, &disk);
        let mut claimed = Claimed::new(7);
        // Someone else resets columns 1..=3 at move 1.
        claimed.add(
            &s,
            &Plan {
                goal: Cell::new(0, 2),
                score: 0.0,
                ends: vec![Cell::new(0, 2)],
                decision: None,
            },
        );
        // From column 3 the planner goes east (fresh cells), not west into the claim.
        let p = Greedy::new(1)
            .plan(&s, Cell::new(0, 3), &claimed, &[])
            .unwrap();
        assert_eq!(p.goal, Cell::new(0, 5));
        // Disk {4, 5, 6}: 1.0 each (capped), λ = 1.
        assert!((p.score - 3.0).abs() < 1e-9);
    }

    #[test]
    fn land_and_other_vehicles_stop_the_first_move() {
        let (map, disk, others) = boxed_in();
        let s = scene(&map, &[0.0; 6], &[1.0; 6], &disk);
        assert_eq!(
            Greedy::new(2).plan(&s, Cell::new(0, 1), &Claimed::new(6), &others),
            None
        );
    }

    #[test]
    fn the_most_optimistic_vehicle_chooses_first() {
        // Two ASVs in a 1×9 channel at columns 3 and 5, disk radius 0; the estimate is high
        // only between them (column 4, ω̂ = 10). Alone, each scores 1·(10 + 1) = 11 by moving
        // to column 4 (the other vehicle stops its second mini-move). Equal scores go in
        // vehicle order: asv_0 takes column 4; asv_1 cannot enter it and goes east to 7.
        let map = GridMap::from_text("1 1 1 1 1 1 1 1 1\n").unwrap();
        let disk = Disk::new(0.0).unwrap();
        let mut importance = [0.0f32; 9];
        importance[4] = 10.0;
        let idleness = [1.0f32; 9];
        let s = scene(&map, &importance, &idleness, &disk);
        let fleet: BTreeMap<AgentId, Cell> = [
            (AgentId::asv(0), Cell::new(0, 3)),
            (AgentId::asv(1), Cell::new(0, 5)),
        ]
        .into();
        let plans = Greedy::new(1).consensus(&s, &fleet, &[AgentId::asv(0), AgentId::asv(1)], &[]);
        let (g0, g1) = (plans[&AgentId::asv(0)].goal, plans[&AgentId::asv(1)].goal);
        assert_ne!(g0, g1);
        // A move of two mini-moves east from 3 is stopped by asv_1 at column 4.
        assert_eq!(g0, Cell::new(0, 4));
        assert_eq!(
            g1,
            Cell::new(0, 7),
            "asv_1 turns away from the claimed cell"
        );
    }
}
