/*!
`rosgraph_msgs`: the simulation clock, published on [`crate::topics::CLOCK`].
*/

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::ros_type;

/// The current time of a simulated clock.
///
/// Mirrors `rosgraph_msgs/msg/Clock.msg`.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default,
)]
pub struct Clock {
    /// Current sim time.
    pub clock: Time,
}

ros_type!("rosgraph_msgs": Clock);
