//! The world core: the lake, its ground truth, where every simulated vehicle is, and what it
//! senses.
//!
//! The world is the only place simulated vehicles move. Planners send goal cells; the world
//! runs the timetable of thesis Algorithm 1: the finished agents move, sense, and wait for
//! their next goal.
//!
//! # Schedules
//!
//! * [`Schedule::Fleet`] (the thesis, and the deterministic mode): the ASV fleet moves
//!   together, once every online ASV has a goal; [`World::advance`] refuses to run while an
//!   agent owes one.
//! * [`Schedule::PerVehicle`] (free-running sim time and wall time): each ASV moves on its own
//!   as soon as it has a goal, and [`World::advance_until`] runs whatever finishes by a given
//!   time, so a vehicle whose planner is slow or gone simply waits in place.
//!
//! Motion is the same in both: a move is `movement_length` one-cell mini-moves towards the
//! goal, each stopped by land, the map's edge, another ASV or an external vehicle; a drone
//! flies straight and photographs where it lands.
use std::sync::Arc;

use hetpatrol_grid::{Cell, GridMap, Patch, Sample, Square};
use serde::{Deserialize, Serialize};

use crate::motion::{flight_time, move_towards, AsvMove};
use crate::timing::{Agent, Due, Timetable};
use crate::{GroundTruth, WorldParams};

/// An ASV's next move: the goal cell (its own cell to hold position and sample where it is)
/// and the reward its planner promises, which orders the fleet when two ASVs want one cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AsvCommand {
    /// Where to go; reached in at most `movement_length` mini-moves when nothing blocks.
    pub target: Cell,
    /// Promised reward; higher moves first.
    pub promised_reward: f64,
}

/// How the ASVs are scheduled (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Schedule {
    /// The ASV fleet moves together (thesis Algorithm 1).
    #[default]
    Fleet,
    /// Every vehicle acts on its own.
    PerVehicle,
}

/// Why a command was refused. Refusals never change the world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandError {
    /// No ASV of this id.
    #[error("unknown ASV id {0}")]
    UnknownAsv(usize),
    /// No drone of this id.
    #[error("unknown drone id {0}")]
    UnknownDrone(usize),
    /// The target lies outside the grid.
    #[error("target {0} is off the map")]
    OffMap(Cell),
    /// The target is land.
    #[error("target {0} is not water")]
    NotWater(Cell),
    /// The promised reward is NaN or infinite.
    #[error("promised reward {0} is not finite")]
    NonFinite(f64),
    /// The agent is still carrying out its previous command.
    #[error("{0:?} is busy until its current action finishes")]
    Busy(Agent),
    /// The vehicle is offline.
    #[error("{0:?} is offline")]
    Offline(Agent),
}

/// The world cannot advance: these agents owe a command.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("waiting for commands from {0:?}")]
pub struct Waiting(pub Vec<Agent>);

/// Could not build a world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// More vehicles than water cells.
    #[error("{vehicles} vehicles of one kind do not fit on {water} water cells")]
    TooManyVehicles {
        /// Vehicles asked for.
        vehicles: usize,
        /// Water cells available.
        water: usize,
    },
    /// A parameter is out of range.
    #[error(transparent)]
    Invalid(#[from] hetpatrol_params::Invalid),
}

/// What one ASV did in an event.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AsvReport {
    /// Whether it moved (or held and sampled) in this event.
    pub acted: bool,
    /// Where it started.
    pub start: Cell,
    /// The move.
    pub motion: AsvMove,
    /// One sample per cell entered, or one at its cell when it could not move.
    pub samples: Vec<Sample>,
}

/// What one drone did in an event.
#[derive(Clone, Debug, PartialEq)]
pub struct DroneReport {
    /// Whether it arrived and took a photo in this event.
    pub captured: bool,
    /// Where it flew from.
    pub start: Cell,
    /// Where it took the photo.
    pub cell: Cell,
    /// Length of the flight in cells.
    pub distance: f64,
    /// The raw capture: ground truth in the camera square, invalid off-map and on land.
    pub capture: Patch,
}

/// One event: which agents acted and what they sensed. Reused between events.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Event {
    /// 0-based event index (the dataset step).
    pub index: u64,
    /// Sim time at the end of the event, in thesis units.
    pub time: f64,
    /// Whether any ASV moved.
    pub asv_moved: bool,
    /// Per ASV; see `acted`.
    pub asvs: Vec<AsvReport>,
    /// Per drone; see `captured`.
    pub drones: Vec<DroneReport>,
    due: Option<Due>,
}

impl Event {
    /// Ids of the drones that took a photo.
    pub fn captured_drones(&self) -> impl Iterator<Item = usize> + '_ {
        self.drones
            .iter()
            .enumerate()
            .filter(|(_, d)| d.captured)
            .map(|(k, _)| k)
    }

    /// Ids of the ASVs that acted.
    pub fn acted_asvs(&self) -> impl Iterator<Item = usize> + '_ {
        self.asvs
            .iter()
            .enumerate()
            .filter(|(_, a)| a.acted)
            .map(|(k, _)| k)
    }
}

/// The simulated world.
#[derive(Clone, Debug)]
pub struct World {
    map: Arc<GridMap>,
    params: WorldParams,
    schedule: Schedule,
    square: Square,
    truth: GroundTruth,
    asv_starts: Vec<Cell>,
    drone_starts: Vec<Cell>,
    asvs: Vec<Cell>,
    asv_distance: Vec<f64>,
    asv_online: Vec<bool>,
    drones: Vec<Cell>,
    drone_distance: Vec<f64>,
    drone_online: Vec<bool>,
    asv_commands: Vec<Option<AsvCommand>>,
    drone_targets: Vec<Option<Cell>>,
    obstacles: Vec<Cell>,
    timetable: Timetable,
    events: u64,
    order: Vec<usize>,
}

impl World {
    /// Builds a world over `map` with `asvs` ASV and `drones` drone starts taken from the
    /// parameters. Starts on land, off the map or on a taken cell move to the nearest free
    /// water cell; the returned notes say which.
    pub fn new(
        map: Arc<GridMap>,
        params: &WorldParams,
        schedule: Schedule,
    ) -> Result<(World, Vec<String>), WorldError> {
        use hetpatrol_params::Validate;
        params.validate()?;
        let square = Square::new(params.influence_side).map_err(|_| {
            hetpatrol_params::Invalid::new("influence_side", params.influence_side, "must be odd")
        })?;
        let mut notes = Vec::new();
        let asv_starts = place(&map, &params.asv_starts, "ASV", &mut notes)?;
        let drone_starts = place(&map, &params.drone_starts, "drone", &mut notes)?;
        let truth = GroundTruth::new(
            &map,
            params.ground_truth.clone(),
            hetpatrol_grid::stream_seed(params.seed, "ground_truth", 0),
        );
        let n_asv = asv_starts.len();
        let n_drone = drone_starts.len();
        let mut world = World {
            schedule,
            square,
            truth,
            asvs: asv_starts.clone(),
            asv_distance: vec![0.0; n_asv],
            asv_online: vec![true; n_asv],
            drones: drone_starts.clone(),
            drone_distance: vec![0.0; n_drone],
            drone_online: vec![true; n_drone],
            asv_commands: vec![None; n_asv],
            drone_targets: vec![None; n_drone],
            obstacles: Vec::new(),
            timetable: Timetable::new(),
            events: 0,
            order: Vec::with_capacity(n_asv),
            asv_starts,
            drone_starts,
            params: params.clone(),
            map,
        };
        world.reset(params.seed);
        Ok((world, notes))
    }

    /// Starts a new episode: new ground truth from `seed`, every vehicle at its start and
    /// online.
    pub fn reset(&mut self, seed: u64) {
        self.params.seed = seed;
        self.truth = GroundTruth::new(
            &self.map,
            self.params.ground_truth.clone(),
            hetpatrol_grid::stream_seed(seed, "ground_truth", 0),
        );
        self.asvs.clone_from(&self.asv_starts);
        self.drones.clone_from(&self.drone_starts);
        self.asv_distance.fill(0.0);
        self.drone_distance.fill(0.0);
        self.asv_online.fill(true);
        self.drone_online.fill(true);
        self.asv_commands.fill(None);
        self.drone_targets.fill(None);
        self.timetable.clear();
        self.events = 0;
    }

    /// The map.
    pub fn map(&self) -> &Arc<GridMap> {
        &self.map
    }

    /// The parameters.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// The schedule.
    pub fn schedule(&self) -> Schedule {
        self.schedule
    }

    /// The camera square.
    pub fn square(&self) -> Square {
        self.square
    }

    /// The ground truth the last event sensed (the first event's before any event).
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// Current ASV cells.
    pub fn asvs(&self) -> &[Cell] {
        &self.asvs
    }

    /// Current drone cells (a drone in flight is at its last photo).
    pub fn drones(&self) -> &[Cell] {
        &self.drones
    }

    /// Where drone `k` is heading and the fraction of the flight done, if it is flying.
    pub fn flight(&self, k: usize) -> Option<(Cell, f64)> {
        let target = (*self.drone_targets.get(k)?)?;
        let left = self.timetable.remaining(Agent::Drone(k))?;
        let total = flight_time(self.drones[k].distance(target), self.params.speed_ratio);
        Some((target, if total > 0.0 { 1.0 - left / total } else { 1.0 }))
    }

    /// Distance travelled by each ASV.
    pub fn asv_distances(&self) -> &[f64] {
        &self.asv_distance
    }

    /// Distance flown by each drone.
    pub fn drone_distances(&self) -> &[f64] {
        &self.drone_distance
    }

    /// Sim time in thesis units.
    pub fn time(&self) -> f64 {
        self.timetable.now()
    }

    /// When the next pending action finishes, in thesis units.
    pub fn next_time(&self) -> Option<f64> {
        self.timetable.next_time()
    }

    /// Events run so far.
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Whether ASV `k` is online.
    pub fn asv_online(&self, k: usize) -> bool {
        self.asv_online.get(k).copied().unwrap_or(false)
    }

    /// Whether drone `k` is online.
    pub fn drone_online(&self, k: usize) -> bool {
        self.drone_online.get(k).copied().unwrap_or(false)
    }

    /// Takes an agent off the lake or puts it back. An offline vehicle stays where it is,
    /// senses nothing and owes nothing; a drone taken offline in flight lands where it took
    /// its last photo.
    pub fn set_online(&mut self, agent: Agent, online: bool) {
        match agent {
            Agent::AsvFleet => self.asv_online.fill(online),
            Agent::Asv(k) => {
                if let Some(o) = self.asv_online.get_mut(k) {
                    *o = online;
                }
                if !online {
                    if let Some(c) = self.asv_commands.get_mut(k) {
                        *c = None;
                    }
                    self.timetable.remove(Agent::Asv(k));
                }
            }
            Agent::Drone(k) => {
                if let Some(o) = self.drone_online.get_mut(k) {
                    *o = online;
                }
                if !online {
                    if let Some(t) = self.drone_targets.get_mut(k) {
                        *t = None;
                    }
                    self.timetable.remove(Agent::Drone(k));
                }
            }
        }
        if self.schedule == Schedule::Fleet && !online && self.fleet_ready() {
            self.schedule_fleet();
        }
    }

    /// Cells that block ASV mini-moves besides land and the other simulated ASVs: where the
    /// external (real) vehicles are.
    pub fn set_obstacles(&mut self, cells: &[Cell]) {
        self.obstacles.clear();
        self.obstacles.extend_from_slice(cells);
    }

    /// The agents that owe a command before the world can advance ([`Schedule::Fleet`]), or
    /// that are idle ([`Schedule::PerVehicle`]).
    pub fn waiting_for(&self) -> Vec<Agent> {
        let mut w = Vec::new();
        match self.schedule {
            Schedule::Fleet => {
                if !self.timetable.contains(Agent::AsvFleet)
                    && (0..self.asvs.len()).any(|k| self.asv_waiting(k))
                {
                    w.push(Agent::AsvFleet);
                }
            }
            Schedule::PerVehicle => {
                w.extend(
                    (0..self.asvs.len())
                        .filter(|&k| self.asv_waiting(k))
                        .map(Agent::Asv),
                );
            }
        }
        w.extend(
            (0..self.drones.len())
                .filter(|&k| self.drone_waiting(k))
                .map(Agent::Drone),
        );
        w
    }

    /// Whether ASV `id` owes a command.
    pub fn asv_waiting(&self, id: usize) -> bool {
        self.asv_online(id) && self.asv_commands.get(id).is_some_and(Option::is_none)
    }

    /// Whether drone `id` owes a command.
    pub fn drone_waiting(&self, id: usize) -> bool {
        self.drone_online(id) && self.drone_targets.get(id).is_some_and(Option::is_none)
    }

    fn fleet_ready(&self) -> bool {
        !self.timetable.contains(Agent::AsvFleet)
            && (0..self.asvs.len()).any(|k| self.asv_online[k])
            && (0..self.asvs.len()).all(|k| !self.asv_online[k] || self.asv_commands[k].is_some())
    }

    fn schedule_fleet(&mut self) {
        self.timetable
            .insert(Agent::AsvFleet, f64::from(self.params.movement_length));
    }

    /// Accepts ASV `id`'s next goal. With [`Schedule::Fleet`] the fleet's move is scheduled
    /// once every online ASV has one; with [`Schedule::PerVehicle`] the ASV starts at once,
    /// or, when already moving, takes the new goal at the end of its move.
    pub fn command_asv(&mut self, id: usize, command: AsvCommand) -> Result<(), CommandError> {
        if id >= self.asvs.len() {
            return Err(CommandError::UnknownAsv(id));
        }
        if !command.promised_reward.is_finite() {
            return Err(CommandError::NonFinite(command.promised_reward));
        }
        if !self.map.contains(command.target) {
            return Err(CommandError::OffMap(command.target));
        }
        if !self.map.is_water(command.target) {
            return Err(CommandError::NotWater(command.target));
        }
        if !self.asv_online[id] {
            return Err(CommandError::Offline(Agent::Asv(id)));
        }
        match self.schedule {
            Schedule::Fleet => {
                if self.asv_commands[id].is_some() {
                    return Err(CommandError::Busy(Agent::AsvFleet));
                }
                self.asv_commands[id] = Some(command);
                if self.fleet_ready() {
                    self.schedule_fleet();
                }
            }
            Schedule::PerVehicle => {
                let idle = !self.timetable.contains(Agent::Asv(id));
                self.asv_commands[id] = Some(command);
                if idle {
                    self.timetable
                        .insert(Agent::Asv(id), f64::from(self.params.movement_length));
                }
            }
        }
        Ok(())
    }

    /// Accepts drone `id`'s next photo position and schedules the flight.
    pub fn command_drone(&mut self, id: usize, target: Cell) -> Result<(), CommandError> {
        if id >= self.drones.len() {
            return Err(CommandError::UnknownDrone(id));
        }
        if !self.map.contains(target) {
            return Err(CommandError::OffMap(target));
        }
        if !self.map.is_water(target) {
            return Err(CommandError::NotWater(target));
        }
        if !self.drone_online[id] {
            return Err(CommandError::Offline(Agent::Drone(id)));
        }
        if self.drone_targets[id].is_some() {
            return Err(CommandError::Busy(Agent::Drone(id)));
        }
        self.drone_targets[id] = Some(target);
        let d = self.drones[id].distance(target);
        self.timetable
            .insert(Agent::Drone(id), flight_time(d, self.params.speed_ratio));
        Ok(())
    }

    /// Runs one event into `event` (reused between calls). With [`Schedule::Fleet`] every
    /// agent must have its command.
    pub fn advance(&mut self, event: &mut Event) -> Result<(), Waiting> {
        if self.schedule == Schedule::Fleet {
            let waiting = self.waiting_for();
            if !waiting.is_empty() {
                return Err(Waiting(waiting));
            }
        }
        if self.run_next(event, f64::INFINITY) {
            Ok(())
        } else {
            Err(Waiting(Vec::new()))
        }
    }

    /// [`Schedule::PerVehicle`]: runs the next event if it finishes by `time` (thesis units)
    /// and returns `true`; otherwise lets the clock run to `time` (everything pending gets
    /// that much closer) and returns `false`.
    pub fn advance_until(&mut self, time: f64, event: &mut Event) -> bool {
        if self.run_next(event, time) {
            return true;
        }
        self.timetable.advance_to(time);
        false
    }

    fn run_next(&mut self, event: &mut Event, limit: f64) -> bool {
        if self.timetable.next_time().is_none_or(|t| t > limit) {
            return false;
        }
        if self.events > 0 {
            // The truth read by event t is the one before its step, so it moves lazily here.
            self.truth.step();
        }
        let mut due = event.due.take().unwrap_or(Due {
            elapsed: 0.0,
            agents: Vec::new(),
        });
        if !self.timetable.next_event_into(&mut due) {
            event.due = Some(due);
            return false;
        }
        event.index = self.events;
        event.time = self.timetable.now();
        event.asv_moved = false;
        event.asvs.resize_with(self.asvs.len(), AsvReport::default);
        for a in &mut event.asvs {
            a.acted = false;
        }
        if event.drones.len() != self.drones.len() {
            event.drones = self
                .drones
                .iter()
                .map(|&c| DroneReport {
                    captured: false,
                    start: c,
                    cell: c,
                    distance: 0.0,
                    capture: Patch::read(&self.map, self.truth.values(), self.square, c),
                })
                .collect();
        }
        for d in &mut event.drones {
            d.captured = false;
        }
        for &agent in &due.agents {
            match agent {
                Agent::AsvFleet => {
                    self.order.clear();
                    self.order
                        .extend((0..self.asvs.len()).filter(|&k| self.asv_online[k]));
                    let commands = &self.asv_commands;
                    let reward = |i: usize| commands[i].map_or(0.0, |c| c.promised_reward);
                    // Highest promised reward first; ties by id: a total, seed-stable order.
                    self.order
                        .sort_by(|&a, &b| reward(b).total_cmp(&reward(a)).then(a.cmp(&b)));
                    for oi in 0..self.order.len() {
                        let i = self.order[oi];
                        self.move_asv(i, &mut event.asvs[i]);
                    }
                }
                Agent::Asv(k) => self.move_asv(k, &mut event.asvs[k]),
                Agent::Drone(k) => self.fly(k, &mut event.drones[k]),
            }
        }
        event.asv_moved = event.asvs.iter().any(|a| a.acted);
        event.due = Some(due);
        self.events += 1;
        true
    }

    fn move_asv(&mut self, i: usize, report: &mut AsvReport) {
        report.acted = true;
        report.start = self.asvs[i];
        let command = self.asv_commands[i].take();
        let target = command.map_or(self.asvs[i], |c| c.target);
        let asvs = &self.asvs;
        let obstacles = &self.obstacles;
        move_towards(
            &self.map,
            asvs[i],
            target,
            self.params.movement_length,
            |c| asvs.iter().enumerate().any(|(j, &o)| j != i && o == c) || obstacles.contains(&c),
            &mut report.motion,
        );
        self.asvs[i] = report.motion.end;
        self.asv_distance[i] += report.motion.distance;
        report.samples.clear();
        let truth = &self.truth;
        if report.motion.visited.is_empty() {
            report.samples.push(Sample {
                cell: report.motion.end,
                value: truth.value(report.motion.end),
            });
        } else {
            report
                .samples
                .extend(report.motion.visited.iter().map(|&cell| Sample {
                    cell,
                    value: truth.value(cell),
                }));
        }
    }

    fn fly(&mut self, k: usize, report: &mut DroneReport) {
        let Some(target) = self.drone_targets[k].take() else {
            return;
        };
        report.captured = true;
        report.start = self.drones[k];
        report.cell = target;
        report.distance = self.drones[k].distance(target);
        self.drone_distance[k] += report.distance;
        self.drones[k] = target;
        report.capture = Patch::read(&self.map, self.truth.values(), self.square, target);
    }
}

/// Places vehicles on free water cells, snapping each start to the nearest free one.
fn place(
    map: &GridMap,
    starts: &[[i32; 2]],
    kind: &str,
    notes: &mut Vec<String>,
) -> Result<Vec<Cell>, WorldError> {
    if starts.len() > map.water_count() {
        return Err(WorldError::TooManyVehicles {
            vehicles: starts.len(),
            water: map.water_count(),
        });
    }
    let mut placed: Vec<Cell> = Vec::with_capacity(starts.len());
    for (k, &[r, c]) in starts.iter().enumerate() {
        let want = Cell::new(r, c);
        let cell = if map.is_water(want) && !placed.contains(&want) {
            want
        } else {
            let mut best = None;
            let mut best_d = f64::INFINITY;
            for &w in map.water_cells() {
                let d = w.distance(want);
                if d < best_d && !placed.contains(&w) {
                    best_d = d;
                    best = Some(w);
                }
            }
            let cell = best.unwrap_or(want);
            notes.push(format!(
                "{kind} {k}: start {want} is not a free water cell; using {cell}"
            ));
            cell
        };
        placed.push(cell);
    }
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world_with(
        text: &str,
        asvs: Vec<[i32; 2]>,
        drones: Vec<[i32; 2]>,
        schedule: Schedule,
    ) -> World {
        let map = Arc::new(GridMap::from_text(text).expect("valid"));
        let params = WorldParams {
            asv_starts: asvs,
            drone_starts: drones,
            influence_side: 3,
            ..WorldParams::default()
        };
        World::new(map, &params, schedule).expect("valid").0
    }

    fn world(text: &str, asvs: Vec<[i32; 2]>, drones: Vec<[i32; 2]>) -> World {
        world_with(text, asvs, drones, Schedule::Fleet)
    }

    const LAKE: &str = "0 0 0 0 0 0\n0 1 1 1 1 0\n0 1 1 1 1 0\n0 1 1 1 1 0\n0 0 0 0 0 0\n";

    fn to(r: i32, c: i32) -> AsvCommand {
        AsvCommand {
            target: Cell::new(r, c),
            promised_reward: 0.0,
        }
    }

    #[test]
    fn waits_for_every_agent_then_runs_the_earliest() {
        let mut w = world(LAKE, vec![[1, 1], [3, 1]], vec![[2, 2]]);
        let mut ev = Event::default();
        assert_eq!(
            w.advance(&mut ev),
            Err(Waiting(vec![Agent::AsvFleet, Agent::Drone(0)]))
        );
        w.command_asv(0, to(1, 3)).expect("valid");
        assert_eq!(
            w.command_asv(0, to(1, 3)),
            Err(CommandError::Busy(Agent::AsvFleet))
        );
        w.command_asv(1, to(3, 3)).expect("valid");
        assert_eq!(
            w.command_drone(0, Cell::new(0, 0)),
            Err(CommandError::NotWater(Cell::new(0, 0)))
        );
        assert_eq!(
            w.command_drone(0, Cell::new(9, 0)),
            Err(CommandError::OffMap(Cell::new(9, 0)))
        );
        assert_eq!(
            w.command_drone(3, Cell::new(1, 1)),
            Err(CommandError::UnknownDrone(3))
        );
        assert_eq!(
            w.command_asv(0, to(0, 0)),
            Err(CommandError::NotWater(Cell::new(0, 0)))
        );
        // A 1-cell flight at ratio 11.67 beats the 2-unit ASV move.
        w.command_drone(0, Cell::new(2, 3)).expect("valid");
        w.advance(&mut ev).expect("ready");
        assert!(!ev.asv_moved);
        assert_eq!(ev.captured_drones().collect::<Vec<_>>(), vec![0]);
        assert_eq!(ev.drones[0].capture.side, 3);
        assert!((ev.time - 1.0 / 11.67).abs() < 1e-12);
        assert_eq!(w.waiting_for(), vec![Agent::Drone(0)]);
        w.command_drone(0, Cell::new(1, 4)).expect("valid");
        w.advance(&mut ev).expect("ready");
        assert!(w.events() == 2);
    }

    #[test]
    fn moves_towards_the_goal_and_stops_there() {
        let mut w = world(LAKE, vec![[1, 1]], vec![]);
        let mut ev = Event::default();
        // Two cells east: both entered, both sampled.
        w.command_asv(0, to(1, 3)).expect("valid");
        w.advance(&mut ev).expect("ready");
        assert_eq!(w.asvs(), &[Cell::new(1, 3)]);
        assert_eq!(ev.asvs[0].samples.len(), 2);
        // One cell away: one mini-move, then it stays at its goal.
        w.command_asv(0, to(2, 4)).expect("valid");
        w.advance(&mut ev).expect("ready");
        assert_eq!(w.asvs(), &[Cell::new(2, 4)]);
        assert_eq!(ev.asvs[0].motion.visited, vec![Cell::new(2, 4)]);
        // Its own cell: hold and sample where it is.
        w.command_asv(0, to(2, 4)).expect("valid");
        w.advance(&mut ev).expect("ready");
        assert_eq!(ev.asvs[0].samples.len(), 1);
        assert_eq!(ev.asvs[0].samples[0].cell, Cell::new(2, 4));
        assert!(
            (ev.time - 6.0).abs() < 1e-12,
            "every move takes the fleet's 2 units"
        );
    }

    #[test]
    fn asvs_never_share_a_cell_and_higher_reward_moves_first() {
        // Two ASVs one cell apart heading at each other: the first mover takes the middle.
        let mut w = world(
            "0 0 0 0 0\n0 1 1 1 0\n0 0 0 0 0\n",
            vec![[1, 1], [1, 3]],
            vec![],
        );
        let west = AsvCommand {
            target: Cell::new(1, 1),
            promised_reward: 5.0,
        };
        w.command_asv(0, to(1, 3)).expect("valid");
        w.command_asv(1, west).expect("valid");
        let mut ev = Event::default();
        w.advance(&mut ev).expect("ready");
        assert_eq!(w.asvs(), &[Cell::new(1, 1), Cell::new(1, 2)]);
        assert!(ev.asvs[0].motion.blocked);
        // Blocked at once: it samples where it is.
        assert_eq!(ev.asvs[0].samples.len(), 1);
        assert_eq!(ev.asvs[0].samples[0].cell, Cell::new(1, 1));
    }

    #[test]
    fn external_vehicles_block_like_asvs() {
        let mut w = world(LAKE, vec![[1, 1]], vec![]);
        w.set_obstacles(&[Cell::new(1, 3)]);
        w.command_asv(0, to(1, 4)).expect("valid");
        let mut ev = Event::default();
        w.advance(&mut ev).expect("ready");
        assert_eq!(w.asvs(), &[Cell::new(1, 2)]);
        assert!(ev.asvs[0].motion.blocked);
    }

    #[test]
    fn an_offline_asv_neither_moves_nor_holds_up_the_fleet() {
        let mut w = world(LAKE, vec![[1, 1], [3, 1]], vec![]);
        w.command_asv(0, to(1, 3)).expect("valid");
        assert_eq!(w.waiting_for(), vec![Agent::AsvFleet]);
        w.set_online(Agent::Asv(1), false);
        assert!(w.waiting_for().is_empty(), "the fleet moves without asv_1");
        assert_eq!(
            w.command_asv(1, to(3, 2)),
            Err(CommandError::Offline(Agent::Asv(1)))
        );
        let mut ev = Event::default();
        w.advance(&mut ev).expect("ready");
        assert!(ev.asvs[0].acted && !ev.asvs[1].acted);
        assert!(ev.asvs[1].samples.is_empty() || !ev.asvs[1].acted);
        assert_eq!(w.asvs()[1], Cell::new(3, 1));
        w.set_online(Agent::Asv(1), true);
        assert!(w.asv_waiting(1));
    }

    #[test]
    fn per_vehicle_schedule_moves_each_asv_on_its_own() {
        let mut w = world_with(
            LAKE,
            vec![[1, 1], [3, 1]],
            vec![[2, 2]],
            Schedule::PerVehicle,
        );
        let mut ev = Event::default();
        // Only asv_0 has a goal: it moves at t = 2 without waiting for the others.
        w.command_asv(0, to(1, 3)).expect("valid");
        assert!(!w.advance_until(1.5, &mut ev));
        assert!((w.time() - 1.5).abs() < 1e-12);
        // A goal for asv_1 at t = 1.5 finishes at 3.5.
        w.command_asv(1, to(3, 3)).expect("valid");
        assert!(w.advance_until(10.0, &mut ev));
        assert_eq!(ev.acted_asvs().collect::<Vec<_>>(), vec![0]);
        assert!((ev.time - 2.0).abs() < 1e-12);
        assert!(w.advance_until(10.0, &mut ev));
        assert_eq!(ev.acted_asvs().collect::<Vec<_>>(), vec![1]);
        assert!((ev.time - 3.5).abs() < 1e-12);
        assert!(!w.advance_until(10.0, &mut ev), "nothing pending");
        assert_eq!(w.asvs(), &[Cell::new(1, 3), Cell::new(3, 3)]);
    }

    #[test]
    fn starts_snap_to_free_water() {
        let map = Arc::new(GridMap::from_text(LAKE).expect("valid"));
        let params = WorldParams {
            asv_starts: vec![[0, 0], [1, 1]],
            drone_starts: vec![[40, 40]],
            ..WorldParams::default()
        };
        let (w, notes) = World::new(map.clone(), &params, Schedule::Fleet).expect("valid");
        assert_eq!(w.asvs(), &[Cell::new(1, 1), Cell::new(1, 2)]);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(w.drones().iter().all(|&c| map.is_water(c)));
        let none = WorldParams {
            asv_starts: vec![],
            ..WorldParams::default()
        };
        let err = World::new(map, &none, Schedule::Fleet).expect_err("no ASV");
        assert!(err.to_string().contains("asv_starts"), "{err}");
    }

    #[test]
    fn rejects_non_finite_rewards() {
        let mut w = world(LAKE, vec![[1, 1]], vec![]);
        let bad = AsvCommand {
            target: Cell::new(1, 1),
            promised_reward: f64::NAN,
        };
        assert!(matches!(
            w.command_asv(0, bad),
            Err(CommandError::NonFinite(_))
        ));
        assert_eq!(w.command_asv(7, to(1, 1)), Err(CommandError::UnknownAsv(7)));
    }
}
