//! `world_sim`: the simulated lake and vehicles of the fleet, as a ROS 2 node.
//!
//! ```text
//! world_sim --ros-args [--params-file FILE] [-p real_time_factor:=10] [-p duration_s:=3600]
//! ```
//! Exit codes: 0 at the end of the run or on Ctrl-C, 2 on an error (printed with its causes).
use std::process::ExitCode;

fn main() -> ExitCode {
    hetpatrol_shell::node_main("world_sim", "/", |setup| {
        hetpatrol_world::ros::run(setup).map(|world| {
            tracing::info!(events = world.world().events(), "world_sim finished");
        })
    })
}
