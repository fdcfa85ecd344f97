//! ROS 2 message structs, type names and topic names shared by every hetpatrol node.
//!
//! # Brief overview
//!
//! Every message is a plain serde struct whose fields follow its `.msg` definition in order and
//! type. ros2-client serialises messages with CDR through serde, so the field order and the Rust
//! primitive types *are* the wire format: `u32` is `uint32`, `Vec<T>` is `T[]` (a length-prefixed
//! sequence), `[T; N]` is `T[N]` (no length prefix), a nested struct is a nested message.
//! Changing the order or a type silently breaks interoperability with rclpy/rclcpp peers.
//!
//! There is one module per ROS package:
//!
//! | module | messages |
//! |---|---|
//! | [`builtin_interfaces`] | [`Time`](builtin_interfaces::Time), [`Duration`](builtin_interfaces::Duration) |
//! | [`std_msgs`] | [`Header`](std_msgs::Header), [`Float32MultiArray`](std_msgs::Float32MultiArray) and its layout |
//! | [`geometry_msgs`] | [`Point`](geometry_msgs::Point), [`Quaternion`](geometry_msgs::Quaternion), [`Pose`](geometry_msgs::Pose), [`PoseStamped`](geometry_msgs::PoseStamped), [`Vector3`](geometry_msgs::Vector3), [`Transform`](geometry_msgs::Transform), [`TransformStamped`](geometry_msgs::TransformStamped) |
//! | [`nav_msgs`] | [`MapMetaData`](nav_msgs::MapMetaData), [`OccupancyGrid`](nav_msgs::OccupancyGrid), [`Path`](nav_msgs::Path) |
//! | [`sensor_msgs`] | [`NavSatStatus`](sensor_msgs::NavSatStatus), [`NavSatFix`](sensor_msgs::NavSatFix), [`Image`](sensor_msgs::Image), [`CompressedImage`](sensor_msgs::CompressedImage) |
//! | [`diagnostic_msgs`] | [`DiagnosticArray`](diagnostic_msgs::DiagnosticArray), [`DiagnosticStatus`](diagnostic_msgs::DiagnosticStatus), [`KeyValue`](diagnostic_msgs::KeyValue) |
//! | [`visualization_msgs`] | [`Marker`](visualization_msgs::Marker), [`MarkerArray`](visualization_msgs::MarkerArray) and their parts |
//! | [`rosgraph_msgs`] | [`Clock`](rosgraph_msgs::Clock) |
//! | [`tf2_msgs`] | [`TFMessage`](tf2_msgs::TFMessage) |
//! | [`mavros_msgs`] | [`GlobalPositionTarget`](mavros_msgs::GlobalPositionTarget) (the MAVROS bridge's setpoint) |
//! | [`hetpatrol_msgs`] | our own package: [`WaterSample`](hetpatrol_msgs::WaterSample), [`DroneSnapshot`](hetpatrol_msgs::DroneSnapshot), [`GoalClaim`](hetpatrol_msgs::GoalClaim), [`AgentReward`](hetpatrol_msgs::AgentReward), [`FleetMetrics`](hetpatrol_msgs::FleetMetrics), [`LockstepTick`](hetpatrol_msgs::LockstepTick), [`MapDatum`](hetpatrol_msgs::MapDatum) |
//!
//! The standard types are what external tools can decode without building anything, so
//! externally interesting data (maps, estimates, poses, transforms) travels on them. The
//! `hetpatrol_msgs` package is also a real ROS 2 interface package under
//! `msgs/ros/hetpatrol_msgs/`; its unit tests parse those `.msg` files and compare them field by
//! field with the Rust structs, so the two cannot drift apart. `msgs/ros/` also holds
//! wire-compatible `tf2_msgs` and `mavros_msgs` packages for the rclpy test peer (neither is on
//! PyPI); the standard structs are checked against their upstream definitions.
//!
//! Each message implements [`RosType`], which gives the package and type name that a node shell
//! passes to `ros2_client::MessageTypeName::new(pkg, name)`. This crate does not depend on
//! ros2-client, so node cores and tools can use the messages without pulling in DDS.
//!
//! Every topic is a typed [`Topic`](topics::Topic) constant in [`topics`], the one owner of
//! topic names: name, message type, scope and QoS class together, with the helpers for
//! per-vehicle names (`topics::WATER_SAMPLE.for_agent("asv_0")` is `/asv_0/water_sample`).
//!
//! Incoming messages are checked at the edge with the `validate`/`grid_shape` helpers, which
//! return a [`MsgError`] naming the offending value instead of panicking.
//!
//! ```
//! use hetpatrol_msgs::{std_msgs::Float32MultiArray, topics, RosType};
//!
//! let grid = Float32MultiArray::grid(2, 3, vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5])?;
//! assert_eq!(grid.grid_shape()?, (2, 3));
//! assert_eq!(Float32MultiArray::type_name(), "std_msgs/msg/Float32MultiArray");
//! assert_eq!(topics::IMPORTANCE_ESTIMATE.type_name(), Float32MultiArray::type_name());
//! assert_eq!(topics::POSE.for_agent("asv_0")?, "/asv_0/pose");
//! # Ok::<(), hetpatrol_msgs::MsgError>(())
//! ```

#![warn(missing_docs)]
// Tests may unwrap: a panic there is the failure report.
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod builtin_interfaces;
pub mod definitions;
pub mod diagnostic_msgs;
mod error;
pub mod geometry_msgs;
pub mod hetpatrol_msgs;
pub mod mavros_msgs;
pub mod nav_msgs;
mod octets;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod topics;
pub mod visualization_msgs;

#[cfg(test)]
mod cdr_golden;
#[cfg(test)]
mod ros_packages;
#[cfg(test)]
mod schema;
#[cfg(test)]
mod wire_tests;

pub use error::MsgError;

/// The ROS 2 type name of a message: `PACKAGE/msg/NAME`.
///
/// A node shell builds `MessageTypeName::new(T::PACKAGE, T::NAME)` from these, which ros2-client
/// maps to the DDS type `PACKAGE::msg::dds_::NAME_`.
pub trait RosType {
    /// The ROS package that defines the message, e.g. `"std_msgs"`.
    const PACKAGE: &'static str;
    /// The message name inside its package, e.g. `"Float32MultiArray"`.
    const NAME: &'static str;

    /// The full ROS 2 name as `ros2 topic list -t` prints it, e.g. `std_msgs/msg/Header`.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// The DDS type name that ROS 2 middlewares register, e.g. `std_msgs::msg::dds_::Header_`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

/// Implements [`RosType`] for message structs of one package.
macro_rules! ros_type {
    ($package:literal: $($name:ident),+ $(,)?) => {
        $(
            impl $crate::RosType for $name {
                const PACKAGE: &'static str = $package;
                const NAME: &'static str = stringify!($name);
            }
        )+
    };
}
pub(crate) use ros_type;

/// Rejects non-finite floats; shared by the per-message validators.
pub(crate) fn check_finite(field: &'static str, value: f64) -> Result<(), MsgError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MsgError::NonFinite { field, value })
    }
}

/// Rejects the first non-finite entry of a float array.
pub(crate) fn check_all_finite(field: &'static str, values: &[f32]) -> Result<(), MsgError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(MsgError::NonFiniteAt {
            field,
            index,
            value: values[index],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_follow_ros_2_and_dds_spelling() {
        use crate::std_msgs::Header;
        assert_eq!(Header::type_name(), "std_msgs/msg/Header");
        assert_eq!(Header::dds_type_name(), "std_msgs::msg::dds_::Header_");
    }

    #[test]
    fn check_all_finite_reports_first_bad_index() {
        let err = check_all_finite("values", &[0.0, f32::NAN, f32::INFINITY]);
        match err {
            Err(MsgError::NonFiniteAt {
                field,
                index,
                value,
            }) => {
                assert_eq!(field, "values");
                assert_eq!(index, 1);
                assert!(value.is_nan());
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(check_all_finite("values", &[0.0, 1.0]).is_ok());
    }
}
