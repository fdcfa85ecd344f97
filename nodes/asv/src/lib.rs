//! The ASV node's core: the planner that chooses each vehicle's next heading.
//!
//! # Brief overview
//!
//! * [`RandomNonRedundant`] — the thesis dataset planner: keep the heading until an obstacle
//!   lies within `lookahead` cells along it, then pick uniformly among the clear headings other
//!   than the reverse.
//! * [`Lawnmower`] — a back-and-forth sweep along the rows, lanes `lane` cells apart.
//! * [`Greedy`] — reward-greedy on the importance estimate, exhaustive `horizon` moves deep.
//! * [`Mcts`] — receding-horizon UCT on the same reward, `mcts_depth` moves deep.
//! * [`Ddqn`] — a learned dueling double DQN over egocentric windows of the same maps
//!   ([`ddqn`]); its network comes in as [`ActionValues`].
//! * [`GuidedPlanner`] — the guided ones (greedy, mcts, ddqn) behind one fleet consensus.
//! * [`AsvNode`] — the `asv` node's handler: decides when its vehicle is due (it reached its
//!   goal, or the move's time is up), plans from its own pose and the other vehicles' poses,
//!   and publishes the goal and a claim (also its heartbeat); with a `mavros` bridge it also
//!   turns the autopilot's fixes into the vehicle's pose.
//! * [`AsvParams`] — the `asv` node's parameters.
//!
//! Motion itself (mini-moves, blocking) belongs to the vehicle: the world for a simulated
//! one, the autopilot for a real one.
//!
//! ```
//! use hetpatrol_asv::RandomNonRedundant;
//! use hetpatrol_grid::{Cell, GridMap};
//! let map = GridMap::from_text(&"1 1 1 1 1 1 1 1 1 1\n".repeat(10))?;
//! let mut planner = RandomNonRedundant::new(4, 7);
//! let heading = planner.plan(&map, Cell::new(5, 5), &[]).expect("open water has clear headings");
//! assert!(map.is_water(Cell::new(5, 5).offset(heading, 4)));
//! # Ok::<(), hetpatrol_grid::Error>(())
//! ```
#![warn(missing_docs)]

mod consensus;
pub mod ddqn;
mod greedy;
mod lawnmower;
mod mcts;
mod node;
#[cfg(feature = "ros")]
pub mod ros;
#[cfg(test)]
mod testing;
mod walk;

pub use consensus::PathPlanner;
pub use ddqn::{ActionValues, Ddqn, Decision, Observation, Tracks};
pub use greedy::{Claimed, Greedy, Plan, Scene};
pub use hetpatrol_protocol::Bridge;
pub use lawnmower::Lawnmower;
pub use mcts::{Mcts, DISCOUNT};
pub use node::{goal_along, AsvConfig, AsvInput, AsvNode, AsvOutput};

use hetpatrol_grid::{Cell, GridMap, Heading};
use hetpatrol_params::{Invalid, Validate};
use hetpatrol_protocol::Helm;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The ASV planners.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AsvPlanner {
    /// The thesis's random non-redundant mover.
    #[default]
    Random,
    /// A back-and-forth sweep along the rows ([`Lawnmower`]).
    Lawnmower,
    /// Reward-greedy on the importance estimate with look-ahead ([`Greedy`]), in consensus
    /// with the other ASVs.
    Greedy,
    /// Receding-horizon UCT on the importance estimate ([`Mcts`]), in consensus with the
    /// other ASVs.
    Mcts,
    /// The learned dueling double DQN ([`Ddqn`]), in consensus with the other ASVs.
    Ddqn,
}

impl AsvPlanner {
    /// Whether the planner reads the importance estimate and the idleness map.
    pub fn guided(self) -> bool {
        matches!(
            self,
            AsvPlanner::Greedy | AsvPlanner::Mcts | AsvPlanner::Ddqn
        )
    }

    /// The planner's name, as `asv:planner` spells it.
    pub fn name(self) -> &'static str {
        match self {
            AsvPlanner::Random => "random",
            AsvPlanner::Lawnmower => "lawnmower",
            AsvPlanner::Greedy => "greedy",
            AsvPlanner::Mcts => "mcts",
            AsvPlanner::Ddqn => "ddqn",
        }
    }
}

/// A guided planner, deciding for the vehicles due in one state together.
#[derive(Clone, Debug, PartialEq)]
pub enum GuidedPlanner {
    /// [`Greedy`].
    Greedy(Greedy),
    /// [`Mcts`].
    Mcts(Mcts),
    /// [`Ddqn`].
    Ddqn(Ddqn),
}

impl GuidedPlanner {
    /// The guided planner `params` select, if any; `values` are the learned planner's (a
    /// `ddqn` planner without them is none: its node holds).
    pub fn from_params(
        params: &AsvParams,
        values: Option<Arc<dyn ActionValues>>,
    ) -> Option<GuidedPlanner> {
        match params.planner {
            AsvPlanner::Greedy => Some(GuidedPlanner::Greedy(Greedy::new(params.horizon))),
            AsvPlanner::Mcts => Some(GuidedPlanner::Mcts(Mcts::new(
                params.mcts_depth,
                params.mcts_rollouts,
            ))),
            AsvPlanner::Ddqn => values.map(|v| GuidedPlanner::Ddqn(Ddqn::new(v))),
            AsvPlanner::Random | AsvPlanner::Lawnmower => None,
        }
    }
}

/// Dispatches to the planner chosen.
impl PathPlanner for GuidedPlanner {
    fn plan_path(
        &self,
        scene: &Scene<'_>,
        from: Cell,
        claimed: &Claimed,
        blocked: &[Cell],
    ) -> Option<Plan> {
        match self {
            GuidedPlanner::Greedy(g) => g.plan_path(scene, from, claimed, blocked),
            GuidedPlanner::Mcts(m) => m.plan_path(scene, from, claimed, blocked),
            GuidedPlanner::Ddqn(d) => d.plan_path(scene, from, claimed, blocked),
        }
    }

    fn optimism(&self, scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> f64 {
        match self {
            GuidedPlanner::Greedy(g) => g.optimism(scene, from, blocked),
            GuidedPlanner::Mcts(m) => m.optimism(scene, from, blocked),
            GuidedPlanner::Ddqn(d) => d.optimism(scene, from, blocked),
        }
    }
}

/// Where the shipped `ddqn` weights are, relative to the project root.
pub const DEFAULT_DDQN_WEIGHTS: &str = "models/ddqn.safetensors";

/// The network of the `ddqn` planner `params` select, read from its weights file (`None` for
/// any other planner): the one loader of the node shell and the headless fleet.
///
/// # Errors
/// The file is missing or does not fit, or this build has no `ddqn` feature (libtorch).
pub fn ddqn_values(params: &AsvParams) -> Result<Option<Arc<dyn ActionValues>>, String> {
    if params.planner != AsvPlanner::Ddqn {
        return Ok(None);
    }
    #[cfg(feature = "ddqn")]
    {
        ddqn::network::NetworkValues::load(std::path::Path::new(&params.ddqn_weights))
            .map(|v| Some(Arc::new(v) as Arc<dyn ActionValues>))
            .map_err(|e| e.to_string())
    }
    #[cfg(not(feature = "ddqn"))]
    {
        Err(format!(
            "planner ddqn ({}) needs libtorch: this build has no `ddqn` feature",
            params.ddqn_weights
        ))
    }
}

/// `asv` node parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AsvParams {
    /// Planner: `random` (the thesis's random non-redundant mover), `lawnmower` (a sweep,
    /// lanes `lane` cells apart), `greedy` (reward-greedy on the estimate, looking `horizon`
    /// moves ahead), `mcts` (UCT, `mcts_depth` moves deep, `mcts_rollouts` iterations) or
    /// `ddqn` (the learned planner, weights from `ddqn_weights`).
    pub planner: AsvPlanner,
    /// Moves the greedy planner looks ahead (1–4; 8^horizon paths per decision).
    pub horizon: u32,
    /// Moves the mcts planner looks ahead (1–32).
    pub mcts_depth: u32,
    /// Tree iterations per mcts decision (1–10000).
    pub mcts_rollouts: u32,
    /// The `ddqn` planner's weights (safetensors, from `hetpatrol train-planner`), relative
    /// to the current directory unless absolute.
    pub ddqn_weights: String,
    /// Cells between the lawnmower's lanes (1–64); a shift is made of whole moves, so it is
    /// rounded up to a multiple of `movement_length`. 4 makes lanes of the default radius-2
    /// disk overlap by one row.
    pub lane: u32,
    /// Cells checked ahead along the heading; 4, twice the move, as the thesis datasets used.
    pub lookahead: u32,
    /// How the vehicle is reached: `sim`, `ros` or `mavros`.
    pub bridge: Bridge,
    /// The claim goes out again every this many seconds: the planner's heartbeat.
    pub heartbeat_s: f64,
    /// Without lockstep: a vehicle that has not reached its goal after this many times the
    /// move's expected duration gets a new one.
    pub goal_timeout_factor: f64,
}

impl Default for AsvParams {
    fn default() -> Self {
        AsvParams {
            planner: AsvPlanner::Random,
            horizon: 2,
            mcts_depth: 10,
            mcts_rollouts: 100,
            ddqn_weights: DEFAULT_DDQN_WEIGHTS.to_owned(),
            lane: 4,
            lookahead: 4,
            bridge: Bridge::Sim,
            heartbeat_s: 1.0,
            goal_timeout_factor: 3.0,
        }
    }
}

impl Validate for AsvParams {
    fn validate(&self) -> Result<(), Invalid> {
        Helm::check_params(self.heartbeat_s, self.goal_timeout_factor)?;
        if !(1..=4).contains(&self.horizon) {
            return Err(Invalid::new("horizon", self.horizon, "must be in [1, 4]"));
        }
        if !(1..=32).contains(&self.mcts_depth) {
            return Err(Invalid::new(
                "mcts_depth",
                self.mcts_depth,
                "must be in [1, 32]",
            ));
        }
        if !(1..=10_000).contains(&self.mcts_rollouts) {
            return Err(Invalid::new(
                "mcts_rollouts",
                self.mcts_rollouts,
                "must be in [1, 10000]",
            ));
        }
        if self.ddqn_weights.trim().is_empty() {
            return Err(Invalid::new(
                "ddqn_weights",
                &self.ddqn_weights,
                "must name a weights file",
            ));
        }
        if !(1..=64).contains(&self.lane) {
            return Err(Invalid::new("lane", self.lane, "must be in [1, 64]"));
        }
        if !(1..=64).contains(&self.lookahead) {
            return Err(Invalid::new(
                "lookahead",
                self.lookahead,
                "must be in [1, 64]",
            ));
        }
        Ok(())
    }
}

/// The random non-redundant mover.
#[derive(Clone, Debug)]
pub struct RandomNonRedundant {
    lookahead: u32,
    heading: Option<Heading>,
    rng: ChaCha8Rng,
}

impl RandomNonRedundant {
    /// A planner checking `lookahead` cells ahead, seeded with `seed`.
    pub fn new(lookahead: u32, seed: u64) -> RandomNonRedundant {
        RandomNonRedundant {
            lookahead: lookahead.max(1),
            heading: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Forgets the heading and reseeds, for a new episode.
    pub fn reset(&mut self, seed: u64) {
        self.heading = None;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The heading being held.
    pub fn heading(&self) -> Option<Heading> {
        self.heading
    }

    /// Whether the `reach` cells along `heading` from `from` are all water and free of the
    /// other ASVs.
    fn clear(map: &GridMap, from: Cell, heading: Heading, reach: u32, others: &[Cell]) -> bool {
        (1..=reach as i32).all(|k| {
            let c = from.offset(heading, k);
            map.is_water(c) && !others.contains(&c)
        })
    }

    /// The next heading from `cell`, or `None` when no neighbour is free water (hold position).
    /// `others` are the other ASVs' cells: they count as obstacles, since a planner that
    /// ignored them would keep pushing into a vehicle that blocks it (two ASVs meeting head on
    /// would stay stuck forever).
    ///
    /// Keeps the heading while `lookahead` cells along it are free water. Otherwise picks
    /// uniformly among clear headings but the reverse; in a channel too narrow for that,
    /// allows the reverse, then shorter reaches, so the ASV never freezes while it can move.
    pub fn plan(&mut self, map: &GridMap, cell: Cell, others: &[Cell]) -> Option<Heading> {
        if let Some(h) = self.heading {
            if Self::clear(map, cell, h, self.lookahead, others) {
                return Some(h);
            }
        }
        let reverse = self.heading.map(Heading::reverse);
        let mut candidates = [Heading::ALL[0]; 8];
        for reach in (1..=self.lookahead).rev() {
            for allow_reverse in [false, true] {
                let mut n = 0;
                for h in Heading::ALL {
                    if (allow_reverse || Some(h) != reverse)
                        && Self::clear(map, cell, h, reach, others)
                    {
                        candidates[n] = h;
                        n += 1;
                    }
                }
                if n > 0 {
                    let h = candidates[self.rng.gen_range(0..n)];
                    self.heading = Some(h);
                    return Some(h);
                }
                if reverse.is_none() {
                    break;
                }
            }
        }
        self.heading = None;
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn open() -> GridMap {
        GridMap::from_text(&"1 1 1 1 1 1 1 1 1 1 1 1\n".repeat(12)).expect("valid")
    }

    #[test]
    fn keeps_heading_until_an_obstacle_is_within_lookahead() {
        let map = open();
        let mut p = RandomNonRedundant::new(4, 1);
        let mut cell = Cell::new(6, 6);
        let first = p.plan(&map, cell, &[]).expect("open");
        // Move by two cells while four stay clear: the heading is kept.
        while RandomNonRedundant::clear(&map, cell, first, 4, &[]) {
            assert_eq!(p.plan(&map, cell, &[]), Some(first));
            cell = cell.offset(first, 2);
            if !map.is_water(cell) {
                break;
            }
        }
    }

    #[test]
    fn never_picks_the_reverse_when_anything_else_is_clear() {
        let map = open();
        for seed in 0..200 {
            let mut p = RandomNonRedundant::new(4, seed);
            // Heading east at the east edge, mid-row: east is blocked.
            p.heading = Heading::from_action(2);
            let h = p.plan(&map, Cell::new(6, 10), &[]).expect("open");
            assert_ne!(h.action(), 6, "reverse chosen with seed {seed}");
            assert!(RandomNonRedundant::clear(&map, Cell::new(6, 10), h, 4, &[]));
        }
    }

    #[test]
    fn dead_end_channel_allows_the_reverse() {
        // A one-cell-wide channel running east, closed at the east end.
        let map =
            GridMap::from_text("0 0 0 0 0 0 0\n1 1 1 1 1 1 0\n0 0 0 0 0 0 0\n").expect("valid");
        let mut p = RandomNonRedundant::new(4, 3);
        p.heading = Heading::from_action(2);
        assert_eq!(
            p.plan(&map, Cell::new(1, 5), &[]).map(Heading::action),
            Some(6)
        );
        let lone = GridMap::from_text("0 0 0\n0 1 0\n0 0 0\n").expect("valid");
        assert_eq!(p.plan(&lone, Cell::new(1, 1), &[]), None);
    }

    #[test]
    fn other_asvs_are_obstacles() {
        let map = open();
        for seed in 0..50 {
            let mut p = RandomNonRedundant::new(4, seed);
            p.heading = Heading::from_action(2);
            // Another ASV three cells east: the heading must change.
            let h = p
                .plan(&map, Cell::new(6, 2), &[Cell::new(6, 5)])
                .expect("open");
            assert_ne!(h.action(), 2);
        }
        // Boxed in by ASVs on every side: hold.
        let mut p = RandomNonRedundant::new(1, 0);
        let c = Cell::new(6, 6);
        let ring: Vec<Cell> = Heading::ALL.iter().map(|&h| c.offset(h, 1)).collect();
        assert_eq!(p.plan(&map, c, &ring), None);
    }

    #[test]
    fn bad_params_name_the_parameter() {
        let p = AsvParams {
            lookahead: 0,
            ..AsvParams::default()
        };
        assert!(p
            .validate()
            .expect_err("zero")
            .to_string()
            .contains("lookahead"));
        let p = AsvParams {
            heartbeat_s: 0.0,
            ..AsvParams::default()
        };
        assert!(p
            .validate()
            .expect_err("zero")
            .to_string()
            .contains("heartbeat_s"));
        let unknown: Result<AsvPlanner, _> = serde_json::from_str("\"fastest\"");
        assert!(unknown.is_err());
    }

    proptest! {
        #[test]
        fn plan_is_deterministic_and_first_cell_is_water(seed in 0u64..1000, r in 0i32..12, c in 0i32..12) {
            let map = open();
            let mut a = RandomNonRedundant::new(4, seed);
            let mut b = RandomNonRedundant::new(4, seed);
            let cell = Cell::new(r, c);
            let ha = a.plan(&map, cell, &[]);
            prop_assert_eq!(ha, b.plan(&map, cell, &[]));
            let h = ha.expect("open water");
            prop_assert!(map.is_water(cell.offset(h, 1)));
        }
    }
}
