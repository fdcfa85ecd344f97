/*!
`geometry_msgs`: points, poses and transforms in the `map` frame.

Positions are metres in ENU (x east, y north, z up, REP-103); orientations are quaternions with
yaw counter-clockwise from east, not a compass heading. [`TransformStamped`] is what `/tf`
carries (inside `tf2_msgs/TFMessage`): the pose of `child_frame_id` in `header.frame_id`.
*/

use serde::{Deserialize, Serialize};

use crate::ros_type;
use crate::std_msgs::Header;

/// A point in space.
///
/// Mirrors `geometry_msgs/msg/Point.msg`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Point {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

/// An orientation as a unit quaternion.
///
/// Mirrors `geometry_msgs/msg/Quaternion.msg`. The default is the identity (`w = 1`), as the
/// `.msg` default values say; an all-zero quaternion is not a rotation.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Quaternion {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
    /// w (scalar) component.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::IDENTITY
    }
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation by `yaw` radians about z (counter-clockwise from east in ENU).
    pub fn from_yaw(yaw: f64) -> Self {
        let half = 0.5 * yaw;
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }

    /// The yaw (rotation about z) of this quaternion, in `(-π, π]`.
    pub fn yaw(&self) -> f64 {
        let siny_cosp = 2.0 * (self.w * self.z + self.x * self.y);
        let cosy_cosp = 1.0 - 2.0 * (self.y * self.y + self.z * self.z);
        siny_cosp.atan2(cosy_cosp)
    }
}

/// A position and an orientation.
///
/// Mirrors `geometry_msgs/msg/Pose.msg`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A pose with a stamp and a frame.
///
/// Mirrors `geometry_msgs/msg/PoseStamped.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct PoseStamped {
    /// Stamp and frame (`map` for vehicle poses).
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// A free vector (a translation, a velocity).
///
/// Mirrors `geometry_msgs/msg/Vector3.msg`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

/// A rigid transform: the child frame's origin and orientation in the parent frame.
///
/// Mirrors `geometry_msgs/msg/Transform.msg`. The default is the identity.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Transform {
    /// Translation (m).
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

impl Transform {
    /// No translation, no rotation.
    pub const IDENTITY: Transform = Transform {
        translation: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        rotation: Quaternion::IDENTITY,
    };
}

/// A transform from `header.frame_id` (parent) to `child_frame_id`, at `header.stamp`.
///
/// Mirrors `geometry_msgs/msg/TransformStamped.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct TransformStamped {
    /// Stamp and parent frame (`map` for vehicle poses).
    pub header: Header,
    /// The child frame, e.g. `asv_0/base_link`.
    pub child_frame_id: String,
    /// The child frame's pose in the parent frame.
    pub transform: Transform,
}

ros_type!(
    "geometry_msgs": Point,
    Quaternion,
    Pose,
    PoseStamped,
    Vector3,
    Transform,
    TransformStamped,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_quaternion_is_identity() {
        assert_eq!(Quaternion::default(), Quaternion::IDENTITY);
        assert_eq!(Pose::default().orientation.w, 1.0);
        assert_eq!(Transform::default(), Transform::IDENTITY);
    }

    #[test]
    fn yaw_round_trips() {
        for yaw in [0.0, 0.5, -2.0, 3.0] {
            let q = Quaternion::from_yaw(yaw);
            assert!(
                (q.yaw() - yaw).abs() < 1e-12,
                "yaw {yaw} came back as {}",
                q.yaw()
            );
        }
        let norm = Quaternion::from_yaw(1.0);
        let n2 = norm.x * norm.x + norm.y * norm.y + norm.z * norm.z + norm.w * norm.w;
        assert!((n2 - 1.0).abs() < 1e-12);
    }
}
