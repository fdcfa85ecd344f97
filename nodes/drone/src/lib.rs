//! The drone camera node's core: where to fly next, and what the camera's noise does to a
//! capture.
//!
//! # Brief overview
//!
//! * [`DroneCamera`] — turns a raw capture into the snapshot the estimator receives, through
//!   the camera's [`NoiseFilter`] (NoNoise, MeanNoise/fog, FishEyeNoise, for any odd square).
//! * [`RandomDronePlanner`] — the dataset planner: a uniformly random water cell other than
//!   the current one.
//! * [`IdlenessSeeker`] — the guided planner: the square with the most estimate-weighted
//!   total idleness per second of flight.
//! * [`DroneNode`] — the `drone_camera` node's handler: filters each capture, decides when
//!   the drone is due and where it flies next.
//!
//! ```
//! use hetpatrol_drone::{DroneCamera, NoiseFilter};
//! use hetpatrol_grid::{Cell, Patch};
//! let camera = DroneCamera::new(NoiseFilter::Mean);
//! let raw = Patch { centre: Cell::new(1, 1), side: 3, values: vec![0.9; 9], valid: vec![true; 9] };
//! let mut snapshot = raw.clone();
//! camera.snapshot(&raw, &mut snapshot);
//! assert!((snapshot.values[4] - 0.9).abs() < 1e-6);
//! ```
#![warn(missing_docs)]

mod node;
#[cfg(feature = "ros")]
pub mod ros;
mod seeker;

use hetpatrol_grid::{Cell, GridMap, Patch};
use hetpatrol_params::{Invalid, Validate};
use hetpatrol_protocol::Helm;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use hetpatrol_grid::{NoiseFilter, NoiseKind, UnknownFilter};
pub use hetpatrol_protocol::Bridge;
pub use node::{DroneConfig, DroneInput, DroneNode, DroneOutput};
pub use seeker::{IdlenessSeeker, Sky, SummedArea};

/// The drone planners.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DronePlanner {
    /// A uniformly random water cell other than the current one (the thesis datasets).
    #[default]
    Random,
    /// The square with the most estimate-weighted total idleness per second of flight
    /// ([`IdlenessSeeker`]).
    Idleness,
}

impl DronePlanner {
    /// Whether the planner reads the importance estimate and the idleness map.
    pub fn guided(self) -> bool {
        !matches!(self, DronePlanner::Random)
    }
}

/// `drone_camera` node parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DroneParams {
    /// The camera's noise filter: `nonoise`, `mean` or `fisheye` (the thesis's names
    /// `NoNoise`, `MeanNoise`, `FishEyeNoise` are accepted; the canonical name goes out).
    pub noise: NoiseKind,
    /// Side of the sharp centre of the fisheye filter.
    pub fisheye_side: usize,
    /// Planner: `random` (a random water cell) or `idleness` (the square with the most
    /// estimate-weighted total idleness per second of flight).
    pub planner: DronePlanner,
    /// The `idleness` planner takes off a photo's worth what its own event ages the lake
    /// (τ on every cell of the total idleness; nothing under the coordinator's
    /// `update_only_with_asv`, where a drone-only event ages nothing).
    pub event_cost: bool,
    /// How the drone is reached: `sim`, `ros` or `mavros`.
    pub bridge: Bridge,
    /// The claim goes out again every this many seconds: the planner's heartbeat.
    pub heartbeat_s: f64,
    /// Without lockstep: a drone that has not reached its goal after this many times the
    /// flight's expected duration gets a new one.
    pub goal_timeout_factor: f64,
}

impl Default for DroneParams {
    fn default() -> Self {
        DroneParams {
            noise: NoiseKind::NoNoise,
            fisheye_side: 5,
            planner: DronePlanner::Random,
            event_cost: true,
            bridge: Bridge::Sim,
            heartbeat_s: 1.0,
            goal_timeout_factor: 3.0,
        }
    }
}

impl DroneParams {
    /// The configured filter.
    pub fn filter(&self) -> NoiseFilter {
        self.noise.filter(self.fisheye_side)
    }
}

impl Validate for DroneParams {
    fn validate(&self) -> Result<(), Invalid> {
        if !(1..=129).contains(&self.fisheye_side) {
            return Err(Invalid::new(
                "fisheye_side",
                self.fisheye_side,
                "must be in [1, 129]",
            ));
        }
        Helm::check_params(self.heartbeat_s, self.goal_timeout_factor)?;
        Ok(())
    }
}

/// A drone's camera: raw capture in, filtered snapshot out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneCamera {
    filter: NoiseFilter,
}

impl DroneCamera {
    /// A camera with the given filter.
    pub fn new(filter: NoiseFilter) -> DroneCamera {
        DroneCamera { filter }
    }

    /// The filter.
    pub fn filter(&self) -> NoiseFilter {
        self.filter
    }

    /// Filters a raw capture into `snapshot` (reused).
    pub fn snapshot(&self, raw: &Patch, snapshot: &mut Patch) {
        self.filter.apply(raw, snapshot);
    }
}

/// The dataset planner: a uniformly random water cell other than the current one.
#[derive(Clone, Debug)]
pub struct RandomDronePlanner {
    rng: ChaCha8Rng,
}

impl RandomDronePlanner {
    /// A planner seeded with `seed`.
    pub fn new(seed: u64) -> RandomDronePlanner {
        RandomDronePlanner {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Reseeds for a new episode.
    pub fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The next photo position from `cell` (the current cell only on a one-cell lake).
    pub fn plan(&mut self, map: &GridMap, cell: Cell) -> Cell {
        let water = map.water_cells();
        match map.water_index(cell) {
            Some(here) if water.len() > 1 => {
                let k = self.rng.gen_range(0..water.len() - 1);
                water[if k >= here { k + 1 } else { k }]
            }
            _ => water[self.rng.gen_range(0..water.len())],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planner_picks_other_water_cells_uniformly() {
        let map = GridMap::from_text("1 1 0\n0 1 1\n").expect("valid");
        let mut p = RandomDronePlanner::new(5);
        let mut counts = [0usize; 4];
        for _ in 0..4000 {
            let t = p.plan(&map, Cell::new(0, 1));
            assert_ne!(t, Cell::new(0, 1));
            assert!(map.is_water(t));
            counts[map.water_index(t).expect("water")] += 1;
        }
        assert_eq!(counts[1], 0);
        for k in [0, 2, 3] {
            assert!((1200..1470).contains(&counts[k]), "{counts:?}");
        }
        let lone = GridMap::from_text("0 1\n").expect("valid");
        assert_eq!(p.plan(&lone, Cell::new(0, 1)), Cell::new(0, 1));
    }

    #[test]
    fn bad_params_name_the_parameter() {
        let p = DroneParams {
            fisheye_side: 0,
            ..DroneParams::default()
        };
        assert!(p
            .validate()
            .expect_err("zero")
            .to_string()
            .contains("fisheye_side"));
    }
}
