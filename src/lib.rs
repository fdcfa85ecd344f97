//! hetpatrol: water-quality monitoring by a heterogeneous fleet of ASVs and drones.
//!
//! This crate composes the node cores (`hetpatrol-world`, `-asv`, `-drone`, `-coordinator`,
//! `-estimator`) into the headless fleet ([`fleet::Fleet`]) that drives simulation,
//! datasets and renders, and holds the glue of the `hetpatrol` command line.
//!
//! ```
//! use std::sync::Arc;
//! use hetpatrol::{config::FleetParams, fleet::Fleet};
//! let params = FleetParams::defaults()?;
//! let map = Arc::new(hetpatrol_grid::default_lake().clone());
//! let (mut fleet, _notes) = Fleet::new(map, &params, 7)?;
//! for _ in 0..10 {
//!     fleet.step()?;
//! }
//! assert!(fleet.observations().visited().count() > 0);
//! # Ok::<(), anyhow::Error>(())
//! ```
#![warn(missing_docs)]

#[cfg(feature = "vae")]
pub mod adam;
pub mod bench;
pub mod cli;
pub mod config;
pub mod dataset;
#[cfg(feature = "vae")]
pub mod evaluate;
pub mod fleet;
pub mod launch;
pub mod npy;
pub mod render;
pub mod simulate;
#[cfg(feature = "vae")]
pub mod train;
