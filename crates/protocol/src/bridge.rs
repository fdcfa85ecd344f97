//! How a vehicle is reached: simulated, a ROS vehicle, or a MAVROS autopilot.
use serde::{Deserialize, Serialize};

/// How the vehicle's pose comes in and its goal goes out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Bridge {
    /// Simulated by `world_sim`: its pose is on `/tf`, it takes `<ns>/goal`.
    #[default]
    Sim,
    /// A ROS vehicle: it publishes `<ns>/pose` (map) or `<ns>/fix` (WGS-84) and takes
    /// `<ns>/goal` or `<ns>/goal/fix`; the node puts its pose on `/tf`.
    Ros,
    /// A MAVROS vehicle: `<ns>/mavros/global_position/global` in,
    /// `<ns>/mavros/setpoint_raw/global` out; the node publishes its pose, fix and TF.
    Mavros,
}
