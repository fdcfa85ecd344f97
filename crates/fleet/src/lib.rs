//! The fleet: every node's parameters, and the headless bus that runs every node core in one
//! thread at full speed.
//!
//! # Brief overview
//!
//! * [`FleetParams`] — the typed parameters of every node, read from one ROS 2 params file
//!   (unknown names and values out of range are errors naming the parameter).
//! * [`HeadlessBus`] — the world, one planner per vehicle, the drones' cameras, the estimator
//!   and the coordinator, each the same handler its ROS 2 node runs, routed here in a fixed
//!   order instead of over DDS: the one code path behind simulation, datasets and training.
//! * [`simulate`] — episodes of the headless fleet, run in parallel, and their statistics.
//! * [`ScenarioArgs`] — the map, params file and overrides every command that builds a fleet
//!   reads from its command line.
//!
//! ```
//! use hetpatrol_fleet::{FleetParams, HeadlessBus};
//! let mut params = FleetParams::defaults()?;
//! params.estimator.estimator = hetpatrol_estimator::EstimatorChoice::Miopic;
//! let loaded = params.world.map_source().load()?;
//! let (mut bus, _notes) = HeadlessBus::new(loaded, &params, 7)?;
//! for _ in 0..10 {
//!     bus.step()?;
//! }
//! assert!(bus.observations().visited().count() > 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod bus;
mod params;
mod scenario;
pub mod simulate;

pub use bus::{BusError, HeadlessBus};
pub use params::{FleetParams, ParamsError, NODES};
pub use scenario::ScenarioArgs;
