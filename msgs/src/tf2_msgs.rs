/*!
`tf2_msgs`: the transform tree on `/tf`.

One [`TFMessage`] carries any number of [`TransformStamped`]; the suite publishes the
`map → <agent_id>/base_link` transform of every vehicle on [`crate::topics::TF`], so rviz2 and
tf2 listeners place the fleet without knowing any hetpatrol type.
*/

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::TransformStamped;
use crate::ros_type;

/// A batch of transforms.
///
/// Mirrors `tf2_msgs/msg/TFMessage.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct TFMessage {
    /// The transforms, each with its own stamp and frames.
    pub transforms: Vec<TransformStamped>,
}

ros_type!("tf2_msgs": TFMessage);
