//! How fast: the thesis's time unit in SI seconds (SYSTEM.md §7, REP-103).
//!
//! The thesis counts time in *units*: one ASV cell at ASV speed. An ASV move of
//! `movement_length` one-cell mini-moves takes `movement_length` units, a drone flight of `d`
//! cells takes `d / speed_ratio`. The event order of Algorithm 1 depends only on these ratios,
//! so the world keeps its timetable in units and stamps in seconds: one unit is
//! `cell_size_m / asv_speed_mps` seconds (102 s for the embedded lake's 170 m cells at
//! 6 km/h). Changing the speed or the cell size changes the unit, never the order.
use hetpatrol_params::Invalid;
use serde::{Deserialize, Serialize};

/// A drone photo takes at least the time of a one-cell flight: a flight of zero length would
/// finish in the same instant it started and repeat a stamp.
pub const MIN_FLIGHT_CELLS: f64 = 1.0;

/// How far a free-running node lets a stamp be ahead of its own clock, seconds.
pub const FREE_RUNNING_HORIZON_S: f64 = 5.0;

/// How much further ahead a free-running estimator or coordinator holds a report, seconds
/// of sim time, waiting for the `/clock` that covers it (which travels on a topic of its
/// own), before it refuses it; at least [`FREE_RUNNING_WAIT_WALL_S`] of wall time at the
/// fleet's pace ([`data_wait_s`]).
pub const FREE_RUNNING_WAIT_S: f64 = 60.0;

/// The wall time of delivery skew a free-running estimator or coordinator waits out: a
/// clock reader that matches late at start-up, or a loaded machine, delays `/clock` by wall
/// seconds, which a fleet at 100× real time turns into hundreds of sim seconds.
pub const FREE_RUNNING_WAIT_WALL_S: f64 = 3.0;

/// The wait beyond the horizon of a node that keeps the fleet's data: none in lockstep,
/// where nothing comes before its state's tick; free running, [`FREE_RUNNING_WAIT_S`] or
/// [`FREE_RUNNING_WAIT_WALL_S`] at `real_time_factor` sim seconds per wall second (1 in wall
/// time), whichever is longer.
pub fn data_wait_s(lockstep: bool, real_time_factor: f64) -> f64 {
    if lockstep {
        return 0.0;
    }
    let rtf = if real_time_factor.is_finite() {
        real_time_factor
    } else {
        1.0
    };
    FREE_RUNNING_WAIT_S.max(rtf * FREE_RUNNING_WAIT_WALL_S)
}

/// Vehicle speeds and the grid they move on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kinematics {
    /// Side of a grid cell, metres.
    pub cell_size_m: f64,
    /// ASV speed, m/s (6 km/h in the thesis).
    pub asv_speed_mps: f64,
    /// Drone speed over ASV speed (70 km/h over 6 km/h).
    pub speed_ratio: f64,
    /// One-cell mini-moves per ASV move.
    pub movement_length: u32,
}

impl Default for Kinematics {
    fn default() -> Self {
        Kinematics {
            cell_size_m: 170.0,
            asv_speed_mps: 6.0 / 3.6,
            speed_ratio: 11.67,
            movement_length: 2,
        }
    }
}

impl Kinematics {
    /// Seconds per thesis time unit: one cell at ASV speed.
    pub fn unit_s(&self) -> f64 {
        self.cell_size_m / self.asv_speed_mps
    }

    /// Units of one ASV move.
    pub fn asv_move_units(&self) -> f64 {
        f64::from(self.movement_length)
    }

    /// Seconds of one ASV move.
    pub fn asv_move_s(&self) -> f64 {
        self.asv_move_units() * self.unit_s()
    }

    /// Units of a drone flight of `distance` cells (at least [`MIN_FLIGHT_CELLS`]).
    pub fn flight_units(&self, distance: f64) -> f64 {
        distance.max(MIN_FLIGHT_CELLS) / self.speed_ratio
    }

    /// Seconds of a drone flight of `distance` cells.
    pub fn flight_s(&self, distance: f64) -> f64 {
        self.flight_units(distance) * self.unit_s()
    }

    /// The longest single action on a `rows`×`cols` grid, seconds: an ASV move or a drone's
    /// flight corner to corner. No report of a vehicle in lockstep can be further ahead of
    /// the last state than this.
    pub fn max_action_s(&self, rows: usize, cols: usize) -> f64 {
        let diagonal = ((rows * rows + cols * cols) as f64).sqrt();
        self.asv_move_s().max(self.flight_s(diagonal))
    }

    /// How far ahead of the newest known time a report may be stamped, seconds. In lockstep
    /// the longest action plus a second of slack; free running, [`FREE_RUNNING_HORIZON_S`]
    /// (clocks of real vehicles disagree, but not by more).
    pub fn horizon_s(&self, rows: usize, cols: usize, lockstep: bool) -> f64 {
        if lockstep {
            self.max_action_s(rows, cols) + 1.0
        } else {
            FREE_RUNNING_HORIZON_S
        }
    }

    /// Drone speed, m/s.
    pub fn drone_speed_mps(&self) -> f64 {
        self.asv_speed_mps * self.speed_ratio
    }

    /// Checks every value, naming the parameter.
    ///
    /// # Errors
    /// [`Invalid`] for a non-positive or non-finite speed, ratio or cell size, or a move
    /// length outside 1..=64.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (name, v) in [
            ("cell_size_m", self.cell_size_m),
            ("asv_speed_mps", self.asv_speed_mps),
            ("speed_ratio", self.speed_ratio),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Invalid::new(name, v, "must be a positive, finite number"));
            }
        }
        if !(1..=64).contains(&self.movement_length) {
            return Err(Invalid::new(
                "movement_length",
                self.movement_length,
                "must be in [1, 64]",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_speeds_in_seconds() {
        let k = Kinematics::default();
        // 170 m at 6 km/h = 1.6667 m/s: 102 s a cell, 204 s a move.
        assert!((k.unit_s() - 102.0).abs() < 1e-9);
        assert!((k.asv_move_s() - 204.0).abs() < 1e-9);
        // 70 km/h drone: 11.67 × 6 km/h; 18.51 cells (thesis Table 1) take 1.5861 units.
        assert!((k.flight_units(18.51) - 1.5861).abs() < 1e-4);
        assert!((k.drone_speed_mps() * 3.6 - 70.02).abs() < 1e-9);
        // A zero-length flight still takes the one-cell time.
        assert_eq!(k.flight_units(0.0), k.flight_units(1.0));
        let bad = Kinematics {
            asv_speed_mps: 0.0,
            ..k
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("asv_speed_mps"));
        let bad = Kinematics {
            movement_length: 0,
            ..k
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("movement_length"));
    }
}
