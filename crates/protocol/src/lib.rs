//! The fleet's live protocol in core types: what node cores say to each other, with no DDS.
//!
//! # Brief overview
//!
//! Every node core (world, ASV, drone camera, estimator, coordinator, monitor) takes typed
//! inputs and emits typed outputs built from the types here. The DDS shells convert ROS
//! messages into them at the edge (`hetpatrol-shell`'s `convert`), and the headless bus
//! (`hetpatrol-fleet`) routes them between cores directly, so both transports drive the same
//! handlers with the same values.
//!
//! * [`AgentId`] — who: `asv_3`, `drone_0` (also the vehicle's ROS namespace).
//! * [`Stamp`] — when: nanoseconds, sim or wall time (REP-103 seconds on the wire).
//! * [`Kinematics`] — how fast: the thesis's time unit (one ASV cell at ASV speed) in seconds.
//! * Reports: [`VehiclePose`], [`SampleReport`], [`SnapshotReport`], [`Goal`], [`Claim`] and
//!   the lockstep [`Watermarks`].
//! * [`Reject`] — why a message was refused, with a stable [`RejectKind`] label for counters.
//! * [`Roster`] — which agents the fleet has and which of them the world simulates.
//! * [`Helm`] — a planner node's view of its own vehicle: when it is due, its claim and
//!   heartbeat, a bridged autopilot's fixes.
//! * [`Guidance`] — a guided planner's latest estimate and idleness map, by stamp.
//! * [`AwakeClock`] — wall time less the node's own stalls, which peers' silence is judged by.
//! * [`StreamWatch`] — which vehicles' reliable streams have gone silent and are read again
//!   from their publisher's history.
//!
//! ```
//! use hetpatrol_protocol::{AgentId, Kinematics, Stamp};
//! let k = Kinematics::default();
//! // One ASV cell of 170 m at 6 km/h is 102 s.
//! assert!((k.unit_s() - 102.0).abs() < 1e-9);
//! assert_eq!(AgentId::parse("asv_3")?, AgentId::asv(3));
//! assert_eq!(Stamp::from_secs_f64(1.5).nanos(), 1_500_000_000);
//! # Ok::<(), hetpatrol_protocol::Reject>(())
//! ```
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod agent;
mod awake;
mod bridge;
mod gate;
mod guidance;
mod helm;
mod intake;
mod kinematics;
mod reject;
mod reports;
mod roster;
mod silence;
mod stamp;

pub use agent::{AgentId, AgentKind};
pub use awake::{AwakeClock, MAX_STEP_S};
pub use bridge::Bridge;
pub use gate::{PoseGate, TimeGate};
pub use guidance::{Guidance, GuideMap, RewardModel};
pub use helm::Helm;
pub use intake::{Intake, MAX_AHEAD, MAX_EARLY};
pub use kinematics::{
    data_wait_s, Kinematics, FREE_RUNNING_HORIZON_S, FREE_RUNNING_WAIT_S, FREE_RUNNING_WAIT_WALL_S,
    MIN_FLIGHT_CELLS,
};
pub use reject::{Reject, RejectKind};
pub use reports::{Claim, Goal, Report, SampleReport, SnapshotReport, VehiclePose, Watermarks};
pub use roster::Roster;
pub use silence::{
    LatestWatch, Origin, StreamWatch, REREAD_BACKOFF_MAX_S, SILENT_INTERVALS, SILENT_MIN_S,
};
pub use stamp::Stamp;
