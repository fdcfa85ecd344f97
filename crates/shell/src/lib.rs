//! The node runtime every hetpatrol ROS 2 node shares; besides the node shells, the only crate
//! that names ros2-client.
//!
//! # Brief overview
//!
//! * [`Discovery`] — domain id from `ROS_DOMAIN_ID` (or a test's own), discovery range
//!   **loopback-only by default**, `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` to reach the LAN;
//!   one [`ros2_client::Context`] (one DDS participant) per node.
//! * [`rendezvous`] — how any number of loopback participants find each other without
//!   multicast on `lo`, beyond the 12 participant slots RustDDS announces itself to.
//! * [`RosArgs`] — `--ros-args` as rcl reads them: repeated `--params-file`, `-p name:=value`,
//!   `-r __ns:=`, `-r __node:=`, topic remaps (also scoped `-r node:from:=to`) and
//!   `--log-level [logger:=]level`; [`NodeSetup`] turns them (plus the shipped params file)
//!   into what a node shell needs.
//! * [`rosout`] — every node's log also on `/rosout` (`rcl_interfaces/Log`), installed with
//!   the stderr log by [`init_logging`].
//! * [`qos`] — the DDS profiles of the QoS classes of `hetpatrol_msgs::topics`.
//! * [`RosNode`] — a node with name resolution and remaps, whose publishers ([`Out`]) and
//!   subscriptions ([`In`]) are made from the typed topics of `hetpatrol_msgs::topics`, so a
//!   topic's name, type and QoS cannot disagree between nodes.
//! * [`Recovery`], [`LatestReadings`] — what a free-running node reads again from its
//!   publishers' history: the samples and snapshots published before its start or held back
//!   by a stalled stream, and the newest map of a map stream gone silent.
//! * [`Shutdown`] — Ctrl-C (SIGINT/SIGTERM) or a caller's request ends every node loop, so
//!   participants leave cleanly.
//! * [`health`] — whether the process's DDS participants still run: RustDDS ends their
//!   threads when the process is stopped and continued, and a node then stops with
//!   [`Error::ParticipantLost`] for its supervisor to restart it, instead of running deaf.
//! * [`Rejects`] — the per-topic counters of malformed messages a shell refused, each
//!   logged once with its reason; [`Traffic`], the messages taken in and sent per topic.
//! * [`services`] — every node's parameter services over its [`ParameterTable`]
//!   ([`parameters`]: `ros2 param list/get/describe/set`), and its health on `/diagnostics`
//!   once a second: refusals per topic and reason, message rates, the time mode.
//! * [`convert`] — pure translations between messages and the core types of
//!   `hetpatrol_protocol`, with every check a message gets at the edge.
//!
//! Node shells follow ros2-client's examples: a [`NodeSetup`], a [`RosNode`] from it,
//! endpoints from the topic table, then one loop over the subscription streams and a timer
//! that converts each message, calls the core's handler and publishes its outputs.
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod args;
mod context;
pub mod convert;
mod driver;
pub mod edge;
pub mod health;
mod history;
mod latest;
mod node;
pub mod parameters;
pub mod qos;
pub mod rendezvous;
pub mod rosout;
mod runtime;
pub mod services;
pub mod spdp;
mod vehicle;
pub mod wire;

pub use args::{expand, normalise_namespace, resolve, RosArgs};
pub use context::{Discovery, Range, MAX_DOMAIN_ID};
pub use driver::{wall_stamp, Incoming, Inputs, WallClock};
pub use history::{Recovery, HISTORY_SETTLE};
pub use latest::LatestReadings;
pub use node::{origin, ros_name, Arrived, In, NodeSetup, Out, RosNode};
pub use parameters::ParameterTable;
pub use runtime::{
    init_logging, init_test_logging, node_main, node_main_with, quiet_dds_logs, Counter, Rejects,
    Shutdown, Traffic,
};
pub use services::{Notes, Services};
pub use vehicle::{ClaimsIn, FleetTime, TimeMsg, VehicleIn, VehicleMsg, VehicleOut, VehicleUpdate};

pub use ros2_client;

/// Why a node could not start or had to stop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Bad `--ros-args` or node options.
    #[error("bad arguments: {0}")]
    Args(String),
    /// A bad environment variable.
    #[error("environment: {0}")]
    Env(String),
    /// DDS refused to create an entity or to send.
    #[error("DDS: {0}")]
    Dds(String),
    /// The params file or an override.
    #[error(transparent)]
    Params(#[from] hetpatrol_params::Error),
    /// A node could not set up its core (map, parameters out of range).
    #[error("{0}")]
    Setup(String),
    /// Something the node waited for never came.
    #[error("timed out: {0}")]
    Timeout(String),
    /// The node's DDS participant stopped running ([`health`]).
    #[error("participant lost: {0}")]
    ParticipantLost(String),
}

impl Error {
    /// A DDS error with context.
    pub fn dds(what: &str, e: impl std::fmt::Display) -> Error {
        Error::Dds(format!("{what}: {e}"))
    }
}
