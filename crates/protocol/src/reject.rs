//! Why a message was refused: one type for every node, with a stable label for counters.
use std::fmt;

/// The kind of fault, as counted per topic. [`RejectKind::label`] is stable: tests, logs and
/// diagnostics key on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum RejectKind {
    /// The bytes did not decode as the topic's type.
    Undecodable,
    /// The message failed its own validator (bad frame, bad layout…).
    Malformed,
    /// A NaN or infinite value.
    NonFinite,
    /// An array, grid or square of the wrong size.
    WrongSize,
    /// A cell or position outside the grid.
    OffMap,
    /// A cell on land.
    NotWater,
    /// An agent this fleet does not have, or one on another agent's topic.
    UnknownAgent,
    /// A value outside its range.
    OutOfRange,
    /// For a state already processed.
    Stale,
    /// Stamped further in the future than any vehicle can be ahead.
    Future,
    /// Already received (same agent, sequence and stamp).
    Duplicate,
    /// A snapshot through another noise filter than the fleet's camera.
    WrongFilter,
    /// A frame that neither TF nor the map datum resolves.
    WrongFrame,
    /// A NavSatFix without a fix.
    NoFix,
    /// More pending data than the node keeps.
    Overflow,
    /// Not acceptable now (the reason says why).
    Refused,
}

impl RejectKind {
    /// The counter label: `non_finite`, `off_map`, …
    pub fn label(self) -> &'static str {
        match self {
            RejectKind::Undecodable => "undecodable",
            RejectKind::Malformed => "malformed",
            RejectKind::NonFinite => "non_finite",
            RejectKind::WrongSize => "wrong_size",
            RejectKind::OffMap => "off_map",
            RejectKind::NotWater => "not_water",
            RejectKind::UnknownAgent => "unknown_agent",
            RejectKind::OutOfRange => "out_of_range",
            RejectKind::Stale => "stale",
            RejectKind::Future => "future",
            RejectKind::Duplicate => "duplicate",
            RejectKind::WrongFilter => "wrong_filter",
            RejectKind::WrongFrame => "wrong_frame",
            RejectKind::NoFix => "no_fix",
            RejectKind::Overflow => "overflow",
            RejectKind::Refused => "refused",
        }
    }
}

/// A refused message: what kind of fault and the full reason. Refused messages never change
/// a node's state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reject {
    /// The kind, for counters.
    pub kind: RejectKind,
    /// What exactly was wrong, with the offending value.
    pub reason: String,
}

impl Reject {
    /// A reject of `kind` saying `reason`.
    pub fn new(kind: RejectKind, reason: impl Into<String>) -> Reject {
        Reject {
            kind,
            reason: reason.into(),
        }
    }

    /// The counter label of its kind.
    pub fn label(&self) -> &'static str {
        self.kind.label()
    }
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.reason)
    }
}

impl std::error::Error for Reject {}
