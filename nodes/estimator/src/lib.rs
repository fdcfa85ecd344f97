//! The estimator's core: turns water samples and drone snapshots into the importance map.
//!
//! # Brief overview
//!
//! * [`Observations`] — the miopic map (last measured value per cell) and the visited mask:
//!   the two input channels of the estimators and of the datasets; and each cell's
//!   freshness (how long before the newest report it was measured), the third input of the
//!   age-aware model.
//! * [`score`] — MSE, RMSE, importance-weighted RMSE and R² on water cells.
//! * [`EstimatorParams`] — the `estimator` node's parameters.
//! * [`Estimator`] / [`EstimatorKind`] — one interface for [`Miopic`], the baselines [`Knn`]
//!   and [`GaussianProcess`], and (feature `vae`) the VAE-UNet in `vae`; [`select`] picks
//!   one from the `estimator` parameter and the fleet.
//! * [`EstimatorNode`] — the `estimator` node's handler: folds samples and snapshots in as
//!   they arrive and publishes the estimate (per lockstep state, or at most every
//!   `estimate_period_s`), driven alike by the headless bus and the DDS shell.
//!
//! ```
//! use hetpatrol_estimator::{EstimatorParams, score};
//! use hetpatrol_grid::{Cell, GridMap, Sample};
//! use hetpatrol_protocol::{AgentId, SampleReport, Stamp};
//! let map = GridMap::from_text("1 1\n1 1\n")?;
//! let mut obs = EstimatorParams::default().observations(&map)?;
//! let sample = Sample { cell: Cell::new(0, 0), value: 1.0 };
//! obs.ingest_sample(&map, &SampleReport { agent: AgentId::asv(0), stamp: Stamp::ZERO, sequence: 0, sample });
//! let s = score(obs.miopic(), &[1.0, 0.0, 0.0, 0.0], map.water_mask());
//! assert_eq!(s.mse, 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod baselines;
mod estimate;
mod miopic;
mod node;
#[cfg(feature = "ros")]
pub mod ros;
pub mod select;
#[cfg(feature = "vae")]
pub mod vae;

use hetpatrol_grid::{Disk, GridMap, NoiseKind, Square};
use hetpatrol_params::{Invalid, Validate};
use serde::{Deserialize, Serialize};

pub use baselines::{sampled_cells, GaussianProcess, Knn};
pub use estimate::{
    Estimate, EstimateError, Estimator, EstimatorKind, KeepMeasured, KeepMeasuredChoice, Miopic,
    Staleness, Symmetries,
};
pub use hetpatrol_grid::{score, Scores};
pub use miopic::{Measurement, MiopicMode, Observations};
pub use node::{EstimatorConfig, EstimatorInput, EstimatorNode, EstimatorOutput};
pub use select::{shipped_model, shipped_model_path, EstimatorChoice, LakeDynamics, ModelFleet};

/// `estimator` node parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorParams {
    /// How ASV samples are painted: `none` (the sample cell) or `miopic` (the disk).
    pub mode: MiopicMode,
    /// ASV influence radius in cells, for mode `miopic`.
    pub influence_radius: f64,
    /// Drone camera side in cells (odd).
    pub influence_side: usize,
    /// Drones mark their whole square as visited (water cells), not only the centre.
    pub influence_drone_visited_map: bool,
    /// Which estimator publishes the estimate (see [`select`]): `auto` (the shipped
    /// VAE-UNet for this fleet, the age-aware one where the world's truth drifts, when the
    /// build has the `vae` feature and the file exists under `models_dir`, else `miopic`
    /// with a warning), `miopic`, `knn` (the fallback
    /// without libtorch), `gp`, `vae` (the shipped model, an error if missing) or a path to
    /// a `.safetensors` model.
    pub estimator: EstimatorChoice,
    /// Where the shipped models are, relative to the current directory unless absolute.
    pub models_dir: String,
    /// Cells whose last value is an exact measurement keep it in the published estimate
    /// ([`KeepMeasured`]): `auto` (on a lake whose simulated truth does not change), `true`,
    /// or `false`, the estimator's own output everywhere (the thesis's protocol for the
    /// VAE-UNet, and the better choice when the truth changes; [`KeepMeasuredChoice`]).
    pub keep_measured: KeepMeasuredChoice,
    /// Grid symmetries the VAE-UNet's estimate is averaged over ([`Symmetries`]): `none`,
    /// `flips` (4 passes) or `dihedral` (8). Other estimators ignore it.
    pub symmetries: Symmetries,
    /// Without lockstep: the shortest time between two estimates, seconds. An estimate goes
    /// out as soon as new data came in and this long has passed since the last.
    pub estimate_period_s: f64,
    /// VAE-UNet: prior samples per estimate, whose mean is the estimate and whose spread its
    /// standard deviation (`imagine(N)`; the thesis uses 10).
    pub prior_samples: i64,
    /// How the lake's truth changes during the mission ([`LakeDynamics`]): `auto` (as the
    /// simulated world's ground truth does), `static`, `changing` (patches come and go) or
    /// `drifting` (patches move all the time). A real lake has no simulated truth to go by:
    /// say it here, and the estimator picks its model and keeps or drops measurements for it.
    pub lake_dynamics: LakeDynamics,
    /// On a lake that changes: the age-aware model's freshness time constant in seconds, or
    /// 0 for the one it was trained with (stored in its weights; 1800 s for the shipped
    /// model, on the simulator's drift). A lake whose patches drift k times slower (in
    /// variance per second) than the simulator's is served by k times the trained constant.
    pub freshness_time_s: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        EstimatorParams {
            mode: MiopicMode::None,
            influence_radius: 2.0,
            influence_side: 9,
            influence_drone_visited_map: false,
            estimator: EstimatorChoice::Auto,
            models_dir: "models".to_owned(),
            keep_measured: KeepMeasuredChoice::Auto,
            symmetries: Symmetries::default(),
            estimate_period_s: 0.02,
            prior_samples: 10,
            lake_dynamics: LakeDynamics::Auto,
            freshness_time_s: 0.0,
        }
    }
}

impl Validate for EstimatorParams {
    fn validate(&self) -> Result<(), Invalid> {
        Disk::new(self.influence_radius).map_err(|_| {
            Invalid::new(
                "influence_radius",
                self.influence_radius,
                "must be in [0, 64]",
            )
        })?;
        Square::new(self.influence_side).map_err(|_| {
            Invalid::new(
                "influence_side",
                self.influence_side,
                "must be odd and in [1, 129]",
            )
        })?;
        if !(1..=1000).contains(&self.prior_samples) {
            return Err(Invalid::new(
                "prior_samples",
                self.prior_samples,
                "must be in [1, 1000]",
            ));
        }
        if !self.estimate_period_s.is_finite() || self.estimate_period_s < 0.0 {
            return Err(Invalid::new(
                "estimate_period_s",
                self.estimate_period_s,
                "must be a non-negative number of seconds",
            ));
        }
        if !self.freshness_time_s.is_finite() || self.freshness_time_s < 0.0 {
            return Err(Invalid::new(
                "freshness_time_s",
                self.freshness_time_s,
                "must be a positive number of seconds, or 0 for the model's own",
            ));
        }
        Ok(())
    }
}

impl EstimatorParams {
    /// What the table of shipped models asks of a mission with `drones` (their noise
    /// filter; `None` without drones) on a lake whose simulated truth changes or drifts as
    /// given: `lake_dynamics`, with `auto` read from the truth. The node and the headless
    /// fleet both ask here.
    pub fn model_fleet(
        &self,
        drones: Option<NoiseKind>,
        truth_changes: bool,
        truth_drifts: bool,
    ) -> ModelFleet {
        let simulated = LakeDynamics::of_truth(truth_changes, truth_drifts);
        ModelFleet::on(drones, self.lake_dynamics.or(simulated))
    }

    /// How stale a measurement grows on a lake of `dynamics` (already resolved from
    /// `auto`): never on a static lake, else with `freshness_time_s` (the model's own where
    /// 0).
    pub fn staleness(&self, dynamics: LakeDynamics) -> Staleness {
        let own = (self.freshness_time_s > 0.0).then_some(self.freshness_time_s);
        Staleness::of(dynamics.changes(), own)
    }

    /// Empty observations over `map`.
    pub fn observations(&self, map: &GridMap) -> Result<Observations, Invalid> {
        self.validate()?;
        let disk = Disk::new(self.influence_radius)
            .map_err(|_| Invalid::new("influence_radius", self.influence_radius, "out of range"))?;
        let square = Square::new(self.influence_side)
            .map_err(|_| Invalid::new("influence_side", self.influence_side, "out of range"))?;
        Ok(Observations::new(
            map,
            self.mode,
            disk,
            square,
            self.influence_drone_visited_map,
        ))
    }
}
