//! Which vehicles the fleet has, and which of them the world simulates.
use std::collections::BTreeSet;

use crate::{AgentId, AgentKind, Reject, RejectKind};

/// The fleet: `asvs` ASVs and `drones` drones (ids `asv_0..`, `drone_0..`), of which the
/// `external` ones are real vehicles the world does not simulate.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Roster {
    /// Number of ASVs.
    pub asvs: u32,
    /// Number of drones.
    pub drones: u32,
    /// Vehicles that exist outside the simulator.
    pub external: BTreeSet<AgentId>,
}

impl Roster {
    /// A fleet of simulated vehicles only.
    pub fn simulated(asvs: u32, drones: u32) -> Roster {
        Roster {
            asvs,
            drones,
            external: BTreeSet::new(),
        }
    }

    /// Whether `a` belongs to the fleet.
    pub fn contains(&self, a: AgentId) -> bool {
        match a.kind {
            AgentKind::Asv => a.index < self.asvs,
            AgentKind::Drone => a.index < self.drones,
        }
    }

    /// Whether the world simulates `a`.
    pub fn is_simulated(&self, a: AgentId) -> bool {
        self.contains(a) && !self.external.contains(&a)
    }

    /// Every agent, ASVs first.
    pub fn agents(&self) -> impl Iterator<Item = AgentId> + '_ {
        (0..self.asvs)
            .map(AgentId::asv)
            .chain((0..self.drones).map(AgentId::drone))
    }

    /// `Ok(a)` when `a` belongs to the fleet and is of `kind`.
    ///
    /// # Errors
    /// [`RejectKind::UnknownAgent`].
    pub fn check(&self, a: AgentId, kind: AgentKind) -> Result<AgentId, Reject> {
        if a.kind == kind && self.contains(a) {
            Ok(a)
        } else {
            Err(Reject::new(
                RejectKind::UnknownAgent,
                format!(
                    "{a} is not one of this fleet's {} (it has {} ASVs and {} drones)",
                    match kind {
                        AgentKind::Asv => "ASVs",
                        AgentKind::Drone => "drones",
                    },
                    self.asvs,
                    self.drones
                ),
            ))
        }
    }
}
