/*!
`hetpatrol_msgs`: the suite's own interface package.

These types carry what no standard message does: water samples and drone snapshots, the
planners' goal claims, the coordinator's rewards and metrics, the world's lockstep ticks and the
map datum. The same package exists for ROS 2 under `msgs/ros/hetpatrol_msgs/`
(`colcon build --packages-select hetpatrol_msgs`), so rclpy and rclcpp peers, `ros2 topic echo`
and rosbag2 can decode them once it is built. The unit tests below parse those `.msg` files and
check every struct against them, field by field and type by type.

Every message has a `std_msgs/Header`, in frame `map` except for [`WaterSample`], whose frame is
the one its `position` is given in (the receiver resolves it). Messages about one vehicle carry
an `agent_id` that is also the vehicle's namespace (`asv_0`, `drone_0`), so a message read from
a bag or a merged stream still says whose it is. WGS-84 positions are degrees, with NaN for
"not given" where a message allows that. Validators check everything a receiver can check
without the grid; [`DroneSnapshot::validate_in_grid`] adds the grid bounds.
*/

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::Point;
use crate::std_msgs::{Header, FRAME_MAP};
use crate::topics::validate_agent_id;
use crate::{check_all_finite, check_finite, ros_type, MsgError};

/// One water-quality sample taken by an ASV.
///
/// Mirrors `hetpatrol_msgs/msg/WaterSample.msg`. The sample says where it was taken, not in
/// which cell: the receiver derives the cell. The place is `latitude`/`longitude` when both are
/// given, else `position` in `header.frame_id`. [`Default`] gives neither (both NaN), so two
/// defaults do not compare equal.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct WaterSample {
    /// When the sample was taken; the frame of `position`, normally `map`.
    pub header: Header,
    /// Vehicle that took it, also its namespace, e.g. `asv_0`.
    pub agent_id: String,
    /// Where it was taken, in `header.frame_id` (m); used when `latitude`/`longitude` are NaN.
    pub position: Point,
    /// WGS-84 latitude of where it was taken (degrees); NaN when not given.
    pub latitude: f64,
    /// WGS-84 longitude of where it was taken (degrees); NaN when not given.
    pub longitude: f64,
    /// Normalised measurement, nominally `0..=1`.
    pub value: f32,
    /// Per-agent counter, +1 per sample, so gaps show lost samples.
    pub sequence: u32,
}

/// A square camera capture of the grid around a drone, after its noise filter.
///
/// Mirrors `hetpatrol_msgs/msg/DroneSnapshot.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct DroneSnapshot {
    /// Sim time of the capture; frame `map`.
    pub header: Header,
    /// Vehicle that took it, also its namespace, e.g. `drone_0`.
    pub agent_id: String,
    /// Grid row under the drone, the centre of the square.
    pub centre_row: i32,
    /// Grid column under the drone.
    pub centre_col: i32,
    /// Side of the square in cells, odd.
    pub side: u32,
    /// One of the `NOISE_FILTER_*` names.
    pub noise_filter: String,
    /// `side × side` values, row-major from [`DroneSnapshot::top_left`].
    pub values: Vec<f32>,
    /// `side × side` flags, same order: true where the cell is on the grid and on water.
    pub valid: Vec<bool>,
    /// Per-agent counter, +1 per snapshot.
    pub sequence: u32,
}

/// The reward the coordinator credits to one vehicle for one event.
///
/// Mirrors `hetpatrol_msgs/msg/AgentReward.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct AgentReward {
    /// Sim time of the event; frame `map`.
    pub header: Header,
    /// Vehicle credited.
    pub agent_id: String,
    /// Reward (thesis eq. 4 for ASVs, eq. 9 for drones).
    pub reward: f64,
    /// Event the reward belongs to.
    pub event_index: u64,
}

/// Fleet-wide metrics after one event.
///
/// Mirrors `hetpatrol_msgs/msg/FleetMetrics.msg`. The estimate errors are NaN when unknown,
/// including in [`Default`]: 0 would claim a perfect estimate. NaN also means two defaults do not
/// compare equal.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct FleetMetrics {
    /// Time of the event; frame `map`.
    pub header: Header,
    /// Event just completed.
    pub event_index: u64,
    /// Seconds since the start (sim time) or of the run (wall time).
    pub sim_time: f64,
    /// Fraction of water cells ever visited.
    pub coverage: f32,
    /// Mean ASV idleness over water cells.
    pub mean_asv_idleness: f32,
    /// Mean total idleness over water cells.
    pub mean_total_idleness: f32,
    /// Σ w·importance / |water| (thesis eq. 3).
    pub weighted_idleness: f32,
    /// ASVs the coordinator currently counts.
    pub asvs_online: u32,
    /// Drones the coordinator currently counts.
    pub drones_online: u32,
    /// MSE of the estimate over water cells; NaN when unknown.
    pub estimate_mse: f32,
    /// RMSE of the estimate; NaN when unknown.
    pub estimate_rmse: f32,
    /// Importance-weighted RMSE of the estimate; NaN when unknown.
    pub estimate_w_rmse: f32,
}

/// A planner's current goal and the reward it promises, on its vehicle's `<ns>/claim`.
///
/// Mirrors `hetpatrol_msgs/msg/GoalClaim.msg`. Every planner publishes one when it decides and
/// republishes it every second, so the claim doubles as the planner's heartbeat.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct GoalClaim {
    /// The state the decision was made for; frame `map`.
    pub header: Header,
    /// Vehicle whose planner claims the goal.
    pub agent_id: String,
    /// The goal in the `map` frame (m).
    pub goal: Point,
    /// The goal's WGS-84 latitude (degrees).
    pub latitude: f64,
    /// The goal's WGS-84 longitude (degrees).
    pub longitude: f64,
    /// Reward the planner expects there; conflicting claims are arbitrated in its favour.
    pub promised_reward: f64,
}

/// The world's end-of-state marker in lockstep simulation, on `/lockstep/tick`.
///
/// Mirrors `hetpatrol_msgs/msg/LockstepTick.msg`. Published after all messages of one state. It
/// carries no positions and no waiting flags: a node compares what it has received with
/// `next_sequence` to know that the state's data is complete.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct LockstepTick {
    /// The state (its sim time); frame `map`.
    pub header: Header,
    /// Every agent of the run.
    pub agent_ids: Vec<String>,
    /// Per agent, same order: data messages (ASV water samples, drone captures) the world has
    /// published for it so far. Sequences count from 0, so this is also the `sequence` its next
    /// data message will carry.
    pub next_sequence: Vec<u32>,
}

/// Where the grid lies on Earth, latched on `/map/datum`.
///
/// Mirrors `hetpatrol_msgs/msg/MapDatum.msg`, whose comments define the conventions: `map` is ENU
/// (metres), the plane tangent to WGS-84 at the origin `latitude`/`longitude`, which is the
/// grid's south-west corner (the outer corner of cell `(rows − 1, 0)`); cell `(row, col)` is
/// centred at
/// `x = (col + 0.5)·cell_size_m`, `y = (rows − row − 0.5)·cell_size_m` (row 0 the north row)
/// when `rotation` is 0, and turned by `rotation` about the origin otherwise
/// ([`MapDatum::cell_centre`]).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct MapDatum {
    /// Stamp of the map; frame `map`.
    pub header: Header,
    /// WGS-84 latitude of the `map` origin (degrees).
    pub latitude: f64,
    /// WGS-84 longitude of the `map` origin (degrees).
    pub longitude: f64,
    /// Height of the lake surface (m); 0 when unknown.
    pub altitude: f64,
    /// Side of a square cell (m).
    pub cell_size_m: f64,
    /// Yaw of the grid's column axis from east (rad, counter-clockwise); 0: columns run east,
    /// rows run south.
    pub rotation: f64,
    /// Rows of the grid.
    pub rows: u32,
    /// Columns of the grid.
    pub cols: u32,
    /// False for a map that is not on Earth (a text map placed at 0°, 0°).
    pub georeferenced: bool,
}

ros_type!(
    "hetpatrol_msgs": WaterSample,
    DroneSnapshot,
    AgentReward,
    FleetMetrics,
    GoalClaim,
    LockstepTick,
    MapDatum,
);

impl Default for WaterSample {
    /// An empty sample without latitude/longitude (both NaN).
    fn default() -> Self {
        WaterSample {
            header: Header::default(),
            agent_id: String::new(),
            position: Point::default(),
            latitude: f64::NAN,
            longitude: f64::NAN,
            value: 0.0,
            sequence: 0,
        }
    }
}

impl Default for FleetMetrics {
    fn default() -> Self {
        FleetMetrics {
            header: Header::default(),
            event_index: 0,
            sim_time: 0.0,
            coverage: 0.0,
            mean_asv_idleness: 0.0,
            mean_total_idleness: 0.0,
            weighted_idleness: 0.0,
            asvs_online: 0,
            drones_online: 0,
            estimate_mse: f32::NAN,
            estimate_rmse: f32::NAN,
            estimate_w_rmse: f32::NAN,
        }
    }
}

fn check_cell(
    row_field: &'static str,
    row: i32,
    col_field: &'static str,
    col: i32,
) -> Result<(), MsgError> {
    for (field, value) in [(row_field, row), (col_field, col)] {
        if value < 0 {
            return Err(MsgError::NegativeCell { field, value });
        }
    }
    Ok(())
}

fn check_in_grid(row: i32, col: i32, rows: usize, cols: usize) -> Result<(), MsgError> {
    // Negative values were rejected before, so the casts keep the value.
    let inside = row >= 0 && col >= 0 && (row as usize) < rows && (col as usize) < cols;
    if inside {
        Ok(())
    } else {
        Err(MsgError::CellOutsideGrid {
            row,
            col,
            rows,
            cols,
        })
    }
}

fn check_unit(field: &'static str, value: f32) -> Result<(), MsgError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(MsgError::OutsideUnitRange {
            field,
            value: f64::from(value),
        })
    }
}

/// Checks a point's three coordinates, naming the field as `prefix.x` and so on.
fn check_point(fields: [&'static str; 3], p: &Point) -> Result<(), MsgError> {
    check_finite(fields[0], p.x)?;
    check_finite(fields[1], p.y)?;
    check_finite(fields[2], p.z)
}

/// A WGS-84 position that must be given: both finite, |lat| <= 90, |lon| <= 180.
fn check_lat_lon(latitude: f64, longitude: f64) -> Result<(), MsgError> {
    check_finite("latitude", latitude)?;
    check_finite("longitude", longitude)?;
    if latitude.abs() <= 90.0 && longitude.abs() <= 180.0 {
        Ok(())
    } else {
        Err(MsgError::LatLon {
            latitude,
            longitude,
        })
    }
}

impl WaterSample {
    /// The WGS-84 position `(latitude, longitude)` when the sample gives one, `None` when both
    /// are NaN (then `position` says where). Run [`WaterSample::validate`] first: a half-given
    /// pair counts as given here.
    pub fn lat_lon(&self) -> Option<(f64, f64)> {
        if self.latitude.is_nan() && self.longitude.is_nan() {
            None
        } else {
            Some((self.latitude, self.longitude))
        }
    }

    /// Checks stamp, agent id, a finite value and position, and latitude/longitude: both NaN,
    /// or both finite with |latitude| <= 90 and |longitude| <= 180.
    ///
    /// The frame is not checked: the receiver resolves `header.frame_id`. The value's `0..=1`
    /// range is a convention, not checked either: a real probe may read slightly outside it,
    /// and clamping is the consumer's choice.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`]; [`MsgError::LatLon`] for a half-given or
    /// out-of-range latitude/longitude.
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.stamp.validate()?;
        validate_agent_id(&self.agent_id)?;
        check_finite("value", f64::from(self.value))?;
        check_point(["position.x", "position.y", "position.z"], &self.position)?;
        match (self.latitude.is_nan(), self.longitude.is_nan()) {
            (true, true) => Ok(()),
            (false, false) => check_lat_lon(self.latitude, self.longitude),
            _ => Err(MsgError::LatLon {
                latitude: self.latitude,
                longitude: self.longitude,
            }),
        }
    }
}

impl DroneSnapshot {
    /// No filter: the raw capture.
    pub const NOISE_FILTER_NONE: &'static str = "nonoise";
    /// Every value replaced by the mean of the square.
    pub const NOISE_FILTER_MEAN: &'static str = "mean";
    /// Centre kept, border ring averaged in blocks (SYSTEM.md §4).
    pub const NOISE_FILTER_FISHEYE: &'static str = "fisheye";
    /// All accepted `noise_filter` values.
    pub const NOISE_FILTERS: [&'static str; 3] = [
        Self::NOISE_FILTER_NONE,
        Self::NOISE_FILTER_MEAN,
        Self::NOISE_FILTER_FISHEYE,
    ];

    /// Grid cell of `values[0]`: the square's top-left corner, which may lie off the grid.
    pub fn top_left(&self) -> (i64, i64) {
        let half = i64::from(self.side / 2);
        (
            i64::from(self.centre_row) - half,
            i64::from(self.centre_col) - half,
        )
    }

    /// Checks frame, stamp, agent id, a non-negative centre, an odd side, a known filter,
    /// `side²` finite values and `side²` flags.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        validate_agent_id(&self.agent_id)?;
        check_cell("centre_row", self.centre_row, "centre_col", self.centre_col)?;
        if self.side % 2 == 0 {
            return Err(MsgError::SnapshotSide(self.side));
        }
        if !Self::NOISE_FILTERS.contains(&self.noise_filter.as_str()) {
            return Err(MsgError::UnknownNoiseFilter(self.noise_filter.clone()));
        }
        let cells = u64::from(self.side) * u64::from(self.side);
        for (field, found) in [("values", self.values.len()), ("valid", self.valid.len())] {
            if found as u64 != cells {
                return Err(MsgError::Length {
                    field,
                    expected: cells,
                    found,
                });
            }
        }
        check_all_finite("values", &self.values)
    }

    /// [`DroneSnapshot::validate`], and the centre lies on a `rows`×`cols` grid.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate_in_grid(&self, rows: usize, cols: usize) -> Result<(), MsgError> {
        self.validate()?;
        check_in_grid(self.centre_row, self.centre_col, rows, cols)
    }
}

impl AgentReward {
    /// Checks frame, stamp, agent id and a finite reward.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        validate_agent_id(&self.agent_id)?;
        check_finite("reward", self.reward)
    }
}

impl FleetMetrics {
    /// Checks frame, stamp, a finite non-negative sim time, fractions in `[0, 1]`, and estimate
    /// errors in `[0, 1]` or NaN (values in `[0, 1]` cannot have larger errors).
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        check_finite("sim_time", self.sim_time)?;
        if self.sim_time < 0.0 {
            return Err(MsgError::NegativeTime(self.sim_time));
        }
        check_unit("coverage", self.coverage)?;
        check_unit("mean_asv_idleness", self.mean_asv_idleness)?;
        check_unit("mean_total_idleness", self.mean_total_idleness)?;
        check_unit("weighted_idleness", self.weighted_idleness)?;
        for (field, value) in [
            ("estimate_mse", self.estimate_mse),
            ("estimate_rmse", self.estimate_rmse),
            ("estimate_w_rmse", self.estimate_w_rmse),
        ] {
            if !value.is_nan() {
                check_unit(field, value)?;
            }
        }
        Ok(())
    }
}

impl GoalClaim {
    /// Checks frame, stamp, agent id, a finite goal and promised reward, and a goal
    /// latitude/longitude in range.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        validate_agent_id(&self.agent_id)?;
        check_point(["goal.x", "goal.y", "goal.z"], &self.goal)?;
        check_lat_lon(self.latitude, self.longitude)?;
        check_finite("promised_reward", self.promised_reward)
    }
}

impl LockstepTick {
    /// The `next_sequence` of `agent_id`, `None` when the tick does not list it.
    pub fn next_sequence_of(&self, agent_id: &str) -> Option<u32> {
        let index = self.agent_ids.iter().position(|id| id == agent_id)?;
        self.next_sequence.get(index).copied()
    }

    /// Checks frame, stamp, one `next_sequence` per agent, valid agent ids and no id twice.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        if self.next_sequence.len() != self.agent_ids.len() {
            return Err(MsgError::Length {
                field: "next_sequence",
                expected: self.agent_ids.len() as u64,
                found: self.next_sequence.len(),
            });
        }
        for (i, id) in self.agent_ids.iter().enumerate() {
            validate_agent_id(id)?;
            if self.agent_ids[..i].contains(id) {
                return Err(MsgError::DuplicateAgentId(id.clone()));
            }
        }
        Ok(())
    }
}

impl MapDatum {
    /// Largest |latitude| of a datum: a single tangent plane near a pole has no useful east.
    pub const MAX_ABS_LATITUDE: f64 = 80.0;

    /// Checks frame, stamp, finite values, a WGS-84 origin within
    /// [`MapDatum::MAX_ABS_LATITUDE`], a positive cell size and at least one row and column.
    ///
    /// # Errors
    /// The first problem found, as a [`MsgError`].
    pub fn validate(&self) -> Result<(), MsgError> {
        self.header.validate_in(FRAME_MAP)?;
        check_lat_lon(self.latitude, self.longitude)?;
        if self.latitude.abs() > Self::MAX_ABS_LATITUDE {
            return Err(MsgError::DatumLatitude(self.latitude));
        }
        check_finite("altitude", self.altitude)?;
        check_finite("rotation", self.rotation)?;
        if !(self.cell_size_m.is_finite() && self.cell_size_m > 0.0) {
            return Err(MsgError::CellSize(self.cell_size_m));
        }
        if self.rows == 0 || self.cols == 0 {
            return Err(MsgError::EmptyGrid {
                rows: self.rows,
                cols: self.cols,
            });
        }
        Ok(())
    }

    /// The `map`-frame centre of cell `(row, col)` (z = 0), by the `.msg` convention. Rows and
    /// columns past the grid give points past its edge.
    pub fn cell_centre(&self, row: u32, col: u32) -> Point {
        let s = self.cell_size_m;
        let along_cols = (f64::from(col) + 0.5) * s;
        let along_rows = (f64::from(self.rows) - f64::from(row) - 0.5) * s;
        let (sin, cos) = self.rotation.sin_cos();
        Point {
            x: along_cols * cos - along_rows * sin,
            y: along_cols * sin + along_rows * cos,
            z: 0.0,
        }
    }

    /// The cell `(row, col)` containing the `map`-frame point `(x, y)`, `None` off the grid, for
    /// non-finite input, or for a datum that [`MapDatum::validate`] rejects. Cells are
    /// half-open: a point on the line between two cells belongs to the one with the larger
    /// column, or the smaller row.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(u32, u32)> {
        let s = self.cell_size_m;
        if !(x.is_finite() && y.is_finite() && s.is_finite() && s > 0.0) {
            return None;
        }
        // Undo the rotation: the grid-aligned coordinates of the point.
        let (sin, cos) = self.rotation.sin_cos();
        let along_cols = x * cos + y * sin;
        let along_rows = -x * sin + y * cos;
        let col = (along_cols / s).floor();
        let from_south = (along_rows / s).floor();
        let (rows, cols) = (f64::from(self.rows), f64::from(self.cols));
        if !((0.0..cols).contains(&col) && (0.0..rows).contains(&from_south)) {
            return None;
        }
        // Both are integral and inside u32's range, so the casts are exact.
        Some(((rows - 1.0 - from_south) as u32, col as u32))
    }
}

#[cfg(test)]
mod tests;
