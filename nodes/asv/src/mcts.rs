//! The receding-horizon UCT planner.
//!
//! Each decision grows a search tree over heading sequences from the vehicle's cell, `depth`
//! moves deep, for `rollouts` iterations. An iteration descends the tree by UCB1, adds one
//! untried move, and finishes the path with the one-step greedy policy (every move the heading
//! whose end disk pays the most). Moves pay as the greedy planner scores them — thesis eq. 4,
//! `Σ w·(ω̂ + λ)` over the move's end disk with idleness aged by τ and reset along the path,
//! the other vehicles' claims included — discounted by [`DISCOUNT`] per move. Only the first
//! move of the most visited branch is executed; the decision is re-planned at the next move.
//!
//! The planner is deterministic (ties go to the first heading in [`Heading::ALL`] order), so
//! every ASV node computes the same consensus from the same state: vehicles plan in sequence,
//! optimists first by their one-move greedy score, and each tree starts from the idleness the
//! earlier vehicles' chosen branches leave.
use hetpatrol_grid::{Cell, Heading};

use crate::greedy::{Claimed, Greedy, Plan, Scene};
use crate::walk::Walk;
use crate::PathPlanner;

/// Discount per move: a move twelve moves away counts half.
pub const DISCOUNT: f64 = 0.95;

/// UCB1's exploration constant, on values normalised to [0, 1] over the tree.
const EXPLORATION: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The UCT planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mcts {
    depth: u32,
    rollouts: u32,
}

#[derive(Clone, Debug)]
struct Node {
    end: Cell,
    /// Moves from the root (the root is 0).
    depth: u32,
    /// What the move into this node pays.
    reward: f64,
    visits: u32,
    /// Sum of the discounted returns from this node's move on.
    value: f64,
    children: Vec<usize>,
    /// The next heading of [`Heading::ALL`] to try expanding.
    untried: usize,
}

impl Node {
    fn new(end: Cell, depth: u32, reward: f64) -> Node {
        Node {
            end,
            depth,
            reward,
            visits: 0,
            value: 0.0,
            children: Vec::new(),
            untried: 0,
        }
    }

    fn mean(&self) -> f64 {
        self.value / f64::from(self.visits.max(1))
    }
}

fn move_number(k: u32) -> u8 {
    u8::try_from(k).unwrap_or(u8::MAX)
}

impl Mcts {
    /// A planner looking `depth` moves ahead (1–64) with `rollouts` iterations per decision
    /// (at least 1).
    pub fn new(depth: u32, rollouts: u32) -> Mcts {
        Mcts {
            depth: depth.clamp(1, 64),
            rollouts: rollouts.max(1),
        }
    }

    /// Moves looked ahead.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// Iterations per decision.
    pub fn rollouts(&self) -> u32 {
        self.rollouts
    }

    /// The most visited branch from `from`, with `claimed` cells already reset by others and
    /// `blocked` cells (the other vehicles and their goals) out of reach of the first move;
    /// `None` when no first move can be made (hold). The plan's score is the expected
    /// discounted return of its first move; its ends are the tree's branch.
    pub fn plan(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        let mut walk = Walk::new(scene, claimed);
        let mut nodes = vec![Node::new(from, 0, 0.0)];
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut path = Vec::with_capacity(self.depth as usize + 1);
        let mut rewards = Vec::with_capacity(self.depth as usize);
        for _ in 0..self.rollouts {
            path.clear();
            rewards.clear();
            let mut at = 0;
            path.push(at);
            // Selection and expansion.
            while nodes[at].depth < self.depth {
                let k = move_number(nodes[at].depth + 1);
                if let Some(child) = Self::expand(&mut nodes, at, &walk, k, blocked) {
                    walk.visit(nodes[child].end, k);
                    rewards.push(nodes[child].reward);
                    path.push(child);
                    at = child;
                    break;
                }
                let Some(child) = Self::select(&nodes, at, lo, hi) else {
                    break;
                };
                walk.visit(nodes[child].end, k);
                rewards.push(nodes[child].reward);
                path.push(child);
                at = child;
            }
            // Rollout: one-step greedy to the horizon.
            let mut cell = nodes[at].end;
            for d in nodes[at].depth + 1..=self.depth {
                let k = move_number(d);
                let best = Heading::ALL
                    .into_iter()
                    .filter_map(|h| walk.step(cell, h, k, blocked))
                    .map(|end| (walk.reward(end, k), end))
                    .fold(None, |b: Option<(f64, Cell)>, x| match b {
                        Some(b) if b.0 >= x.0 => Some(b),
                        _ => Some(x),
                    });
                let Some((r, end)) = best else {
                    break;
                };
                walk.visit(end, k);
                rewards.push(r);
                cell = end;
            }
            // Backup: each node on the path gets the discounted return from its move on.
            let mut ret = 0.0;
            for j in (0..rewards.len()).rev() {
                ret = rewards[j] + DISCOUNT * ret;
                if let Some(&n) = path.get(j + 1) {
                    let node = &mut nodes[n];
                    node.visits += 1;
                    node.value += ret;
                    lo = lo.min(node.mean());
                    hi = hi.max(node.mean());
                }
            }
            nodes[0].visits += 1;
            walk.rewind();
        }
        let first = Self::most_visited(&nodes, 0)?;
        let mut ends = vec![nodes[first].end];
        let mut at = first;
        while let Some(next) = Self::most_visited(&nodes, at) {
            ends.push(nodes[next].end);
            at = next;
        }
        Some(Plan {
            goal: nodes[first].end,
            score: nodes[first].mean(),
            ends,
            decision: None,
        })
    }

    /// Adds the next untried move of `at` as a child, scored in `walk`'s state.
    fn expand(
        nodes: &mut Vec<Node>,
        at: usize,
        walk: &Walk<'_, '_>,
        k: u8,
        blocked: &[Cell],
    ) -> Option<usize> {
        while nodes[at].untried < Heading::ALL.len() {
            let h = Heading::ALL[nodes[at].untried];
            nodes[at].untried += 1;
            if let Some(end) = walk.step(nodes[at].end, h, k, blocked) {
                let child = nodes.len();
                let depth = nodes[at].depth + 1;
                nodes.push(Node::new(end, depth, walk.reward(end, k)));
                nodes[at].children.push(child);
                return Some(child);
            }
        }
        None
    }

    /// The child of `at` with the highest UCB1 value (first on ties).
    fn select(nodes: &[Node], at: usize, lo: f64, hi: f64) -> Option<usize> {
        let span = if hi > lo { hi - lo } else { 1.0 };
        let ln_n = f64::from(nodes[at].visits.max(1)).ln();
        let mut best: Option<(f64, usize)> = None;
        for &c in &nodes[at].children {
            let n = &nodes[c];
            let q = (n.mean() - lo) / span;
            let u = q + EXPLORATION * (ln_n / f64::from(n.visits.max(1))).sqrt();
            if best.is_none_or(|b| u > b.0) {
                best = Some((u, c));
            }
        }
        best.map(|b| b.1)
    }

    /// The child of `at` visited most (the higher mean on ties, then the first).
    fn most_visited(nodes: &[Node], at: usize) -> Option<usize> {
        let mut best: Option<usize> = None;
        for &c in &nodes[at].children {
            let better = best.is_none_or(|b| {
                let (n, m) = (&nodes[c], &nodes[b]);
                n.visits > m.visits || (n.visits == m.visits && n.mean() > m.mean())
            });
            if better {
                best = Some(c);
            }
        }
        best
    }
}

/// UCT vehicles are ordered by their one-move greedy score.
impl PathPlanner for Mcts {
    fn plan_path(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        self.plan(scene, from, claimed, blocked)
    }

    /// The one-move greedy score: cheap, and what the first move is worth at once.
    fn optimism(&self, scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> f64 {
        Greedy::new(1).optimism(scene, from, blocked)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::testing::{boxed_in, channel, scene};
    use hetpatrol_grid::{Disk, GridMap};

    #[test]
    fn one_move_deep_it_is_the_one_step_greedy_planner() {
        // Depth 1 with enough iterations to try all eight moves once: the most visited child
        // ties at one visit, so the higher mean (the move's eq. 4 reward) wins, as greedy's.
        // The channel of greedy's hand-computed case: east pays 0.51·4.2 = 2.142.
        let (map, disk, importance, idleness) = channel();
        let s = scene(&map, &importance, &idleness, &disk);
        let p = Mcts::new(1, 8)
            .plan(&s, Cell::new(0, 0), &Claimed::new(7), &[])
            .unwrap();
        assert_eq!(p.goal, Cell::new(0, 2));
        assert!((p.score - 2.142).abs() < 1e-6, "{}", p.score);
    }

    #[test]
    fn looks_past_a_poor_first_move_to_a_rich_region() {
        // A 1×13 channel, the ASV at column 6, disk radius 0, fresh idleness 1 everywhere,
        // λ = 0. West pays a little right away (ω̂ = 0.3 at columns 0..=4), east nothing for
        // two moves, then ω̂ = 5 at column 12. By hand, with γ = 0.95 and moves of two cells:
        //   west, west, west: 0.3 + 0.95·0.3 + 0.95²·0.3 ≈ 0.856;
        //   east, east, east: 0 + 0.95·0 + 0.95²·5 ≈ 4.51.
        // The one-step greedy planner goes west; three moves deep, UCT goes east.
        let map = GridMap::from_text(&["1"; 13].join(" ")).unwrap();
        let disk = Disk::new(0.0).unwrap();
        let mut importance = [0.0f32; 13];
        for v in &mut importance[..5] {
            *v = 0.3;
        }
        importance[12] = 5.0;
        let idleness = [1.0f32; 13];
        let mut s = scene(&map, &importance, &idleness, &disk);
        s.lambda = 0.0;
        let greedy = Greedy::new(1)
            .plan(&s, Cell::new(0, 6), &Claimed::new(13), &[])
            .unwrap();
        assert_eq!(greedy.goal, Cell::new(0, 4));
        let p = Mcts::new(3, 30)
            .plan(&s, Cell::new(0, 6), &Claimed::new(13), &[])
            .unwrap();
        assert_eq!(p.goal, Cell::new(0, 8));
        assert_eq!(
            p.ends,
            vec![Cell::new(0, 8), Cell::new(0, 10), Cell::new(0, 12)]
        );
        // The score is the mean return over east's subtree: at most the east branch's
        // 4.51, above the west branch's best.
        assert!(
            p.score > 0.856 && p.score <= 0.95 * 0.95 * 5.0 + 1e-9,
            "{}",
            p.score
        );
    }

    #[test]
    fn boxed_in_it_holds() {
        let (map, disk, others) = boxed_in();
        let s = scene(&map, &[0.0; 6], &[1.0; 6], &disk);
        assert_eq!(
            Mcts::new(10, 30).plan(&s, Cell::new(0, 1), &Claimed::new(6), &others),
            None
        );
    }
}
