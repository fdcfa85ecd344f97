//! A process that is stopped and continued loses its RustDDS threads; its nodes must notice.
//! This binary holds one test because it stops its own process (every thread of it) with
//! SIGSTOP, as a debugger or a suspend would, and a second test running beside it would
//! lose its participants too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;
use std::time::{Duration, Instant};

use hetpatrol_params::ParamsFile;
use hetpatrol_shell::{health, Discovery, Error, NodeSetup, Shutdown};

/// This binary's domain (no other test uses it).
const DOMAIN: u16 = 206;

#[test]
fn a_stopped_and_continued_process_reports_its_participant_lost() {
    let node = NodeSetup::new(
        Discovery::localhost(DOMAIN),
        ParamsFile::empty(),
        "/",
        "sleeper",
        Shutdown::default(),
    )
    .unwrap()
    .node()
    .unwrap();
    // The names the check counts are the ones RustDDS gives its threads.
    let before = health::running().expect("/proc");
    assert!(
        before.event_loops >= 1 && before.discovery >= 1,
        "{before:?}"
    );
    health::check().expect("a fresh participant runs");

    // A helper process stops this one, waits, and continues it.
    let me = std::process::id().to_string();
    let mut stopper = Command::new("sh")
        .args([
            "-c",
            &format!("sleep 0.5; kill -STOP {me}; sleep 1; kill -CONT {me}"),
        ])
        .spawn()
        .expect("sh");
    assert!(stopper.wait().unwrap().success());

    // Within a few seconds (the discovery thread polls with a 5 s cap) the check says so.
    let t0 = Instant::now();
    let verdict = loop {
        match health::check() {
            Err(e) => break Some(e),
            Ok(()) if t0.elapsed() > Duration::from_secs(15) => break None,
            Ok(()) => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    let after = health::running().expect("/proc");
    match verdict {
        Some(Error::ParticipantLost(why)) => {
            assert!(why.contains("SIGSTOP"), "{why}");
            assert!(
                after.event_loops < before.event_loops || after.discovery < before.discovery,
                "{before:?} -> {after:?}"
            );
        }
        other => panic!("no loss reported ({other:?}); threads {before:?} -> {after:?}"),
    }
    drop(node);
}
