//! The `asv` node's handler: when the vehicle is due, where it goes next.
//!
//! The planner sees what a real system has: its own pose, the other vehicles' poses (`/tf`),
//! the map, the other planners' claims and, for the guided planners (`greedy`, `mcts`, `ddqn`), the latest
//! importance estimate and ASV idleness map ([`Guidance`]). It decides for itself when its
//! vehicle is due:
//!
//! * it has no goal yet, or
//! * its pose is in the goal cell and the move's time (`movement_length` cells at the ASV's
//!   speed) has passed since the goal was set, or
//! * `goal_timeout_factor` times the move's time has passed (blocked, or slower than
//!   planned). In lockstep the factor is 1: a simulated move always takes exactly its time,
//!   so the planner decides at every move's end, as the thesis's fleet does.
//!
//! A guided planner decides a due state only once it holds that state's estimate and
//! idleness map (lockstep; free running it uses the newest it has). It then runs the fleet's
//! consensus ([`PathPlanner::consensus`]) over the ASVs that moved in that state, whose poses came
//! in the same message, and keeps its own part; the goals other planners claimed are taken.
//!
//! A decision is a [`Goal`] for the vehicle and a [`Claim`] for the fleet, stamped with the
//! pose that made it due; the claim goes out again every `heartbeat_s` as the planner's
//! heartbeat. With a `mavros` bridge the node also turns the autopilot's fixes into the
//! vehicle's pose ([`AsvOutput::Pose`]).
use std::collections::BTreeMap;

use hetpatrol_grid::{stream_seed, Cell, Disk, GridMap, Heading, LatLon, LoadedMap};
use hetpatrol_protocol::{
    AgentId, AgentKind, Claim, Goal, Guidance, GuideMap, Helm, Kinematics, PoseGate, Reject,
    RewardModel, Roster, Stamp, VehiclePose,
};

use crate::{
    ActionValues, AsvParams, AsvPlanner, Bridge, Decision, GuidedPlanner, Lawnmower, PathPlanner,
    RandomNonRedundant, Scene, Tracks,
};
use std::sync::Arc;

/// The unguided planner a node runs when it is not guided.
#[derive(Clone, Debug)]
enum Mover {
    Random(Box<RandomNonRedundant>),
    Lawnmower(Lawnmower),
}

/// How the node runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsvConfig {
    /// The vehicle.
    pub agent: AgentId,
    /// Deterministic mode (the goal timeout factor is 1).
    pub lockstep: bool,
    /// The fleet seed: the planner's random stream is `stream_seed(seed, "asv", k)`.
    pub seed: u64,
    /// Vehicle speeds.
    pub kinematics: Kinematics,
    /// How far ahead of the fleet's newest time a pose may be stamped, seconds.
    pub horizon_s: f64,
    /// The rewards a guided planner plans for (the coordinator's parameters).
    pub rewards: RewardModel,
}

/// What the node takes in.
#[derive(Clone, Copy, Debug)]
pub enum AsvInput<'a> {
    /// Vehicle poses (one TF message, or the vehicle's own `<ns>/pose`).
    Poses(&'a [VehiclePose]),
    /// A bridged autopilot's fix: where the vehicle is, in WGS-84.
    Fix {
        /// When.
        stamp: Stamp,
        /// Where.
        at: LatLon,
    },
    /// Another planner's claim.
    Claim(&'a Claim),
    /// The wall clock, seconds since the node started (heartbeat).
    Wall(f64),
    /// The fleet's time: lockstep ticks, `/clock`, or the wall clock. Poses are checked
    /// against it ([`PoseGate`]).
    Time(Stamp),
    /// A map of a state for guided planners (row-major): the importance estimate, or the
    /// ASV idleness map `w_A`.
    Guidance {
        /// Which.
        map: GuideMap,
        /// The state.
        stamp: Stamp,
        /// The values.
        field: &'a [f32],
    },
}

/// What the node sends out.
#[derive(Clone, Debug, PartialEq)]
pub enum AsvOutput {
    /// The vehicle's next goal.
    Goal(Goal),
    /// The claim of that goal (also re-sent as the heartbeat).
    Claim(Claim),
    /// The vehicle's pose, from a bridged fix: the shell publishes it on `<ns>/pose`, `/tf`
    /// and `<ns>/fix`.
    Pose(VehiclePose),
    /// A refused input.
    Rejected(Reject),
}

/// The goal `length` mini-moves away along `heading`, stopping before land: what a
/// heading-based planner sends. `None` (hold) gives `from` itself.
pub fn goal_along(map: &GridMap, from: Cell, heading: Option<Heading>, length: u32) -> Cell {
    let Some(h) = heading else {
        return from;
    };
    let mut goal = from;
    for _ in 0..length {
        let next = goal.offset(h, 1);
        if !map.is_water(next) {
            break;
        }
        goal = next;
    }
    goal
}

/// The ASV planner's handler.
#[derive(Debug)]
pub struct AsvNode {
    loaded: LoadedMap,
    roster: Roster,
    cfg: AsvConfig,
    params: AsvParams,
    mover: Mover,
    helm: Helm,
    gate: PoseGate,
    others: BTreeMap<AgentId, Cell>,
    claims: BTreeMap<AgentId, Claim>,
    guided: Option<GuidedPlanner>,
    guidance: Guidance,
    disk: Disk,
    /// A guided decision waiting for its state's maps: the own pose, and the ASVs that moved
    /// in that state.
    pending: Option<(VehiclePose, BTreeMap<AgentId, Cell>)>,
    /// Every ASV's last move ends, from the poses (the learned planner's track layer).
    tracks: Tracks,
    /// The learned planner's last decision and the state it was made in.
    decision: Option<(Stamp, Decision)>,
}

impl AsvNode {
    /// The planner of `cfg.agent` over `loaded`.
    pub fn new(loaded: LoadedMap, roster: Roster, params: AsvParams, cfg: AsvConfig) -> AsvNode {
        let mover = if params.planner == AsvPlanner::Lawnmower {
            let band = Lawnmower::band_of(&loaded.map, cfg.agent.index, roster.asvs);
            Mover::Lawnmower(Lawnmower::for_vehicle(params.lane, cfg.agent.index).within(band))
        } else {
            let mut random = RandomNonRedundant::new(params.lookahead, 0);
            random.reset(stream_seed(cfg.seed, "asv", u64::from(cfg.agent.index)));
            Mover::Random(Box::new(random))
        };
        let factor = if cfg.lockstep {
            1.0
        } else {
            params.goal_timeout_factor
        };
        let guided = GuidedPlanner::from_params(&params, None);
        // The coordinator validated its radius; a bad one leaves the disk a single cell.
        let disk = Disk::new(cfg.rewards.influence_radius)
            .or_else(|_| Disk::new(0.0))
            .unwrap_or_else(|_| unreachable!("a zero radius is valid"));
        AsvNode {
            guided,
            guidance: Guidance::new(loaded.map.water_mask()),
            disk,
            pending: None,
            tracks: Tracks::default(),
            decision: None,
            helm: Helm::new(cfg.agent, factor, params.heartbeat_s),
            gate: PoseGate::new(cfg.horizon_s),
            loaded,
            roster,
            cfg,
            params,
            mover,
            others: BTreeMap::new(),
            claims: BTreeMap::new(),
        }
    }

    /// The node with the learned planner's action values: a `ddqn` node holds until it has
    /// them (other planners ignore them).
    #[must_use]
    pub fn with_values(mut self, values: Arc<dyn ActionValues>) -> AsvNode {
        if self.params.planner == AsvPlanner::Ddqn {
            self.guided = GuidedPlanner::from_params(&self.params, Some(values));
        }
        self
    }

    /// The learned planner's last decision, with the state it was made in.
    pub fn decision(&self) -> Option<&(Stamp, Decision)> {
        self.decision.as_ref()
    }

    /// Starts a new episode of `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.cfg.seed = seed;
        match &mut self.mover {
            Mover::Random(r) => r.reset(stream_seed(seed, "asv", u64::from(self.cfg.agent.index))),
            Mover::Lawnmower(l) => l.reset(),
        }
        self.helm.reset();
        self.gate.reset();
        self.others.clear();
        self.claims.clear();
        self.guidance.reset();
        self.pending = None;
        self.tracks.clear();
        self.decision = None;
    }

    /// The estimate and idleness map a guided planner plans on (the fresh state until
    /// maps come).
    pub fn guidance(&self) -> &Guidance {
        &self.guidance
    }

    /// Whether the planner reads the estimate and the idleness map.
    pub fn guided(&self) -> bool {
        self.guided.is_some() || self.params.planner == AsvPlanner::Ddqn
    }

    /// The vehicle.
    pub fn agent(&self) -> AgentId {
        self.cfg.agent
    }

    /// The current goal.
    pub fn goal(&self) -> Option<Goal> {
        self.helm.goal()
    }

    /// The vehicle's last pose.
    pub fn pose(&self) -> Option<VehiclePose> {
        self.helm.pose()
    }

    /// The claims of the other planners, by vehicle.
    pub fn claims(&self) -> &BTreeMap<AgentId, Claim> {
        &self.claims
    }

    /// The bridge mode.
    pub fn bridge(&self) -> Bridge {
        self.params.bridge
    }

    /// The map and its georeference.
    pub fn map(&self) -> &LoadedMap {
        &self.loaded
    }

    /// Handles one input.
    pub fn handle(&mut self, input: AsvInput<'_>, out: &mut Vec<AsvOutput>) {
        match input {
            AsvInput::Time(now) => {
                for poses in self.gate.time(now) {
                    self.handle(AsvInput::Poses(&poses), out);
                }
            }
            AsvInput::Poses(poses) => {
                let mut refused = Vec::new();
                let poses = match self.gate.admit(poses, &mut refused) {
                    Ok(Some(p)) => p,
                    Ok(None) => return,
                    Err(r) => {
                        out.push(AsvOutput::Rejected(r));
                        return;
                    }
                };
                out.extend(refused.into_iter().map(AsvOutput::Rejected));
                let mut own = None;
                let mut moved = BTreeMap::new();
                for p in &poses {
                    if let Err(r) = p.check(&self.roster, &self.loaded.map) {
                        out.push(AsvOutput::Rejected(r));
                        continue;
                    }
                    // A fix on land (a boat at the shore whose position rounds to a land
                    // cell) counts from the nearest water cell, so no plan starts, or sends a
                    // goal, on land.
                    let p = VehiclePose {
                        cell: self.loaded.map.nearest_water(p.cell),
                        ..*p
                    };
                    if p.agent == self.cfg.agent {
                        own = Some(p);
                    } else if p.agent.kind == AgentKind::Asv {
                        self.others.insert(p.agent, p.cell);
                    }
                    if p.agent.kind == AgentKind::Asv {
                        moved.insert(p.agent, (p.stamp, p.cell));
                        self.tracks.saw(p.agent, p.cell);
                    }
                }
                // Decide after the whole message: the others' poses of the same state count.
                if let Some(p) = own {
                    let moved = moved
                        .into_iter()
                        .filter(|(_, (s, _))| *s == p.stamp)
                        .map(|(a, (_, c))| (a, c))
                        .collect();
                    self.own_pose(p, moved, out);
                }
            }
            AsvInput::Fix { stamp, at } => match self.helm.fix(&self.loaded.georef, stamp, at) {
                Ok(p) => {
                    // The pose goes out as the fix says; the plan starts on water (above).
                    out.push(AsvOutput::Pose(p));
                    let p = VehiclePose {
                        cell: self.loaded.map.nearest_water(p.cell),
                        ..p
                    };
                    self.tracks.saw(p.agent, p.cell);
                    self.own_pose(p, [(p.agent, p.cell)].into(), out);
                }
                Err(r) => out.push(AsvOutput::Rejected(r)),
            },
            AsvInput::Claim(c) => {
                // Its own claim (a bus that echoes) is no news.
                if c.agent == self.cfg.agent {
                    return;
                }
                match c.check(&self.roster, &self.loaded.map) {
                    Ok(()) => {
                        self.claims.insert(c.agent, *c);
                    }
                    Err(r) => out.push(AsvOutput::Rejected(r)),
                }
            }
            AsvInput::Wall(t) => {
                if let Some(c) = self.helm.wall(t) {
                    out.push(AsvOutput::Claim(c));
                }
            }
            AsvInput::Guidance { map, stamp, field } => {
                if self.guided() {
                    match self.guidance.take(map, stamp, field) {
                        Ok(()) => self.decide_guided(out),
                        Err(r) => out.push(AsvOutput::Rejected(r)),
                    }
                }
            }
        }
    }

    fn own_pose(
        &mut self,
        p: VehiclePose,
        moved: BTreeMap<AgentId, Cell>,
        out: &mut Vec<AsvOutput>,
    ) {
        if !self.helm.pose_in(p) {
            return;
        }
        if self.guided() {
            self.pending = Some((p, moved));
            self.decide_guided(out);
            return;
        }
        let others: Vec<Cell> = self.others.values().copied().collect();
        let map = &self.loaded.map;
        let length = self.cfg.kinematics.movement_length;
        let heading = match &mut self.mover {
            Mover::Random(r) => r.plan(map, p.cell, &others),
            Mover::Lawnmower(l) => l.plan(map, p.cell, &others, length),
        };
        let cell = goal_along(map, p.cell, heading, length);
        let (goal, claim) = self
            .helm
            .decide(cell, self.cfg.kinematics.asv_move_s(), 0.0);
        out.push(AsvOutput::Goal(goal));
        out.push(AsvOutput::Claim(claim));
    }

    /// The guided decision of the pending pose, once its state's maps are in.
    fn decide_guided(&mut self, out: &mut Vec<AsvOutput>) {
        let Some((p, _)) = self.pending.as_ref() else {
            return;
        };
        if !self.guidance.ready(p.stamp, self.cfg.lockstep) {
            return;
        }
        let Some((p, moved)) = self.pending.take() else {
            return;
        };
        let map = &self.loaded.map;
        let (importance, idleness) = self.guidance.maps();
        let scene = Scene {
            map,
            importance,
            idleness,
            disk: &self.disk,
            tau: self.cfg.rewards.forgetting_factor as f32,
            lambda: self.cfg.rewards.min_information_importance,
            movement_length: self.cfg.kinematics.movement_length,
            tracks: Some(&self.tracks),
        };
        // Every ASV where it is; those that moved with this one decide with it, in
        // lockstep (free running, each decides alone against the others' claims).
        let mut fleet = self.others.clone();
        fleet.insert(self.cfg.agent, p.cell);
        let due: Vec<AgentId> = if self.cfg.lockstep {
            moved.keys().copied().collect()
        } else {
            vec![self.cfg.agent]
        };
        let taken: Vec<Cell> = self
            .claims
            .iter()
            .filter(|(a, _)| a.kind == AgentKind::Asv && !due.contains(a))
            .map(|(_, c)| c.cell)
            .collect();
        // A `ddqn` node without its values holds: the shell and the bus refuse to start one.
        let mut plans = match &self.guided {
            Some(planner) => planner.consensus(&scene, &fleet, &due, &taken),
            None => BTreeMap::new(),
        };
        let own = plans.remove(&self.cfg.agent);
        let (cell, score) = own
            .as_ref()
            .map_or((p.cell, 0.0), |plan| (plan.goal, plan.score));
        self.decision = own.and_then(|plan| plan.decision).map(|d| (p.stamp, *d));
        let (goal, claim) = self
            .helm
            .decide(cell, self.cfg.kinematics.asv_move_s(), score);
        out.push(AsvOutput::Goal(goal));
        out.push(AsvOutput::Claim(claim));
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_grid::{Enu, Georeference};
    use hetpatrol_protocol::RejectKind;
    use std::sync::Arc;

    fn loaded() -> LoadedMap {
        let map = GridMap::from_text(&"1 1 1 1 1 1 1 1 1 1\n".repeat(10)).unwrap();
        LoadedMap {
            georef: Georeference::new(LatLon::new(-25.3, -57.3), 10.0, 10, 10).unwrap(),
            map: Arc::new(map),
            description: "open".into(),
        }
    }

    /// The test fleet's config for `agent`: 10 m cells at 2 m/s, seed 3.
    fn config(agent: AgentId, lockstep: bool) -> AsvConfig {
        AsvConfig {
            agent,
            lockstep,
            seed: 3,
            kinematics: Kinematics {
                cell_size_m: 10.0,
                asv_speed_mps: 2.0,
                ..Kinematics::default()
            },
            horizon_s: 100.0,
            rewards: RewardModel::default(),
        }
    }

    /// A planner that knows the fleet's time is 0.
    fn node(lockstep: bool) -> AsvNode {
        let mut n = AsvNode::new(
            loaded(),
            Roster::simulated(2, 1),
            AsvParams::default(),
            config(AgentId::asv(0), lockstep),
        );
        n.handle(AsvInput::Time(Stamp::ZERO), &mut Vec::new());
        n
    }

    fn pose(a: AgentId, t: f64, r: i32, c: i32) -> VehiclePose {
        VehiclePose {
            agent: a,
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(r, c),
            position: Enu::new(0.0, 0.0),
            yaw: 0.0,
        }
    }

    fn goals(out: &[AsvOutput]) -> Vec<Goal> {
        out.iter()
            .filter_map(|o| match o {
                AsvOutput::Goal(g) => Some(*g),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn plans_like_the_random_mover_and_decides_when_due() {
        let mut n = node(true);
        let mut out = Vec::new();
        let (a0, a1) = (AgentId::asv(0), AgentId::asv(1));
        n.handle(
            AsvInput::Poses(&[pose(a1, 0.0, 5, 6), pose(a0, 0.0, 5, 2)]),
            &mut out,
        );
        let g = goals(&out);
        assert_eq!(g.len(), 1, "due at once: no goal yet");
        // The same decision as the planner core with the same stream and obstacles.
        let map = n.map().map.clone();
        let mut reference = RandomNonRedundant::new(4, 0);
        reference.reset(stream_seed(3, "asv", 0));
        let h = reference.plan(&map, Cell::new(5, 2), &[Cell::new(5, 6)]);
        assert_eq!(g[0].cell, goal_along(&map, Cell::new(5, 2), h, 2));
        assert_eq!(g[0].stamp, Stamp::ZERO);
        assert!(matches!(out[1], AsvOutput::Claim(c) if c.cell == g[0].cell));
        out.clear();
        // A drone-only state: its own pose did not move on: not due.
        n.handle(AsvInput::Poses(&[pose(a0, 3.0, 5, 2)]), &mut out);
        assert!(goals(&out).is_empty());
        // The move's end (2 cells of 10 m at 2 m/s = 10 s): due, wherever it ended.
        n.handle(AsvInput::Poses(&[pose(a0, 10.0, 5, 3)]), &mut out);
        assert_eq!(goals(&out).len(), 1);
    }

    #[test]
    fn a_guided_planner_decides_with_its_states_maps_in_consensus() {
        let mut n = AsvNode::new(
            loaded(),
            Roster::simulated(2, 1),
            AsvParams {
                planner: AsvPlanner::Greedy,
                ..AsvParams::default()
            },
            config(AgentId::asv(1), true),
        );
        assert!(n.guided());
        let mut out = Vec::new();
        n.handle(AsvInput::Time(Stamp::ZERO), &mut out);
        let (a0, a1) = (AgentId::asv(0), AgentId::asv(1));
        let t = Stamp::ZERO;
        n.handle(
            AsvInput::Poses(&[pose(a0, 0.0, 5, 2), pose(a1, 0.0, 5, 6)]),
            &mut out,
        );
        assert!(goals(&out).is_empty(), "no maps of the state yet");
        let mut importance = vec![0.0f32; 100];
        importance[5 * 10 + 4] = 5.0; // between the two
        let idleness = vec![1.0f32; 100];
        n.handle(
            AsvInput::Guidance {
                map: GuideMap::Estimate,
                stamp: t,
                field: &importance,
            },
            &mut out,
        );
        assert!(goals(&out).is_empty(), "the idleness map is still missing");
        n.handle(
            AsvInput::Guidance {
                map: GuideMap::Idleness,
                stamp: t,
                field: &idleness,
            },
            &mut out,
        );
        let g = goals(&out);
        assert_eq!(g.len(), 1);
        // The fleet's consensus over both ASVs, computed independently, gives this goal.
        let map = n.map().map.clone();
        let disk = Disk::new(2.0).unwrap();
        let scene = Scene {
            map: &map,
            importance: &importance,
            idleness: &idleness,
            disk: &disk,
            tau: 0.01,
            lambda: 1.0,
            movement_length: 2,
            tracks: None,
        };
        let fleet = [(a0, Cell::new(5, 2)), (a1, Cell::new(5, 6))].into();
        let plans = crate::Greedy::new(2).consensus(&scene, &fleet, &[a0, a1], &[]);
        assert_eq!(g[0].cell, plans[&a1].goal);
        assert_ne!(plans[&a0].goal, plans[&a1].goal);
        // A map of the wrong size is refused, not used.
        out.clear();
        n.handle(
            AsvInput::Guidance {
                map: GuideMap::Estimate,
                stamp: t,
                field: &[0.0; 3],
            },
            &mut out,
        );
        assert!(matches!(&out[..], [AsvOutput::Rejected(r)] if r.kind == RejectKind::Malformed));
    }

    #[test]
    fn free_running_waits_for_arrival_or_the_timeout() {
        let mut n = node(false);
        let mut out = Vec::new();
        let a0 = AgentId::asv(0);
        n.handle(AsvInput::Poses(&[pose(a0, 0.0, 5, 5)]), &mut out);
        let g = goals(&out)[0];
        out.clear();
        // In the goal cell before the move's time: not yet (one move per move period).
        n.handle(
            AsvInput::Poses(&[pose(a0, 6.0, g.cell.row, g.cell.col)]),
            &mut out,
        );
        assert!(goals(&out).is_empty());
        // Arrived and the time is up.
        n.handle(
            AsvInput::Poses(&[pose(a0, 10.5, g.cell.row, g.cell.col)]),
            &mut out,
        );
        assert_eq!(goals(&out).len(), 1);
        let g = goals(&out)[0];
        out.clear();
        // Stuck elsewhere: a new goal only after 3 × 10 s.
        n.handle(AsvInput::Poses(&[pose(a0, 30.0, 0, 0)]), &mut out);
        assert!(goals(&out).is_empty() || g.cell == Cell::new(0, 0));
        n.handle(AsvInput::Poses(&[pose(a0, 41.0, 0, 0)]), &mut out);
        assert_eq!(goals(&out).len(), 1);
        // The heartbeat re-sends the last claim.
        out.clear();
        n.handle(AsvInput::Wall(5.0), &mut out);
        assert!(matches!(out[..], [AsvOutput::Claim(_)]));
        out.clear();
        n.handle(AsvInput::Wall(5.5), &mut out);
        assert!(out.is_empty(), "once a second");
    }

    #[test]
    fn a_bridged_fix_becomes_the_vehicles_pose() {
        let mut n = node(false);
        let mut out = Vec::new();
        let c = Cell::new(4, 7);
        let at = n.map().georef.cell_to_latlon(c);
        n.handle(
            AsvInput::Fix {
                stamp: Stamp::from_secs_f64(1.0),
                at,
            },
            &mut out,
        );
        let p = out
            .iter()
            .find_map(|o| match o {
                AsvOutput::Pose(p) => Some(*p),
                _ => None,
            })
            .unwrap();
        assert_eq!((p.agent, p.cell), (AgentId::asv(0), c));
        assert_eq!(goals(&out).len(), 1, "and it plans from it");
        out.clear();
        n.handle(
            AsvInput::Fix {
                stamp: Stamp::from_secs_f64(2.0),
                at: LatLon::new(f64::NAN, 0.0),
            },
            &mut out,
        );
        assert!(matches!(&out[..], [AsvOutput::Rejected(r)] if r.kind == RejectKind::NoFix));
        out.clear();
        n.handle(
            AsvInput::Fix {
                stamp: Stamp::from_secs_f64(2.0),
                at: LatLon::new(-20.0, -57.3),
            },
            &mut out,
        );
        assert!(matches!(&out[..], [AsvOutput::Rejected(r)] if r.kind == RejectKind::OffMap));
    }

    #[test]
    fn a_pose_on_land_plans_from_the_nearest_water() {
        // Land on the west column: a fix there (a boat at the shore) must not give a goal on
        // land, which the world would refuse and the boat never reach.
        let map = GridMap::from_text(&"0 1 1 1 1\n".repeat(5)).unwrap();
        let mut n = AsvNode::new(
            LoadedMap {
                georef: Georeference::new(LatLon::new(-25.3, -57.3), 10.0, 5, 5).unwrap(),
                map: Arc::new(map),
                description: "shore".into(),
            },
            Roster::simulated(1, 1),
            AsvParams::default(),
            config(AgentId::asv(0), true),
        );
        let mut out = Vec::new();
        n.handle(AsvInput::Time(Stamp::ZERO), &mut out);
        n.handle(
            AsvInput::Poses(&[pose(AgentId::asv(0), 0.0, 2, 0)]),
            &mut out,
        );
        let g = goals(&out);
        assert_eq!(g.len(), 1);
        assert!(n.map().map.is_water(g[0].cell), "{g:?}");
        assert_eq!(
            n.pose().map(|p| p.cell),
            Some(Cell::new(2, 1)),
            "snapped east"
        );
    }

    #[test]
    fn goals_along_a_heading_stop_before_land() {
        let map = GridMap::from_text("0 0 0 0 0 0\n0 1 1 1 1 0\n0 0 0 0 0 0\n").unwrap();
        let east = Heading::from_action(2);
        assert_eq!(goal_along(&map, Cell::new(1, 1), east, 2), Cell::new(1, 3));
        assert_eq!(goal_along(&map, Cell::new(1, 3), east, 2), Cell::new(1, 4));
        assert_eq!(goal_along(&map, Cell::new(1, 4), east, 2), Cell::new(1, 4));
        assert_eq!(goal_along(&map, Cell::new(1, 4), None, 2), Cell::new(1, 4));
    }

    /// A well-formed input the planner must refuse, for the fuzzing below.
    #[derive(Clone, Copy, Debug)]
    enum Bad {
        /// A pose of a vehicle the fleet does not have.
        StrangerPose,
        /// Another ASV's pose off the map.
        PoseOffMap,
        /// Another ASV's pose stamped beyond the horizon.
        FuturePose,
        /// Another ASV's pose with a NaN yaw.
        NanPose,
        /// A claim of a vehicle the fleet does not have.
        StrangerClaim,
        /// Another ASV's claim of a goal off the map.
        ClaimOffMap,
        /// Another ASV's claim promising NaN.
        NanClaim,
        /// An estimate of the wrong size (guided planners only).
        ShortMap,
        /// An idleness map holding a NaN (guided planners only).
        NanMap,
    }

    fn bad() -> impl proptest::strategy::Strategy<Value = Bad> {
        use proptest::prelude::*;
        prop_oneof![
            Just(Bad::StrangerPose),
            Just(Bad::PoseOffMap),
            Just(Bad::FuturePose),
            Just(Bad::NanPose),
            Just(Bad::StrangerClaim),
            Just(Bad::ClaimOffMap),
            Just(Bad::NanClaim),
            Just(Bad::ShortMap),
            Just(Bad::NanMap),
        ]
    }

    /// One state of the clean stream: the fleet's time, both ASVs' poses, the other ASV's
    /// claim and, for a guided planner, the state's maps. Every 10 s, one move's time, so
    /// the planner is due at each.
    fn feed(n: &mut AsvNode, i: usize, cells: (usize, usize), out: &mut Vec<AsvOutput>) {
        let t = 10.0 * i as f64;
        let (a0, a1) = (AgentId::asv(0), AgentId::asv(1));
        let at = |k: usize| ((k / 10) as i32, (k % 10) as i32);
        let ((r0, c0), (r1, c1)) = (at(cells.0), at(cells.1));
        n.handle(AsvInput::Time(Stamp::from_secs_f64(t)), out);
        n.handle(
            AsvInput::Claim(&Claim {
                agent: a1,
                stamp: Stamp::from_secs_f64(t),
                cell: Cell::new(r1, c1),
                score: (i % 7) as f64,
            }),
            out,
        );
        n.handle(
            AsvInput::Poses(&[pose(a1, t, r1, c1), pose(a0, t, r0, c0)]),
            out,
        );
        if n.guided() {
            let importance: Vec<f32> = (0..100)
                .map(|k| ((k * 7 + i * 3) % 11) as f32 / 10.0)
                .collect();
            let idleness: Vec<f32> = (0..100).map(|k| ((k + i) % 5) as f32 / 4.0).collect();
            for (map, field) in [
                (GuideMap::Estimate, &importance),
                (GuideMap::Idleness, &idleness),
            ] {
                n.handle(
                    AsvInput::Guidance {
                        map,
                        stamp: Stamp::from_secs_f64(t),
                        field,
                    },
                    out,
                );
            }
        }
    }

    /// Sends `b` at state `i`; the refusal it must get, if the planner reads that input.
    fn inject(n: &mut AsvNode, b: Bad, i: usize, out: &mut Vec<AsvOutput>) -> Option<RejectKind> {
        let t = 10.0 * i as f64;
        let a1 = AgentId::asv(1);
        let claim = |agent, r, c, score| Claim {
            agent,
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(r, c),
            score,
        };
        let guided = n.guided();
        let mut bad_map = |field: &[f32], map| {
            n.handle(
                AsvInput::Guidance {
                    map,
                    stamp: Stamp::from_secs_f64(t),
                    field,
                },
                out,
            );
        };
        let kind = match b {
            Bad::ShortMap | Bad::NanMap if !guided => {
                // An unguided planner does not read the maps at all.
                bad_map(&[0.5; 3], GuideMap::Estimate);
                return None;
            }
            Bad::ShortMap => {
                bad_map(&[0.5; 99], GuideMap::Estimate);
                RejectKind::Malformed
            }
            Bad::NanMap => {
                let mut f = vec![0.5; 100];
                f[17] = f32::NAN;
                bad_map(&f, GuideMap::Idleness);
                RejectKind::OutOfRange
            }
            Bad::StrangerPose => {
                n.handle(AsvInput::Poses(&[pose(AgentId::asv(7), t, 1, 1)]), out);
                RejectKind::UnknownAgent
            }
            Bad::PoseOffMap => {
                n.handle(AsvInput::Poses(&[pose(a1, t, 10, 3)]), out);
                RejectKind::OffMap
            }
            Bad::FuturePose => {
                n.handle(AsvInput::Poses(&[pose(a1, t + 1e4, 1, 1)]), out);
                RejectKind::Future
            }
            Bad::NanPose => {
                let mut p = pose(a1, t, 1, 1);
                p.yaw = f64::NAN;
                n.handle(AsvInput::Poses(&[p]), out);
                RejectKind::NonFinite
            }
            Bad::StrangerClaim => {
                n.handle(AsvInput::Claim(&claim(AgentId::asv(9), 1, 1, 0.0)), out);
                RejectKind::UnknownAgent
            }
            Bad::ClaimOffMap => {
                n.handle(AsvInput::Claim(&claim(a1, -1, 0, 0.0)), out);
                RejectKind::OffMap
            }
            Bad::NanClaim => {
                n.handle(AsvInput::Claim(&claim(a1, 1, 1, f64::NAN)), out);
                RejectKind::NonFinite
            }
        };
        Some(kind)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// A lockstep planner (random mover or greedy) fed a clean stream, and the same
        /// stream with bad inputs mixed in: each bad input refused for its own reason, and
        /// the goals, claims and what the planner holds of the others identical to the clean
        /// run's.
        #[test]
        fn bad_input_leaves_the_decisions_identical(
            guided in proptest::bool::ANY,
            clean in proptest::collection::vec((0usize..100, 0usize..100), 1..25),
            noise in proptest::collection::vec((bad(), 0usize..25), 0..25),
        ) {
            let make = || {
                let planner = if guided { AsvPlanner::Greedy } else { AsvPlanner::Random };
                let mut n = AsvNode::new(
                    loaded(),
                    Roster::simulated(2, 1),
                    AsvParams { planner, ..AsvParams::default() },
                    config(AgentId::asv(0), true),
                );
                n.handle(AsvInput::Time(Stamp::ZERO), &mut Vec::new());
                n
            };
            let decisions = |out: &[AsvOutput]| -> Vec<AsvOutput> {
                out.iter().filter(|o| !matches!(o, AsvOutput::Rejected(_))).cloned().collect()
            };
            let mut reference = make();
            let mut clean_out = Vec::new();
            for (i, &cells) in clean.iter().enumerate() {
                feed(&mut reference, i, cells, &mut clean_out);
            }
            proptest::prop_assert_eq!(decisions(&clean_out).len(), clean_out.len(), "a clean run refuses nothing");
            proptest::prop_assert_eq!(goals(&clean_out).len(), clean.len(), "a goal every state");

            let mut fuzzed = make();
            let (mut want, mut got) = (Vec::new(), Vec::new());
            for (i, &cells) in clean.iter().enumerate() {
                for &(b, _) in noise.iter().filter(|n| n.1 % clean.len() == i) {
                    want.extend(inject(&mut fuzzed, b, i, &mut got));
                }
                feed(&mut fuzzed, i, cells, &mut got);
            }
            let mut refused: Vec<RejectKind> = got
                .iter()
                .filter_map(|o| match o {
                    AsvOutput::Rejected(r) => Some(r.kind),
                    _ => None,
                })
                .collect();
            let key = |k: &RejectKind| format!("{k:?}");
            refused.sort_by_key(key);
            want.sort_by_key(key);
            proptest::prop_assert_eq!(refused, want);
            proptest::prop_assert_eq!(decisions(&got), decisions(&clean_out));
            proptest::prop_assert_eq!(fuzzed.claims(), reference.claims());
            proptest::prop_assert_eq!(fuzzed.goal(), reference.goal());
        }
    }
}
