//! `asv`: the planner of one ASV as a ROS 2 node; run one per vehicle in its namespace:
//!
//! ```text
//! asv --ros-args -r __ns:=/asv_0 [--params-file FILE] [-p bridge:=mavros]
//! ```
//! Exit codes: 0 on Ctrl-C, 2 on an error.
use std::process::ExitCode;

fn main() -> ExitCode {
    hetpatrol_shell::node_main("asv", "/asv_0", hetpatrol_asv::ros::run)
}
