//! The coordinator's core: idleness maps, the rewards they pay to ASVs and drones, and the
//! fleet metrics.
//!
//! # Brief overview
//!
//! * [`Idleness`] — ASV and total idleness, updated once per event, paying eq. 4 / eq. 9
//!   rewards with redundancy (see the module docs of [`idleness`]).
//! * [`FleetMetrics`] — coverage, mean idleness and importance-weighted idleness.
//! * [`bound`] — what no patrol can beat: lower bounds on the weighted idleness for a
//!   fleet's capacity.
//! * [`CoordinatorParams`] — the `coordinator` node's parameters.
//!
//! * [`CoordinatorNode`] — the `coordinator` node's handler: the maps from the vehicles'
//!   poses, samples and snapshots and the estimate, per lockstep state or per second,
//!   driven alike by the headless bus and the DDS shell.
//!
//! ```
//! use hetpatrol_coordinator::{Acted, CoordinatorParams, Rewards};
//! use hetpatrol_grid::{Cell, GridMap};
//! let map = GridMap::from_text("1 1 1 1 1\n")?;
//! let mut idleness = CoordinatorParams::default().idleness(&map)?;
//! let mut rewards = Rewards::default();
//! let acted = Acted { asv_acted: &[true], asvs: &[Cell::new(0, 0)], drones: &[], drone_acted: &[] };
//! idleness.update(&map, acted, &[0.0; 5], 1.0, &mut rewards);
//! assert_eq!(idleness.asv()[0], 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod bound;
pub mod idleness;
mod node;
#[cfg(feature = "ros")]
pub mod ros;

use hetpatrol_grid::{Disk, GridMap, Square, VisitedMask};
use hetpatrol_params::{Invalid, Validate};
use hetpatrol_protocol::Kinematics;
use serde::{Deserialize, Serialize};

pub use idleness::{Acted, Idleness, Rewards};
pub use node::{
    CoordinatorConfig, CoordinatorInput, CoordinatorNode, CoordinatorOutput, MetricsReport,
};

/// `coordinator` node parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoordinatorParams {
    /// A vehicle whose pose (free running) or planner heartbeat has been silent this long,
    /// wall seconds, is dropped from coordination until it comes back.
    pub vehicle_timeout_s: f64,
    /// Without lockstep: the idleness maps and metrics go out every this many seconds.
    pub idleness_period_s: f64,
    /// τ: idleness gained per update (a cell saturates after 1/τ updates).
    pub forgetting_factor: f64,
    /// Drone-only events do not age total idleness.
    pub update_only_with_asv: bool,
    /// ASV influence radius in cells (radius 2: the 13-cell disk).
    pub influence_radius: f64,
    /// Drone camera side in cells (odd).
    pub influence_side: usize,
    /// λ of eq. 4: importance floor that keeps exploration rewarded.
    pub min_information_importance: f64,
}

impl Default for CoordinatorParams {
    fn default() -> Self {
        CoordinatorParams {
            vehicle_timeout_s: 5.0,
            idleness_period_s: 1.0,
            forgetting_factor: 0.01,
            update_only_with_asv: false,
            influence_radius: 2.0,
            influence_side: 9,
            min_information_importance: 1.0,
        }
    }
}

impl Validate for CoordinatorParams {
    fn validate(&self) -> Result<(), Invalid> {
        if !self.forgetting_factor.is_finite() || !(0.0..=1.0).contains(&self.forgetting_factor) {
            return Err(Invalid::new(
                "forgetting_factor",
                self.forgetting_factor,
                "must be in [0, 1]",
            ));
        }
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
        for (name, v) in [
            ("vehicle_timeout_s", self.vehicle_timeout_s),
            ("idleness_period_s", self.idleness_period_s),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Invalid::new(
                    name,
                    v,
                    "must be a positive number of seconds",
                ));
            }
        }
        if !self.min_information_importance.is_finite() || self.min_information_importance < 0.0 {
            return Err(Invalid::new(
                "min_information_importance",
                self.min_information_importance,
                "must be >= 0",
            ));
        }
        Ok(())
    }
}

impl CoordinatorParams {
    /// The rewards these parameters pay, as a guided planner scores its options.
    pub fn reward_model(&self) -> hetpatrol_protocol::RewardModel {
        hetpatrol_protocol::RewardModel {
            influence_radius: self.influence_radius,
            influence_side: self.influence_side,
            forgetting_factor: self.forgetting_factor,
            min_information_importance: self.min_information_importance,
            update_only_with_asv: self.update_only_with_asv,
        }
    }

    /// Fresh idleness maps over `map`.
    pub fn idleness(&self, map: &GridMap) -> Result<Idleness, Invalid> {
        self.validate()?;
        let disk = Disk::new(self.influence_radius)
            .map_err(|_| Invalid::new("influence_radius", self.influence_radius, "out of range"))?;
        let square = Square::new(self.influence_side)
            .map_err(|_| Invalid::new("influence_side", self.influence_side, "out of range"))?;
        Ok(Idleness::new(
            map,
            self.forgetting_factor as f32,
            self.update_only_with_asv,
            disk,
            square,
        ))
    }

    /// Wall time: how fast each map ages, per second, so that on average it ages as the
    /// thesis's per-event rule does for this fleet. ASV idleness gains τ per ASV move
    /// (`movement_length` cells at ASV speed); total idleness gains τ per event of the fleet,
    /// whose rate is one ASV move plus, per drone, one photo per average flight. The
    /// average flight is between two distinct water cells drawn uniformly, which is the
    /// random planner's, and close for the others.
    pub fn wall_rates(&self, map: &GridMap, kin: &Kinematics, drones: usize) -> IdlenessRates {
        let tau = self.forgetting_factor;
        let move_s = kin.asv_move_s();
        let flight_s = kin.flight_s(mean_distance(map));
        let events_per_s = 1.0 / move_s + drones as f64 / flight_s;
        IdlenessRates {
            asv_per_s: tau / move_s,
            total_per_s: tau * events_per_s,
            events_per_s,
        }
    }
}

/// How fast idleness ages in wall time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdlenessRates {
    /// ASV idleness gained per second.
    pub asv_per_s: f64,
    /// Total idleness gained per second.
    pub total_per_s: f64,
    /// The fleet's expected events per second behind `total_per_s`.
    pub events_per_s: f64,
}

/// Mean distance in cells between two distinct water cells of `map` (every pair up to
/// 4000 cells, an even subsample of them beyond).
pub fn mean_distance(map: &GridMap) -> f64 {
    let cells = map.water_cells();
    let step = cells.len().div_ceil(4000).max(1);
    let picked: Vec<_> = cells.iter().step_by(step).collect();
    let (mut sum, mut n) = (0.0f64, 0u64);
    for (i, a) in picked.iter().enumerate() {
        for b in &picked[i + 1..] {
            sum += a.distance(**b);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// What the fleet has achieved so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FleetMetrics {
    /// Fraction of water cells ever measured.
    pub coverage: f64,
    /// Mean ASV idleness over water.
    pub mean_asv_idleness: f64,
    /// Mean total idleness over water.
    pub mean_total_idleness: f64,
    /// `Σ w_T·ω / |water|` with ω the ground truth (or the estimate, live).
    pub weighted_idleness: f64,
}

impl FleetMetrics {
    /// Metrics from the current maps.
    pub fn measure(
        map: &GridMap,
        idleness: &Idleness,
        visited: &VisitedMask,
        importance: &[f32],
    ) -> FleetMetrics {
        FleetMetrics {
            coverage: visited.coverage(map),
            mean_asv_idleness: idleness.mean(idleness.asv()),
            mean_total_idleness: idleness.mean(idleness.total()),
            weighted_idleness: idleness.weighted(idleness.total(), importance),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_params_name_the_parameter() {
        for (p, name) in [
            (
                CoordinatorParams {
                    influence_radius: -1.0,
                    ..Default::default()
                },
                "influence_radius",
            ),
            (
                CoordinatorParams {
                    influence_side: 8,
                    ..Default::default()
                },
                "influence_side",
            ),
            (
                CoordinatorParams {
                    forgetting_factor: f64::NAN,
                    ..Default::default()
                },
                "forgetting_factor",
            ),
            (
                CoordinatorParams {
                    min_information_importance: -0.5,
                    ..Default::default()
                },
                "min_information_importance",
            ),
        ] {
            let err = p.validate().expect_err("invalid");
            assert!(err.to_string().contains(name), "{err}");
        }
    }
}
