//! What vehicles and nodes report to each other, in core types.
//!
//! | report | carried on | from |
//! |---|---|---|
//! | [`VehiclePose`] | `/tf`, `<ns>/pose`, `<ns>/fix` | the vehicle (the world for a simulated one, or a bridge) |
//! | [`SampleReport`] | `/asv_k/water_sample` | the ASV's probe |
//! | [`SnapshotReport`] | `/drone_k/capture` (raw), `/drone_k/snapshot` (filtered) | the drone's camera, its camera node |
//! | [`Goal`] | `<ns>/goal` | the vehicle's planner |
//! | [`Claim`] | `<vehicle>/claim` | every planner: its goal and promised reward, also its heartbeat |
//! | [`Watermarks`] | `/lockstep/tick` | the world in lockstep mode only |
use hetpatrol_grid::{Cell, Enu, GridMap, NoiseKind, Patch, Sample};

use crate::{AgentId, Reject, RejectKind, Stamp};

/// Where a vehicle is: its cell and exact position in the `map` frame, and its heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehiclePose {
    /// The vehicle.
    pub agent: AgentId,
    /// When it was there.
    pub stamp: Stamp,
    /// The grid cell containing `position`.
    pub cell: Cell,
    /// Metres east and north of the map origin.
    pub position: Enu,
    /// Yaw, radians counter-clockwise from east (REP-103).
    pub yaw: f64,
}

/// One water sample of an ASV's probe. The cell is derived by the receiver from the position
/// the vehicle reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleReport {
    /// The ASV.
    pub agent: AgentId,
    /// When it was taken.
    pub stamp: Stamp,
    /// Per-agent counter, +1 per sample: exactly-once delivery and gap detection.
    pub sequence: u32,
    /// Where and what.
    pub sample: Sample,
}

/// One square camera capture of a drone: raw from the camera, or filtered by its camera node.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotReport {
    /// The drone.
    pub agent: AgentId,
    /// When it was taken.
    pub stamp: Stamp,
    /// Per-agent counter, +1 per capture; a snapshot keeps its capture's.
    pub sequence: u32,
    /// The filter the values went through (`NoNoise` for a raw capture).
    pub filter: NoiseKind,
    /// The square of values with validity flags.
    pub patch: Patch,
}

/// What a vehicle measured: the two reports the estimator and the coordinator take in, one
/// message each, told apart by their vehicle and sequence number ([`Report::key`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// An ASV's water sample.
    Sample(SampleReport),
    /// A drone's snapshot.
    Snapshot(SnapshotReport),
}

impl Report {
    /// The vehicle and its sequence number: one message, whichever way it came (live, from a
    /// publisher's history, or repeated).
    #[must_use]
    pub fn key(&self) -> (AgentId, u32) {
        match self {
            Report::Sample(s) => (s.agent, s.sequence),
            Report::Snapshot(s) => (s.agent, s.sequence),
        }
    }

    /// Whether `a` and `b` are one message: the same kind of report with the same
    /// [`Report::key`] (the stamp and values are not compared: a repeat is refused as such
    /// even where a faulty sender changed them).
    #[must_use]
    pub fn same(a: &Report, b: &Report) -> bool {
        std::mem::discriminant(a) == std::mem::discriminant(b) && a.key() == b.key()
    }
}

/// Where a planner sends its vehicle next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// The vehicle.
    pub agent: AgentId,
    /// The state the decision was made for (the vehicle's pose stamp).
    pub stamp: Stamp,
    /// The target cell (its centre is the target position).
    pub cell: Cell,
}

/// A planner's claim: its goal and the reward it promises, shared with the whole fleet.
///
/// Claims let later planners avoid goals already taken, order ASVs that want one cell (higher
/// promised reward first), and, republished every second, are the planner's heartbeat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Claim {
    /// The planner's vehicle.
    pub agent: AgentId,
    /// The state the decision was made for.
    pub stamp: Stamp,
    /// The goal cell.
    pub cell: Cell,
    /// The promised reward.
    pub score: f64,
}

/// Lockstep only: how many data messages the world has published so far per simulated
/// vehicle (ASV water samples, drone captures), once every message of the state at `stamp`
/// is out.
///
/// A node that folds in samples or snapshots knows it has the whole state when its intake
/// reaches these counts, whatever order DDS delivered them in. The watermarks say nothing of
/// where anyone is or who is waiting: nodes learn that from the vehicle topics themselves.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Watermarks {
    /// The state.
    pub stamp: Stamp,
    /// Per agent, sequences `0..next` have been published.
    pub next: Vec<(AgentId, u32)>,
}

impl Claim {
    /// Whether a planner can take this claim in: its vehicle is one of the fleet's (`roster`),
    /// its goal on `map`, and its promised reward a finite number. Planners order and avoid
    /// goals by claims, and the world and coordinator hear heartbeats in them, so all apply
    /// this one check.
    ///
    /// # Errors
    /// `unknown_agent`, `off_map` or `non_finite`.
    pub fn check(&self, roster: &crate::Roster, map: &GridMap) -> Result<(), Reject> {
        let a = self.agent;
        if !roster.contains(a) {
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!("claim of {a}, which is not in this fleet"),
            ));
        }
        if !map.contains(self.cell) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("claim of {a} for {} is off the map", self.cell),
            ));
        }
        if !self.score.is_finite() {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("claim of {a} promises {}", self.score),
            ));
        }
        Ok(())
    }
}

impl VehiclePose {
    /// Whether a node can believe this pose: its vehicle is one of the fleet's, its cell on
    /// `map`, and its position and yaw finite numbers.
    ///
    /// # Errors
    /// `unknown_agent`, `off_map` or `non_finite`.
    pub fn check(&self, roster: &crate::Roster, map: &GridMap) -> Result<(), Reject> {
        let a = self.agent;
        if !roster.contains(a) {
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!("pose of {a}, which is not in this fleet"),
            ));
        }
        if !map.contains(self.cell) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("pose of {a} at {} is off the map", self.cell),
            ));
        }
        if ![self.position.x, self.position.y, self.yaw]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("pose of {a} is not finite"),
            ));
        }
        Ok(())
    }
}

impl SampleReport {
    /// Whether the sample can be folded into maps over `map`: its cell is water and its
    /// value a finite number in `[0, 1]`. Every node that keeps state from samples applies
    /// the same check, so they all keep or refuse the same ones.
    ///
    /// # Errors
    /// `off_map`, `not_water`, `non_finite` or `out_of_range`.
    pub fn check(&self, map: &GridMap) -> Result<(), Reject> {
        let (a, cell, v) = (self.agent, self.sample.cell, self.sample.value);
        if !map.contains(cell) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("sample of {a} at {cell} is off the map"),
            ));
        }
        if !map.is_water(cell) {
            return Err(Reject::new(
                RejectKind::NotWater,
                format!("sample of {a} at {cell} is on land"),
            ));
        }
        if !v.is_finite() {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("sample of {a} is {v}"),
            ));
        }
        if !(0.0..=1.0).contains(&v) {
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("sample value {v} of {a} is outside [0, 1]"),
            ));
        }
        Ok(())
    }
}

impl SnapshotReport {
    /// Whether the snapshot can be folded into maps over `map` by a fleet whose drones carry
    /// a `camera` filter with a `side`×`side` footprint: taken through that filter, of that
    /// size, centred on the map, finite values in `[0, 1]`. As for samples, every node that
    /// keeps state from snapshots applies this same check.
    ///
    /// # Errors
    /// `wrong_filter`, `wrong_size`, `off_map`, `non_finite` or `out_of_range`.
    pub fn check(&self, map: &GridMap, camera: NoiseKind, side: usize) -> Result<(), Reject> {
        let (a, p) = (self.agent, &self.patch);
        if self.filter != camera {
            return Err(Reject::new(
                RejectKind::WrongFilter,
                format!(
                    "a snapshot of {a} through filter {}, but the fleet's camera is {camera}",
                    self.filter
                ),
            ));
        }
        if p.side != side || p.values.len() != p.side * p.side || p.valid.len() != p.values.len() {
            return Err(Reject::new(
                RejectKind::WrongSize,
                format!(
                    "snapshot of {a} is {}×{} with {} values, the camera's is {side}×{side}",
                    p.side,
                    p.side,
                    p.values.len()
                ),
            ));
        }
        if !map.contains(p.centre) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("snapshot of {a} centred off the map at {}", p.centre),
            ));
        }
        if let Some(v) = p.values.iter().find(|v| !v.is_finite()) {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("snapshot of {a} holds {v}"),
            ));
        }
        if let Some(v) = p.values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("snapshot value {v} of {a} is outside [0, 1]"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use hetpatrol_grid::{GridMap, Sample};

    use super::*;
    use crate::RejectKind;

    fn map() -> GridMap {
        // 3×3, land in the top-right corner.
        let water = [true, true, false, true, true, true, true, true, true];
        GridMap::new(3, 3, water.to_vec(), None).expect("map")
    }

    fn sample(r: i32, c: i32, value: f32) -> SampleReport {
        SampleReport {
            agent: AgentId::asv(0),
            stamp: Stamp::ZERO,
            sequence: 0,
            sample: Sample {
                cell: Cell::new(r, c),
                value,
            },
        }
    }

    fn kind(r: Result<(), Reject>) -> Option<RejectKind> {
        r.err().map(|e| e.kind)
    }

    #[test]
    fn one_message_is_its_vehicle_and_sequence_whatever_its_stamp_or_value() {
        let a = sample(1, 1, 0.2);
        let mut later = sample(2, 0, 0.9);
        later.stamp = Stamp::from_secs_f64(5.0);
        assert!(Report::same(&Report::Sample(a), &Report::Sample(later)));
        let mut next = a;
        next.sequence = 1;
        assert!(!Report::same(&Report::Sample(a), &Report::Sample(next)));
        let mut other = a;
        other.agent = AgentId::asv(1);
        assert!(!Report::same(&Report::Sample(a), &Report::Sample(other)));
        assert_eq!(Report::Sample(next).key(), (AgentId::asv(0), 1));
    }

    #[test]
    fn samples_are_checked_for_place_and_value() {
        let m = map();
        assert_eq!(kind(sample(1, 1, 0.5).check(&m)), None);
        assert_eq!(kind(sample(1, 1, 1.0).check(&m)), None);
        assert_eq!(kind(sample(3, 0, 0.5).check(&m)), Some(RejectKind::OffMap));
        assert_eq!(kind(sample(-1, 0, 0.5).check(&m)), Some(RejectKind::OffMap));
        assert_eq!(
            kind(sample(0, 2, 0.5).check(&m)),
            Some(RejectKind::NotWater)
        );
        assert_eq!(
            kind(sample(1, 1, f32::NAN).check(&m)),
            Some(RejectKind::NonFinite)
        );
        assert_eq!(
            kind(sample(1, 1, 1.01).check(&m)),
            Some(RejectKind::OutOfRange)
        );
        assert_eq!(
            kind(sample(1, 1, -0.0001).check(&m)),
            Some(RejectKind::OutOfRange)
        );
    }

    #[test]
    fn snapshots_are_checked_for_camera_size_place_and_values() {
        let m = map();
        let good = SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::ZERO,
            sequence: 0,
            filter: NoiseKind::Mean,
            patch: Patch {
                centre: Cell::new(0, 2),
                side: 3,
                values: vec![0.25; 9],
                valid: vec![true; 9],
            },
        };
        // Centred on land is fine: a drone may fly over the shore.
        assert_eq!(kind(good.check(&m, NoiseKind::Mean, 3)), None);
        assert_eq!(
            kind(good.check(&m, NoiseKind::FishEye, 3)),
            Some(RejectKind::WrongFilter)
        );
        assert_eq!(
            kind(good.check(&m, NoiseKind::Mean, 5)),
            Some(RejectKind::WrongSize)
        );
        let mut short = good.clone();
        short.patch.values.pop();
        assert_eq!(
            kind(short.check(&m, NoiseKind::Mean, 3)),
            Some(RejectKind::WrongSize)
        );
        let mut off = good.clone();
        off.patch.centre = Cell::new(0, 3);
        assert_eq!(
            kind(off.check(&m, NoiseKind::Mean, 3)),
            Some(RejectKind::OffMap)
        );
        let mut nan = good.clone();
        nan.patch.values[4] = f32::INFINITY;
        assert_eq!(
            kind(nan.check(&m, NoiseKind::Mean, 3)),
            Some(RejectKind::NonFinite)
        );
        let mut big = good;
        big.patch.values[8] = 2.0;
        assert_eq!(
            kind(big.check(&m, NoiseKind::Mean, 3)),
            Some(RejectKind::OutOfRange)
        );
    }
}
