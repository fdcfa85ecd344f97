//! `fleet_recorder`: records every topic of a running fleet into an MCAP file.
//!
//! ```text
//! fleet_recorder OUT.mcap [--ros-args --params-file FILE]
//! ```
//! The params file names the fleet (its vehicles' topics are recorded). Ctrl-C ends the
//! recording and writes the file's summary. Exit codes: 0 on Ctrl-C, 2 on an error.
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1).filter(|a| !a.starts_with('-')) else {
        eprintln!("usage: fleet_recorder OUT.mcap [--ros-args …]");
        return ExitCode::from(2);
    };
    hetpatrol_shell::node_main_with("fleet_recorder", "/", 1, |setup| {
        hetpatrol_recorder::ros::run(setup, std::path::Path::new(&path), None)
    })
}
