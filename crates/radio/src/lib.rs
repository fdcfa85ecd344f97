//! A radio link between two "hosts" on one machine, for testing the fleet under the faults a
//! lake's radio links have: loss, partitions that heal, reordering and duplication.
//!
//! # Brief overview
//!
//! * [`Host`] — a private network namespace with nothing but its own loopback: a machine of
//!   its own, as far as DDS can tell. Child processes enter it by its [`Host::path`].
//! * [`Relay`] — the only way between this process's network and a [`Host`]: it owns the
//!   RTPS ports of the participants on the far side and forwards each datagram across, through
//!   a [`Link`] that drops, delays, swaps or repeats it.
//! * [`Conditions`] and [`Schedule`] — what the link does, and when that changes
//!   (`loss=0.3`, `20:down`, `50:up`).
//!
//! Every participant stays loopback-only: DDS on each side only ever talks to `127.0.0.1`,
//! where the relay answers for the participants of the other side. Nothing here reaches any
//! other address. This kernel has no netem and no packet filter, so the faults live in user
//! space, in the relay.
//!
//! Creating namespaces needs `CAP_SYS_ADMIN` (root); without it [`Host::new`] says so.
#![warn(missing_docs)]

mod host;
mod link;
mod relay;

pub use host::{enter, Host};
pub use link::{Channel, Conditions, Link, LinkStats, Schedule, SpecError};
pub use relay::{ports_of_slot, Relay, SLOTS};

/// What can go wrong setting up hosts and relays.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A namespace could not be made or entered (no `CAP_SYS_ADMIN`, no `/proc`).
    #[error("network namespace: {0}")]
    Namespace(String),
    /// A relay port could not be opened.
    #[error("relay: {0}")]
    Relay(String),
}
