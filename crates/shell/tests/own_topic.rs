//! A node that reads a topic it also writes (the world's `/tf` with external vehicles, the
//! monitor's `/diagnostics`) must go on writing it for good. RustDDS 0.15.1 matches the
//! writer with the node's own reader, and now and then that reader never acknowledges; a
//! reliable writer then refuses every write after its 8,192-sample window. These tests spin
//! real participants on a private domain and write past that window.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_params::ParamsFile;
use hetpatrol_shell::{Discovery, Error, NodeSetup, RosNode, Shutdown};

/// This binary's domain (no other test uses it).
const DOMAIN: u16 = 205;

/// More samples than the writer's window (RustDDS's `DEFAULT_WRITER_MAX_SAMPLES`).
const PAST_THE_WINDOW: usize = 9_000;

fn node(name: &str) -> RosNode {
    NodeSetup::new(
        Discovery::localhost(DOMAIN),
        ParamsFile::empty(),
        "/",
        name,
        Shutdown::default(),
    )
    .unwrap()
    .node()
    .unwrap()
}

#[test]
fn a_node_that_reads_its_own_topic_writes_it_past_the_send_window() {
    // The race is at matching: without the guard, 2 of 4 runs of three rounds each failed
    // here. Five fleets of fresh participants make a miss unlikely to pass.
    for round in 0..5 {
        let mut listener = node("listener");
        let heard = listener.subscription(&topics::TF, None).unwrap();
        let mut a = node("writer_a");
        let out_a = a.publisher(&topics::TF, None).unwrap();
        let _own_a = a.subscription(&topics::TF, None).unwrap();
        let mut b = node("writer_b");
        let out_b = b.publisher(&topics::TF, None).unwrap();
        let from_a = b.subscription(&topics::TF, None).unwrap();
        // Let discovery match every pair before writing.
        std::thread::sleep(Duration::from_secs(2));
        let mut refused = 0;
        let mut b_heard = 0;
        for _ in 0..PAST_THE_WINDOW {
            if !out_a.publish(TFMessage::default()) {
                // Each refusal waits out the send timeout: one is enough to know.
                refused += 1;
                break;
            }
            while let Ok(Some(_)) = heard.inner().take() {}
            while let Ok(Some(_)) = from_a.inner().take() {
                b_heard += 1;
            }
        }
        assert!(out_b.publish(TFMessage::default()));
        assert_eq!(refused, 0, "round {round}: writes refused");
        // The other writer's node still hears the topic (its reader is only best effort).
        let t0 = Instant::now();
        while b_heard == 0 && t0.elapsed() < Duration::from_secs(5) {
            while let Ok(Some(_)) = from_a.inner().take() {
                b_heard += 1;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            b_heard > 0,
            "round {round}: writer_b heard nothing of writer_a"
        );
    }
}

#[test]
fn publishing_a_topic_after_reading_it_reliably_is_refused() {
    let mut n = node("late_writer");
    let _reader = n.subscription(&topics::TF, None).unwrap();
    match n.publisher(&topics::TF, None) {
        Err(Error::Setup(m)) => assert!(m.contains("/tf"), "{m}"),
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("a writer after a reliable reader of the same node was allowed"),
    }
}
