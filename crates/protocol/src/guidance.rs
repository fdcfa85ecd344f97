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
}

impl Default for RewardModel {
    fn default() -> Self {
        RewardModel {
            influence_radius: 2.0,
            influence_side: 9,
            forgetting_factor: 0.01,
            min_information_importance: 1.0,
        }
    }
}

impl hetpatrol_params::Validate for RewardModel {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

/// Which of the two maps a message carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GuideMap {
    /// The importance estimate ω̂.
    Estimate,
    /// The idleness map the planner is paid to reduce (`w_A` for ASVs, `w_T` for drones).
    Idleness,
}

/// The latest estimate and idleness map, by stamp.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Guidance {
    estimate: Option<(Stamp, Vec<f32>)>,
    idleness: Option<(Stamp, Vec<f32>)>,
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
    /// No maps yet.
    pub fn new() -> Guidance {
        Guidance::default()
    }

    /// Forgets both maps (a new episode).
    pub fn reset(&mut self) {
        self.estimate = None;
        self.idleness = None;
    }

    /// Takes the estimate of `stamp` (row-major, `cells` long, finite, ≥ 0); an older one
    /// than held is ignored.
    ///
    /// # Errors
    /// A map of the wrong size or with bad values, which is not kept.
    pub fn estimate(&mut self, stamp: Stamp, field: &[f32], cells: usize) -> Result<(), Reject> {
        check(field, cells, "the estimate")?;
        Self::keep(&mut self.estimate, stamp, field);
        Ok(())
    }

    /// Takes the idleness map of `stamp` (values in [0, 1] expected; checked as the estimate).
    ///
    /// # Errors
    /// As [`Guidance::estimate`].
    pub fn idleness(&mut self, stamp: Stamp, field: &[f32], cells: usize) -> Result<(), Reject> {
        check(field, cells, "the idleness map")?;
        Self::keep(&mut self.idleness, stamp, field);
        Ok(())
    }

    /// [`Guidance::estimate`] or [`Guidance::idleness`], as `which` says.
    ///
    /// # Errors
    /// As [`Guidance::estimate`].
    pub fn take(
        &mut self,
        which: GuideMap,
        stamp: Stamp,
        field: &[f32],
        cells: usize,
    ) -> Result<(), Reject> {
        match which {
            GuideMap::Estimate => self.estimate(stamp, field, cells),
            GuideMap::Idleness => self.idleness(stamp, field, cells),
        }
    }

    fn keep(slot: &mut Option<(Stamp, Vec<f32>)>, stamp: Stamp, field: &[f32]) {
        if slot.as_ref().is_some_and(|(s, _)| *s > stamp) {
            return;
        }
        match slot {
            Some((s, v)) => {
                *s = stamp;
                v.clear();
                v.extend_from_slice(field);
            }
            None => *slot = Some((stamp, field.to_vec())),
        }
    }

    /// Whether both maps of state `stamp` are in (lockstep), or, free running, any maps.
    pub fn ready(&self, stamp: Stamp, lockstep: bool) -> bool {
        if !lockstep {
            return true;
        }
        let of = |m: &Option<(Stamp, Vec<f32>)>| m.as_ref().is_some_and(|(s, _)| *s >= stamp);
        of(&self.estimate) && of(&self.idleness)
    }

    /// The estimate and idleness to plan on, over `water` (true on water): the held maps, or
    /// the fresh state (estimate 0, idleness 1 on water) for those not heard yet.
    pub fn maps(&self, water: &[bool]) -> (Vec<f32>, Vec<f32>) {
        let estimate = match &self.estimate {
            Some((_, v)) => v.clone(),
            None => vec![0.0; water.len()],
        };
        let idleness = match &self.idleness {
            Some((_, v)) => v.clone(),
            None => water.iter().map(|&w| f32::from(u8::from(w))).collect(),
        };
        (estimate, idleness)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_waits_for_both_maps_of_the_state() {
        let mut g = Guidance::new();
        let t = Stamp::from_secs_f64(10.0);
        assert!(g.ready(t, false), "free running never waits");
        assert!(!g.ready(t, true));
        g.estimate(t, &[0.5, 0.0], 2).unwrap();
        assert!(!g.ready(t, true));
        g.idleness(Stamp::from_secs_f64(5.0), &[1.0, 1.0], 2)
            .unwrap();
        assert!(
            !g.ready(t, true),
            "an older idleness map is not this state's"
        );
        g.idleness(t, &[0.2, 1.0], 2).unwrap();
        assert!(g.ready(t, true));
        // An older map never replaces a newer one.
        g.estimate(Stamp::from_secs_f64(1.0), &[9.0, 9.0], 2)
            .unwrap();
        assert_eq!(g.maps(&[true, false]).0, vec![0.5, 0.0]);
    }

    #[test]
    fn bad_maps_are_refused_and_not_kept() {
        let mut g = Guidance::new();
        let t = Stamp::ZERO;
        assert_eq!(
            g.estimate(t, &[0.0], 2).unwrap_err().kind,
            RejectKind::Malformed
        );
        assert_eq!(
            g.idleness(t, &[f32::NAN, 0.0], 2).unwrap_err().kind,
            RejectKind::OutOfRange
        );
        assert_eq!(
            g.maps(&[true, false]),
            (vec![0.0, 0.0], vec![1.0, 0.0]),
            "the fresh state until real maps come"
        );
    }
}
