//! The `estimator` node's handler: samples and snapshots in, the importance estimate out.
//!
//! Samples and snapshots are folded into the [`Observations`] as they arrive, in any order
//! (the observations are last-writer-wins by stamp, so the order of delivery never matters),
//! each admitted once per agent and sequence. When to estimate depends on the mode:
//!
//! * **Lockstep**: once per world state, when the intake reaches the state's
//!   [`Watermarks`], stamped with the state. Every estimate is the same function of the same
//!   observations in the headless bus and over DDS.
//! * **Free running** (wall time, or sim time at a rate): at most every `period_s`, while
//!   something new came in, stamped with the time given in [`EstimatorInput::Time`].
//!
//! Every refused input is reported as an [`EstimatorOutput::Rejected`] with its reason and
//! never touches the maps: agents outside the fleet, cells on land, values outside `[0, 1]`,
//! snapshots of another camera (side or filter), stamps further ahead than any vehicle can
//! be, repeats. Which snapshot cells are exact measurements follows the fleet's configured
//! camera, never the label a sender puts on a snapshot.
use std::sync::Arc;

use hetpatrol_grid::{GridMap, NoiseFilter};
use hetpatrol_protocol::{
    AgentKind, Intake, Reject, Report, Roster, SampleReport, SnapshotReport, Stamp, TimeGate,
    Watermarks,
};

use crate::{Estimate, Estimator, Measurement, Observations};

/// How the estimator runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorConfig {
    /// One estimate per world state (deterministic mode).
    pub lockstep: bool,
    /// Free running: the shortest time between two estimates, seconds.
    pub period_s: f64,
    /// How far a stamp may be ahead of the newest known time (the last state in lockstep,
    /// the clock otherwise) before it is refused as `future`, seconds.
    pub horizon_s: f64,
    /// How much further ahead a report is held until the clock covers it, seconds
    /// ([`hetpatrol_protocol::data_wait_s`]: 0 in lockstep).
    pub wait_s: f64,
}

/// What the estimator takes in.
#[derive(Clone, Copy, Debug)]
pub enum EstimatorInput<'a> {
    /// An ASV's water sample.
    Sample(&'a SampleReport),
    /// A drone's filtered snapshot.
    Snapshot(&'a SnapshotReport),
    /// Lockstep: a state's data is all out.
    Tick(&'a Watermarks),
    /// Free running: the time now.
    Time(Stamp),
}

impl<'a> From<&'a Report> for EstimatorInput<'a> {
    fn from(r: &'a Report) -> Self {
        match r {
            Report::Sample(s) => EstimatorInput::Sample(s),
            Report::Snapshot(s) => EstimatorInput::Snapshot(s),
        }
    }
}

/// What the estimator sends out.
#[derive(Clone, Debug, PartialEq)]
pub enum EstimatorOutput {
    /// A new estimate for this stamp ([`EstimatorNode::estimate`]).
    Estimate(Stamp),
    /// A refused input.
    Rejected(Reject),
    /// The estimator failed; the last good estimate stands.
    Notice(String),
}

/// The estimator's handler.
pub struct EstimatorNode {
    map: Arc<GridMap>,
    roster: Roster,
    camera: NoiseFilter,
    side: usize,
    obs: Observations,
    estimator: Box<dyn Estimator>,
    estimate: Estimate,
    scratch: Estimate,
    intake: Intake,
    /// The newest time known, and the reports that came before any.
    gate: TimeGate<Report>,
    last_estimate: Option<Stamp>,
    dirty: bool,
    errors: u64,
    cfg: EstimatorConfig,
}

impl std::fmt::Debug for EstimatorNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EstimatorNode")
            .field("estimator", &self.estimator.name())
            .field("cfg", &self.cfg)
            .finish_non_exhaustive()
    }
}

impl EstimatorNode {
    /// An estimator over `map` for `roster`, whose drones carry `camera`.
    pub fn new(
        map: Arc<GridMap>,
        roster: Roster,
        camera: NoiseFilter,
        obs: Observations,
        estimator: Box<dyn Estimator>,
        cfg: EstimatorConfig,
    ) -> EstimatorNode {
        let n = map.rows() * map.cols();
        EstimatorNode {
            side: obs.square().side(),
            estimate: Estimate {
                mean: vec![0.0; n],
                std: None,
            },
            scratch: Estimate {
                mean: vec![0.0; n],
                std: None,
            },
            map,
            roster,
            camera,
            obs,
            estimator,
            intake: Intake::new(),
            gate: TimeGate::waiting(cfg.horizon_s, cfg.wait_s),
            last_estimate: None,
            dirty: true,
            errors: 0,
            cfg,
        }
    }

    /// The latest estimate (zero before the first).
    pub fn estimate(&self) -> &Estimate {
        &self.estimate
    }

    /// The observations so far.
    pub fn observations(&self) -> &Observations {
        &self.obs
    }

    /// Changes the shortest time between two free-running estimates (a parameter set while
    /// running); the next estimate is due that long after the last one.
    pub fn set_period_s(&mut self, period_s: f64) {
        self.cfg.period_s = period_s;
    }

    /// The estimator's name.
    pub fn estimator_name(&self) -> &str {
        self.estimator.name()
    }

    /// Estimates that failed (the last good one was kept).
    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// The exactly-once bookkeeping of every agent's samples and snapshots.
    pub fn intake(&self) -> &hetpatrol_protocol::Intake {
        &self.intake
    }

    /// Messages known lost: gaps in a vehicle's sequence that never closed, or published
    /// before this node joined.
    pub fn lost(&self) -> u64 {
        self.intake.lost()
    }

    /// Forgets everything, for a new episode.
    pub fn reset(&mut self) {
        self.obs.reset();
        self.intake.clear();
        self.gate.reset();
        self.last_estimate = None;
        self.dirty = true;
        self.estimate.mean.fill(0.0);
        self.estimate.std = None;
    }

    /// What a lockstep state still waits for, for a log line; empty when nothing.
    pub fn waiting(&self) -> String {
        match self.intake.pending() {
            Some(w) => {
                let missing: Vec<String> = self
                    .intake
                    .missing(w)
                    .iter()
                    .map(|(a, have, want)| format!("{a} {have}/{want}"))
                    .collect();
                format!("state {} waits for {}", w.stamp, missing.join(", "))
            }
            None => String::new(),
        }
    }

    /// When the next free-running estimate is due, if something is waiting for it.
    pub fn due_at(&self) -> Option<Stamp> {
        if self.cfg.lockstep || !self.dirty {
            return None;
        }
        Some(
            self.last_estimate
                .map_or(Stamp::ZERO, |t| t.plus_secs(self.cfg.period_s)),
        )
    }

    /// Handles one input.
    pub fn handle(&mut self, input: EstimatorInput<'_>, out: &mut Vec<EstimatorOutput>) {
        let r = match input {
            EstimatorInput::Sample(s) => self.sample(s),
            EstimatorInput::Snapshot(s) => self.snapshot(s),
            EstimatorInput::Tick(w) => {
                self.tick(w);
                self.release(out);
                Ok(())
            }
            EstimatorInput::Time(now) => {
                self.gate.advance(now);
                self.release(out);
                if !self.cfg.lockstep {
                    let due = self.due_at().is_some_and(|d| now >= d);
                    if due {
                        self.run(now, out);
                    }
                }
                Ok(())
            }
        };
        if let Err(r) = r {
            out.push(EstimatorOutput::Rejected(r));
        }
        if self.cfg.lockstep {
            self.try_lockstep(out);
        }
    }

    /// Takes in the held reports, now that there is a time reference.
    fn release(&mut self, out: &mut Vec<EstimatorOutput>) {
        for h in self.gate.take_held() {
            let r = match &h {
                Report::Sample(s) => self.sample(s),
                Report::Snapshot(s) => self.snapshot(s),
            };
            if let Err(r) = r {
                out.push(EstimatorOutput::Rejected(r));
            }
        }
    }

    fn sample(&mut self, s: &SampleReport) -> Result<(), Reject> {
        self.roster.check(s.agent, AgentKind::Asv)?;
        s.check(&self.map)?;
        if !self.gate.ready(s.stamp)? {
            return self.gate.hold_once(Report::Sample(*s), Report::same);
        }
        self.intake.admit(s.agent, s.sequence, s.stamp)?;
        self.obs.ingest_sample(&self.map, s);
        self.dirty = true;
        Ok(())
    }

    fn snapshot(&mut self, s: &SnapshotReport) -> Result<(), Reject> {
        self.roster.check(s.agent, AgentKind::Drone)?;
        s.check(&self.map, self.camera.kind(), self.side)?;
        if !self.gate.ready(s.stamp)? {
            return self
                .gate
                .hold_once(Report::Snapshot(s.clone()), Report::same);
        }
        self.intake.admit(s.agent, s.sequence, s.stamp)?;
        self.obs
            .ingest_snapshot(&self.map, s, Measurement::of_filter(self.camera));
        self.dirty = true;
        Ok(())
    }

    fn tick(&mut self, w: &Watermarks) {
        self.gate.advance(w.stamp);
        if !self.cfg.lockstep {
            return;
        }
        self.intake.tick(w);
    }

    fn try_lockstep(&mut self, out: &mut Vec<EstimatorOutput>) {
        if let Some(w) = self.intake.take_complete() {
            self.run(w.stamp, out);
        }
    }

    fn run(&mut self, stamp: Stamp, out: &mut Vec<EstimatorOutput>) {
        let r = self
            .estimator
            .estimate_into(&self.obs, &self.map, &mut self.scratch)
            .map_err(|e| e.to_string())
            .and_then(|()| checked(&mut self.scratch, &self.map));
        match r {
            Ok(()) => std::mem::swap(&mut self.estimate, &mut self.scratch),
            Err(why) => {
                self.errors += 1;
                out.push(EstimatorOutput::Notice(format!(
                    "estimator {} failed ({} so far), keeping the last good estimate: {why}",
                    self.estimator.name(),
                    self.errors
                )));
            }
        }
        self.dirty = false;
        self.last_estimate = Some(stamp);
        out.push(EstimatorOutput::Estimate(stamp));
    }
}

/// Checks `e` has the map's shape and is finite (mean in [0, 1], std non-negative), and
/// zeroes land.
fn checked(e: &mut Estimate, map: &GridMap) -> Result<(), String> {
    let n = map.rows() * map.cols();
    if e.mean.len() != n || e.std.as_ref().is_some_and(|s| s.len() != n) {
        return Err(format!("estimate of the wrong size (want {n} cells)"));
    }
    // Branch-free passes: they run on every estimate.
    if e.mean.iter().fold(false, |b, v| b | !v.is_finite()) {
        return Err("non-finite mean".to_owned());
    }
    if e.std
        .iter()
        .flatten()
        .fold(false, |b, &v| b | !(v.is_finite() && v >= 0.0))
    {
        return Err("non-finite or negative standard deviation".to_owned());
    }
    for (v, &w) in e.mean.iter_mut().zip(map.water_mask()) {
        *v = if w { v.clamp(0.0, 1.0) } else { 0.0 };
    }
    if let Some(s) = &mut e.std {
        for (v, &w) in s.iter_mut().zip(map.water_mask()) {
            if !w {
                *v = 0.0;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::{EstimatorParams, Miopic};
    use hetpatrol_grid::{Cell, NoiseKind, Patch, Sample};
    use hetpatrol_protocol::AgentId;
    use hetpatrol_protocol::RejectKind;

    fn node(lockstep: bool, camera: NoiseFilter) -> EstimatorNode {
        node_with_horizon(lockstep, camera, 1000.0)
    }

    fn node_with_horizon(lockstep: bool, camera: NoiseFilter, horizon_s: f64) -> EstimatorNode {
        let map = Arc::new(GridMap::from_text("1 1 1 1\n1 1 0 1\n1 1 1 1\n1 1 1 1\n").unwrap());
        let obs = EstimatorParams {
            influence_side: 3,
            ..EstimatorParams::default()
        }
        .observations(&map)
        .unwrap();
        EstimatorNode::new(
            map,
            Roster::simulated(2, 1),
            camera,
            obs,
            Box::new(Miopic),
            EstimatorConfig {
                lockstep,
                period_s: 1.0,
                horizon_s,
                wait_s: hetpatrol_protocol::data_wait_s(lockstep, 1.0),
            },
        )
    }

    fn sample(asv: u32, seq: u32, t: f64, r: i32, c: i32, v: f32) -> SampleReport {
        SampleReport {
            agent: AgentId::asv(asv),
            stamp: Stamp::from_secs_f64(t),
            sequence: seq,
            sample: Sample {
                cell: Cell::new(r, c),
                value: v,
            },
        }
    }

    fn snapshot(seq: u32, t: f64, r: i32, c: i32, v: f32) -> SnapshotReport {
        SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::from_secs_f64(t),
            sequence: seq,
            filter: NoiseKind::NoNoise,
            patch: Patch {
                centre: Cell::new(r, c),
                side: 3,
                values: vec![v; 9],
                valid: vec![true; 9],
            },
        }
    }

    fn estimates(out: &[EstimatorOutput]) -> Vec<Stamp> {
        out.iter()
            .filter_map(|o| match o {
                EstimatorOutput::Estimate(s) => Some(*s),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn lockstep_estimates_once_the_state_is_complete_in_any_order() {
        let t = 204.0;
        let tick = Watermarks {
            stamp: Stamp::from_secs_f64(t),
            next: vec![
                (AgentId::asv(0), 2),
                (AgentId::asv(1), 1),
                (AgentId::drone(0), 1),
            ],
        };
        let s = [
            sample(0, 0, t, 0, 0, 0.1),
            sample(0, 1, t, 0, 1, 0.2),
            sample(1, 0, t, 3, 3, 0.3),
        ];
        let p = snapshot(0, t, 1, 1, 0.9);
        let mut reference = None;
        let initial = Watermarks {
            stamp: Stamp::ZERO,
            next: tick.next.iter().map(|&(a, _)| (a, 0)).collect(),
        };
        for order in [[0, 1, 2, 3, 4], [4, 3, 2, 1, 0], [2, 4, 0, 3, 1]] {
            let mut n = node(true, NoiseFilter::NoNoise);
            let mut out = Vec::new();
            n.handle(EstimatorInput::Tick(&initial), &mut out);
            assert_eq!(estimates(&out), vec![Stamp::ZERO]);
            out.clear();
            for k in order {
                match k {
                    0..=2 => n.handle(EstimatorInput::Sample(&s[k]), &mut out),
                    3 => n.handle(EstimatorInput::Snapshot(&p), &mut out),
                    _ => n.handle(EstimatorInput::Tick(&tick), &mut out),
                }
                if estimates(&out).is_empty() {
                    assert!(!n.waiting().is_empty() || k != 4);
                }
            }
            assert_eq!(
                estimates(&out),
                vec![tick.stamp],
                "one estimate, for the state"
            );
            let e = n.estimate().mean.clone();
            // The snapshot (drone, same stamp) overwrote the samples under its square.
            assert_eq!(e[0], 0.9);
            assert_eq!(e[1], 0.9);
            assert_eq!(e[15], 0.3);
            assert_eq!(e[6], 0.0, "land");
            match &reference {
                None => reference = Some(e),
                Some(r) => assert_eq!(&e, r),
            }
        }
    }

    /// Free running, a sample that comes before the clock that covers it (7 s ahead of a 5 s
    /// horizon) waits for the clock and is then taken in; one beyond the horizon and the
    /// wait is refused.
    #[test]
    fn a_sample_ahead_of_the_clock_waits_for_it() {
        let mut n = node_with_horizon(false, NoiseFilter::NoNoise, 5.0);
        let mut out = Vec::new();
        let at = Stamp::from_secs_f64;
        n.handle(EstimatorInput::Time(at(100.0)), &mut out);
        out.clear();
        n.handle(
            EstimatorInput::Sample(&sample(0, 0, 107.0, 0, 0, 0.5)),
            &mut out,
        );
        assert!(out.is_empty(), "{out:?}");
        assert_eq!(n.intake().admitted(AgentId::asv(0)), 0, "held");
        n.handle(EstimatorInput::Time(at(101.0)), &mut out);
        assert_eq!(n.intake().admitted(AgentId::asv(0)), 0, "still 6 s ahead");
        n.handle(EstimatorInput::Time(at(102.0)), &mut out);
        assert_eq!(n.intake().admitted(AgentId::asv(0)), 1, "taken in");
        assert!(
            !out.iter()
                .any(|o| matches!(o, EstimatorOutput::Rejected(_))),
            "{out:?}"
        );
        let far = 102.0 + 5.0 + hetpatrol_protocol::FREE_RUNNING_WAIT_S + 1.0;
        n.handle(
            EstimatorInput::Sample(&sample(0, 1, far, 0, 1, 0.5)),
            &mut out,
        );
        assert!(
            matches!(out.last(), Some(EstimatorOutput::Rejected(r)) if r.kind == RejectKind::Future),
            "{out:?}"
        );
    }

    #[test]
    fn bad_inputs_are_refused_with_a_reason_and_change_nothing() {
        let mut n = node(true, NoiseFilter::NoNoise);
        let mut out = Vec::new();
        let tick = Watermarks {
            stamp: Stamp::from_secs_f64(10.0),
            next: vec![(AgentId::asv(0), 0)],
        };
        n.handle(EstimatorInput::Tick(&tick), &mut out);
        let good = sample(0, 0, 10.0, 0, 0, 0.5);
        n.handle(EstimatorInput::Sample(&good), &mut out);
        let before = n.observations().miopic().to_vec();
        out.clear();
        let bad = [
            (sample(5, 1, 10.0, 0, 0, 0.5), RejectKind::UnknownAgent),
            (sample(0, 1, 10.0, 1, 2, 0.5), RejectKind::NotWater),
            (sample(0, 1, 10.0, 9, 0, 0.5), RejectKind::OffMap),
            (sample(0, 1, 10.0, 0, 1, f32::NAN), RejectKind::NonFinite),
            (sample(0, 1, 10.0, 0, 1, 1.5), RejectKind::OutOfRange),
            (sample(0, 1, 1e4, 0, 1, 0.5), RejectKind::Future),
            (good, RejectKind::Duplicate),
        ];
        for (s, kind) in &bad {
            n.handle(EstimatorInput::Sample(s), &mut out);
            match out.pop() {
                Some(EstimatorOutput::Rejected(r)) => assert_eq!(r.kind, *kind, "{r}"),
                other => panic!("{kind:?}: {other:?}"),
            }
        }
        let mut wide = snapshot(0, 10.0, 1, 1, 0.5);
        wide.patch.side = 5;
        n.handle(EstimatorInput::Snapshot(&wide), &mut out);
        assert!(
            matches!(out.pop(), Some(EstimatorOutput::Rejected(r)) if r.kind == RejectKind::WrongSize)
        );
        let mut foggy = snapshot(0, 10.0, 1, 1, 0.5);
        foggy.filter = NoiseKind::Mean;
        n.handle(EstimatorInput::Snapshot(&foggy), &mut out);
        assert!(
            matches!(out.pop(), Some(EstimatorOutput::Rejected(r)) if r.kind == RejectKind::WrongFilter)
        );
        let as_asv = SnapshotReport {
            agent: AgentId::asv(0),
            ..snapshot(0, 10.0, 1, 1, 0.5)
        };
        n.handle(EstimatorInput::Snapshot(&as_asv), &mut out);
        assert!(
            matches!(out.pop(), Some(EstimatorOutput::Rejected(r)) if r.kind == RejectKind::UnknownAgent)
        );
        assert_eq!(
            n.observations().miopic(),
            before.as_slice(),
            "nothing bad got in"
        );
    }

    #[test]
    fn a_restarted_node_does_not_wait_for_what_it_missed() {
        let mut n = node(true, NoiseFilter::NoNoise);
        let mut out = Vec::new();
        // It comes up at the state after 10 samples of asv_0; the history holds the last.
        let s9 = sample(0, 9, 40.0, 0, 0, 0.7);
        n.handle(EstimatorInput::Sample(&s9), &mut out);
        let tick = Watermarks {
            stamp: Stamp::from_secs_f64(40.0),
            next: vec![(AgentId::asv(0), 10)],
        };
        n.handle(EstimatorInput::Tick(&tick), &mut out);
        assert_eq!(estimates(&out), vec![tick.stamp]);
        assert_eq!(n.estimate().mean[0], 0.7);
        assert_eq!(n.lost(), 9);
    }

    #[test]
    fn the_configured_camera_decides_what_is_exact() {
        // A fish-eye fleet: a snapshot labelled fisheye has only its sharp centre exact.
        let mut n = node(false, NoiseFilter::FishEye { inner: 1 });
        let mut out = Vec::new();
        n.handle(EstimatorInput::Time(Stamp::ZERO), &mut out);
        out.clear();
        let mut p = snapshot(0, 1.0, 1, 1, 0.5);
        p.filter = NoiseKind::FishEye;
        n.handle(EstimatorInput::Snapshot(&p), &mut out);
        assert!(out.is_empty(), "{out:?}");
        let exact: Vec<usize> = (0..16).filter(|&i| n.observations().exact()[i]).collect();
        assert_eq!(exact, [5], "the centre cell (1, 1) only");
    }

    #[test]
    fn free_running_estimates_at_most_every_period() {
        let mut n = node(false, NoiseFilter::NoNoise);
        let mut out = Vec::new();
        n.handle(EstimatorInput::Time(Stamp::from_secs_f64(0.0)), &mut out);
        assert_eq!(estimates(&out).len(), 1, "a first estimate at once");
        n.handle(EstimatorInput::Time(Stamp::from_secs_f64(5.0)), &mut out);
        assert_eq!(estimates(&out).len(), 1, "nothing new: no estimate");
        let s = sample(0, 0, 5.0, 0, 0, 0.5);
        n.handle(EstimatorInput::Sample(&s), &mut out);
        n.handle(EstimatorInput::Time(Stamp::from_secs_f64(5.1)), &mut out);
        assert_eq!(
            estimates(&out).len(),
            2,
            "new data and a period since the last"
        );
        let s = sample(0, 1, 5.2, 0, 1, 0.5);
        n.handle(EstimatorInput::Sample(&s), &mut out);
        n.handle(EstimatorInput::Time(Stamp::from_secs_f64(5.5)), &mut out);
        assert_eq!(estimates(&out).len(), 2, "within the period");
        assert_eq!(n.due_at(), Some(Stamp::from_secs_f64(6.1)));
        n.handle(EstimatorInput::Time(Stamp::from_secs_f64(6.1)), &mut out);
        assert_eq!(
            estimates(&out),
            vec![
                Stamp::ZERO,
                Stamp::from_secs_f64(5.1),
                Stamp::from_secs_f64(6.1)
            ]
        );
    }
}
