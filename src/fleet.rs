//! The headless bus: every node core of the fleet, wired in a fixed order, one event a step.
//!
//! This is the one code path behind `simulate`, `dataset` and training data: the world
//! advances one event, the ASVs' samples and the drones' filtered snapshots reach the
//! estimator, the coordinator ages and resets idleness and pays rewards, and the agents that
//! acted plan their next command. The live nodes run the same cores over DDS.
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use hetpatrol_asv::RandomNonRedundant;
use hetpatrol_coordinator::{Acted, FleetMetrics, Idleness, Rewards};
use hetpatrol_drone::{DroneCamera, NoiseFilter, RandomDronePlanner};
use hetpatrol_estimator::{Measurement, Observations};
use hetpatrol_grid::{stream_seed, GridMap, Patch, Sample};
use hetpatrol_world::{Agent, AsvCommand, Event, World};

use crate::config::FleetParams;

/// The whole simulated fleet over one lake.
pub struct Fleet {
    map: Arc<GridMap>,
    params: FleetParams,
    world: World,
    asv_planners: Vec<RandomNonRedundant>,
    drone_planners: Vec<RandomDronePlanner>,
    camera: DroneCamera,
    /// Which cells of the camera's snapshots are exact.
    snapshot_kind: Measurement,
    idleness: Idleness,
    observations: Observations,
    rewards: Rewards,
    event: Event,
    snapshot: Patch,
    samples: Vec<Sample>,
    others: Vec<hetpatrol_grid::Cell>,
    drone_acted: Vec<bool>,
    seed: u64,
}

impl Fleet {
    /// Builds the fleet over `map` and resets it to episode `seed`. Returns notes on starts
    /// that had to move to water.
    pub fn new(map: Arc<GridMap>, params: &FleetParams, seed: u64) -> Result<(Fleet, Vec<String>)> {
        let mut world_params = params.world.clone();
        world_params.seed = seed;
        let (world, notes) =
            World::new(map.clone(), &world_params).context("building the world")?;
        let filter = params.drone.filter().context("drone_camera parameters")?;
        let idleness = params
            .coordinator
            .idleness(&map)
            .context("coordinator parameters")?;
        let observations = params
            .estimator
            .observations(&map)
            .context("estimator parameters")?;
        let n_asv = world.asvs().len();
        let n_drone = world.drones().len();
        if params.asv.planner != "random" || params.drone.planner != "random" {
            bail!("only the `random` planners run headless");
        }
        let mut fleet = Fleet {
            asv_planners: (0..n_asv)
                .map(|_| RandomNonRedundant::new(params.asv.lookahead, 0))
                .collect(),
            drone_planners: (0..n_drone).map(|_| RandomDronePlanner::new(0)).collect(),
            camera: DroneCamera::new(filter),
            snapshot_kind: match filter {
                NoiseFilter::NoNoise => Measurement::Exact,
                NoiseFilter::FishEye { inner } => Measurement::SharpCentre { inner },
                NoiseFilter::Mean => Measurement::Filtered,
            },
            idleness,
            observations,
            rewards: Rewards::default(),
            event: Event::default(),
            snapshot: Patch {
                centre: Default::default(),
                side: 0,
                values: Vec::new(),
                valid: Vec::new(),
            },
            samples: Vec::new(),
            others: Vec::new(),
            drone_acted: vec![false; n_drone],
            params: params.clone(),
            world,
            map,
            seed,
        };
        fleet.reset(seed);
        Ok((fleet, notes))
    }

    /// Starts episode `seed`: new ground truth, vehicles at their starts, empty maps.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.world.reset(seed);
        for (k, p) in self.asv_planners.iter_mut().enumerate() {
            p.reset(stream_seed(seed, "asv", k as u64));
        }
        for (k, p) in self.drone_planners.iter_mut().enumerate() {
            p.reset(stream_seed(seed, "drone", k as u64));
        }
        self.idleness.reset();
        self.observations.reset();
        self.event = Event::default();
    }

    /// Sends a command for every agent that owes one.
    fn plan(&mut self) -> Result<()> {
        for agent in self.world.waiting_for() {
            match agent {
                Agent::AsvFleet => {
                    for k in 0..self.asv_planners.len() {
                        if self.world.asv_waiting(k) {
                            self.others.clear();
                            let asvs = self.world.asvs();
                            self.others.extend(
                                asvs.iter()
                                    .enumerate()
                                    .filter(|&(j, _)| j != k)
                                    .map(|(_, &c)| c),
                            );
                            let heading =
                                self.asv_planners[k].plan(&self.map, asvs[k], &self.others);
                            self.world.command_asv(
                                k,
                                AsvCommand {
                                    heading,
                                    promised_reward: 0.0,
                                },
                            )?;
                        }
                    }
                }
                Agent::Drone(k) => {
                    let target = self.drone_planners[k].plan(&self.map, self.world.drones()[k]);
                    self.world.command_drone(k, target)?;
                }
            }
        }
        Ok(())
    }

    /// Runs one event and routes what was sensed to the estimator and the coordinator.
    pub fn step(&mut self) -> Result<&Event> {
        self.plan()?;
        self.world
            .advance(&mut self.event)
            .context("advancing the world")?;
        let map = &*self.map;
        if self.event.asv_moved {
            self.samples.clear();
            for report in &self.event.asvs {
                self.samples.extend_from_slice(&report.samples);
            }
            self.observations.ingest_samples(map, &self.samples);
        }
        for (k, report) in self.event.drones.iter().enumerate() {
            self.drone_acted[k] = report.captured;
            if report.captured {
                self.camera.snapshot(&report.capture, &mut self.snapshot);
                self.observations
                    .ingest_snapshot(map, &self.snapshot, self.snapshot_kind);
            }
        }
        self.idleness.update(
            map,
            Acted {
                asv_moved: self.event.asv_moved,
                asvs: self.world.asvs(),
                drones: self.world.drones(),
                drone_acted: &self.drone_acted,
            },
            self.observations.miopic(),
            self.params.coordinator.min_information_importance,
            &mut self.rewards,
        );
        Ok(&self.event)
    }

    /// The map.
    pub fn map(&self) -> &Arc<GridMap> {
        &self.map
    }

    /// The world (positions, ground truth, time).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The estimator's inputs.
    pub fn observations(&self) -> &Observations {
        &self.observations
    }

    /// The idleness maps.
    pub fn idleness(&self) -> &Idleness {
        &self.idleness
    }

    /// Rewards of the last event.
    pub fn rewards(&self) -> &Rewards {
        &self.rewards
    }

    /// The last event.
    pub fn event(&self) -> &Event {
        &self.event
    }

    /// The episode seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The parameters.
    pub fn params(&self) -> &FleetParams {
        &self.params
    }

    /// Fleet metrics now, weighting idleness by the ground truth.
    pub fn metrics(&self) -> FleetMetrics {
        FleetMetrics::measure(
            &self.map,
            &self.idleness,
            self.observations.visited(),
            self.world.truth().values(),
        )
    }
}
