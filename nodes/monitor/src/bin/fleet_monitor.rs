//! `fleet_monitor`: prints a running fleet's progress (metrics once a second).
//!
//! ```text
//! fleet_monitor [--ros-args --params-file FILE]
//! ```
//! Exit codes: 0 on Ctrl-C, 2 on an error.
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

fn main() -> ExitCode {
    hetpatrol_shell::node_main("fleet_monitor", "/", |setup| {
        let seen = Arc::new(Mutex::new(hetpatrol_monitor::MonitorNode::default()));
        hetpatrol_monitor::ros::run(setup, &seen, false)
    })
}
