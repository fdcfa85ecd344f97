//! hetpatrol: water-quality monitoring by a heterogeneous fleet of ASVs and drones.
//!
//! This crate is the `hetpatrol` command line: glue between the node crates (`nodes/`), the
//! headless bus, its statistics and the fleet parameters (`hetpatrol-fleet`), the learning
//! pipeline (`hetpatrol-learn`: datasets, training, evaluation) and the renders
//! (`hetpatrol-render`). Its own modules are the commands that only wire those together: the
//! launcher of the live fleet over DDS, the closed-loop planner comparison and the benchmarks.
//!
//! ```
//! use hetpatrol_fleet::{FleetParams, HeadlessBus};
//! let params = FleetParams::defaults()?;
//! let loaded = params.world.map_source().load()?;
//! let (mut fleet, _notes) = HeadlessBus::with_miopic(loaded, &params, 7)?;
//! let stats = hetpatrol_fleet::simulate::run_episode(&mut fleet, 7, 20, |_, _| {})?;
//! assert_eq!(stats.coverage.len(), 20);
//! # Ok::<(), anyhow::Error>(())
//! ```
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod delivery;
mod lake;
pub mod launch;
pub mod patrol;
pub mod record;
pub mod replay;
pub mod view;
