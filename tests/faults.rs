//! The fleet under crashes: nodes killed, stopped and continued, restarted by the launcher.
//! (The radio link's faults, loss to a partition, have a test binary of their own:
//! `tests/partition.rs`.)
//!
//! Domain ids 221…224 (their RTPS ports sit above the kernel's ephemeral range, so no
//! socket of another test can take one by chance).
#![allow(clippy::unwrap_used)]
use std::process::Command;

use crate::util::online_between;

/// A supervised wall-time launch on the pond, one process per node, each node that dies
/// started again after `respawn_delay` s (vehicles silent for 2 s are taken offline); returns
/// it with the path of its metrics CSV.
fn respawning_pond_fleet(
    name: &str,
    domain: u16,
    duration_s: u32,
    respawn_delay: &str,
) -> (crate::util::Supervised, std::path::PathBuf) {
    let dir = crate::util::tmp_dir(name);
    let mut cmd = crate::util::pond_launch(domain, duration_s, &dir);
    cmd.args(crate::util::PROCESSES_QUICK_TIMEOUT).args([
        "--respawn",
        "--respawn-delay",
        respawn_delay,
    ]);
    let launch = crate::util::Supervised::spawn(cmd.env("HETPATROL_LOG", "warn"));
    (launch, dir.join("run.csv"))
}

#[test]
fn a_killed_drone_and_world_are_restarted_and_the_fleet_goes_on() {
    // kill -9 the drone's node at 10 s and the world at 20 s of a 40 s wall-time mission,
    // each restarted after 2 s: the drone is counted again, samples flow again from the
    // restarted world, and the mission still ends on time.
    let (launch, csv) = respawning_pond_fleet("restart", 221, 40, "2");
    let drone_killed = launch.kill_at("/drone_0 drone_camera", 10.0);
    let world_killed = launch.kill_at("/ world_sim", 20.0);
    let (status, lines, wall) = launch.finish();
    assert!(status.success(), "{lines:?}");
    for node in ["/drone_0 drone_camera", "/ world_sim"] {
        assert!(
            lines
                .iter()
                .any(|l| l.contains(node) && l.contains("(restart 1)")),
            "{node} was not restarted: {lines:?}"
        );
    }
    // The restarted world ran what was left of the 40 s, not 40 s more.
    assert!(wall < 40.0 + 15.0, "{wall} s");
    let rows = crate::util::metrics_rows(&std::fs::read_to_string(&csv).unwrap());
    let online = online_between(&rows, drone_killed + 2.0 + 4.0, world_killed);
    assert!(
        !online.is_empty() && online.iter().all(|&(a, d)| (a, d) == (4, 1)),
        "the drone is back: {online:?}"
    );
    // Samples flow again from the restarted world: ASV idleness falls somewhere after it.
    let idleness: Vec<f64> = rows
        .iter()
        .filter(|r| (world_killed + 2.0..world_killed + 15.0).contains(&r.stamp_s))
        .map(|r| r.mean_asv_idleness)
        .collect();
    assert!(
        idleness.windows(2).any(|w| w[1] < w[0]),
        "no sample after the world's restart: {idleness:?}"
    );
}

#[test]
fn a_stopped_and_continued_node_is_restarted_and_rejoins() {
    // SIGSTOP the drone's process at 8 s of a 30 s wall-time mission and SIGCONT it 3 s
    // later, as a debugger or a laptop's suspend would. RustDDS ends its participant's
    // threads on the interrupted poll; the node must notice, stop with "participant lost",
    // and be started again by --respawn, rather than live on deaf and mute.
    let (launch, csv) = respawning_pond_fleet("suspend", 222, 30, "1");
    let continued = launch.stop_at("/drone_0 drone_camera", 8.0, 3.0);
    let (status, lines, _) = launch.finish();
    assert!(status.success(), "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("/drone_0 drone_camera") && l.contains("(restart 1)")),
        "the drone was not restarted: {lines:?}"
    );
    // Noticed within a second or two, restarted after 1 s, found again within 5 s.
    let rows = crate::util::metrics_rows(&std::fs::read_to_string(&csv).unwrap());
    let online = online_between(&rows, continued + 9.0, continued + 17.0);
    assert!(
        !online.is_empty() && online.iter().all(|&(a, d)| (a, d) == (4, 1)),
        "the drone is back: {online:?}"
    );
}

/// A 60 s wall-time fleet on the pond, every node in one process, its stderr piped; returns
/// the child with the paths of its CSV and PNG.
fn one_process_pond_fleet(
    name: &str,
    domain: u16,
) -> (std::process::Child, std::path::PathBuf, std::path::PathBuf) {
    let dir = crate::util::tmp_dir(name);
    let mut cmd = crate::util::pond_launch(domain, 60, &dir);
    let child = cmd
        .env("HETPATROL_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    (child, dir.join("run.csv"), dir.join("run.png"))
}

#[test]
fn a_fleet_in_one_process_that_was_stopped_and_continued_ends_with_a_clear_error() {
    // Every node of an in-process launch loses its participant's threads together when the
    // process is stopped and continued. Nothing can restart a thread, so the launch must end
    // with an error that says what happened, not run on deaf until someone notices.
    let (child, _, _) = one_process_pond_fleet("suspend-one", 223);
    let pid = child.id().to_string();
    std::thread::sleep(std::time::Duration::from_secs(5));
    for sig in ["-STOP", "-CONT"] {
        assert!(Command::new("kill")
            .args([sig, &pid])
            .status()
            .unwrap()
            .success());
        std::thread::sleep(std::time::Duration::from_secs(2));
    }
    let continued = std::time::Instant::now();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("participant lost"), "{stderr}");
    // Long before the 60 s mission would have ended.
    assert!(continued.elapsed().as_secs_f64() < 20.0, "{stderr}");
}

#[test]
fn an_interrupted_launch_still_writes_what_the_fleet_did() {
    // Ctrl-C (SIGINT) 8 s into a 60 s wall-time mission: the launch says it was interrupted
    // (exit code 2), and its CSV and PNG hold the metrics up to then rather than nothing.
    let (child, csv, png) = one_process_pond_fleet("interrupted", 224);
    std::thread::sleep(std::time::Duration::from_secs(8));
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("interrupted before the end"), "{stderr}");
    let rows = crate::util::metrics_rows(&std::fs::read_to_string(&csv).unwrap());
    // About 8 s of the mission ran: its states' metrics are there.
    assert!(rows.len() >= 3, "{} rows", rows.len());
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
}
