//! Parameters of the world simulator (`world_sim` in a params file).
use std::collections::BTreeSet;

use hetpatrol_grid::MapSource;
use hetpatrol_params::{Invalid, Validate};
use hetpatrol_protocol::{AgentId, Kinematics, Roster};
use serde::{Deserialize, Serialize};

use crate::ShekelParams;

/// Cells as a ROS 2 integer array: `[row0, col0, row1, col1, …]`. The nested form
/// `[[row0, col0], …]` older files used is still read, but rcl refuses such a file.
pub mod cell_pairs {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Form {
        Flat(Vec<i32>),
        Nested(Vec<[i32; 2]>),
    }

    /// Writes the flat form.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(cells: &[[i32; 2]], s: S) -> Result<S::Ok, S::Error> {
        cells
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<i32>>()
            .serialize(s)
    }

    /// Reads the flat form (an even number of integers) or the nested one.
    ///
    /// # Errors
    /// Neither form, or an odd number of integers.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[i32; 2]>, D::Error> {
        match Form::deserialize(d).map_err(|_| {
            D::Error::custom("expected cells as a flat integer array [row0, col0, row1, col1, …]")
        })? {
            Form::Nested(cells) => Ok(cells),
            Form::Flat(v) if v.len() % 2 == 0 => {
                Ok(v.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
            }
            Form::Flat(v) => Err(D::Error::custom(format!(
                "{} integers do not make [row, col] pairs: give an even number, row then column",
                v.len()
            ))),
        }
    }
}

/// `world_sim` parameters. Starts are given on the map's grid; a start on land or off the
/// map is moved to the nearest free water cell (and reported), so one params file serves
/// maps of slightly different outline. The number of starts is the fleet's size; the
/// `external_vehicles` among them are real vehicles the world does not simulate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldParams {
    /// Map file (0/1 text or GeoJSON); empty = the embedded default lake.
    pub map_file: String,
    /// Side of a grid cell in metres (GeoJSON maps are rasterised at it).
    pub cell_size_m: f64,
    /// Fleet seed: every random stream of an episode derives from it.
    pub seed: u64,
    /// ASV start cells `[row, col]`; their number is the fleet's ASV count. In a params
    /// file a flat integer array `[row0, col0, row1, col1, …]`, since ROS 2 parameters hold
    /// no arrays of arrays (`cell_pairs`).
    #[serde(with = "cell_pairs")]
    pub asv_starts: Vec<[i32; 2]>,
    /// Drone start cells `[row, col]`, flat in a file like `asv_starts`; empty = an
    /// ASV-only fleet.
    #[serde(with = "cell_pairs")]
    pub drone_starts: Vec<[i32; 2]>,
    /// Vehicles that are real (`asv_2`, `drone_0`): the world does not simulate them, their
    /// pose and samples come from outside. Not allowed with `lockstep`.
    pub external_vehicles: Vec<String>,
    /// One-cell mini-moves per ASV move.
    pub movement_length: u32,
    /// ASV speed in m/s (6 km/h); one thesis time unit is `cell_size_m / asv_speed_mps` s.
    pub asv_speed_mps: f64,
    /// Drone speed over ASV speed (70 km/h over 6 km/h).
    pub speed_ratio: f64,
    /// Side of the drone camera square, in cells (odd).
    pub influence_side: usize,
    /// Without lockstep: simulated vehicles report their pose every this many seconds (a
    /// GNSS rate), besides at the end of every move.
    pub pose_period_s: f64,
    /// A vehicle whose planner has been silent this long (wall seconds; its claims are its
    /// heartbeat) is taken offline; it comes back when its planner does.
    pub vehicle_timeout_s: f64,
    /// Sim seconds per wall second: 0 runs a lockstep fleet as fast as it answers. Ignored
    /// in wall time (`use_sim_time: false`), which is real time.
    pub real_time_factor: f64,
    /// End the run after the first event at or past this sim time (s); 0 = no end.
    pub duration_s: f64,
    /// End the run after this many events; 0 = no end.
    pub max_events: u64,
    /// The Shekel ground truth.
    pub ground_truth: ShekelParams,
}

impl Default for WorldParams {
    fn default() -> Self {
        let k = Kinematics::default();
        WorldParams {
            map_file: String::new(),
            cell_size_m: hetpatrol_grid::DEFAULT_LAKE_CELL_SIZE_M,
            seed: 0,
            // The embedded lake's starts, as in params/fleet_default.yaml.
            asv_starts: vec![[60, 17], [68, 24], [61, 28], [53, 24]],
            drone_starts: vec![[30, 12]],
            external_vehicles: Vec::new(),
            movement_length: k.movement_length,
            asv_speed_mps: k.asv_speed_mps,
            speed_ratio: k.speed_ratio,
            influence_side: 9,
            pose_period_s: 1.0,
            vehicle_timeout_s: 5.0,
            real_time_factor: 0.0,
            duration_s: 0.0,
            max_events: 0,
            ground_truth: ShekelParams::default(),
        }
    }
}

impl WorldParams {
    /// The map file and cell size.
    pub fn map_source(&self) -> MapSource {
        MapSource {
            file: self.map_file.clone(),
            cell_size_m: self.cell_size_m,
        }
    }

    /// Sim seconds per wall second of a run: `real_time_factor` in sim time (0: as fast as
    /// a lockstep fleet answers), 1 in wall time.
    pub fn pace(&self, use_sim_time: bool) -> f64 {
        if use_sim_time {
            self.real_time_factor
        } else {
            1.0
        }
    }

    /// The vehicle speeds and the cell size.
    pub fn kinematics(&self) -> Kinematics {
        Kinematics {
            cell_size_m: self.cell_size_m,
            asv_speed_mps: self.asv_speed_mps,
            speed_ratio: self.speed_ratio,
            movement_length: self.movement_length,
        }
    }

    /// The fleet: one ASV per ASV start, one drone per drone start, the external ones marked.
    ///
    /// # Errors
    /// [`Invalid`] naming `external_vehicles` for an id that is not one of the fleet's.
    pub fn roster(&self) -> Result<Roster, Invalid> {
        let mut roster =
            Roster::simulated(self.asv_starts.len() as u32, self.drone_starts.len() as u32);
        let mut external = BTreeSet::new();
        for name in &self.external_vehicles {
            let id = AgentId::parse(name)
                .ok()
                .filter(|&a| roster.contains(a))
                .ok_or_else(|| {
                    Invalid::new(
                        "external_vehicles",
                        name,
                        "must name vehicles of the fleet (asv_<k> below the number of asv_starts, drone_<k> below the number of drone_starts)",
                    )
                })?;
            external.insert(id);
        }
        roster.external = external;
        Ok(roster)
    }

    /// Refuses real vehicles in deterministic mode, which would wait for them by the state.
    ///
    /// # Errors
    /// [`Invalid`] naming `external_vehicles` when `lockstep` is on and the list is not empty.
    pub fn check_lockstep(&self, lockstep: bool) -> Result<(), Invalid> {
        if lockstep && !self.external_vehicles.is_empty() {
            return Err(Invalid::new(
                "external_vehicles",
                format!("{:?}", self.external_vehicles),
                "a real vehicle cannot run in lockstep: set lockstep: false (with use_sim_time: false for wall time)",
            ));
        }
        Ok(())
    }
}

impl Validate for WorldParams {
    fn validate(&self) -> Result<(), Invalid> {
        self.kinematics().validate()?;
        if self.asv_starts.is_empty() {
            return Err(Invalid::new(
                "asv_starts",
                "[]",
                "the fleet needs at least one ASV",
            ));
        }
        if self.asv_starts.len() > 1024 || self.drone_starts.len() > 1024 {
            return Err(Invalid::new(
                "asv_starts/drone_starts",
                self.asv_starts.len().max(self.drone_starts.len()),
                "at most 1024 vehicles of each kind",
            ));
        }
        self.roster()?;
        if self.influence_side % 2 == 0 || !(1..=129).contains(&self.influence_side) {
            return Err(Invalid::new(
                "influence_side",
                self.influence_side,
                "must be odd and in [1, 129]",
            ));
        }
        for (name, v) in [
            ("real_time_factor", self.real_time_factor),
            ("duration_s", self.duration_s),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(Invalid::new(name, v, "must be a non-negative number"));
            }
        }
        for (name, v) in [
            ("pose_period_s", self.pose_period_s),
            ("vehicle_timeout_s", self.vehicle_timeout_s),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Invalid::new(
                    name,
                    v,
                    "must be a positive number of seconds",
                ));
            }
        }
        self.ground_truth.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_are_flat_row_col_pairs() {
        let p: WorldParams =
            serde_yaml::from_str("asv_starts: [3, 4, 5, 6]\ndrone_starts: []").expect("valid");
        assert_eq!(p.asv_starts, vec![[3, 4], [5, 6]]);
        assert!(p.drone_starts.is_empty());
        // The nested form older files used still reads the same.
        let nested: WorldParams =
            serde_yaml::from_str("asv_starts: [[3, 4], [5, 6]]").expect("valid");
        assert_eq!(nested.asv_starts, p.asv_starts);
        // Written back flat, as rcl can hold it.
        let text = serde_yaml::to_string(&p).expect("valid");
        assert!(text.contains("asv_starts:\n- 3\n- 4\n- 5\n- 6"), "{text}");
        let odd = serde_yaml::from_str::<WorldParams>("asv_starts: [3, 4, 5]").expect_err("odd");
        assert!(odd.to_string().contains("even number"), "{odd}");
    }

    #[test]
    fn external_vehicles_must_belong_to_the_fleet() {
        let p = WorldParams {
            external_vehicles: vec!["asv_2".into(), "drone_0".into()],
            ..WorldParams::default()
        };
        let r = p.roster().expect("valid");
        assert!(!r.is_simulated(AgentId::asv(2)) && r.is_simulated(AgentId::asv(1)));
        for bad in ["asv_4", "drone_1", "boat"] {
            let p = WorldParams {
                external_vehicles: vec![bad.into()],
                ..WorldParams::default()
            };
            let e = p.validate().expect_err(bad);
            assert!(e.to_string().contains("external_vehicles"), "{e}");
        }
        let p = WorldParams {
            asv_speed_mps: -1.0,
            ..WorldParams::default()
        };
        assert!(p
            .validate()
            .expect_err("speed")
            .to_string()
            .contains("asv_speed_mps"));
    }
}
