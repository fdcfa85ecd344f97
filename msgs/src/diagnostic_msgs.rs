/*!
`diagnostic_msgs`: every node's health on [`crate::topics::DIAGNOSTICS`], as
`rqt_robot_monitor` and the diagnostic aggregator read it.
*/

use serde::{Deserialize, Serialize};

use crate::ros_type;
use crate::std_msgs::Header;

/// One named value of a status.
///
/// Mirrors `diagnostic_msgs/msg/KeyValue.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value, as text.
    pub value: String,
}

/// The state of one part of the system.
///
/// Mirrors `diagnostic_msgs/msg/DiagnosticStatus.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], [`DiagnosticStatus::WARN`], [`DiagnosticStatus::ERROR`] or
    /// [`DiagnosticStatus::STALE`] (`byte` on the wire).
    pub level: u8,
    /// What is reported on, e.g. `estimator: intake`.
    pub name: String,
    /// A one-line summary.
    pub message: String,
    /// The hardware it runs on (the node's fully qualified name for a software part).
    pub hardware_id: String,
    /// The figures behind the summary.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Everything is fine.
    pub const OK: u8 = 0;
    /// Working, with something a person should look at.
    pub const WARN: u8 = 1;
    /// Not working.
    pub const ERROR: u8 = 2;
    /// No recent report.
    pub const STALE: u8 = 3;
}

/// A batch of statuses.
///
/// Mirrors `diagnostic_msgs/msg/DiagnosticArray.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct DiagnosticArray {
    /// When the statuses were taken.
    pub header: Header,
    /// The statuses.
    pub status: Vec<DiagnosticStatus>,
}

ros_type!("diagnostic_msgs": KeyValue, DiagnosticStatus, DiagnosticArray);
