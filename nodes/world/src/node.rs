//! The `world_sim` node's handler: one code path for the headless bus and the DDS shell.
//!
//! [`WorldNode`] wraps the [`World`] core and speaks the live protocol: goals and claims from
//! the planners come in, and out go what the simulated vehicles' hardware would publish
//! (poses, water samples, raw camera captures), the clock, the ground truth and, in lockstep,
//! the [`Watermarks`] of every state.
//!
//! # Lockstep (deterministic)
//!
//! The world publishes a state (the data of the event just run, the poses of the vehicles
//! that acted, the watermarks, then the clock) and advances only when every output owed for
//! that state has arrived: an estimate and the idleness maps stamped with it, and a goal and a
//! claim from every vehicle that finished its action. So the fleet's results do not depend on
//! DDS latency, and the DDS fleet reproduces the headless one bit for bit. A vehicle whose
//! planner stays silent for `vehicle_timeout_s` goes offline rather than stall the fleet; an
//! estimator or coordinator that answered before and stops answering is waited for that long
//! too, then skipped, with a notice. Silence is counted in time the world itself ran
//! ([`AwakeClock`]), so a world that was frozen does not wake to drop the whole fleet.
//!
//! # Free running (sim time at a real-time factor, or wall time)
//!
//! Every vehicle acts on its own ([`Schedule::PerVehicle`]): a goal starts a move at once,
//! time runs by the clock given in [`WorldInput::Wall`], poses go out every
//! `pose_period_s` besides at the end of every move, and nothing waits for anyone.
use std::collections::BTreeMap;

use hetpatrol_grid::{Cell, Enu, Georeference, GridMap, LoadedMap, NoiseKind};
use hetpatrol_protocol::{
    AgentId, AgentKind, AwakeClock, Claim, Goal, Kinematics, Reject, RejectKind, Roster,
    SampleReport, SnapshotReport, Stamp, VehiclePose, Watermarks,
};

use crate::world::Schedule;
use crate::{Agent, AsvCommand, CommandError, Event, World, WorldError, WorldParams};

/// Where stamps count from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeBase {
    /// Sim time from 0, published on `/clock`.
    Sim,
    /// Wall time: stamps are `epoch` plus the seconds run (real time, no `/clock`).
    Wall {
        /// The wall-clock stamp of the start.
        epoch: Stamp,
    },
}

/// How a world run goes and ends.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// Deterministic mode: advance only when every owed output of a state is in.
    pub lockstep: bool,
    /// Where stamps count from.
    pub time: TimeBase,
    /// Sim seconds per wall second; 0 = as fast as the fleet answers (lockstep only).
    pub rtf: f64,
    /// Stop after this many events.
    pub max_events: Option<u64>,
    /// Stop after the first event at or past this sim time (seconds).
    pub max_sim_time_s: Option<f64>,
    /// Lockstep: wait for the estimate of every state.
    pub wait_for_estimate: bool,
    /// Lockstep: wait for the idleness maps of every state.
    pub wait_for_idleness: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            lockstep: true,
            time: TimeBase::Sim,
            rtf: 0.0,
            max_events: None,
            max_sim_time_s: None,
            wait_for_estimate: true,
            wait_for_idleness: true,
        }
    }
}

/// What the world takes in.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldInput {
    /// The wall clock: seconds since the node started. Drives pacing, free-running time and
    /// the planners' heartbeat timeouts.
    Wall(f64),
    /// A planner's goal for its vehicle.
    Goal(Goal),
    /// A planner's claim (its promised reward, and its heartbeat).
    Claim(Claim),
    /// The estimator published the estimate of this state.
    Estimate(Stamp),
    /// The coordinator published the idleness maps of this state.
    Idleness(Stamp),
    /// Where an external (real) vehicle is: an obstacle to simulated ASVs.
    ExternalPose(VehiclePose),
    /// Lockstep: advance if the current state has every owed output (and pacing allows).
    Advance,
}

/// What the world sends out.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldOutput {
    /// The map and its datum (read them from [`WorldNode::map`]); once, at the start.
    Map,
    /// The ground truth as of this stamp ([`WorldNode::truth`]); at the start and whenever it
    /// changes.
    Truth(Stamp),
    /// Sim time (only with [`TimeBase::Sim`]).
    Clock(Stamp),
    /// Where simulated vehicles are: one TF message, and each vehicle's pose and fix.
    Poses {
        /// Their stamp.
        stamp: Stamp,
        /// One per vehicle.
        poses: Vec<VehiclePose>,
    },
    /// A water sample of a simulated ASV's probe.
    Sample(SampleReport),
    /// A raw capture of a simulated drone's camera.
    Capture(SnapshotReport),
    /// Lockstep: every data message of this state is out.
    Tick(Watermarks),
    /// A vehicle whose planner went silent was taken off the lake.
    Offline(AgentId),
    /// A vehicle came back.
    Online(AgentId),
    /// Something worth a warning (a node skipped after a timeout).
    Notice(String),
    /// A refused input.
    Rejected(Reject),
    /// The run reached its end with the state at this stamp.
    Done(Stamp),
}

/// What a lockstep state still waits for.
#[derive(Clone, Debug, Default)]
struct Barrier {
    stamp: Stamp,
    goals: BTreeMap<AgentId, Option<Cell>>,
    scores: BTreeMap<AgentId, Option<f64>>,
    estimate: bool,
    idleness: bool,
    committed: bool,
    since: f64,
}

/// The world simulator's handler.
#[derive(Debug)]
pub struct WorldNode {
    world: World,
    loaded: LoadedMap,
    kin: Kinematics,
    cfg: WorldConfig,
    timeout_s: f64,
    pose_period_s: f64,
    roster: Roster,
    sim_asvs: Vec<AgentId>,
    sim_drones: Vec<AgentId>,
    sequences: BTreeMap<AgentId, u32>,
    heard: BTreeMap<AgentId, f64>,
    scores: BTreeMap<AgentId, f64>,
    /// Each vehicle's latest goal: the state it answered, and the cell.
    last_goal: BTreeMap<AgentId, (Stamp, Cell)>,
    pending_flights: BTreeMap<usize, Cell>,
    yaw: BTreeMap<AgentId, f64>,
    external: BTreeMap<AgentId, Cell>,
    barrier: Option<Barrier>,
    estimator_seen: bool,
    coordinator_seen: bool,
    event: Event,
    wall: f64,
    /// What silence is judged by: the wall less this node's own stalls.
    awake: AwakeClock,
    last_pose_s: f64,
    stamp: Stamp,
    truth_changes: bool,
    done: bool,
}

impl WorldNode {
    /// A world over `loaded` with `params`. Returns notes on starts that moved to water.
    ///
    /// # Errors
    /// Parameters out of range, or `lockstep` with external vehicles (a real vehicle never
    /// waits) or free running at `rtf` 0.
    pub fn new(
        loaded: LoadedMap,
        params: &WorldParams,
        cfg: WorldConfig,
    ) -> Result<(WorldNode, Vec<String>), WorldError> {
        use hetpatrol_params::{Invalid, Validate};
        params.validate()?;
        let roster = params.roster()?;
        params.check_lockstep(cfg.lockstep)?;
        if !(cfg.rtf.is_finite() && cfg.rtf >= 0.0) || (!cfg.lockstep && cfg.rtf <= 0.0) {
            return Err(Invalid::new(
                "rtf",
                cfg.rtf,
                "must be > 0 without lockstep (0, as fast as possible, needs lockstep)",
            )
            .into());
        }
        let sim_asvs: Vec<AgentId> = (0..roster.asvs)
            .map(AgentId::asv)
            .filter(|&a| roster.is_simulated(a))
            .collect();
        let sim_drones: Vec<AgentId> = (0..roster.drones)
            .map(AgentId::drone)
            .filter(|&a| roster.is_simulated(a))
            .collect();
        // The simulation core knows only the vehicles it simulates.
        let mut core_params = params.clone();
        core_params.external_vehicles.clear();
        core_params.asv_starts = sim_asvs.iter().map(|a| params.asv_starts[a.k()]).collect();
        core_params.drone_starts = sim_drones
            .iter()
            .map(|a| params.drone_starts[a.k()])
            .collect();
        if core_params.asv_starts.is_empty() {
            // Every ASV is real: the core still needs one to exist; keep it offline.
            core_params.asv_starts = params.asv_starts[..1].to_vec();
        }
        let schedule = if cfg.lockstep {
            Schedule::Fleet
        } else {
            Schedule::PerVehicle
        };
        let (mut world, notes) = World::new(loaded.map.clone(), &core_params, schedule)?;
        if sim_asvs.is_empty() {
            world.set_online(Agent::Asv(0), false);
        }
        let truth_changes = params.ground_truth.changes();
        let node = WorldNode {
            kin: params.kinematics(),
            timeout_s: params.vehicle_timeout_s,
            pose_period_s: params.pose_period_s,
            sequences: sim_asvs
                .iter()
                .chain(&sim_drones)
                .map(|&a| (a, 0))
                .collect(),
            roster,
            sim_asvs,
            sim_drones,
            heard: BTreeMap::new(),
            scores: BTreeMap::new(),
            last_goal: BTreeMap::new(),
            pending_flights: BTreeMap::new(),
            yaw: BTreeMap::new(),
            external: BTreeMap::new(),
            barrier: None,
            estimator_seen: false,
            coordinator_seen: false,
            event: Event::default(),
            wall: 0.0,
            awake: AwakeClock::default(),
            last_pose_s: 0.0,
            stamp: Stamp::ZERO,
            truth_changes,
            done: false,
            world,
            loaded,
            cfg,
        };
        Ok((node, notes))
    }

    /// Starts a new episode of `seed`: new ground truth, every vehicle at its start and
    /// online, nothing published yet (call [`WorldNode::start`]).
    pub fn reset(&mut self, seed: u64) {
        self.world.reset(seed);
        for s in self.sequences.values_mut() {
            *s = 0;
        }
        self.heard.clear();
        self.scores.clear();
        self.last_goal.clear();
        self.pending_flights.clear();
        self.yaw.clear();
        self.barrier = None;
        self.event = Event::default();
        self.wall = 0.0;
        self.awake = AwakeClock::default();
        self.last_pose_s = 0.0;
        self.stamp = Stamp::ZERO;
        self.done = false;
    }

    /// The event of the latest state.
    pub fn last_event(&self) -> &Event {
        &self.event
    }

    /// The map.
    pub fn map(&self) -> &GridMap {
        &self.loaded.map
    }

    /// The map's georeference (the datum).
    pub fn georef(&self) -> &Georeference {
        &self.loaded.georef
    }

    /// The world core.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The ground truth's values, row-major.
    pub fn truth(&self) -> &[f32] {
        self.world.truth().values()
    }

    /// The vehicle speeds.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// The fleet.
    pub fn roster(&self) -> &Roster {
        &self.roster
    }

    /// The stamp of the latest state.
    pub fn stamp(&self) -> Stamp {
        self.stamp
    }

    /// Whether the run is over.
    pub fn done(&self) -> bool {
        self.done
    }

    /// The stamp of sim time `units` (thesis units).
    fn stamp_of(&self, units: f64) -> Stamp {
        let s = Stamp::from_secs_f64(units * self.kin.unit_s());
        match self.cfg.time {
            TimeBase::Sim => s,
            TimeBase::Wall { epoch } => Stamp::from_nanos(epoch.nanos().saturating_add(s.nanos())),
        }
    }

    /// Sim seconds since the start of `stamp`.
    fn secs_of(&self, stamp: Stamp) -> f64 {
        match self.cfg.time {
            TimeBase::Sim => stamp.as_secs_f64(),
            TimeBase::Wall { epoch } => stamp.secs_since(epoch),
        }
    }

    /// What the lockstep is waiting for, for a log line; empty when nothing.
    pub fn waiting(&self) -> String {
        let Some(b) = &self.barrier else {
            return String::new();
        };
        let mut parts = Vec::new();
        if !b.estimate {
            parts.push("the estimate".to_owned());
        }
        if !b.idleness {
            parts.push("the idleness maps".to_owned());
        }
        for (a, g) in &b.goals {
            if g.is_none() {
                parts.push(format!("{a}'s goal"));
            }
        }
        for (a, s) in &b.scores {
            if s.is_none() {
                parts.push(format!("{a}'s claim"));
            }
        }
        if parts.is_empty() {
            return String::new();
        }
        format!("state {} waits for {}", b.stamp, parts.join(", "))
    }

    /// The wall time (seconds since start) at which the world next has something to do on
    /// its own, if it knows.
    pub fn wake_at(&self) -> Option<f64> {
        if self.done {
            return None;
        }
        let rtf = self.cfg.rtf;
        if self.cfg.lockstep {
            let b = self.barrier.as_ref()?;
            if !b.committed || rtf <= 0.0 {
                return None;
            }
            let t = self.world.next_time()? * self.kin.unit_s();
            return Some(t / rtf);
        }
        let next_event = self.world.next_time().map(|t| t * self.kin.unit_s());
        let next_pose = self.last_pose_s + self.pose_period_s;
        let t = next_event.map_or(next_pose, |e| e.min(next_pose));
        Some(t / rtf)
    }

    /// Publishes the initial state: map, ground truth, every vehicle's pose and, in lockstep,
    /// the first (empty) watermarks; then waits for the first goals.
    pub fn start(&mut self, out: &mut Vec<WorldOutput>) {
        out.push(WorldOutput::Map);
        self.stamp = self.stamp_of(0.0);
        out.push(WorldOutput::Truth(self.stamp));
        let poses = self.all_poses(self.stamp);
        out.push(WorldOutput::Poses {
            stamp: self.stamp,
            poses,
        });
        if self.cfg.lockstep {
            out.push(WorldOutput::Tick(self.watermarks()));
            self.open_barrier();
        }
        if self.cfg.time == TimeBase::Sim {
            out.push(WorldOutput::Clock(self.stamp));
        }
    }

    /// Handles one input.
    pub fn handle(&mut self, input: WorldInput, out: &mut Vec<WorldOutput>) {
        match input {
            WorldInput::Wall(t) => {
                self.wall = self.wall.max(t);
                self.awake.tick(t);
                self.check_liveness(out);
                if self.cfg.lockstep {
                    self.try_advance(out);
                } else {
                    self.run_free(out);
                }
            }
            WorldInput::Advance => {
                if self.cfg.lockstep {
                    self.try_advance(out);
                }
            }
            WorldInput::Goal(g) => self.goal(g, out),
            WorldInput::Claim(c) => self.claim(c, out),
            WorldInput::Estimate(s) => {
                self.estimator_seen = true;
                if let Some(b) = self.barrier.as_mut().filter(|b| b.stamp == s) {
                    b.estimate = true;
                }
            }
            WorldInput::Idleness(s) => {
                self.coordinator_seen = true;
                if let Some(b) = self.barrier.as_mut().filter(|b| b.stamp == s) {
                    b.idleness = true;
                }
            }
            WorldInput::ExternalPose(p) => {
                if let Err(r) = p.check(&self.roster, &self.loaded.map) {
                    out.push(WorldOutput::Rejected(r));
                } else if !self.roster.is_simulated(p.agent) {
                    if p.agent.is_asv() {
                        self.external.insert(p.agent, p.cell);
                        let cells: Vec<Cell> = self.external.values().copied().collect();
                        self.world.set_obstacles(&cells);
                    }
                } else {
                    out.push(WorldOutput::Rejected(Reject::new(
                        RejectKind::UnknownAgent,
                        format!("{} is not an external vehicle of this fleet", p.agent),
                    )));
                }
            }
        }
    }

    fn sim_index(&self, a: AgentId) -> Option<usize> {
        match a.kind {
            AgentKind::Asv => self.sim_asvs.iter().position(|&x| x == a),
            AgentKind::Drone => self.sim_drones.iter().position(|&x| x == a),
        }
    }

    fn online(&self, a: AgentId) -> bool {
        match (a.kind, self.sim_index(a)) {
            (AgentKind::Asv, Some(i)) => self.world.asv_online(i),
            (AgentKind::Drone, Some(i)) => self.world.drone_online(i),
            _ => false,
        }
    }

    fn goal(&mut self, g: Goal, out: &mut Vec<WorldOutput>) {
        if !self.roster.contains(g.agent) {
            out.push(WorldOutput::Rejected(Reject::new(
                RejectKind::UnknownAgent,
                format!("goal for {}, which is not in this fleet", g.agent),
            )));
            return;
        }
        let Some(i) = self.sim_index(g.agent) else {
            // A real vehicle's goal: its autopilot takes it, not the simulator.
            return;
        };
        if !self.loaded.map.is_water(g.cell) {
            let kind = if self.loaded.map.contains(g.cell) {
                RejectKind::NotWater
            } else {
                RejectKind::OffMap
            };
            out.push(WorldOutput::Rejected(Reject::new(
                kind,
                format!("goal {} for {} is not a water cell", g.cell, g.agent),
            )));
            return;
        }
        if self
            .last_goal
            .get(&g.agent)
            .is_some_and(|&(s, _)| g.stamp < s)
        {
            return; // superseded
        }
        if self.cfg.lockstep {
            let Some(b) = self.barrier.as_mut() else {
                return;
            };
            if g.stamp > b.stamp {
                out.push(WorldOutput::Rejected(Reject::new(
                    RejectKind::Future,
                    format!(
                        "goal of {} for {} while the state is {}",
                        g.agent, g.stamp, b.stamp
                    ),
                )));
                return;
            }
            if g.stamp < b.stamp {
                return; // an answer to an older state
            }
            match b.goals.get_mut(&g.agent) {
                Some(slot) => *slot = Some(g.cell),
                None => {
                    // Not owed (a vehicle that just came back): it joins the next move.
                    if !b.committed && self.online(g.agent) {
                        let score = self.scores.get(&g.agent).copied().unwrap_or(0.0);
                        self.command(i, g.agent, g.cell, score, out);
                    }
                }
            }
        } else {
            let score = self.scores.get(&g.agent).copied().unwrap_or(0.0);
            self.command(i, g.agent, g.cell, score, out);
        }
        self.last_goal.insert(g.agent, (g.stamp, g.cell));
    }

    fn claim(&mut self, c: Claim, out: &mut Vec<WorldOutput>) {
        if let Err(r) = c.check(&self.roster, &self.loaded.map) {
            out.push(WorldOutput::Rejected(r));
            return;
        }
        self.heard.insert(c.agent, self.awake.now());
        if self.sim_index(c.agent).is_some() && !self.online(c.agent) {
            self.bring_online(c.agent, out);
        }
        self.scores.insert(c.agent, c.score);
        if let Some(slot) = self
            .barrier
            .as_mut()
            .filter(|b| b.stamp == c.stamp)
            .and_then(|b| b.scores.get_mut(&c.agent))
        {
            *slot = Some(c.score);
        }
    }

    fn command(
        &mut self,
        i: usize,
        a: AgentId,
        cell: Cell,
        score: f64,
        out: &mut Vec<WorldOutput>,
    ) {
        let r = match a.kind {
            AgentKind::Asv => self.world.command_asv(
                i,
                AsvCommand {
                    target: cell,
                    promised_reward: score,
                },
            ),
            AgentKind::Drone => match self.world.command_drone(i, cell) {
                Err(CommandError::Busy(_)) if !self.cfg.lockstep => {
                    // Free running: the new photo position follows the current flight.
                    self.pending_flights.insert(i, cell);
                    Ok(())
                }
                r => r,
            },
        };
        if let Err(e) = r {
            out.push(WorldOutput::Rejected(Reject::new(
                RejectKind::Refused,
                format!("{a}: {e}"),
            )));
        }
    }

    fn bring_online(&mut self, a: AgentId, out: &mut Vec<WorldOutput>) {
        let Some(i) = self.sim_index(a) else {
            return;
        };
        let agent = match a.kind {
            AgentKind::Asv => Agent::Asv(i),
            AgentKind::Drone => Agent::Drone(i),
        };
        self.world.set_online(agent, true);
        out.push(WorldOutput::Online(a));
        // Its planner needs to see where it is before it can answer.
        let pose = self.pose_of(a, self.stamp);
        out.push(WorldOutput::Poses {
            stamp: self.stamp,
            poses: vec![pose],
        });
        if let Some(b) = self.barrier.as_mut().filter(|b| !b.committed) {
            // A planner answers each state once: a goal it gave for this state before it
            // went offline still stands, or the state would wait for it for ever.
            let given = self
                .last_goal
                .get(&a)
                .filter(|(s, _)| *s == b.stamp)
                .map(|&(_, c)| c);
            b.goals.insert(a, given);
            b.scores.insert(a, None);
        }
    }

    fn take_offline(&mut self, a: AgentId, out: &mut Vec<WorldOutput>) {
        let Some(i) = self.sim_index(a) else {
            return;
        };
        let agent = match a.kind {
            AgentKind::Asv => Agent::Asv(i),
            AgentKind::Drone => Agent::Drone(i),
        };
        self.world.set_online(agent, false);
        self.pending_flights.remove(&i);
        if let Some(b) = self.barrier.as_mut() {
            b.goals.remove(&a);
            b.scores.remove(&a);
        }
        out.push(WorldOutput::Offline(a));
    }

    /// Vehicles whose planner went silent go offline; in lockstep, an estimator or
    /// coordinator that answered before and is now silent is skipped.
    fn check_liveness(&mut self, out: &mut Vec<WorldOutput>) {
        let now = self.awake.now();
        let lost: Vec<AgentId> = self
            .heard
            .iter()
            .filter(|&(&a, &t)| now - t > self.timeout_s && self.online(a))
            .map(|(&a, _)| a)
            .collect();
        for a in lost {
            self.take_offline(a, out);
        }
        let timeout = self.timeout_s;
        let (est_seen, coord_seen) = (self.estimator_seen, self.coordinator_seen);
        if let Some(b) = self.barrier.as_mut() {
            if now - b.since > timeout {
                if !b.estimate && est_seen {
                    b.estimate = true;
                    out.push(WorldOutput::Notice(format!(
                        "no estimate for state {} within {timeout} s: going on without it",
                        b.stamp
                    )));
                }
                if !b.idleness && coord_seen {
                    b.idleness = true;
                    out.push(WorldOutput::Notice(format!(
                        "no idleness maps for state {} within {timeout} s: going on without them",
                        b.stamp
                    )));
                }
            }
        }
    }

    fn open_barrier(&mut self) {
        let mut goals = BTreeMap::new();
        if !self.done {
            for agent in self.world.waiting_for() {
                match agent {
                    Agent::AsvFleet => {
                        for (i, &a) in self.sim_asvs.iter().enumerate() {
                            if self.world.asv_waiting(i) {
                                goals.insert(a, None);
                            }
                        }
                    }
                    Agent::Asv(i) => {
                        goals.insert(self.sim_asvs[i], None);
                    }
                    Agent::Drone(i) => {
                        goals.insert(self.sim_drones[i], None);
                    }
                }
            }
        }
        let scores = goals.keys().map(|&a| (a, None)).collect();
        self.barrier = Some(Barrier {
            stamp: self.stamp,
            goals,
            scores,
            estimate: !self.cfg.wait_for_estimate,
            idleness: !self.cfg.wait_for_idleness,
            committed: false,
            since: self.awake.now(),
        });
    }

    fn try_advance(&mut self, out: &mut Vec<WorldOutput>) {
        let Some(b) = self.barrier.as_ref() else {
            return;
        };
        let complete = b.estimate
            && b.idleness
            && b.goals.values().all(Option::is_some)
            && b.scores.values().all(Option::is_some);
        if !complete {
            return;
        }
        if self.done {
            self.barrier = None;
            out.push(WorldOutput::Done(self.stamp));
            return;
        }
        if !b.committed {
            let orders: Vec<(AgentId, Cell, f64)> = b
                .goals
                .iter()
                .filter_map(|(&a, g)| {
                    let score = b.scores.get(&a).copied().flatten().unwrap_or(0.0);
                    g.map(|c| (a, c, score))
                })
                .collect();
            for (a, cell, score) in orders {
                if let Some(i) = self.sim_index(a) {
                    self.command(i, a, cell, score, out);
                }
            }
            if let Some(b) = self.barrier.as_mut() {
                b.committed = true;
            }
        }
        if self.cfg.rtf > 0.0 {
            if let Some(t) = self.world.next_time() {
                if t * self.kin.unit_s() / self.cfg.rtf > self.wall {
                    return; // paced: the shell wakes us at `wake_at`
                }
            }
        }
        let mut event = std::mem::take(&mut self.event);
        if self.world.advance(&mut event).is_err() {
            // Nothing can move: every vehicle offline or still owing; wait for them.
            self.event = event;
            if let Some(b) = self.barrier.as_mut() {
                b.committed = false;
            }
            return;
        }
        self.publish_event(&event, out);
        self.event = event;
        out.push(WorldOutput::Tick(self.watermarks()));
        if self.cfg.time == TimeBase::Sim {
            out.push(WorldOutput::Clock(self.stamp));
        }
        self.check_done();
        self.open_barrier();
    }

    fn check_done(&mut self) {
        let secs = self.secs_of(self.stamp);
        self.done = self
            .cfg
            .max_events
            .is_some_and(|m| self.world.events() >= m)
            || self.cfg.max_sim_time_s.is_some_and(|t| secs >= t);
    }

    fn run_free(&mut self, out: &mut Vec<WorldOutput>) {
        if self.done {
            return;
        }
        let now_s = self.wall * self.cfg.rtf;
        let units = now_s / self.kin.unit_s();
        let mut event = std::mem::take(&mut self.event);
        while self.world.advance_until(units, &mut event) {
            self.publish_event(&event, out);
            for k in event.captured_drones().collect::<Vec<_>>() {
                if let Some(cell) = self.pending_flights.remove(&k) {
                    let a = self.sim_drones[k];
                    let score = self.scores.get(&a).copied().unwrap_or(0.0);
                    self.command(k, a, cell, score, out);
                }
            }
            self.check_done();
            if self.done {
                self.event = event;
                out.push(WorldOutput::Done(self.stamp));
                return;
            }
        }
        self.event = event;
        let stamp = self.stamp_of(units);
        self.stamp = self.stamp.max(stamp);
        if now_s - self.last_pose_s >= self.pose_period_s {
            self.last_pose_s = now_s;
            let poses = self.all_poses(stamp);
            if !poses.is_empty() {
                out.push(WorldOutput::Poses { stamp, poses });
            }
        }
        if self.cfg.time == TimeBase::Sim {
            out.push(WorldOutput::Clock(stamp));
        }
        self.done = self.cfg.max_sim_time_s.is_some_and(|t| now_s >= t);
        if self.done {
            out.push(WorldOutput::Done(stamp));
        }
    }

    fn next_sequence(&mut self, a: AgentId) -> u32 {
        let s = self.sequences.entry(a).or_insert(0);
        let n = *s;
        *s = s.wrapping_add(1);
        n
    }

    fn publish_event(&mut self, event: &Event, out: &mut Vec<WorldOutput>) {
        self.stamp = self.stamp_of(event.time);
        let stamp = self.stamp;
        let mut poses = Vec::new();
        for k in event.acted_asvs() {
            let a = self.sim_asvs[k];
            let report = &event.asvs[k];
            for &sample in &report.samples {
                let sequence = self.next_sequence(a);
                out.push(WorldOutput::Sample(SampleReport {
                    agent: a,
                    stamp,
                    sequence,
                    sample,
                }));
            }
            let (start, end) = (report.start, report.motion.end);
            if start != end {
                self.yaw
                    .insert(a, yaw_of((end.row - start.row, end.col - start.col)));
            }
            poses.push(self.pose_of(a, stamp));
        }
        for k in event.captured_drones() {
            let a = self.sim_drones[k];
            let d = &event.drones[k];
            let sequence = self.next_sequence(a);
            out.push(WorldOutput::Capture(SnapshotReport {
                agent: a,
                stamp,
                sequence,
                filter: NoiseKind::NoNoise,
                patch: d.capture.clone(),
            }));
            if d.start != d.cell {
                self.yaw.insert(
                    a,
                    yaw_of((d.cell.row - d.start.row, d.cell.col - d.start.col)),
                );
            }
            poses.push(self.pose_of(a, stamp));
        }
        if self.truth_changes {
            out.push(WorldOutput::Truth(stamp));
        }
        if !poses.is_empty() {
            out.push(WorldOutput::Poses { stamp, poses });
        }
    }

    /// How many samples and snapshots each agent has published so far (sequences `0..next`),
    /// as of the current state: what the lockstep ticks announce, in any time mode.
    pub fn published(&self) -> Watermarks {
        self.watermarks()
    }

    fn watermarks(&self) -> Watermarks {
        Watermarks {
            stamp: self.stamp,
            next: self.sequences.iter().map(|(&a, &n)| (a, n)).collect(),
        }
    }

    fn pose_of(&self, a: AgentId, stamp: Stamp) -> VehiclePose {
        let (cell, position) = match (a.kind, self.sim_index(a)) {
            (AgentKind::Asv, Some(i)) => {
                let c = self.world.asvs()[i];
                (c, self.loaded.georef.cell_to_enu(c))
            }
            (AgentKind::Drone, Some(i)) => {
                let c = self.world.drones()[i];
                let from = self.loaded.georef.cell_to_enu(c);
                match self.world.flight(i).filter(|_| !self.cfg.lockstep) {
                    // Free running: a drone in flight is where it is on its way.
                    Some((target, f)) => {
                        let to = self.loaded.georef.cell_to_enu(target);
                        let p =
                            Enu::new(from.x + f * (to.x - from.x), from.y + f * (to.y - from.y));
                        (self.loaded.georef.enu_to_cell(p).unwrap_or(c), p)
                    }
                    None => (c, from),
                }
            }
            _ => (Cell::default(), Enu::new(0.0, 0.0)),
        };
        VehiclePose {
            agent: a,
            stamp,
            cell,
            position,
            yaw: self.yaw.get(&a).copied().unwrap_or(0.0),
        }
    }

    fn all_poses(&self, stamp: Stamp) -> Vec<VehiclePose> {
        self.sim_asvs
            .iter()
            .chain(&self.sim_drones)
            .filter(|&&a| self.online(a))
            .map(|&a| self.pose_of(a, stamp))
            .collect()
    }
}

/// Yaw (ENU, counter-clockwise from east) of a grid direction `(d_row, d_col)`: rows run
/// south.
pub fn yaw_of(delta: (i32, i32)) -> f64 {
    f64::from(-delta.0).atan2(f64::from(delta.1))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_grid::MapSource;
    use std::sync::Arc;

    const LAKE: &str = "1 1 1 1 1 1 1 1\n1 1 1 1 1 1 1 1\n1 1 1 1 1 1 1 1\n1 1 1 1 1 1 1 1\n1 1 1 1 1 1 1 1\n1 1 1 1 1 1 1 1\n";

    fn loaded(cell_size_m: f64) -> LoadedMap {
        let map = GridMap::from_text(LAKE).expect("valid");
        LoadedMap {
            georef: Georeference::unreferenced(cell_size_m, map.rows(), map.cols()).expect("ok"),
            map: Arc::new(map),
            description: "test".into(),
        }
    }

    fn params() -> WorldParams {
        WorldParams {
            cell_size_m: 10.0,
            asv_speed_mps: 2.0,
            asv_starts: vec![[1, 1], [4, 1]],
            drone_starts: vec![[3, 6]],
            influence_side: 3,
            ..WorldParams::default()
        }
    }

    fn node(cfg: WorldConfig) -> WorldNode {
        WorldNode::new(loaded(10.0), &params(), cfg)
            .expect("valid")
            .0
    }

    fn answer(
        n: &mut WorldNode,
        stamp: Stamp,
        goals: &[(AgentId, Cell)],
        out: &mut Vec<WorldOutput>,
    ) {
        for &(a, cell) in goals {
            n.handle(
                WorldInput::Goal(Goal {
                    agent: a,
                    stamp,
                    cell,
                }),
                out,
            );
            heartbeat(n, a, stamp, cell, out);
        }
        n.handle(WorldInput::Estimate(stamp), out);
        n.handle(WorldInput::Idleness(stamp), out);
        n.handle(WorldInput::Advance, out);
    }

    /// The wall clock from `from` to `to` as a running node's loop gives it: in steps of a
    /// tenth of a second.
    fn walk(n: &mut WorldNode, from: f64, to: f64, out: &mut Vec<WorldOutput>) {
        let steps = ((to - from) / 0.1).round() as usize;
        for k in 1..=steps {
            n.handle(WorldInput::Wall(from + 0.1 * k as f64), out);
        }
    }

    fn heartbeat(
        n: &mut WorldNode,
        a: AgentId,
        stamp: Stamp,
        cell: Cell,
        out: &mut Vec<WorldOutput>,
    ) {
        n.handle(
            WorldInput::Claim(Claim {
                agent: a,
                stamp,
                cell,
                score: 0.0,
            }),
            out,
        );
    }

    fn ticks(out: &[WorldOutput]) -> Vec<Watermarks> {
        out.iter()
            .filter_map(|o| match o {
                WorldOutput::Tick(w) => Some(w.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn lockstep_waits_for_every_owed_output_then_runs_one_event() {
        let mut n = node(WorldConfig::default());
        let mut out = Vec::new();
        n.start(&mut out);
        assert!(matches!(out[0], WorldOutput::Map));
        assert!(
            matches!(&out[2], WorldOutput::Poses { poses, .. } if poses.len() == 3),
            "every vehicle's pose at the start"
        );
        assert_eq!(ticks(&out).len(), 1);
        out.clear();
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        // Everything but the drone's claim: no event yet.
        n.handle(
            WorldInput::Goal(Goal {
                agent: d0,
                stamp: Stamp::ZERO,
                cell: Cell::new(3, 0),
            }),
            &mut out,
        );
        answer(
            &mut n,
            Stamp::ZERO,
            &[(a0, Cell::new(1, 3)), (a1, Cell::new(4, 3))],
            &mut out,
        );
        assert!(ticks(&out).is_empty(), "{}", n.waiting());
        assert!(n.waiting().contains("drone_0's claim"), "{}", n.waiting());
        n.handle(
            WorldInput::Claim(Claim {
                agent: d0,
                stamp: Stamp::ZERO,
                cell: Cell::new(3, 0),
                score: 0.0,
            }),
            &mut out,
        );
        n.handle(WorldInput::Advance, &mut out);
        // The drone flies 6 cells at 11.67 × 2 m/s (2.57 s), before the ASV fleet's move
        // (2 cells of 10 m at 2 m/s: 10 s).
        let t = ticks(&out);
        assert_eq!(t.len(), 1);
        let flight = 6.0 * 10.0 / (2.0 * 11.67);
        assert_eq!(t[0].stamp, Stamp::from_secs_f64(flight));
        assert!(out
            .iter()
            .any(|o| matches!(o, WorldOutput::Capture(c) if c.agent == d0)));
        assert!(!out.iter().any(|o| matches!(o, WorldOutput::Sample(_))));
        assert_eq!(
            t[0].next,
            vec![(a0, 0), (a1, 0), (d0, 1)],
            "one capture so far"
        );
        // Only the drone owes a goal now; the ASVs' move is under way.
        out.clear();
        let s = n.stamp();
        n.handle(WorldInput::Estimate(s), &mut out);
        n.handle(WorldInput::Idleness(s), &mut out);
        assert!(n.waiting().contains("drone_0's goal") && !n.waiting().contains("asv_0"));
        // Two more photos (3 and 3.85 s) and the fleet's move ends at 10 s.
        let mut stamps = Vec::new();
        let mut samples = Vec::new();
        for target in [Cell::new(3, 7), Cell::new(0, 0), Cell::new(5, 5)] {
            out.clear();
            let s = n.stamp();
            answer(&mut n, s, &[(d0, target)], &mut out);
            stamps.push(ticks(&out)[0].stamp);
            samples.extend(out.iter().filter_map(|o| match o {
                WorldOutput::Sample(s) => Some((s.agent, s.sequence, s.sample.cell)),
                _ => None,
            }));
            if !samples.is_empty() {
                break;
            }
        }
        assert_eq!(
            *stamps.last().unwrap(),
            Stamp::from_secs_f64(10.0),
            "the fleet: 2 units of 5 s"
        );
        assert_eq!(
            samples,
            vec![
                (a0, 0, Cell::new(1, 2)),
                (a0, 1, Cell::new(1, 3)),
                (a1, 0, Cell::new(4, 2)),
                (a1, 1, Cell::new(4, 3))
            ]
        );
        assert_eq!(ticks(&out)[0].next[..2], [(a0, 2), (a1, 2)]);
        // A goal for an older state is ignored, one for a future state refused.
        out.clear();
        n.handle(
            WorldInput::Goal(Goal {
                agent: a0,
                stamp: Stamp::from_secs_f64(99.0),
                cell: Cell::new(1, 4),
            }),
            &mut out,
        );
        assert!(matches!(&out[0], WorldOutput::Rejected(r) if r.kind == RejectKind::Future));
    }

    /// A lockstep world at wall time 0.5 s whose state 0 every planner answered but asv_1's,
    /// heard once before.
    fn asv_1_owes_state_0() -> (WorldNode, Vec<WorldOutput>) {
        let mut n = node(WorldConfig::default());
        let mut out = Vec::new();
        n.start(&mut out);
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        n.handle(WorldInput::Wall(0.5), &mut out);
        heartbeat(&mut n, a1, Stamp::from_nanos(-1), Cell::new(4, 1), &mut out);
        answer(
            &mut n,
            Stamp::ZERO,
            &[(a0, Cell::new(1, 3)), (d0, Cell::new(3, 0))],
            &mut out,
        );
        out.clear();
        (n, out)
    }

    #[test]
    fn a_silent_planner_goes_offline_instead_of_stalling_the_fleet() {
        let (mut n, mut out) = asv_1_owes_state_0();
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        walk(&mut n, 0.5, 3.0, &mut out);
        assert!(ticks(&out).is_empty(), "within the timeout it still waits");
        // The others keep their heartbeat.
        for (a, c) in [(a0, Cell::new(1, 3)), (d0, Cell::new(3, 0))] {
            heartbeat(&mut n, a, Stamp::ZERO, c, &mut out);
        }
        walk(&mut n, 3.0, 6.0, &mut out);
        assert!(out.contains(&WorldOutput::Offline(a1)));
        assert_eq!(ticks(&out).len(), 1, "the fleet went on without asv_1");
        // It comes back when its planner does: its pose goes out at once.
        out.clear();
        let s = n.stamp();
        heartbeat(&mut n, a1, s, Cell::new(4, 1), &mut out);
        assert!(out.contains(&WorldOutput::Online(a1)));
        assert!(out
            .iter()
            .any(|o| matches!(o, WorldOutput::Poses { poses, .. } if poses[0].agent == a1)));
    }

    #[test]
    fn a_freeze_of_the_world_itself_takes_no_planner_offline() {
        let (mut n, mut out) = asv_1_owes_state_0();
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        // The process was frozen for 20 s: its queues hold the planners' heartbeats, unread.
        n.handle(WorldInput::Wall(20.5), &mut out);
        assert!(
            !out.iter().any(|o| matches!(o, WorldOutput::Offline(_))),
            "{out:?}"
        );
        // A planner that really stays silent is still found: 5 s of the world running.
        walk(&mut n, 20.5, 23.0, &mut out);
        assert!(
            !out.contains(&WorldOutput::Offline(a1)),
            "1 + 2.5 s of silence"
        );
        for (a, c) in [(a0, Cell::new(1, 3)), (d0, Cell::new(3, 0))] {
            heartbeat(&mut n, a, Stamp::ZERO, c, &mut out);
        }
        walk(&mut n, 23.0, 25.0, &mut out);
        assert!(
            out.contains(&WorldOutput::Offline(a1)),
            "1 + 4.5 s of silence"
        );
        assert!(!out.contains(&WorldOutput::Offline(a0)));
    }

    #[test]
    fn a_planner_back_online_is_not_owed_the_goal_it_gave_before() {
        let mut n = node(WorldConfig::default());
        let mut out = Vec::new();
        n.start(&mut out);
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        n.handle(WorldInput::Wall(0.5), &mut out);
        // Both ASVs answer state 0; the drone does not yet.
        let goals = [(a0, Cell::new(1, 3)), (a1, Cell::new(4, 3))];
        for &(a, cell) in &goals {
            n.handle(
                WorldInput::Goal(Goal {
                    agent: a,
                    stamp: Stamp::ZERO,
                    cell,
                }),
                &mut out,
            );
            heartbeat(&mut n, a, Stamp::ZERO, cell, &mut out);
        }
        n.handle(WorldInput::Estimate(Stamp::ZERO), &mut out);
        n.handle(WorldInput::Idleness(Stamp::ZERO), &mut out);
        heartbeat(&mut n, d0, Stamp::from_nanos(-1), Cell::new(3, 6), &mut out);
        // asv_1's planner falls silent long enough to go offline, then comes back; a planner
        // answers a state once, so its heartbeat is all it sends.
        for k in 0..3 {
            let t = 0.5 + 2.0 * f64::from(k);
            walk(&mut n, t, t + 2.0, &mut out);
            heartbeat(&mut n, a0, Stamp::ZERO, goals[0].1, &mut out);
            heartbeat(&mut n, d0, Stamp::from_nanos(-1), Cell::new(3, 6), &mut out);
        }
        assert!(out.contains(&WorldOutput::Offline(a1)));
        heartbeat(&mut n, a1, Stamp::ZERO, goals[1].1, &mut out);
        assert!(out.contains(&WorldOutput::Online(a1)));
        assert!(!n.waiting().contains("asv_1"), "{}", n.waiting());
        out.clear();
        // The drone's answer completes the state, with asv_1's goal of before.
        n.handle(
            WorldInput::Goal(Goal {
                agent: d0,
                stamp: Stamp::ZERO,
                cell: Cell::new(3, 0),
            }),
            &mut out,
        );
        heartbeat(&mut n, d0, Stamp::ZERO, Cell::new(3, 0), &mut out);
        n.handle(WorldInput::Advance, &mut out);
        assert_eq!(ticks(&out).len(), 1, "{}", n.waiting());
    }

    #[test]
    fn free_running_moves_each_vehicle_as_its_goal_comes() {
        let mut n = node(WorldConfig {
            lockstep: false,
            rtf: 1.0,
            ..WorldConfig::default()
        });
        let mut out = Vec::new();
        n.start(&mut out);
        out.clear();
        let a0 = AgentId::asv(0);
        n.handle(
            WorldInput::Goal(Goal {
                agent: a0,
                stamp: Stamp::ZERO,
                cell: Cell::new(1, 3),
            }),
            &mut out,
        );
        // A 2-cell move of 10 m cells at 2 m/s takes 10 s; poses every second meanwhile.
        n.handle(WorldInput::Wall(4.0), &mut out);
        assert!(!out.iter().any(|o| matches!(o, WorldOutput::Sample(_))));
        assert!(out
            .iter()
            .any(|o| matches!(o, WorldOutput::Poses { poses, .. } if poses.len() == 3)));
        out.clear();
        n.handle(WorldInput::Wall(10.5), &mut out);
        let samples: Vec<Stamp> = out
            .iter()
            .filter_map(|o| match o {
                WorldOutput::Sample(s) => Some(s.stamp),
                _ => None,
            })
            .collect();
        assert_eq!(samples, vec![Stamp::from_secs_f64(10.0); 2]);
        assert_eq!(n.world().asvs()[0], Cell::new(1, 3));
        assert_eq!(
            n.world().asvs()[1],
            Cell::new(4, 1),
            "asv_1 had no goal: it waits"
        );
        assert!(ticks(&out).is_empty(), "no watermarks without lockstep");
    }

    #[test]
    fn an_external_vehicle_is_not_simulated_and_its_pose_is_an_obstacle() {
        let mut p = params();
        p.external_vehicles = vec!["asv_0".into()];
        let mut n = WorldNode::new(
            loaded(10.0),
            &p,
            WorldConfig {
                lockstep: false,
                rtf: 1.0,
                ..WorldConfig::default()
            },
        )
        .expect("valid")
        .0;
        let mut out = Vec::new();
        n.start(&mut out);
        // The world publishes no pose for the real vehicle: its own node does.
        let posed: Vec<AgentId> = out
            .iter()
            .filter_map(|o| match o {
                WorldOutput::Poses { poses, .. } => Some(poses.iter().map(|p| p.agent)),
                _ => None,
            })
            .flatten()
            .collect();
        assert!(!posed.contains(&AgentId::asv(0)), "{posed:?}");
        assert!(posed.contains(&AgentId::asv(1)));
        out.clear();
        // A goal for it is not the world's to carry out.
        n.handle(
            WorldInput::Goal(Goal {
                agent: AgentId::asv(0),
                stamp: Stamp::ZERO,
                cell: Cell::new(1, 3),
            }),
            &mut out,
        );
        n.handle(WorldInput::Wall(20.0), &mut out);
        assert!(
            !out.iter()
                .any(|o| matches!(o, WorldOutput::Sample(s) if s.agent == AgentId::asv(0))),
            "no simulated samples of a real vehicle"
        );
        // Its pose (from /tf) makes its cell an obstacle for the simulated ASVs; a pose of a
        // simulated vehicle from outside is refused.
        let pose = |agent, cell: Cell| VehiclePose {
            agent,
            stamp: Stamp::from_secs_f64(20.0),
            cell,
            position: Enu { x: 0.0, y: 0.0 },
            yaw: 0.0,
        };
        out.clear();
        n.handle(
            WorldInput::ExternalPose(pose(AgentId::asv(0), Cell::new(4, 2))),
            &mut out,
        );
        assert!(out.is_empty(), "{out:?}");
        n.handle(
            WorldInput::ExternalPose(pose(AgentId::asv(1), Cell::new(4, 2))),
            &mut out,
        );
        assert!(
            matches!(&out[..], [WorldOutput::Rejected(r)] if r.kind == RejectKind::UnknownAgent)
        );
    }

    #[test]
    fn lockstep_refuses_real_vehicles_and_free_running_needs_a_rate() {
        let p = WorldParams {
            external_vehicles: vec!["asv_1".into()],
            ..params()
        };
        let e = WorldNode::new(loaded(10.0), &p, WorldConfig::default()).expect_err("lockstep");
        assert!(e.to_string().contains("external_vehicles"), "{e}");
        let e = WorldNode::new(
            loaded(10.0),
            &params(),
            WorldConfig {
                lockstep: false,
                ..WorldConfig::default()
            },
        )
        .expect_err("rtf 0");
        assert!(e.to_string().contains("rtf"), "{e}");
        let _ = MapSource::embedded();
    }

    /// A well-formed input the world must refuse, or must not take for the current state's,
    /// for the fuzzing below.
    #[derive(Clone, Copy, Debug)]
    enum Bad {
        /// A goal for a vehicle the fleet does not have.
        StrangerGoal,
        /// A goal off the map.
        GoalOffMap,
        /// A goal on land.
        GoalOnLand,
        /// A goal for a state the world has not reached.
        FutureGoal,
        /// A claim of a vehicle the fleet does not have.
        StrangerClaim,
        /// A claim promising NaN.
        NanClaim,
        /// A claim of a goal off the map.
        ClaimOffMap,
        /// A simulated vehicle's pose, as if it were a real one.
        SimulatedAsExternal,
        /// An external pose of a vehicle the fleet does not have.
        StrangerExternal,
        /// An estimate and idleness maps of another state: not this state's answers.
        OtherStatesAnswers,
    }

    fn bad() -> impl proptest::strategy::Strategy<Value = Bad> {
        use proptest::prelude::*;
        proptest::sample::select(vec![
            Bad::StrangerGoal,
            Bad::GoalOffMap,
            Bad::GoalOnLand,
            Bad::FutureGoal,
            Bad::StrangerClaim,
            Bad::NanClaim,
            Bad::ClaimOffMap,
            Bad::SimulatedAsExternal,
            Bad::StrangerExternal,
            Bad::OtherStatesAnswers,
        ])
        .boxed()
    }

    /// Sends `b` to the world; the refusal it must get, if any.
    fn inject(n: &mut WorldNode, b: Bad, out: &mut Vec<WorldOutput>) -> Option<RejectKind> {
        let (a0, a1, s) = (AgentId::asv(0), AgentId::asv(1), n.stamp());
        let goal = |agent, r, c| {
            WorldInput::Goal(Goal {
                agent,
                stamp: s,
                cell: Cell::new(r, c),
            })
        };
        let claim = |agent, r, c, score| {
            WorldInput::Claim(Claim {
                agent,
                stamp: s,
                cell: Cell::new(r, c),
                score,
            })
        };
        let external = |agent| {
            WorldInput::ExternalPose(VehiclePose {
                agent,
                stamp: s,
                cell: Cell::new(2, 2),
                position: Enu::new(25.0, 35.0),
                yaw: 0.0,
            })
        };
        let (input, kind) = match b {
            Bad::StrangerGoal => (goal(AgentId::asv(7), 1, 1), RejectKind::UnknownAgent),
            Bad::GoalOffMap => (goal(a0, 6, 0), RejectKind::OffMap),
            Bad::GoalOnLand => (goal(a1, 0, 7), RejectKind::NotWater),
            Bad::FutureGoal => (
                WorldInput::Goal(Goal {
                    agent: a0,
                    stamp: Stamp::from_secs_f64(s.as_secs_f64() + 1000.0),
                    cell: Cell::new(2, 2),
                }),
                RejectKind::Future,
            ),
            Bad::StrangerClaim => (
                claim(AgentId::drone(5), 1, 1, 0.0),
                RejectKind::UnknownAgent,
            ),
            Bad::NanClaim => (claim(a0, 1, 1, f64::NAN), RejectKind::NonFinite),
            Bad::ClaimOffMap => (claim(a1, -1, -1, 0.0), RejectKind::OffMap),
            Bad::SimulatedAsExternal => (external(a0), RejectKind::UnknownAgent),
            Bad::StrangerExternal => (external(AgentId::asv(8)), RejectKind::UnknownAgent),
            Bad::OtherStatesAnswers => {
                let other = Stamp::from_secs_f64(s.as_secs_f64() + 5.0);
                n.handle(WorldInput::Estimate(other), out);
                n.handle(WorldInput::Idleness(other), out);
                n.handle(WorldInput::Advance, out);
                return None;
            }
        };
        n.handle(input, out);
        n.handle(WorldInput::Advance, out);
        Some(kind)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// A lockstep world (two ASVs and a drone, a lake with a land cell) answered by a clean
        /// fleet, and the same fleet with bad inputs mixed in: each bad input refused for its
        /// own reason, and every output (samples, captures, poses, truth, ticks) identical to
        /// the clean run's.
        #[test]
        fn bad_input_leaves_the_world_identical(
            clean in proptest::collection::vec(0usize..47, 1..40),
            noise in proptest::collection::vec((bad(), 0usize..40), 0..30),
        ) {
            let lake = LAKE.replacen("1\n", "0\n", 1);
            let map = GridMap::from_text(&lake).expect("valid");
            let water: Vec<Cell> = (0..6)
                .flat_map(|r| (0..8).map(move |c| Cell::new(r, c)))
                .filter(|&c| map.is_water(c))
                .collect();
            proptest::prop_assert_eq!(water.len(), 47);
            let make = || {
                let loaded = LoadedMap {
                    georef: Georeference::unreferenced(10.0, 6, 8).expect("ok"),
                    map: Arc::new(map.clone()),
                    description: "land in a corner".into(),
                };
                let mut n = WorldNode::new(loaded, &params(), WorldConfig::default()).expect("valid").0;
                let mut out = Vec::new();
                n.start(&mut out);
                (n, out)
            };
            // Each vehicle owed a goal gets the next water cell of the stream, shifted by its
            // index, so the vehicles go different ways.
            let step = |n: &mut WorldNode, choice: usize, out: &mut Vec<WorldOutput>| {
                let owed: Vec<AgentId> = n.barrier.as_ref().map(|b| b.goals.keys().copied().collect()).unwrap_or_default();
                let goals: Vec<(AgentId, Cell)> = owed
                    .iter()
                    .enumerate()
                    .map(|(k, &a)| (a, water[(choice + 13 * k) % water.len()]))
                    .collect();
                let s = n.stamp();
                answer(n, s, &goals, out);
            };
            let (mut reference, mut clean_out) = make();
            for &choice in &clean {
                step(&mut reference, choice, &mut clean_out);
            }
            let refused = |out: &[WorldOutput]| -> Vec<RejectKind> {
                let mut v: Vec<RejectKind> = out
                    .iter()
                    .filter_map(|o| match o {
                        WorldOutput::Rejected(r) => Some(r.kind),
                        _ => None,
                    })
                    .collect();
                v.sort_by_key(|k| format!("{k:?}"));
                v
            };
            let kept = |out: &[WorldOutput]| -> Vec<WorldOutput> {
                out.iter().filter(|o| !matches!(o, WorldOutput::Rejected(_))).cloned().collect()
            };
            proptest::prop_assert_eq!(refused(&clean_out), vec![]);
            proptest::prop_assert_eq!(ticks(&clean_out).len(), clean.len() + 1, "one event a state");

            let (mut fuzzed, mut got) = make();
            let mut want = Vec::new();
            for (i, &choice) in clean.iter().enumerate() {
                for &(b, _) in noise.iter().filter(|n| n.1 % clean.len() == i) {
                    want.extend(inject(&mut fuzzed, b, &mut got));
                }
                step(&mut fuzzed, choice, &mut got);
            }
            want.sort_by_key(|k| format!("{k:?}"));
            proptest::prop_assert_eq!(refused(&got), want);
            proptest::prop_assert_eq!(kept(&got), kept(&clean_out));
            proptest::prop_assert_eq!(fuzzed.truth(), reference.truth());
            proptest::prop_assert_eq!(fuzzed.stamp(), reference.stamp());
        }
    }
}
