//! hetpatrol: water-quality monitoring by a heterogeneous fleet of ASVs and drones.
//!
//! This crate is the `hetpatrol` command line: glue between the node crates (`nodes/`), the
//! headless bus and fleet parameters (`hetpatrol-fleet`), and the tools around them:
//! simulation statistics, NPY datasets, PNG renders, benchmarks, training and evaluation of
//! the estimator, and the launcher of the live fleet over DDS.
//!
//! ```
//! use hetpatrol_fleet::{FleetParams, HeadlessBus};
//! let params = FleetParams::defaults()?;
//! let loaded = params.world.map_source().load()?;
//! let (mut fleet, _notes) = HeadlessBus::with_miopic(loaded, &params, 7)?;
//! let stats = hetpatrol::simulate::run_episode(&mut fleet, 7, 20, |_, _| {})?;
//! assert_eq!(stats.coverage.len(), 20);
//! # Ok::<(), anyhow::Error>(())
//! ```
#![warn(missing_docs)]

#[cfg(feature = "vae")]
pub mod adam;
pub mod bench;
pub mod cli;
pub mod dataset;
#[cfg(feature = "vae")]
pub mod evaluate;
pub mod launch;
pub mod npy;
pub mod patrol;
pub mod render;
pub mod simulate;
#[cfg(feature = "vae")]
pub mod train;
