//! Who: the agent ids of the fleet, which are also the vehicles' ROS namespaces.
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::{Reject, RejectKind};

/// The two kinds of vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum AgentKind {
    /// An Autonomous Surface Vehicle: samples the water.
    Asv,
    /// A drone: photographs the lake from above.
    Drone,
}

impl AgentKind {
    /// The id prefix: `asv_`, `drone_`.
    pub fn prefix(self) -> &'static str {
        match self {
            AgentKind::Asv => "asv_",
            AgentKind::Drone => "drone_",
        }
    }
}

/// One vehicle: its kind and index, written `asv_3` or `drone_0`.
///
/// The order (every ASV by index, then every drone) is the fixed order in which the fleet's
/// simultaneous reports are applied, so results never depend on arrival order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct AgentId {
    /// ASV or drone.
    pub kind: AgentKind,
    /// Index within its kind.
    pub index: u32,
}

impl AgentId {
    /// ASV `k`.
    pub const fn asv(k: u32) -> AgentId {
        AgentId {
            kind: AgentKind::Asv,
            index: k,
        }
    }

    /// Drone `k`.
    pub const fn drone(k: u32) -> AgentId {
        AgentId {
            kind: AgentKind::Drone,
            index: k,
        }
    }

    /// Whether this is an ASV.
    pub fn is_asv(self) -> bool {
        self.kind == AgentKind::Asv
    }

    /// The index as a `usize`.
    pub fn k(self) -> usize {
        self.index as usize
    }

    /// Parses `asv_<k>` or `drone_<k>` (`k` decimal, no sign, no leading zeros but `0`).
    ///
    /// # Errors
    /// [`RejectKind::UnknownAgent`] naming the text.
    pub fn parse(text: &str) -> Result<AgentId, Reject> {
        let bad = || {
            Reject::new(
                RejectKind::UnknownAgent,
                format!("{text:?} is not an agent id (asv_<k> or drone_<k>)"),
            )
        };
        let (kind, digits) = if let Some(d) = text.strip_prefix(AgentKind::Asv.prefix()) {
            (AgentKind::Asv, d)
        } else if let Some(d) = text.strip_prefix(AgentKind::Drone.prefix()) {
            (AgentKind::Drone, d)
        } else {
            return Err(bad());
        };
        let canonical = !digits.is_empty()
            && digits.bytes().all(|b| b.is_ascii_digit())
            && (digits == "0" || !digits.starts_with('0'));
        if !canonical {
            return Err(bad());
        }
        let index = digits.parse::<u32>().map_err(|_| bad())?;
        Ok(AgentId { kind, index })
    }

    /// The vehicle's namespace, `/asv_3`.
    pub fn namespace(self) -> String {
        format!("/{self}")
    }

    /// The vehicle's body frame (REP-105 `base_link`), namespaced: `asv_3/base_link`.
    pub fn base_link(self) -> String {
        format!("{self}/base_link")
    }
}

impl fmt::Display for AgentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.kind.prefix(), self.index)
    }
}

impl TryFrom<String> for AgentId {
    type Error = Reject;
    fn try_from(s: String) -> Result<AgentId, Reject> {
        AgentId::parse(&s)
    }
}

impl From<AgentId> for String {
    fn from(a: AgentId) -> String {
        a.to_string()
    }
}

impl std::str::FromStr for AgentId {
    type Err = Reject;
    fn from_str(s: &str) -> Result<AgentId, Reject> {
        AgentId::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_order_asvs_first() {
        for (text, id) in [
            ("asv_0", AgentId::asv(0)),
            ("asv_12", AgentId::asv(12)),
            ("drone_3", AgentId::drone(3)),
        ] {
            assert_eq!(AgentId::parse(text).unwrap(), id);
            assert_eq!(id.to_string(), text);
        }
        assert!(
            AgentId::asv(10) > AgentId::asv(2),
            "numeric, not text order"
        );
        assert!(AgentId::drone(0) > AgentId::asv(40));
        assert_eq!(AgentId::asv(1).namespace(), "/asv_1");
        assert_eq!(AgentId::drone(1).base_link(), "drone_1/base_link");
        for bad in [
            "",
            "asv_",
            "asv_01",
            "asv_-1",
            "boat_1",
            "asv_1x",
            "ASV_1",
            "asv_99999999999",
        ] {
            assert_eq!(
                AgentId::parse(bad).unwrap_err().kind,
                RejectKind::UnknownAgent,
                "{bad}"
            );
        }
    }
}
