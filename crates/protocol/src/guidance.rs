//! What a guided planner plans on: the latest importance estimate and idleness map it heard,
//! each with the stamp of the state it describes.
//!
//! In lockstep a planner decides a state only with the maps of that very state (the estimate
//! and idleness the headless bus hands it before it decides), so the live fleet decides what
//! the headless one does. Free running, it plans on the newest maps it has, or on fresh ones
//! (idleness 1, estimate 0) before any arrive.
use serde::{Deserialize, Serialize};

use crate::{Reject, RejectKind, Stamp};

/// The fleet's reward model as a guided planner scores its options: the coordinator's
/// parameters (footprints, forgetting factor, λ), which pay the rewards it plans for. A
/// planner node reads them from the `coordinator` section of the shared params file (the
/// coordinator checks them; other names there are the coordinator's own business).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RewardModel {
    /// ASV influence radius, cells.
    pub influence_radius: f64,
    /// Drone camera square side, cells.
    pub influence_side: usize,
    /// Idleness added per move (τ).
    pub forgetting_factor: f64,
    /// λ of eq. 4.
    pub min_information_importance: f64,
    /// Drone-only events do not age the total idleness, so a photo's own event costs nothing.
    pub update_only_with_asv: bool,
}

impl Default for RewardModel {
    fn default() -> Self {
        RewardModel {
            influence_radius: 2.0,
            influence_side: 9,
            forgetting_factor: 0.01,
            min_information_importance: 1.0,
            update_only_with_asv: false,
        }
    }
}

impl hetpatrol_params::Validate for RewardModel {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

/// Which of the two maps a message carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum GuideMap {
    /// The importance estimate ω̂.
    Estimate,
    /// The idleness map the planner is paid to reduce (`w_A` for ASVs, `w_T` for drones).
    Idleness,
}

/// The latest estimate and idleness map, by stamp: until the first of each comes, the fresh
/// state (estimate 0, idleness 1 on water).
#[derive(Clone, Debug, PartialEq)]
pub struct Guidance {
    estimate: Held,
    idleness: Held,
    /// Idleness of the fresh state: 1 on water, 0 on land.
    fresh: Vec<f32>,
}

/// One map and the stamp of the state it describes (`None`: the fresh state).
#[derive(Clone, Debug, PartialEq)]
struct Held {
    stamp: Option<Stamp>,
    field: Vec<f32>,
}

impl Held {
    /// Keeps `field` unless a newer map is held.
    fn keep(&mut self, stamp: Stamp, field: &[f32]) {
        if self.stamp.is_some_and(|s| s > stamp) {
            return;
        }
        self.stamp = Some(stamp);
        self.field.clear();
        self.field.extend_from_slice(field);
    }

    fn of(&self, stamp: Stamp) -> bool {
        self.stamp.is_some_and(|s| s >= stamp)
    }
}

fn check(field: &[f32], cells: usize, what: &str) -> Result<(), Reject> {
    if field.len() != cells {
        return Err(Reject::new(
            RejectKind::Malformed,
            format!("{what} has {} cells, the map {cells}", field.len()),
        ));
    }
    if let Some(v) = field.iter().find(|v| !v.is_finite() || **v < 0.0) {
        return Err(Reject::new(
            RejectKind::OutOfRange,
            format!("{what} holds {v}: values must be finite and ≥ 0"),
        ));
    }
    Ok(())
}

impl Guidance {
    /// The fresh state over a map whose cells are water where `water` is true (row-major).
    pub fn new(water: &[bool]) -> Guidance {
        let fresh: Vec<f32> = water.iter().map(|&w| f32::from(u8::from(w))).collect();
        Guidance {
            estimate: Held {
                stamp: None,
                field: vec![0.0; water.len()],
            },
            idleness: Held {
                stamp: None,
                field: fresh.clone(),
            },
            fresh,
        }
    }

    /// Back to the fresh state (a new episode).
    pub fn reset(&mut self) {
        self.estimate.stamp = None;
        self.estimate.field.fill(0.0);
        self.idleness.stamp = None;
        self.idleness.field.clone_from(&self.fresh);
    }

    /// Takes the map `which` of state `stamp` (row-major, as many cells as the map, finite,
    /// ≥ 0); one older than the map held is ignored.
    ///
    /// # Errors
    /// A map of the wrong size or with bad values, which is not kept.
    pub fn take(&mut self, which: GuideMap, stamp: Stamp, field: &[f32]) -> Result<(), Reject> {
        let (held, what) = match which {
            GuideMap::Estimate => (&mut self.estimate, "the estimate"),
            GuideMap::Idleness => (&mut self.idleness, "the idleness map"),
        };
        check(field, self.fresh.len(), what)?;
        held.keep(stamp, field);
        Ok(())
    }

    /// Whether both maps of state `stamp` are in (lockstep), or, free running, any maps.
    pub fn ready(&self, stamp: Stamp, lockstep: bool) -> bool {
        !lockstep || (self.estimate.of(stamp) && self.idleness.of(stamp))
    }

    /// The estimate and the idleness map to plan on.
    pub fn maps(&self) -> (&[f32], &[f32]) {
        (&self.estimate.field, &self.idleness.field)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_waits_for_both_maps_of_the_state() {
        let mut g = Guidance::new(&[true, false]);
        let t = Stamp::from_secs_f64(10.0);
        assert!(g.ready(t, false), "free running never waits");
        assert!(!g.ready(t, true));
        g.take(GuideMap::Estimate, t, &[0.5, 0.0]).unwrap();
        assert!(!g.ready(t, true));
        g.take(GuideMap::Idleness, Stamp::from_secs_f64(5.0), &[1.0, 1.0])
            .unwrap();
        assert!(
            !g.ready(t, true),
            "an older idleness map is not this state's"
        );
        g.take(GuideMap::Idleness, t, &[0.2, 1.0]).unwrap();
        assert!(g.ready(t, true));
        // An older map never replaces a newer one.
        g.take(GuideMap::Estimate, Stamp::from_secs_f64(1.0), &[9.0, 9.0])
            .unwrap();
        assert_eq!(g.maps().0, &[0.5, 0.0]);
        // A new episode starts fresh again.
        g.reset();
        assert!(!g.ready(Stamp::ZERO, true));
        assert_eq!(g.maps(), (&[0.0, 0.0][..], &[1.0, 0.0][..]));
    }

    #[test]
    fn bad_maps_are_refused_and_not_kept() {
        let mut g = Guidance::new(&[true, false]);
        let t = Stamp::ZERO;
        assert_eq!(
            g.take(GuideMap::Estimate, t, &[0.0]).unwrap_err().kind,
            RejectKind::Malformed
        );
        assert_eq!(
            g.take(GuideMap::Idleness, t, &[f32::NAN, 0.0])
                .unwrap_err()
                .kind,
            RejectKind::OutOfRange
        );
        assert_eq!(
            g.maps(),
            (&[0.0, 0.0][..], &[1.0, 0.0][..]),
            "the fresh state until real maps come"
        );
    }
}
