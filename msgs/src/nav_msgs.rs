/*!
`nav_msgs`: the lake as an occupancy grid, for navigation and for rviz2.

`data` is row-major from cell (0, 0) at `info.origin`, x (width) fastest. Values are 0..=100
with −1 for unknown. Two topics use it: the navigation map ([`topics::MAP`]: water
[`OCCUPANCY_FREE`], land and outside [`OCCUPANCY_OCCUPIED`]) and a lossy visual twin of the
importance estimate ([`topics::IMPORTANCE_ESTIMATE_GRID`]: `round(100 × importance)` on water,
see [`occupancy_from_fraction`], land [`OCCUPANCY_UNKNOWN`]) that rviz2 shows without plugins.

[`topics::MAP`]: crate::topics::MAP
[`topics::IMPORTANCE_ESTIMATE_GRID`]: crate::topics::IMPORTANCE_ESTIMATE_GRID
*/

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::Pose;
use crate::std_msgs::Header;
use crate::{ros_type, MsgError};

/// Cell value for unknown (rviz2 draws it apart from the 0..=100 scale).
pub const OCCUPANCY_UNKNOWN: i8 = -1;
/// Cell value for free space (water on the navigation map).
pub const OCCUPANCY_FREE: i8 = 0;
/// Cell value for certainly occupied space (land on the navigation map).
pub const OCCUPANCY_OCCUPIED: i8 = 100;

/// Size and georeference of an occupancy grid.
///
/// Mirrors `nav_msgs/msg/MapMetaData.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Cell side (m/cell).
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Real-world pose of the corner of cell (0, 0).
    pub origin: Pose,
}

/// A 2-D grid of occupancy values.
///
/// Mirrors `nav_msgs/msg/OccupancyGrid.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct OccupancyGrid {
    /// Stamp and frame (`map`).
    pub header: Header,
    /// Size and georeference.
    pub info: MapMetaData,
    /// Row-major cell values, x fastest: 0..=100, or −1 for unknown.
    pub data: Vec<i8>,
}

/// A vehicle's track (or plan) as poses in one frame.
///
/// Mirrors `nav_msgs/msg/Path.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Path {
    /// Frame of the poses; stamp of the newest.
    pub header: Header,
    /// The poses, oldest first.
    pub poses: Vec<crate::geometry_msgs::PoseStamped>,
}

ros_type!("nav_msgs": MapMetaData, OccupancyGrid, Path);

impl OccupancyGrid {
    /// `(height, width)` after checking that `data` has one value per cell and that the
    /// resolution is a positive length.
    ///
    /// # Errors
    /// [`MsgError::Resolution`] or [`MsgError::Length`].
    pub fn grid_shape(&self) -> Result<(usize, usize), MsgError> {
        let res = self.info.resolution;
        if !(res.is_finite() && res > 0.0) {
            return Err(MsgError::Resolution(res));
        }
        let cells = u64::from(self.info.width) * u64::from(self.info.height);
        if self.data.len() as u64 != cells {
            return Err(MsgError::Length {
                field: "data",
                expected: cells,
                found: self.data.len(),
            });
        }
        Ok((self.info.height as usize, self.info.width as usize))
    }
}

/// Maps a fraction in `[0, 1]` to an occupancy value `0..=100`, rounding to nearest.
///
/// Values outside the range are clamped and NaN maps to [`OCCUPANCY_UNKNOWN`], because this is
/// only for display: a wrong colour is better than a dropped frame.
pub fn occupancy_from_fraction(value: f32) -> i8 {
    if value.is_nan() {
        return OCCUPANCY_UNKNOWN;
    }
    // The clamp keeps the cast exact.
    (value.clamp(0.0, 1.0) * 100.0).round() as i8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(width: u32, height: u32, len: usize) -> OccupancyGrid {
        OccupancyGrid {
            info: MapMetaData {
                resolution: 5.0,
                width,
                height,
                ..MapMetaData::default()
            },
            data: vec![0; len],
            ..OccupancyGrid::default()
        }
    }

    #[test]
    fn grid_shape_is_height_then_width() {
        assert_eq!(grid(4, 3, 12).grid_shape(), Ok((3, 4)));
    }

    #[test]
    fn grid_shape_rejects_length_mismatch_and_bad_resolution() {
        assert_eq!(
            grid(4, 3, 11).grid_shape(),
            Err(MsgError::Length {
                field: "data",
                expected: 12,
                found: 11
            })
        );
        let mut g = grid(4, 3, 12);
        g.info.resolution = 0.0;
        assert_eq!(g.grid_shape(), Err(MsgError::Resolution(0.0)));
        g.info.resolution = f32::NAN;
        assert!(matches!(g.grid_shape(), Err(MsgError::Resolution(_))));
    }

    #[test]
    fn fraction_to_occupancy_rounds_and_clamps() {
        assert_eq!(occupancy_from_fraction(0.0), 0);
        assert_eq!(occupancy_from_fraction(0.254), 25);
        assert_eq!(occupancy_from_fraction(0.256), 26);
        assert_eq!(occupancy_from_fraction(1.0), 100);
        assert_eq!(occupancy_from_fraction(1.5), 100);
        assert_eq!(occupancy_from_fraction(-0.2), 0);
        assert_eq!(occupancy_from_fraction(f32::INFINITY), 100);
        assert_eq!(occupancy_from_fraction(f32::NAN), OCCUPANCY_UNKNOWN);
    }
}
