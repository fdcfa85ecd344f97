//! The fleet's parameters: one typed struct per node, read from a ROS 2 params file.
use hetpatrol_asv::AsvParams;
use hetpatrol_coordinator::CoordinatorParams;
use hetpatrol_drone::DroneParams;
use hetpatrol_estimator::{EstimatorParams, ModelFleet};
use hetpatrol_grid::NoiseKind;
use hetpatrol_params::{Invalid, ParamsFile};
use hetpatrol_protocol::{Kinematics, Roster};
use hetpatrol_world::WorldParams;
use serde::Serialize;

/// ROS node names whose sections the fleet reads.
pub const NODES: [&str; 5] = [
    "world_sim",
    "asv",
    "drone_camera",
    "coordinator",
    "estimator",
];

/// Parameters of every node of the fleet.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FleetParams {
    /// `world_sim`.
    pub world: WorldParams,
    /// `asv` (every ASV).
    pub asv: AsvParams,
    /// `drone_camera` (every drone).
    pub drone: DroneParams,
    /// `coordinator`.
    pub coordinator: CoordinatorParams,
    /// `estimator`.
    pub estimator: EstimatorParams,
}

/// Why the fleet's parameters cannot be read or do not hold together.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    /// The file or a node's section.
    #[error(transparent)]
    File(#[from] hetpatrol_params::Error),
    /// A value out of range.
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// Two nodes disagree about a shared value.
    #[error("{0}")]
    Inconsistent(String),
    /// A default cannot be serialised (a bug).
    #[error("serialising defaults: {0}")]
    Yaml(#[from] serde_yaml::Error),
}

impl FleetParams {
    /// Reads every node's section of `file`, rejecting unknown names and values out of range.
    ///
    /// # Errors
    /// [`ParamsError`] naming the parameter.
    pub fn from_file(file: &ParamsFile) -> Result<FleetParams, ParamsError> {
        let declared = [
            serde_yaml::to_value(WorldParams::default())?,
            serde_yaml::to_value(AsvParams::default())?,
            serde_yaml::to_value(DroneParams::default())?,
            serde_yaml::to_value(CoordinatorParams::default())?,
            serde_yaml::to_value(EstimatorParams::default())?,
        ];
        file.check_wildcards(&declared)?;
        let p = FleetParams {
            world: file.node("world_sim", "")?,
            asv: file.node("asv", "")?,
            drone: file.node("drone_camera", "")?,
            coordinator: file.node("coordinator", "")?,
            estimator: file.node("estimator", "")?,
        };
        p.check_consistent()?;
        Ok(p)
    }

    /// Reads `path` (or the shipped defaults when `None`), applies `overrides`
    /// (`node:name:=value`, or `name:=value` for every node) and checks everything. Returns
    /// the typed parameters and the file with the overrides applied (what each node reads).
    ///
    /// # Errors
    /// An unreadable file, a bad override, unknown names, values out of range.
    pub fn load(
        path: Option<&std::path::Path>,
        overrides: &[String],
    ) -> Result<(FleetParams, ParamsFile), ParamsError> {
        let mut file = ParamsFile::load_or_shipped(path)?;
        for o in overrides {
            file.apply_override(o)?;
        }
        Ok((FleetParams::from_file(&file)?, file))
    }

    /// The shipped defaults (`params/fleet_default.yaml`).
    ///
    /// # Errors
    /// Never for the file as shipped.
    pub fn defaults() -> Result<FleetParams, ParamsError> {
        FleetParams::from_file(&ParamsFile::shipped()?)
    }

    /// Parameters that several nodes read must agree, or the fleet would disagree about
    /// what a footprint is.
    ///
    /// # Errors
    /// [`ParamsError::Inconsistent`] naming the parameter.
    pub fn check_consistent(&self) -> Result<(), ParamsError> {
        let sides = [
            ("world_sim", self.world.influence_side),
            ("coordinator", self.coordinator.influence_side),
            ("estimator", self.estimator.influence_side),
        ];
        if sides.iter().any(|s| s.1 != sides[0].1) {
            return Err(ParamsError::Inconsistent(format!(
                "parameter `influence_side` differs between nodes: {sides:?}; set it once under /**"
            )));
        }
        if self.coordinator.influence_radius != self.estimator.influence_radius {
            return Err(ParamsError::Inconsistent(format!(
                "parameter `influence_radius` differs: coordinator {} vs estimator {}; set it once under /**",
                self.coordinator.influence_radius, self.estimator.influence_radius
            )));
        }
        if self.world.vehicle_timeout_s != self.coordinator.vehicle_timeout_s {
            return Err(ParamsError::Inconsistent(format!(
                "parameter `vehicle_timeout_s` differs: world_sim {} vs coordinator {}; set it once under /**",
                self.world.vehicle_timeout_s, self.coordinator.vehicle_timeout_s
            )));
        }
        Ok(())
    }

    /// Removes every drone (an ASV-only fleet: one event per ASV move).
    pub fn without_drones(mut self) -> FleetParams {
        self.world.drone_starts.clear();
        self.world
            .external_vehicles
            .retain(|v| !v.starts_with("drone_"));
        self
    }

    /// The drones' camera, or `None` for an ASV-only fleet: what picks the shipped model.
    pub fn drones(&self) -> Option<NoiseKind> {
        (!self.world.drone_starts.is_empty()).then_some(self.drone.noise)
    }

    /// What the table of shipped models asks of this mission: its drones and how its lake
    /// changes (`estimator:lake_dynamics`, or what the simulated truth does where `auto`).
    pub fn model_fleet(&self) -> ModelFleet {
        let truth = &self.world.ground_truth;
        self.estimator
            .model_fleet(self.drones(), truth.changes(), truth.dynamic)
    }

    /// The vehicle speeds and cell size.
    pub fn kinematics(&self) -> Kinematics {
        self.world.kinematics()
    }

    /// The fleet's vehicles.
    ///
    /// # Errors
    /// [`Invalid`] for external vehicles outside the fleet.
    pub fn roster(&self) -> Result<Roster, Invalid> {
        self.world.roster()
    }

    /// A name for the fleet's model and files: `nodrone`, or the drones' filter.
    pub fn model_name(&self) -> &'static str {
        self.drones().map_or("nodrone", NoiseKind::name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_estimator::{LakeDynamics, Staleness};

    fn load(overrides: &[&str]) -> Result<FleetParams, ParamsError> {
        let mut file = ParamsFile::shipped()?;
        for o in overrides {
            file.apply_override(o)?;
        }
        FleetParams::from_file(&file)
    }

    #[test]
    fn shipped_defaults_parse() {
        let p = FleetParams::defaults().expect("shipped params are valid");
        assert_eq!(p.world.asv_starts.len(), 4);
        assert_eq!(p.world.drone_starts.len(), 1);
        assert_eq!(p.coordinator.forgetting_factor, 0.01);
        assert_eq!(p.asv.lookahead, 4);
        assert!(
            (p.kinematics().unit_s() - 102.0).abs() < 1e-9,
            "170 m at 6 km/h"
        );
        assert_eq!(p.drones(), Some(NoiseKind::NoNoise));
        assert_eq!(p.clone().without_drones().drones(), None);
    }

    #[test]
    fn overrides_and_unknown_names() {
        let p = load(&["drone_camera:noise:=mean", "influence_side:=7"]).expect("valid");
        assert_eq!(p.drone.noise, NoiseKind::Mean);
        assert_eq!(p.estimator.influence_side, 7);
        assert_eq!(p.world.influence_side, 7);
        let p = load(&["drone_camera:noise:=FishEyeNoise"]).expect("an alias");
        assert_eq!(
            p.drone.noise.name(),
            "fisheye",
            "parsed once, canonical after"
        );
        for (o, name) in [
            ("asv:lookahed:=3", "lookahed"),
            ("influence_radius:=-2", "influence_radius"),
            ("influence_side:=8", "influence_side"),
            ("world_sim:asv_starts:=[]", "asv_starts"),
            ("estimator:influence_side:=7", "influence_side"),
            ("drone_camera:noise:=infrared", "infrared"),
            ("asv:planner:=fastest", "fastest"),
            ("asv:horizon:=9", "horizon"),
            ("drone_camera:planner:=nearest", "nearest"),
            ("world_sim:external_vehicles:=[asv_9]", "external_vehicles"),
            ("world_sim:asv_speed_mps:=0", "asv_speed_mps"),
            ("coordinator:vehicle_timeout_s:=9", "vehicle_timeout_s"),
        ] {
            let err = load(&[o]).expect_err(o);
            assert!(err.to_string().contains(name), "{o}: {err}");
        }
    }

    #[test]
    fn keep_measured_is_auto_by_default_and_takes_booleans() {
        use hetpatrol_estimator::KeepMeasuredChoice as K;
        let p = FleetParams::defaults().expect("shipped params are valid");
        assert_eq!(p.estimator.keep_measured, K::Auto);
        assert_eq!(p.model_fleet().lake, LakeDynamics::Static);
        for (v, want) in [
            ("true", K::Always),
            ("false", K::Never),
            ("auto", K::Auto),
            ("'false'", K::Never),
        ] {
            let p = load(&[&format!("estimator:keep_measured:={v}")]).expect(v);
            assert_eq!(p.estimator.keep_measured, want, "{v}");
        }
        let err = load(&["estimator:keep_measured:=sometimes"]).expect_err("not a choice");
        assert!(err.to_string().contains("sometimes"), "{err}");
        let p = load(&["world_sim:ground_truth.peak_change:=300"]).expect("valid");
        assert_eq!(p.model_fleet().lake, LakeDynamics::Changing);
        let p = load(&["world_sim:ground_truth.dynamic:=true"]).expect("valid");
        assert_eq!(p.model_fleet().lake, LakeDynamics::Drifting);
    }

    #[test]
    fn a_lake_said_to_drift_overrides_the_simulated_truth() {
        // A real lake has no simulated truth: the parameter says what it does.
        let p = load(&["estimator:lake_dynamics:=drifting"]).expect("valid");
        assert!(!p.world.ground_truth.changes());
        assert_eq!(p.model_fleet().lake, LakeDynamics::Drifting);
        let p = load(&[
            "world_sim:ground_truth.dynamic:=true",
            "estimator:lake_dynamics:=static",
        ])
        .expect("valid");
        assert_eq!(p.model_fleet().lake, LakeDynamics::Static);
        let err = load(&["estimator:lake_dynamics:=tidal"]).expect_err("not a choice");
        assert!(err.to_string().contains("tidal"), "{err}");
        let err = load(&["estimator:freshness_time_s:=-5"]).expect_err("negative");
        assert!(err.to_string().contains("freshness_time_s"), "{err}");
        let p = load(&["estimator:freshness_time_s:=3600"]).expect("valid");
        assert_eq!(
            p.estimator.staleness(LakeDynamics::Drifting),
            Staleness::TimeConstant(3600.0)
        );
        assert_eq!(
            p.estimator.staleness(LakeDynamics::Static),
            Staleness::Never
        );
        let p = FleetParams::defaults().expect("valid");
        assert_eq!(
            p.estimator.staleness(LakeDynamics::Changing),
            Staleness::Trained
        );
    }

    #[test]
    fn the_estimator_parameter_is_parsed_and_checked() {
        use hetpatrol_estimator::EstimatorChoice;
        let p = FleetParams::defaults().expect("shipped params are valid");
        assert_eq!(p.estimator.estimator, EstimatorChoice::Auto);
        assert_eq!(p.estimator.models_dir, "models");
        for name in [
            "miopic",
            "knn",
            "gp",
            "vae",
            "/some/where/model.safetensors",
        ] {
            let p = load(&[&format!("estimator:estimator:={name}")]).expect("valid");
            assert_eq!(p.estimator.estimator.to_string(), name);
        }
        let err = load(&["estimator:estimator:=bogus"]).expect_err("unknown estimator");
        let msg = err.to_string();
        assert!(msg.contains("estimator") && msg.contains("bogus"), "{msg}");
        assert!(msg.contains("knn"), "{msg}");
    }
}
