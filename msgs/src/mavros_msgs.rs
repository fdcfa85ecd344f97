/*!
`mavros_msgs`: the global position setpoint a MAVROS bridge sends to an autopilot.

MAVROS turns a [`GlobalPositionTarget`] published on `<vehicle>/mavros/setpoint_raw/global`
([`crate::topics::MAVROS_SETPOINT_GLOBAL`]) into the MAVLink `SET_POSITION_TARGET_GLOBAL_INT`
message. The struct follows the MAVROS interface field for field; only the constants the `.msg`
declares are mirrored, plus [`GlobalPositionTarget::TYPE_MASK_POSITION_ONLY`], which is ours.
*/

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::Vector3;
use crate::ros_type;
use crate::std_msgs::Header;

/// A WGS-84 position (and optionally velocity, acceleration and yaw) setpoint.
///
/// Mirrors `mavros_msgs/msg/GlobalPositionTarget.msg`. Velocity and acceleration are ENU, yaw is
/// counter-clockwise from east (MAVROS converts to MAVLink's NED). Which fields the autopilot
/// uses is told by `type_mask`: every set `IGNORE_*` bit drops one.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct GlobalPositionTarget {
    /// Stamp of the setpoint; MAVROS does not read `frame_id` (`coordinate_frame` says it).
    pub header: Header,
    /// One of the `FRAME_*` constants: how `altitude` is measured.
    pub coordinate_frame: u8,
    /// Bit set of the `IGNORE_*` constants (and [`GlobalPositionTarget::FORCE`]).
    pub type_mask: u16,
    /// Latitude (degrees, north positive, WGS-84).
    pub latitude: f64,
    /// Longitude (degrees, east positive, WGS-84).
    pub longitude: f64,
    /// Altitude (m): above mean sea level, above home or above terrain, by `coordinate_frame`.
    pub altitude: f32,
    /// Velocity (m/s, ENU).
    pub velocity: Vector3,
    /// Acceleration (m/s², ENU), or force when [`GlobalPositionTarget::FORCE`] is set.
    pub acceleration_or_force: Vector3,
    /// Yaw (rad, counter-clockwise from east).
    pub yaw: f32,
    /// Yaw rate (rad/s).
    pub yaw_rate: f32,
}

impl GlobalPositionTarget {
    /// `altitude` above mean sea level (MAVLink `MAV_FRAME_GLOBAL_INT`).
    pub const FRAME_GLOBAL_INT: u8 = 5;
    /// `altitude` above the home position (MAVLink `MAV_FRAME_GLOBAL_RELATIVE_ALT_INT`).
    pub const FRAME_GLOBAL_REL_ALT: u8 = 6;
    /// `altitude` above the terrain (MAVLink `MAV_FRAME_GLOBAL_TERRAIN_ALT_INT`).
    pub const FRAME_GLOBAL_TERRAIN_ALT: u8 = 11;

    /// Ignore `latitude`.
    pub const IGNORE_LATITUDE: u16 = 1;
    /// Ignore `longitude`.
    pub const IGNORE_LONGITUDE: u16 = 2;
    /// Ignore `altitude`.
    pub const IGNORE_ALTITUDE: u16 = 4;
    /// Ignore `velocity.x`.
    pub const IGNORE_VX: u16 = 8;
    /// Ignore `velocity.y`.
    pub const IGNORE_VY: u16 = 16;
    /// Ignore `velocity.z`.
    pub const IGNORE_VZ: u16 = 32;
    /// Ignore `acceleration_or_force.x`.
    pub const IGNORE_AFX: u16 = 64;
    /// Ignore `acceleration_or_force.y`.
    pub const IGNORE_AFY: u16 = 128;
    /// Ignore `acceleration_or_force.z`.
    pub const IGNORE_AFZ: u16 = 256;
    /// `acceleration_or_force` is a force, not an acceleration.
    pub const FORCE: u16 = 512;
    /// Ignore `yaw`.
    pub const IGNORE_YAW: u16 = 1024;
    /// Ignore `yaw_rate`.
    pub const IGNORE_YAW_RATE: u16 = 2048;

    /// The `type_mask` of a position-only target: velocity, acceleration, yaw and yaw rate
    /// ignored; latitude, longitude and altitude used. Not a `.msg` constant.
    pub const TYPE_MASK_POSITION_ONLY: u16 = Self::IGNORE_VX
        | Self::IGNORE_VY
        | Self::IGNORE_VZ
        | Self::IGNORE_AFX
        | Self::IGNORE_AFY
        | Self::IGNORE_AFZ
        | Self::IGNORE_YAW
        | Self::IGNORE_YAW_RATE;

    /// A position-only target at `latitude`, `longitude` (degrees, WGS-84) and `altitude` metres
    /// above the home position, stamped `stamp`.
    ///
    /// The frame is [`GlobalPositionTarget::FRAME_GLOBAL_REL_ALT`] because that is the one a
    /// surface vehicle can fill in without knowing anything it does not measure: home is where
    /// the autopilot was armed, on the water, so `altitude = 0` means "on the surface" whatever
    /// the lake's height. [`GlobalPositionTarget::FRAME_GLOBAL_INT`] would need the surface's
    /// height above mean sea level, which the map datum often does not know (0 there), and a
    /// wrong value would be a real error for an autopilot that honours it;
    /// [`GlobalPositionTarget::FRAME_GLOBAL_TERRAIN_ALT`] needs a terrain model, which describes
    /// ground, not water. A boat's autopilot ignores the altitude anyway; a drone bridge uses
    /// the same frame with its flight height above home. The altitude is sent, not masked,
    /// because autopilots take latitude, longitude and altitude as one position setpoint.
    ///
    /// `header.frame_id` stays empty: the frame is in `coordinate_frame`.
    pub fn position(stamp: Time, latitude: f64, longitude: f64, altitude: f32) -> Self {
        GlobalPositionTarget {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            coordinate_frame: Self::FRAME_GLOBAL_REL_ALT,
            type_mask: Self::TYPE_MASK_POSITION_ONLY,
            latitude,
            longitude,
            altitude,
            velocity: Vector3::default(),
            acceleration_or_force: Vector3::default(),
            yaw: 0.0,
            yaw_rate: 0.0,
        }
    }
}

ros_type!("mavros_msgs": GlobalPositionTarget);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_target_uses_position_and_nothing_else() {
        let t = GlobalPositionTarget::position(Time { sec: 3, nanosec: 0 }, -25.3, -57.1, 0.0);
        assert_eq!(
            t.coordinate_frame,
            GlobalPositionTarget::FRAME_GLOBAL_REL_ALT
        );
        assert_eq!(t.type_mask, 3576);
        let position_bits = GlobalPositionTarget::IGNORE_LATITUDE
            | GlobalPositionTarget::IGNORE_LONGITUDE
            | GlobalPositionTarget::IGNORE_ALTITUDE;
        assert_eq!(t.type_mask & position_bits, 0, "position must be used");
        assert_eq!(t.type_mask & GlobalPositionTarget::FORCE, 0);
        assert_eq!((t.latitude, t.longitude, t.altitude), (-25.3, -57.1, 0.0));
        assert_eq!(t.header.stamp, Time { sec: 3, nanosec: 0 });
    }
}
