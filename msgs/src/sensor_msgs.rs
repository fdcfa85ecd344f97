/*!
`sensor_msgs`: GNSS fixes and camera images.

A real ASV reports its position as [`NavSatFix`] (WGS-84) beside its `map`-frame pose; the
datum on `/map/datum` relates the two. [`Image`] carries the stamped twins of the grids
(`/importance_estimate/image`, `/idleness/asv/image`, `/idleness/total/image`:
[`Image::ENCODING_32FC1`], `height` = rows, `width` = cols, row-major like the grid,
little-endian, frame `map`) and raw camera frames; the suite's own snapshots use
`hetpatrol_msgs/DroneSnapshot`, which carries grid cells. The topics are in [`crate::topics`].
*/

use serde::{Deserialize, Serialize};

use crate::ros_type;
use crate::std_msgs::Header;

/// Status of a satellite fix.
///
/// Mirrors `sensor_msgs/msg/NavSatStatus.msg` (Jazzy and later, with `STATUS_UNKNOWN` as the
/// default `status`).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct NavSatStatus {
    /// One of the `STATUS_*` constants; a fix is valid when `status >= STATUS_FIX`.
    pub status: i8,
    /// Bit set of the `SERVICE_*` constants used by the receiver.
    pub service: u16,
}

impl NavSatStatus {
    /// Status not yet set (the `.msg` default).
    pub const STATUS_UNKNOWN: i8 = -2;
    /// Unable to fix position.
    pub const STATUS_NO_FIX: i8 = -1;
    /// Unaugmented fix.
    pub const STATUS_FIX: i8 = 0;
    /// Fix with satellite-based augmentation.
    pub const STATUS_SBAS_FIX: i8 = 1;
    /// Fix with ground-based augmentation.
    pub const STATUS_GBAS_FIX: i8 = 2;

    /// No service known; compare with `==`, since it is no bit.
    pub const SERVICE_UNKNOWN: u16 = 0;
    /// GPS.
    pub const SERVICE_GPS: u16 = 1;
    /// GLONASS.
    pub const SERVICE_GLONASS: u16 = 2;
    /// COMPASS, including BeiDou.
    pub const SERVICE_COMPASS: u16 = 4;
    /// Galileo.
    pub const SERVICE_GALILEO: u16 = 8;

    /// Whether the status reports a usable fix.
    pub fn has_fix(&self) -> bool {
        self.status >= Self::STATUS_FIX
    }
}

impl Default for NavSatStatus {
    fn default() -> Self {
        NavSatStatus {
            status: Self::STATUS_UNKNOWN,
            service: Self::SERVICE_UNKNOWN,
        }
    }
}

/// A satellite fix in WGS-84.
///
/// Mirrors `sensor_msgs/msg/NavSatFix.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct NavSatFix {
    /// Measurement time; frame of the antenna on the vehicle (e.g. `asv_0/base_link`).
    pub header: Header,
    /// Fix status.
    pub status: NavSatStatus,
    /// Latitude (degrees, north positive).
    pub latitude: f64,
    /// Longitude (degrees, east positive).
    pub longitude: f64,
    /// Altitude above the WGS-84 ellipsoid (m); NaN when unknown.
    pub altitude: f64,
    /// Position covariance (m²), ENU, row-major.
    pub position_covariance: [f64; 9],
    /// One of the `COVARIANCE_TYPE_*` constants.
    pub position_covariance_type: u8,
}

impl NavSatFix {
    /// Covariance unknown (0, so also the default).
    pub const COVARIANCE_TYPE_UNKNOWN: u8 = 0;
    /// Covariance approximated, e.g. from dilution of precision.
    pub const COVARIANCE_TYPE_APPROXIMATED: u8 = 1;
    /// Only the diagonal is known.
    pub const COVARIANCE_TYPE_DIAGONAL_KNOWN: u8 = 2;
    /// The full covariance is known.
    pub const COVARIANCE_TYPE_KNOWN: u8 = 3;
}

/// An uncompressed image; (0, 0) is the top-left pixel.
///
/// Mirrors `sensor_msgs/msg/Image.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct Image {
    /// Acquisition time; the camera's optical frame (e.g. `drone_0/camera_optical`).
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding, e.g. [`Image::ENCODING_32FC1`].
    pub encoding: String,
    /// 1 when `data` is big-endian.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// `step × height` bytes.
    #[serde(with = "crate::octets")]
    pub data: Vec<u8>,
}

impl Image {
    /// One float32 channel, `step = width × 4`: exact scalar fields.
    pub const ENCODING_32FC1: &'static str = "32FC1";
    /// One unsigned byte channel.
    pub const ENCODING_MONO8: &'static str = "mono8";
}

/// A compressed image (a marker's texture here, always empty).
///
/// Mirrors `sensor_msgs/msg/CompressedImage.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct CompressedImage {
    /// Acquisition time and optical frame.
    pub header: Header,
    /// `jpeg`, `png`, …
    pub format: String,
    /// The compressed bytes.
    #[serde(with = "crate::octets")]
    pub data: Vec<u8>,
}

ros_type!("sensor_msgs": NavSatStatus, NavSatFix, Image, CompressedImage);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_msg_defaults() {
        let fix = NavSatFix::default();
        assert_eq!(fix.status.status, NavSatStatus::STATUS_UNKNOWN);
        assert!(!fix.status.has_fix());
        assert_eq!(
            fix.position_covariance_type,
            NavSatFix::COVARIANCE_TYPE_UNKNOWN
        );
        assert_eq!(fix.position_covariance, [0.0; 9]);
    }

    #[test]
    fn has_fix_from_status_fix_upwards() {
        let s = |status| NavSatStatus {
            status,
            service: NavSatStatus::SERVICE_GPS,
        };
        assert!(!s(NavSatStatus::STATUS_NO_FIX).has_fix());
        assert!(s(NavSatStatus::STATUS_FIX).has_fix());
        assert!(s(NavSatStatus::STATUS_GBAS_FIX).has_fix());
    }
}
