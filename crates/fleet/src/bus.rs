//! The headless bus: every node core of the fleet, wired in a fixed order, one event a step.
//!
//! Each node's handler runs exactly as its ROS 2 node runs it; the bus only stands in for DDS.
//! Every output goes into one queue and is delivered, in the order it was produced, to every
//! handler that subscribes to it over DDS:
//!
//! | output | delivered to |
//! |---|---|
//! | world: poses (`/tf`) | coordinator, every planner |
//! | world: water sample | estimator, coordinator |
//! | world: raw capture | that drone's camera |
//! | world: watermarks (`/lockstep/tick`) | estimator, coordinator, every planner (its time) |
//! | world: ground truth | coordinator |
//! | camera: snapshot | estimator, coordinator |
//! | estimator: estimate | coordinator, world, guided planners |
//! | coordinator: idleness | world; guided planners (ASVs `w_A`, drones `w_T`) |
//! | planner: goal | world |
//! | planner: claim | world, coordinator, the other planners (ASV claims: ASV planners) |
//!
//! A step advances the world by one event (thesis Algorithm 1) and delivers everything that
//! follows from it, until every handler has answered: the estimate, the idleness maps and the
//! new goals of that state are in, and the next event is ready to run. The deterministic mode
//! of the live fleet waits for exactly the same answers, which is why the two agree bit for
//! bit.
use std::collections::VecDeque;

use std::sync::Arc;

use hetpatrol_asv::{ActionValues, AsvConfig, AsvInput, AsvNode, AsvOutput};
use hetpatrol_coordinator::{
    CoordinatorConfig, CoordinatorInput, CoordinatorNode, CoordinatorOutput, FleetMetrics,
    IdlenessRates, MetricsReport,
};
use hetpatrol_drone::{DroneConfig, DroneInput, DroneNode, DroneOutput};
use hetpatrol_estimator::{
    select, Estimate, Estimator, EstimatorConfig, EstimatorInput, EstimatorNode, EstimatorOutput,
    Observations,
};
use hetpatrol_grid::{GridMap, LoadedMap, VisitedMask};
use hetpatrol_monitor::Trails;
use hetpatrol_protocol::{AgentId, GuideMap, Reject, Roster};
use hetpatrol_world::{Event, World, WorldConfig, WorldInput, WorldNode, WorldOutput};

use crate::FleetParams;

/// Why the bus cannot be built or run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    /// Parameters out of range.
    #[error(transparent)]
    Invalid(#[from] hetpatrol_params::Invalid),
    /// The world.
    #[error(transparent)]
    World(#[from] hetpatrol_world::WorldError),
    /// The estimator cannot be built.
    #[error(transparent)]
    Estimator(#[from] select::SelectError),
    /// The learned ASV planner's network cannot be had.
    #[error("asv planner ddqn: {0}")]
    Planner(String),
    /// The fleet did not answer a state (a handler refused what another sent).
    #[error("the fleet stalled: {0}")]
    Stalled(String),
}

/// One output in flight.
#[derive(Debug)]
enum Msg {
    World(WorldOutput),
    Estimator(EstimatorOutput),
    Coordinator(CoordinatorOutput),
    Asv(AsvOutput),
    Drone(DroneOutput),
}

/// The whole fleet over one lake, headless.
pub struct HeadlessBus {
    loaded: LoadedMap,
    params: FleetParams,
    world: WorldNode,
    asvs: Vec<AsvNode>,
    drones: Vec<DroneNode>,
    estimator: EstimatorNode,
    coordinator: CoordinatorNode,
    queue: VecDeque<Msg>,
    world_out: Vec<WorldOutput>,
    est_out: Vec<EstimatorOutput>,
    coord_out: Vec<CoordinatorOutput>,
    asv_out: Vec<AsvOutput>,
    drone_out: Vec<DroneOutput>,
    rejects: Vec<(String, Reject)>,
    trails: Trails,
    seed: u64,
    started: bool,
    /// Guided planners read the ground truth instead of the estimate (an oracle, for
    /// evaluations).
    truth_guidance: bool,
}

impl std::fmt::Debug for HeadlessBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeadlessBus")
            .field("seed", &self.seed)
            .field("events", &self.world.world().events())
            .finish_non_exhaustive()
    }
}

impl HeadlessBus {
    /// The fleet of `params` over `loaded`, episode `seed`, with the estimator the params
    /// name. Returns notes on starts that had to move to water.
    ///
    /// # Errors
    /// Parameters out of range, external vehicles (the headless bus simulates every
    /// vehicle), or an estimator that cannot be built.
    pub fn new(
        loaded: LoadedMap,
        params: &FleetParams,
        seed: u64,
    ) -> Result<(HeadlessBus, Vec<String>), BusError> {
        let (estimator, _fallback) = select::build(&params.estimator, params.model_fleet())?;
        HeadlessBus::with_estimator(loaded, params, seed, estimator)
    }

    /// [`HeadlessBus::new`] with the miopic map as the estimate, whatever the params say: for
    /// datasets and training data, which record the estimator's inputs, not its output.
    ///
    /// # Errors
    /// As [`HeadlessBus::new`].
    pub fn with_miopic(
        loaded: LoadedMap,
        params: &FleetParams,
        seed: u64,
    ) -> Result<(HeadlessBus, Vec<String>), BusError> {
        HeadlessBus::with_estimator(loaded, params, seed, Box::new(hetpatrol_estimator::Miopic))
    }

    /// [`HeadlessBus::new`] with a given estimator.
    ///
    /// # Errors
    /// As [`HeadlessBus::new`].
    pub fn with_estimator(
        loaded: LoadedMap,
        params: &FleetParams,
        seed: u64,
        estimator: Box<dyn Estimator>,
    ) -> Result<(HeadlessBus, Vec<String>), BusError> {
        let values = hetpatrol_asv::ddqn_values(&params.asv).map_err(BusError::Planner)?;
        HeadlessBus::with_values(loaded, params, seed, estimator, values)
    }

    /// [`HeadlessBus::with_estimator`] whose `ddqn` planners ask `values` (a trainer's
    /// network) instead of the weights file the params name.
    ///
    /// # Errors
    /// As [`HeadlessBus::new`].
    pub fn with_values(
        loaded: LoadedMap,
        params: &FleetParams,
        seed: u64,
        estimator: Box<dyn Estimator>,
        values: Option<Arc<dyn ActionValues>>,
    ) -> Result<(HeadlessBus, Vec<String>), BusError> {
        let mut wp = params.world.clone();
        wp.seed = seed;
        let roster: Roster = wp.roster()?;
        let (world, notes) = WorldNode::new(loaded.clone(), &wp, WorldConfig::default())?;
        let kin = wp.kinematics();
        let map = loaded.map.clone();
        let horizon_s = kin.horizon_s(map.rows(), map.cols(), true);
        let rewards = params.coordinator.reward_model();
        let asvs = (0..roster.asvs)
            .map(|k| {
                let node = AsvNode::new(
                    loaded.clone(),
                    roster.clone(),
                    params.asv.clone(),
                    AsvConfig {
                        agent: AgentId::asv(k),
                        lockstep: true,
                        seed,
                        kinematics: kin,
                        horizon_s,
                        rewards,
                    },
                );
                match &values {
                    Some(v) => node.with_values(Arc::clone(v)),
                    None => node,
                }
            })
            .collect();
        let drones = (0..roster.drones)
            .map(|k| {
                DroneNode::new(
                    loaded.clone(),
                    roster.clone(),
                    &params.drone,
                    DroneConfig {
                        agent: AgentId::drone(k),
                        lockstep: true,
                        seed,
                        kinematics: kin,
                        horizon_s,
                        side: wp.influence_side,
                        rewards,
                    },
                )
            })
            .collect();
        let obs = params.estimator.observations(&map)?;
        let estimator = EstimatorNode::new(
            map.clone(),
            roster.clone(),
            params.drone.filter(),
            obs,
            estimator,
            EstimatorConfig {
                lockstep: true,
                period_s: params.estimator.estimate_period_s,
                horizon_s,
                wait_s: 0.0,
            },
        );
        let square = params
            .estimator
            .influence_drone_visited_map
            .then(|| hetpatrol_grid::Square::new(params.estimator.influence_side).ok())
            .flatten();
        let coordinator = CoordinatorNode::new(
            map.clone(),
            roster,
            params.coordinator.idleness(&map)?,
            VisitedMask::new(&map, square),
            CoordinatorConfig {
                lockstep: true,
                lambda: params.coordinator.min_information_importance,
                timeout_s: params.coordinator.vehicle_timeout_s,
                rates: IdlenessRates {
                    asv_per_s: 0.0,
                    total_per_s: 0.0,
                    events_per_s: 0.0,
                },
                publish_period_s: params.coordinator.idleness_period_s,
                horizon_s,
                wait_s: 0.0,
                camera: params.drone.noise,
                camera_side: wp.influence_side,
            },
        );
        let mut params = params.clone();
        params.world.seed = seed;
        Ok((
            HeadlessBus {
                loaded,
                params,
                world,
                asvs,
                drones,
                estimator,
                coordinator,
                queue: VecDeque::new(),
                world_out: Vec::new(),
                est_out: Vec::new(),
                coord_out: Vec::new(),
                asv_out: Vec::new(),
                drone_out: Vec::new(),
                rejects: Vec::new(),
                trails: Trails::default(),
                seed,
                started: false,
                truth_guidance: false,
            },
            notes,
        ))
    }

    /// Guided planners read the ground truth in place of the fleet's estimate: the oracle
    /// that bounds what a better estimate could give them. The estimator still runs, and
    /// its estimate is still what the coordinator and the metrics see.
    pub fn guide_with_truth(&mut self, on: bool) {
        self.truth_guidance = on;
    }

    /// Starts episode `seed`: new ground truth, vehicles at their starts, empty maps.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.params.world.seed = seed;
        self.world.reset(seed);
        for a in &mut self.asvs {
            a.reset(seed);
        }
        for d in &mut self.drones {
            d.reset(seed);
        }
        self.estimator.reset();
        self.coordinator.reset();
        self.queue.clear();
        self.rejects.clear();
        self.trails.clear();
        self.started = false;
    }

    /// Runs one event and everything that follows from it.
    ///
    /// # Errors
    /// [`BusError::Stalled`] when the fleet cannot run the event (a handler refused what
    /// another sent: see [`HeadlessBus::rejects`]).
    pub fn step(&mut self) -> Result<&Event, BusError> {
        if !self.started {
            self.started = true;
            self.world.start(&mut self.world_out);
            self.drain_world();
            self.run_queue();
        }
        let before = self.world.world().events();
        self.world.handle(WorldInput::Advance, &mut self.world_out);
        self.drain_world();
        self.run_queue();
        if self.world.world().events() == before {
            let why = match self.world.waiting() {
                w if w.is_empty() => "nothing left to run".to_owned(),
                w => w,
            };
            return Err(BusError::Stalled(format!(
                "{why}; refused: {:?}",
                self.rejects
                    .iter()
                    .map(|(w, r)| format!("{w}: {r}"))
                    .collect::<Vec<_>>()
            )));
        }
        Ok(self.world.last_event())
    }

    fn drain_world(&mut self) {
        self.queue.extend(self.world_out.drain(..).map(Msg::World));
    }

    fn run_queue(&mut self) {
        while let Some(m) = self.queue.pop_front() {
            self.deliver(m);
        }
    }

    fn deliver(&mut self, m: Msg) {
        match m {
            Msg::World(o) => self.route_world(o),
            Msg::Estimator(EstimatorOutput::Estimate(stamp)) => {
                let mean = &self.estimator.estimate().mean;
                self.coordinator.handle(
                    CoordinatorInput::Estimate { stamp, mean },
                    &mut self.coord_out,
                );
                self.world
                    .handle(WorldInput::Estimate(stamp), &mut self.world_out);
                let field = if self.truth_guidance {
                    self.world.truth()
                } else {
                    &mean[..]
                };
                let map = GuideMap::Estimate;
                for a in self.asvs.iter_mut().filter(|a| a.guided()) {
                    a.handle(AsvInput::Guidance { map, stamp, field }, &mut self.asv_out);
                }
                for d in self.drones.iter_mut().filter(|d| d.guided()) {
                    d.handle(
                        DroneInput::Guidance { map, stamp, field },
                        &mut self.drone_out,
                    );
                }
            }
            Msg::Estimator(EstimatorOutput::Rejected(r)) => self.reject("estimator", r),
            Msg::Estimator(EstimatorOutput::Notice(_)) => {}
            Msg::Coordinator(o) => match o {
                CoordinatorOutput::Idleness(stamp) => {
                    self.world
                        .handle(WorldInput::Idleness(stamp), &mut self.world_out);
                    let (idleness, map) = (self.coordinator.idleness(), GuideMap::Idleness);
                    for a in self.asvs.iter_mut().filter(|a| a.guided()) {
                        let field = idleness.asv();
                        a.handle(AsvInput::Guidance { map, stamp, field }, &mut self.asv_out);
                    }
                    for d in self.drones.iter_mut().filter(|d| d.guided()) {
                        let field = idleness.total();
                        d.handle(
                            DroneInput::Guidance { map, stamp, field },
                            &mut self.drone_out,
                        );
                    }
                }
                CoordinatorOutput::Rejected(r) => self.reject("coordinator", r),
                _ => {}
            },
            Msg::Asv(o) => self.route_planner(o),
            Msg::Drone(o) => match o {
                DroneOutput::Snapshot(s) => {
                    self.estimator
                        .handle(EstimatorInput::Snapshot(&s), &mut self.est_out);
                    self.coordinator
                        .handle(CoordinatorInput::Snapshot(&s), &mut self.coord_out);
                }
                DroneOutput::Goal(g) => self.world.handle(WorldInput::Goal(g), &mut self.world_out),
                DroneOutput::Claim(c) => {
                    self.world.handle(WorldInput::Claim(c), &mut self.world_out);
                    self.coordinator
                        .handle(CoordinatorInput::Claim(&c), &mut self.coord_out);
                    for a in &mut self.asvs {
                        a.handle(AsvInput::Claim(&c), &mut self.asv_out);
                    }
                    for d in &mut self.drones {
                        d.handle(DroneInput::Claim(&c), &mut self.drone_out);
                    }
                }
                DroneOutput::Rejected(r) => self.reject("drone_camera", r),
                DroneOutput::Pose(_) => {}
            },
        }
        self.collect();
    }

    fn route_planner(&mut self, o: AsvOutput) {
        match o {
            AsvOutput::Goal(g) => self.world.handle(WorldInput::Goal(g), &mut self.world_out),
            AsvOutput::Claim(c) => {
                self.world.handle(WorldInput::Claim(c), &mut self.world_out);
                self.coordinator
                    .handle(CoordinatorInput::Claim(&c), &mut self.coord_out);
                // Every planner hears it (its own ignores it), as over the vehicles' `claim` topics.
                for a in &mut self.asvs {
                    a.handle(AsvInput::Claim(&c), &mut self.asv_out);
                }
            }
            AsvOutput::Rejected(r) => self.reject("asv", r),
            AsvOutput::Pose(_) => {}
        }
    }

    fn route_world(&mut self, o: WorldOutput) {
        match o {
            WorldOutput::Poses { poses, .. } => {
                self.trails.record(&poses);
                self.coordinator
                    .handle(CoordinatorInput::Poses(&poses), &mut self.coord_out);
                for a in &mut self.asvs {
                    a.handle(AsvInput::Poses(&poses), &mut self.asv_out);
                }
                for d in &mut self.drones {
                    d.handle(DroneInput::Poses(&poses), &mut self.drone_out);
                }
            }
            WorldOutput::Sample(s) => {
                self.estimator
                    .handle(EstimatorInput::Sample(&s), &mut self.est_out);
                self.coordinator
                    .handle(CoordinatorInput::Sample(&s), &mut self.coord_out);
            }
            WorldOutput::Capture(c) => {
                if let Some(d) = self.drones.get_mut(c.agent.k()) {
                    d.handle(DroneInput::Capture(&c), &mut self.drone_out);
                }
            }
            WorldOutput::Tick(w) => {
                self.estimator
                    .handle(EstimatorInput::Tick(&w), &mut self.est_out);
                self.coordinator
                    .handle(CoordinatorInput::Tick(&w), &mut self.coord_out);
                for a in &mut self.asvs {
                    a.handle(AsvInput::Time(w.stamp), &mut self.asv_out);
                }
                for d in &mut self.drones {
                    d.handle(DroneInput::Time(w.stamp), &mut self.drone_out);
                }
            }
            WorldOutput::Truth(_) => {
                let truth = self.world.truth();
                self.coordinator
                    .handle(CoordinatorInput::Truth(truth), &mut self.coord_out);
            }
            WorldOutput::Rejected(r) => self.reject("world_sim", r),
            WorldOutput::Map
            | WorldOutput::Clock(_)
            | WorldOutput::Offline(_)
            | WorldOutput::Online(_)
            | WorldOutput::Notice(_)
            | WorldOutput::Done(_) => {}
        }
    }

    fn collect(&mut self) {
        self.queue
            .extend(self.est_out.drain(..).map(Msg::Estimator));
        self.queue
            .extend(self.coord_out.drain(..).map(Msg::Coordinator));
        self.queue.extend(self.asv_out.drain(..).map(Msg::Asv));
        self.queue.extend(self.drone_out.drain(..).map(Msg::Drone));
        self.queue.extend(self.world_out.drain(..).map(Msg::World));
    }

    fn reject(&mut self, node: &str, r: Reject) {
        self.rejects.push((node.to_owned(), r));
    }

    /// Every vehicle's path so far, from its poses.
    pub fn trails(&self) -> &Trails {
        &self.trails
    }

    /// Messages a handler refused (none in a healthy fleet).
    pub fn rejects(&self) -> &[(String, Reject)] {
        &self.rejects
    }

    /// The map.
    pub fn map(&self) -> &GridMap {
        &self.loaded.map
    }

    /// The map with its georeference.
    pub fn loaded(&self) -> &LoadedMap {
        &self.loaded
    }

    /// The world (positions, ground truth, time in thesis units).
    pub fn world(&self) -> &World {
        self.world.world()
    }

    /// The world's handler.
    pub fn world_node(&self) -> &WorldNode {
        &self.world
    }

    /// The last event.
    pub fn event(&self) -> &Event {
        self.world.last_event()
    }

    /// The estimator's inputs.
    pub fn observations(&self) -> &Observations {
        self.estimator.observations()
    }

    /// The latest estimate.
    pub fn estimate(&self) -> &Estimate {
        self.estimator.estimate()
    }

    /// The estimator's handler.
    pub fn estimator(&self) -> &EstimatorNode {
        &self.estimator
    }

    /// The idleness maps.
    pub fn idleness(&self) -> &hetpatrol_coordinator::Idleness {
        self.coordinator.idleness()
    }

    /// The coordinator's handler.
    pub fn coordinator(&self) -> &CoordinatorNode {
        &self.coordinator
    }

    /// The planners.
    pub fn planners(&self) -> &[AsvNode] {
        &self.asvs
    }

    /// Rewards of the last event.
    pub fn rewards(&self) -> &hetpatrol_coordinator::Rewards {
        self.coordinator.rewards()
    }

    /// The coordinator's metrics of the last state (idleness weighted by the estimate).
    pub fn coordinator_metrics(&self) -> MetricsReport {
        self.coordinator.metrics()
    }

    /// The episode seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The parameters.
    pub fn params(&self) -> &FleetParams {
        &self.params
    }

    /// Fleet metrics now, weighting idleness by the ground truth (what an evaluation wants;
    /// the coordinator's own weigh it by the estimate).
    pub fn metrics(&self) -> FleetMetrics {
        FleetMetrics::measure(
            &self.loaded.map,
            self.coordinator.idleness(),
            self.estimator.observations().visited(),
            self.world.truth(),
        )
    }
}
