//! A crowded domain: a dozen ROS 2 tools (rclpy processes, Fast DDS) open before the fleet, so that every
//! node of the fleet gets a participant slot beyond the 12 RustDDS announces itself to, and
//! the nodes meet only through the discovery rendezvous.
//!
//! A binary of its own, run alone after the integration tests: beside their few hundred
//! participants, one of a dozen Fast DDS readers in one process now and then matched nothing
//! from the estimator in 2 minutes (README, Limits). Needs `HETPATROL_ROS_PYTHON`, as
//! `tests/interop.rs` does; its domain, 219, no other test uses.
#![allow(clippy::unwrap_used)]

use std::io::BufRead;

use hetpatrol::launch::{run_in_process, LaunchPlan};
use hetpatrol_shell::{Discovery, Shutdown};

mod util;

use util::{rclpy_command, ros_python};

/// A dozen ROS 2 tools opened before the fleet take the 12 participant slots RustDDS
/// announces itself to, so every node of the fleet gets a later slot. The nodes still find
/// each other (through the discovery rendezvous): the deterministic fleet runs, and every tool
/// sees the estimator's writer of `/importance_estimate` and reads an estimate with measured
/// cells, which the estimator has only once the world, the vehicles and it have met.
#[test]
fn a_fleet_started_after_a_dozen_ros_tools_runs_and_each_tool_reads_the_estimate() {
    let Some(py) = ros_python() else { return };
    let d = Discovery::localhost(219);
    // Twelve processes, as twelve tools would be, each started once the last is up, so that
    // they take the slots in turn.
    let mut tools = Vec::new();
    for _ in 0..12 {
        let mut tool = rclpy_command(&py, d.domain_id, "many_tools.py")
            .args(["1", "120"])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(tool.stdout.take().unwrap()).lines();
        assert_eq!(lines.next().unwrap().unwrap(), "ready");
        tools.push((tool, lines));
    }
    for pid in 0..12 {
        let port = hetpatrol_shell::rendezvous::slot_port(d.domain_id, pid).unwrap();
        assert!(
            std::net::UdpSocket::bind((std::net::Ipv4Addr::LOCALHOST, port)).is_err(),
            "slot {pid} is free: the tools did not take the first 12 slots"
        );
    }
    // Lockstep, an event every 110 sim seconds or so at 25 times real time: it runs until
    // every tool has read (Fast DDS matches some of them late on a loaded machine).
    let plan = LaunchPlan::load(
        None,
        &[
            "world_sim:seed:=10000".to_owned(),
            "world_sim:real_time_factor:=25".to_owned(),
            "estimator:estimator:=miopic".to_owned(),
        ],
    )
    .unwrap();
    let sd = Shutdown::new();
    let fleet = std::thread::spawn({
        let sd = sd.clone();
        move || run_in_process(&plan, d, &sd, true)
    });
    let mut seen = Vec::new();
    let mut all_read = true;
    for (mut tool, mut lines) in tools {
        seen.push(lines.next().expect("a tool's report").unwrap());
        all_read &= tool.wait().unwrap().success();
    }
    sd.request();
    match fleet.join().unwrap() {
        Ok(_) => {}
        Err(e) if e.to_string().contains("shutdown requested") => {}
        other => panic!("the fleet did not run until stopped: {:?}", other.err()),
    }
    assert!(
        all_read,
        "not every tool saw the estimator's writer and read a measured estimate: {seen:?}"
    );
    eprintln!("fleet of 10 participants after 12 rclpy tools: {seen:?}");
}
