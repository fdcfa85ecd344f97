//! The world simulator's core: the lake, its Shekel ground truth, vehicle motion, sensing and
//! the event timing of the heterogeneous fleet.
//!
//! # Brief overview
//!
//! * [`GroundTruth`] — the algae field (static, drifting, or gaining and losing peaks).
//! * [`Timetable`] — thesis Algorithm 1: who finishes next, one event at a time.
//! * [`World`] — takes goal cells ([`AsvCommand`]s and drone targets), runs one [`Event`]
//!   per [`World::advance`], and reports every move, water sample and raw drone capture.
//! * [`move_towards`] — ASV kinematics: one-cell mini-moves towards a goal, stopped by land
//!   or another vehicle.
//! * [`WorldNode`] — the `world_sim` node's handler: the world in the live protocol (goals
//!   and claims in; poses, samples, captures, the clock and, in lockstep, the watermarks
//!   out), driven alike by the headless bus and the DDS shell.
//!
//! The core has no I/O, no clock and no global RNG; given a seed it is deterministic. The
//! headless simulator and the `world_sim` node drive the same [`World`].
//!
//! The `world_sim` node's topics are in the table of [`WorldNode`]'s shell (`ros.rs`).
//!
//! ```
//! use std::sync::Arc;
//! use hetpatrol_grid::{default_lake, Cell};
//! use hetpatrol_world::{AsvCommand, Event, Schedule, World, WorldParams};
//! let params = WorldParams { drone_starts: vec![], ..WorldParams::default() };
//! let (mut world, _notes) = World::new(Arc::new(default_lake().clone()), &params, Schedule::Fleet)?;
//! for id in 0..world.asvs().len() {
//!     let here = world.asvs()[id];
//!     world.command_asv(id, AsvCommand { target: here, promised_reward: 0.0 })?;
//! }
//! let mut event = Event::default();
//! world.advance(&mut event)?;
//! assert!(event.asv_moved, "holding ASVs still sample where they are");
//! assert_eq!(event.asvs[0].samples.len(), 1);
//! # let _ = Cell::default();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod motion;
mod node;
mod params;
#[cfg(feature = "ros")]
pub mod ros;
mod shekel;
mod timing;
mod world;

pub mod lakes; // random lake shapes for estimator training
pub use motion::{flight_time, move_towards, AsvMove};
pub use node::{yaw_of, TimeBase, WorldConfig, WorldInput, WorldNode, WorldOutput};
pub use params::WorldParams;
pub use shekel::{GroundTruth, Peak, ShekelParams};
pub use timing::{Agent, Due, Timetable, TIE_EPSILON};
pub use world::{
    AsvCommand, AsvReport, CommandError, DroneReport, Event, Schedule, Waiting, World, WorldError,
};
