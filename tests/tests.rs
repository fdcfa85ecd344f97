//! Integration tests of hetpatrol, one binary. Each module says what it covers.

// The helpers every module uses: the reference map, unique temp dirs, running the binary.
mod util;

// The headless fleet against the reference runs of the thesis code (SYSTEM.md §2–§8).
mod faithfulness;

// Invariants of the headless fleet for any seed: agents on water, idleness bounded,
// determinism.
mod invariants;

// The command line: simulate, dataset, render, and bad input.
mod cli;

// The intake under fuzzing: raw and mutated CDR payloads of every inbound message type, and
// bad values, through the subscriptions' decode and the nodes' edge conversions.
mod fuzz;

// The fleet as ROS 2 nodes over real DDS in this process (loopback only, a domain per test):
// identical to the headless fleet, any start order, latched topics, malformed input.
mod dds;

// Crashes: nodes killed, stopped and continued, and restarted by the launcher. (The faulty
// radio link between two hosts is `tests/partition.rs`, a binary of its own.)
mod faults;

// A real ROS 2 peer: rclpy from PyPI (HETPATROL_ROS_PYTHON, see scripts/setup-ros-venv) reads
// the estimate and plays a real ASV.
mod interop;

// The shipped rviz2 config against the topic table.
mod rviz;

// The VAE-UNet (feature `vae`, libtorch from scripts/setup-libtorch): shipped models, train, evaluate.
#[cfg(feature = "vae")]
mod vae;
