//! `drone_camera`: the camera filter and planner of one drone as a ROS 2 node; run one per
//! drone in its namespace:
//!
//! ```text
//! drone_camera --ros-args -r __ns:=/drone_0 [--params-file FILE] [-p noise:=fisheye]
//! ```
//! Exit codes: 0 on Ctrl-C, 2 on an error.
use std::process::ExitCode;

fn main() -> ExitCode {
    hetpatrol_shell::node_main("drone_camera", "/drone_0", hetpatrol_drone::ros::run)
}
