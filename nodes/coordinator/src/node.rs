//! The `coordinator` node's handler: idleness maps, rewards and fleet metrics from what the
//! vehicles report.
//!
//! Positions come from the vehicles' poses (`/tf`); who acted, from their water samples and
//! snapshots; the importance ω̂ of eq. 4, from the estimate.
//!
//! * **Lockstep**: one update per world state, exactly the thesis's per-event rule: when a
//!   state's samples and snapshots are all in (its [`Watermarks`]), the acting vehicles'
//!   poses for it and its estimate have arrived, both maps age by τ, the acting vehicles are
//!   paid eq. 4 / eq. 9 against that estimate, and their footprints reset.
//! * **Free running**: both maps age continuously at [`IdlenessRates`] per second; an ASV is
//!   paid and resets its disk whenever its pose reaches a new cell, a drone whenever it
//!   photographs; the maps and metrics go out every `publish_period_s`.
//!
//! A vehicle whose planner heartbeat (its claims) or, free running, whose pose has been
//! silent for `timeout_s` seconds of the coordinator's own running time ([`AwakeClock`]) is
//! dropped: its position no longer counts in redundancy, until it reports again.
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use hetpatrol_grid::{score, Cell, GridMap, NoiseKind, VisitedMask};
use hetpatrol_protocol::{
    AgentId, AgentKind, AwakeClock, Claim, Intake, Reject, RejectKind, Report, Roster,
    SampleReport, SnapshotReport, Stamp, TimeGate, VehiclePose, Watermarks,
};

use crate::{Acted, Idleness, IdlenessRates, Rewards};

/// At most this many future states' worth of acting vehicles are held (a flood of bogus
/// stamps cannot grow the coordinator without bound).
pub const MAX_PENDING_STATES: usize = 4096;

/// How the coordinator runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoordinatorConfig {
    /// One update per world state (deterministic mode).
    pub lockstep: bool,
    /// λ of eq. 4.
    pub lambda: f64,
    /// Wall seconds of silence after which a vehicle is dropped.
    pub timeout_s: f64,
    /// Free running: how fast the maps age.
    pub rates: IdlenessRates,
    /// Free running: seconds between publications.
    pub publish_period_s: f64,
    /// How far a stamp may be ahead of the newest known time, seconds.
    pub horizon_s: f64,
    /// How much further ahead a report is held until the clock covers it, seconds
    /// ([`hetpatrol_protocol::data_wait_s`]: 0 in lockstep).
    pub wait_s: f64,
    /// The filter of the fleet's drone cameras: snapshots through another are refused, as
    /// the estimator refuses them.
    pub camera: NoiseKind,
    /// The side of a snapshot, cells.
    pub camera_side: usize,
}

/// What the coordinator takes in.
#[derive(Clone, Copy, Debug)]
pub enum CoordinatorInput<'a> {
    /// Vehicle poses (one TF message).
    Poses(&'a [VehiclePose]),
    /// An ASV's water sample.
    Sample(&'a SampleReport),
    /// A drone's snapshot.
    Snapshot(&'a SnapshotReport),
    /// Lockstep: a state's data is all out.
    Tick(&'a Watermarks),
    /// The estimate of this stamp.
    Estimate {
        /// Its stamp.
        stamp: Stamp,
        /// ω̂, row-major.
        mean: &'a [f32],
    },
    /// The ground truth (simulation only), for the estimate errors in the metrics.
    Truth(&'a [f32]),
    /// A planner's claim: its heartbeat.
    Claim(&'a Claim),
    /// The wall clock, seconds since the node started: drops silent vehicles.
    Wall(f64),
    /// Free running: the time now (ages the maps).
    Time(Stamp),
}

impl<'a> From<&'a Report> for CoordinatorInput<'a> {
    fn from(r: &'a Report) -> Self {
        match r {
            Report::Sample(s) => CoordinatorInput::Sample(s),
            Report::Snapshot(s) => CoordinatorInput::Snapshot(s),
        }
    }
}

/// The coordinator's metrics after an update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsReport {
    /// The state (lockstep) or time (free running).
    pub stamp: Stamp,
    /// Updates applied so far (lockstep: events; 0 for the initial state).
    pub event_index: u64,
    /// Seconds since the start.
    pub sim_time_s: f64,
    /// Fraction of water cells ever measured.
    pub coverage: f64,
    /// Mean ASV idleness over water.
    pub mean_asv_idleness: f64,
    /// Mean total idleness over water.
    pub mean_total_idleness: f64,
    /// `Σ w_T·ω̂ / |water|`: total idleness weighted by the estimate (thesis eq. 3).
    pub weighted_idleness: f64,
    /// MSE of the estimate against the ground truth; NaN when no truth is known.
    pub estimate_mse: f64,
    /// RMSE; NaN when unknown.
    pub estimate_rmse: f64,
    /// Importance-weighted RMSE; NaN when unknown.
    pub estimate_w_rmse: f64,
    /// ASVs counted now.
    pub asvs_online: u32,
    /// Drones counted now.
    pub drones_online: u32,
}

/// What the coordinator sends out.
#[derive(Clone, Debug, PartialEq)]
pub enum CoordinatorOutput {
    /// New idleness maps for this stamp ([`CoordinatorNode::idleness`]).
    Idleness(Stamp),
    /// A reward credited to a vehicle.
    Reward {
        /// The vehicle.
        agent: AgentId,
        /// The state or time.
        stamp: Stamp,
        /// Eq. 4 or eq. 9.
        reward: f64,
        /// [`MetricsReport::event_index`] of the update.
        event_index: u64,
    },
    /// A vehicle went silent and is no longer counted.
    Lost(AgentId),
    /// A lost vehicle reported again.
    Rejoined(AgentId),
    /// A refused input.
    Rejected(Reject),
}

/// A report waiting for a time reference to check its stamp against.
#[derive(Debug)]
enum Held {
    Pose(VehiclePose),
    Report(Report),
}

impl Held {
    /// Whether two held reports are one message; poses are never refused as repeats here.
    fn same(a: &Held, b: &Held) -> bool {
        match (a, b) {
            (Held::Report(x), Held::Report(y)) => Report::same(x, y),
            _ => false,
        }
    }
}

/// The coordinator's handler.
#[derive(Debug)]
pub struct CoordinatorNode {
    map: Arc<GridMap>,
    roster: Roster,
    idleness: Idleness,
    visited: VisitedMask,
    rewards: Rewards,
    cfg: CoordinatorConfig,
    positions: BTreeMap<AgentId, (Stamp, Cell)>,
    last_reset: BTreeMap<AgentId, Cell>,
    heard: BTreeMap<AgentId, f64>,
    seen: BTreeMap<AgentId, f64>,
    lost: BTreeSet<AgentId>,
    intake: Intake,
    acted: BTreeMap<Stamp, BTreeSet<AgentId>>,
    held: Option<(Stamp, Vec<f32>)>,
    /// Free running: the latest estimate.
    importance: Vec<f32>,
    /// Lockstep: the estimate the latest update used (kept for the metrics).
    used: Vec<f32>,
    last_update: Option<Stamp>,
    truth: Option<Vec<f32>>,
    events: u64,
    /// The newest time known, and the reports that came before any.
    gate: TimeGate<Held>,
    start: Option<Stamp>,
    last_time: Option<Stamp>,
    last_publish: Option<Stamp>,
    /// What silence is judged by: the wall less this node's own stalls.
    awake: AwakeClock,
    totals: BTreeMap<AgentId, f64>,
}

impl CoordinatorNode {
    /// A coordinator over `map` for `roster`, with `idleness` and `visited` fresh.
    pub fn new(
        map: Arc<GridMap>,
        roster: Roster,
        idleness: Idleness,
        visited: VisitedMask,
        cfg: CoordinatorConfig,
    ) -> CoordinatorNode {
        let n = map.rows() * map.cols();
        CoordinatorNode {
            importance: vec![0.0; n],
            used: vec![0.0; n],
            last_update: None,
            map,
            roster,
            idleness,
            visited,
            rewards: Rewards::default(),
            cfg,
            positions: BTreeMap::new(),
            last_reset: BTreeMap::new(),
            heard: BTreeMap::new(),
            seen: BTreeMap::new(),
            lost: BTreeSet::new(),
            intake: Intake::new(),
            acted: BTreeMap::new(),
            held: None,
            truth: None,
            events: 0,
            gate: TimeGate::waiting(cfg.horizon_s, cfg.wait_s),
            start: None,
            last_time: None,
            last_publish: None,
            awake: AwakeClock::default(),
            totals: BTreeMap::new(),
        }
    }

    /// Every vehicle's rewards so far, summed.
    pub fn reward_totals(&self) -> &BTreeMap<AgentId, f64> {
        &self.totals
    }

    /// The idleness maps.
    pub fn idleness(&self) -> &Idleness {
        &self.idleness
    }

    /// The visited mask (coverage).
    pub fn visited(&self) -> &VisitedMask {
        &self.visited
    }

    /// The rewards of the last lockstep update.
    pub fn rewards(&self) -> &Rewards {
        &self.rewards
    }

    /// Vehicles no longer counted.
    pub fn lost(&self) -> &BTreeSet<AgentId> {
        &self.lost
    }

    /// Where each counted vehicle last reported.
    pub fn positions(&self) -> impl Iterator<Item = (AgentId, Cell)> + '_ {
        self.positions.iter().map(|(&a, &(_, c))| (a, c))
    }

    /// Forgets everything, for a new episode.
    pub fn reset(&mut self) {
        self.idleness.reset();
        self.visited.clear();
        self.positions.clear();
        self.last_reset.clear();
        self.intake.clear();
        self.acted.clear();
        self.held = None;
        self.events = 0;
        self.gate.reset();
        self.start = None;
        self.last_time = None;
        self.last_publish = None;
        self.last_update = None;
        self.importance.fill(0.0);
        self.used.fill(0.0);
        self.totals.clear();
    }

    /// Picks up maps published before a restart.
    ///
    /// # Errors
    /// When they do not fit the grid.
    pub fn restore(&mut self, asv: &[f32], total: &[f32]) -> Result<(), String> {
        self.idleness.restore(asv, total)
    }

    /// What a lockstep state still waits for, for a log line; empty when nothing.
    pub fn waiting(&self) -> String {
        let Some(w) = self.intake.pending() else {
            return String::new();
        };
        let mut parts: Vec<String> = self
            .intake
            .missing(w)
            .iter()
            .map(|(a, have, want)| format!("{a} data {have}/{want}"))
            .collect();
        if self.held.as_ref().is_none_or(|(s, _)| *s != w.stamp) {
            parts.push("the estimate".to_owned());
        }
        for a in self.acted.get(&w.stamp).into_iter().flatten() {
            if self.positions.get(a).is_none_or(|&(s, _)| s < w.stamp) {
                parts.push(format!("{a}'s pose"));
            }
        }
        format!("state {} waits for {}", w.stamp, parts.join(", "))
    }

    /// Handles one input.
    pub fn handle(&mut self, input: CoordinatorInput<'_>, out: &mut Vec<CoordinatorOutput>) {
        let r = match input {
            CoordinatorInput::Poses(poses) => {
                for p in poses {
                    if let Err(r) = self.pose(p, out) {
                        out.push(CoordinatorOutput::Rejected(r));
                    }
                }
                Ok(())
            }
            CoordinatorInput::Sample(s) => self.sample(s),
            CoordinatorInput::Snapshot(s) => self.snapshot(s, out),
            CoordinatorInput::Tick(w) => {
                self.tick(w);
                self.release(out);
                Ok(())
            }
            CoordinatorInput::Estimate { stamp, mean } => self.estimate(stamp, mean, out),
            CoordinatorInput::Truth(t) => {
                if t.len() == self.importance.len() && t.iter().all(|v| v.is_finite()) {
                    self.truth = Some(t.to_vec());
                    Ok(())
                } else {
                    Err(Reject::new(
                        RejectKind::WrongSize,
                        format!(
                            "ground truth of {} values for {} cells",
                            t.len(),
                            self.importance.len()
                        ),
                    ))
                }
            }
            CoordinatorInput::Claim(c) => {
                if self.roster.contains(c.agent) {
                    self.heard.insert(c.agent, self.awake.now());
                    self.rejoin(c.agent, out);
                    Ok(())
                } else {
                    Err(Reject::new(
                        RejectKind::UnknownAgent,
                        format!("claim of {}, which is not in this fleet", c.agent),
                    ))
                }
            }
            CoordinatorInput::Wall(t) => {
                self.awake.tick(t);
                self.check_liveness(out);
                Ok(())
            }
            CoordinatorInput::Time(now) => {
                self.time(now, out);
                self.release(out);
                Ok(())
            }
        };
        if let Err(r) = r {
            out.push(CoordinatorOutput::Rejected(r));
        }
        if self.cfg.lockstep {
            self.try_update(out);
        }
    }

    fn cell_ok(&self, what: &str, a: AgentId, cell: Cell) -> Result<(), Reject> {
        if !self.map.contains(cell) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("{what} of {a} at {cell} is off the map"),
            ));
        }
        if !self.map.is_water(cell) {
            return Err(Reject::new(
                RejectKind::NotWater,
                format!("{what} of {a} at {cell} is on land"),
            ));
        }
        Ok(())
    }

    /// Takes in the held reports, now that there is a time reference.
    fn release(&mut self, out: &mut Vec<CoordinatorOutput>) {
        for h in self.gate.take_held() {
            let r = match &h {
                Held::Pose(p) => self.pose(p, out),
                Held::Report(Report::Sample(s)) => self.sample(s),
                Held::Report(Report::Snapshot(s)) => self.snapshot(s, out),
            };
            if let Err(r) = r {
                out.push(CoordinatorOutput::Rejected(r));
            }
        }
    }

    fn rejoin(&mut self, a: AgentId, out: &mut Vec<CoordinatorOutput>) {
        if !self.silent(a, self.awake.now()) && self.lost.remove(&a) {
            out.push(CoordinatorOutput::Rejoined(a));
        }
    }

    fn pose(&mut self, p: &VehiclePose, out: &mut Vec<CoordinatorOutput>) -> Result<(), Reject> {
        if !self.roster.contains(p.agent) {
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!("pose of {}, which is not in this fleet", p.agent),
            ));
        }
        self.cell_ok("pose", p.agent, p.cell)?;
        if !self.gate.ready(p.stamp)? {
            return self.gate.hold(Held::Pose(*p));
        }
        if self
            .positions
            .get(&p.agent)
            .is_some_and(|&(s, _)| s > p.stamp)
        {
            return Ok(()); // older than what we have
        }
        self.seen.insert(p.agent, self.awake.now());
        self.rejoin(p.agent, out);
        self.positions.insert(p.agent, (p.stamp, p.cell));
        if !self.cfg.lockstep && p.agent.is_asv() && self.last_reset.get(&p.agent) != Some(&p.cell)
        {
            self.last_reset.insert(p.agent, p.cell);
            let (asvs, drones) = self.cells();
            let reward = self.idleness.asv_arrived(
                &self.map,
                p.cell,
                (&asvs, &drones),
                &self.importance,
                self.cfg.lambda,
            );
            *self.totals.entry(p.agent).or_insert(0.0) += reward;
            out.push(CoordinatorOutput::Reward {
                agent: p.agent,
                stamp: p.stamp,
                reward,
                event_index: self.events,
            });
        }
        Ok(())
    }

    fn sample(&mut self, s: &SampleReport) -> Result<(), Reject> {
        self.roster.check(s.agent, AgentKind::Asv)?;
        s.check(&self.map)?;
        if !self.gate.ready(s.stamp)? {
            return self
                .gate
                .hold_once(Held::Report(Report::Sample(*s)), Held::same);
        }
        self.intake.admit(s.agent, s.sequence, s.stamp)?;
        self.visited.mark_sample(&self.map, s.sample.cell);
        if self.cfg.lockstep {
            self.note_acted(s.stamp, s.agent)?;
        }
        Ok(())
    }

    fn snapshot(
        &mut self,
        s: &SnapshotReport,
        out: &mut Vec<CoordinatorOutput>,
    ) -> Result<(), Reject> {
        self.roster.check(s.agent, AgentKind::Drone)?;
        s.check(&self.map, self.cfg.camera, self.cfg.camera_side)?;
        if !self.gate.ready(s.stamp)? {
            return self
                .gate
                .hold_once(Held::Report(Report::Snapshot(s.clone())), Held::same);
        }
        self.intake.admit(s.agent, s.sequence, s.stamp)?;
        self.visited.mark_snapshot(&self.map, s.patch.centre);
        if self.cfg.lockstep {
            self.note_acted(s.stamp, s.agent)?;
        } else {
            let (asvs, drones) = self.cells();
            let reward =
                self.idleness
                    .drone_photographed(&self.map, s.patch.centre, (&asvs, &drones));
            *self.totals.entry(s.agent).or_insert(0.0) += reward;
            out.push(CoordinatorOutput::Reward {
                agent: s.agent,
                stamp: s.stamp,
                reward,
                event_index: self.events,
            });
        }
        Ok(())
    }

    fn note_acted(&mut self, stamp: Stamp, a: AgentId) -> Result<(), Reject> {
        if self.acted.len() >= MAX_PENDING_STATES && !self.acted.contains_key(&stamp) {
            return Err(Reject::new(
                RejectKind::Overflow,
                format!(
                    "{MAX_PENDING_STATES} states already pending; {a}'s report for {stamp} dropped"
                ),
            ));
        }
        self.acted.entry(stamp).or_default().insert(a);
        Ok(())
    }

    fn tick(&mut self, w: &Watermarks) {
        self.gate.advance(w.stamp);
        self.start.get_or_insert(w.stamp);
        if !self.cfg.lockstep {
            return;
        }
        self.intake.tick(w);
    }

    fn estimate(
        &mut self,
        stamp: Stamp,
        mean: &[f32],
        out: &mut Vec<CoordinatorOutput>,
    ) -> Result<(), Reject> {
        if mean.len() != self.importance.len() {
            return Err(Reject::new(
                RejectKind::WrongSize,
                format!(
                    "estimate of {} values for {} cells",
                    mean.len(),
                    self.importance.len()
                ),
            ));
        }
        // No early exit: this loop runs every state and vectorises; NaN fails both tests.
        let bad = mean
            .iter()
            .fold(false, |b, &v| b | !(0.0..=1.0).contains(&v));
        if bad {
            let v = mean
                .iter()
                .find(|v| !(**v >= 0.0 && **v <= 1.0))
                .copied()
                .unwrap_or(f32::NAN);
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("estimate value {v} is not in [0, 1]"),
            ));
        }
        if !self.cfg.lockstep {
            self.importance.copy_from_slice(mean);
            return Ok(());
        }
        // Lockstep: update at once when the state is complete, else hold a copy.
        if self.ready(stamp) {
            self.update(stamp, mean, out);
        } else if self.intake.pending().is_none_or(|p| stamp >= p.stamp) {
            self.held = Some((stamp, mean.to_vec()));
        }
        Ok(())
    }

    /// Whether lockstep state `stamp` has all it needs but its estimate.
    fn ready(&self, stamp: Stamp) -> bool {
        let Some(w) = self.intake.pending().filter(|w| w.stamp == stamp) else {
            return false;
        };
        if !self.intake.reaches(w) {
            return false;
        }
        self.acted.get(&stamp).into_iter().flatten().all(|a| {
            self.positions.get(a).is_some_and(|&(s, _)| s >= stamp) || self.lost.contains(a)
        })
    }

    fn try_update(&mut self, out: &mut Vec<CoordinatorOutput>) {
        let Some(stamp) = self.held.as_ref().map(|h| h.0) else {
            return;
        };
        if self.ready(stamp) {
            if let Some((s, mean)) = self.held.take() {
                self.update(s, &mean, out);
            }
        }
    }

    /// Every counted vehicle's cell, ASVs and drones, in agent order.
    fn cells(&self) -> (Vec<Cell>, Vec<Cell>) {
        let mut asvs = Vec::new();
        let mut drones = Vec::new();
        for (a, &(_, c)) in &self.positions {
            if self.lost.contains(a) {
                continue;
            }
            match a.kind {
                AgentKind::Asv => asvs.push(c),
                AgentKind::Drone => drones.push(c),
            }
        }
        (asvs, drones)
    }

    /// One lockstep event: the thesis's per-event rule.
    fn update(&mut self, stamp: Stamp, mean: &[f32], out: &mut Vec<CoordinatorOutput>) {
        self.intake.clear_pending();
        self.used.copy_from_slice(mean);
        let acted = self.acted.remove(&stamp).unwrap_or_default();
        self.acted = self.acted.split_off(&stamp);
        let mut asv_ids = Vec::new();
        let mut drone_ids = Vec::new();
        let (mut asvs, mut drones) = (Vec::new(), Vec::new());
        for (&a, &(_, c)) in &self.positions {
            if self.lost.contains(&a) {
                continue;
            }
            match a.kind {
                AgentKind::Asv => {
                    asv_ids.push(a);
                    asvs.push(c);
                }
                AgentKind::Drone => {
                    drone_ids.push(a);
                    drones.push(c);
                }
            }
        }
        let asv_acted: Vec<bool> = asv_ids.iter().map(|a| acted.contains(a)).collect();
        let drone_acted: Vec<bool> = drone_ids.iter().map(|a| acted.contains(a)).collect();
        self.idleness.update(
            &self.map,
            Acted {
                asv_acted: &asv_acted,
                asvs: &asvs,
                drones: &drones,
                drone_acted: &drone_acted,
            },
            mean,
            self.cfg.lambda,
            &mut self.rewards,
        );
        if !acted.is_empty() {
            self.events += 1;
        }
        self.start.get_or_insert(stamp);
        for (ids, rewards) in [
            (&asv_ids, &self.rewards.asv),
            (&drone_ids, &self.rewards.drone),
        ] {
            for (a, r) in ids.iter().zip(rewards) {
                if let Some(reward) = *r {
                    *self.totals.entry(*a).or_insert(0.0) += reward;
                    out.push(CoordinatorOutput::Reward {
                        agent: *a,
                        stamp,
                        reward,
                        event_index: self.events,
                    });
                }
            }
        }
        self.last_update = Some(stamp);
        out.push(CoordinatorOutput::Idleness(stamp));
    }

    fn time(&mut self, now: Stamp, out: &mut Vec<CoordinatorOutput>) {
        self.gate.advance(now);
        self.start.get_or_insert(now);
        if self.cfg.lockstep {
            return;
        }
        if let Some(last) = self.last_time {
            let dt = now.secs_since(last);
            if dt > 0.0 {
                self.idleness.age_by(
                    (self.cfg.rates.asv_per_s * dt) as f32,
                    (self.cfg.rates.total_per_s * dt) as f32,
                );
            }
        }
        if self.last_time.is_none_or(|l| now > l) {
            self.last_time = Some(now);
        }
        let due = self
            .last_publish
            .is_none_or(|l| now.secs_since(l) >= self.cfg.publish_period_s);
        if due {
            self.last_publish = Some(now);
            self.events += 1;
            self.last_update = Some(now);
            out.push(CoordinatorOutput::Idleness(now));
        }
    }

    fn check_liveness(&mut self, out: &mut Vec<CoordinatorOutput>) {
        let now = self.awake.now();
        let gone: Vec<AgentId> = self
            .heard
            .keys()
            .chain(self.seen.keys())
            .copied()
            .filter(|&a| self.silent(a, now))
            .collect();
        for a in gone {
            if self.lost.insert(a) {
                out.push(CoordinatorOutput::Lost(a));
            }
        }
    }

    /// Whether `a` has been silent beyond the timeout at awake time `now`: its claims, or,
    /// free running, its poses. A vehicle rejoins only once neither is, so that a burst of
    /// claims repaired after a partition, ahead of the poses, does not count it in and out
    /// again at every turn.
    fn silent(&self, a: AgentId, now: f64) -> bool {
        let stale =
            |m: &BTreeMap<AgentId, f64>| m.get(&a).is_some_and(|&t| now - t > self.cfg.timeout_s);
        stale(&self.heard) || (!self.cfg.lockstep && stale(&self.seen))
    }

    /// The metrics of the latest update (each [`CoordinatorOutput::Idleness`]), idleness
    /// weighted by the estimate it used: what goes out on `/fleet/metrics` with the maps.
    /// Computed on demand, so a headless run that does not look pays nothing.
    pub fn metrics(&self) -> MetricsReport {
        let stamp = self.last_update.unwrap_or_default();
        let map = &*self.map;
        let importance = if self.cfg.lockstep {
            &self.used
        } else {
            &self.importance
        };
        let (mse, rmse, w_rmse) = match &self.truth {
            Some(t) => {
                let s = score(importance, t, map.water_mask());
                (s.mse, s.rmse, s.w_rmse)
            }
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        let online = |kind: AgentKind| {
            self.positions
                .keys()
                .filter(|a| a.kind == kind && !self.lost.contains(a))
                .count() as u32
        };
        MetricsReport {
            stamp,
            event_index: self.events,
            sim_time_s: self.start.map_or(0.0, |s| stamp.secs_since(s)),
            coverage: self.visited.coverage(map),
            mean_asv_idleness: self.idleness.mean(self.idleness.asv()),
            mean_total_idleness: self.idleness.mean(self.idleness.total()),
            weighted_idleness: self.idleness.weighted(self.idleness.total(), importance),
            estimate_mse: mse,
            estimate_rmse: rmse,
            estimate_w_rmse: w_rmse,
            asvs_online: online(AgentKind::Asv),
            drones_online: online(AgentKind::Drone),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::CoordinatorParams;
    use hetpatrol_grid::{Enu, Patch, Sample};

    fn map() -> Arc<GridMap> {
        Arc::new(GridMap::from_text(&"1 1 1 1 1 1\n".repeat(6)).unwrap())
    }

    fn params() -> CoordinatorParams {
        CoordinatorParams {
            influence_side: 3,
            influence_radius: 1.0,
            forgetting_factor: 0.1,
            ..CoordinatorParams::default()
        }
    }

    fn node(lockstep: bool) -> CoordinatorNode {
        let map = map();
        let p = params();
        CoordinatorNode::new(
            map.clone(),
            Roster::simulated(2, 1),
            p.idleness(&map).unwrap(),
            VisitedMask::new(&map, None),
            CoordinatorConfig {
                lockstep,
                lambda: 1.0,
                timeout_s: 5.0,
                rates: IdlenessRates {
                    asv_per_s: 0.01,
                    total_per_s: 0.02,
                    events_per_s: 2.0,
                },
                publish_period_s: 1.0,
                horizon_s: 1000.0,
                wait_s: hetpatrol_protocol::data_wait_s(lockstep, 1.0),
                camera: NoiseKind::NoNoise,
                camera_side: 3,
            },
        )
    }

    fn pose(a: AgentId, t: f64, r: i32, c: i32) -> VehiclePose {
        VehiclePose {
            agent: a,
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(r, c),
            position: Enu::new(0.0, 0.0),
            yaw: 0.0,
        }
    }

    fn sample(a: u32, seq: u32, t: f64, r: i32, c: i32) -> SampleReport {
        SampleReport {
            agent: AgentId::asv(a),
            stamp: Stamp::from_secs_f64(t),
            sequence: seq,
            sample: Sample {
                cell: Cell::new(r, c),
                value: 0.5,
            },
        }
    }

    #[test]
    fn a_lockstep_state_is_the_thesis_rule_whatever_the_arrival_order() {
        let (a0, a1, d0) = (AgentId::asv(0), AgentId::asv(1), AgentId::drone(0));
        let t = Stamp::from_secs_f64(10.0);
        let initial = Watermarks {
            stamp: Stamp::ZERO,
            next: vec![(a0, 0), (a1, 0), (d0, 0)],
        };
        let tick = Watermarks {
            stamp: t,
            next: vec![(a0, 2), (a1, 1), (d0, 0)],
        };
        let estimate = vec![0.5f32; 36];
        let starts = [
            pose(a0, 0.0, 1, 1),
            pose(a1, 0.0, 4, 1),
            pose(d0, 0.0, 4, 4),
        ];
        let moved = [pose(a0, 10.0, 1, 3), pose(a1, 10.0, 4, 1)];
        let samples = [
            sample(0, 0, 10.0, 1, 2),
            sample(0, 1, 10.0, 1, 3),
            sample(1, 0, 10.0, 4, 1),
        ];
        // The reference: the thesis rule applied by hand with the Idleness core.
        let m = map();
        let mut reference = params().idleness(&m).unwrap();
        let mut rewards = Rewards::default();
        reference.update(
            &m,
            Acted {
                asv_acted: &[true, true],
                asvs: &[Cell::new(1, 3), Cell::new(4, 1)],
                drones: &[Cell::new(4, 4)],
                drone_acted: &[false],
            },
            &estimate,
            1.0,
            &mut rewards,
        );
        for order in [[0, 1, 2, 3, 4], [4, 3, 2, 1, 0], [1, 4, 0, 2, 3]] {
            let mut n = node(true);
            let mut out = Vec::new();
            n.handle(CoordinatorInput::Poses(&starts), &mut out);
            n.handle(CoordinatorInput::Tick(&initial), &mut out);
            n.handle(
                CoordinatorInput::Estimate {
                    stamp: Stamp::ZERO,
                    mean: &estimate,
                },
                &mut out,
            );
            assert!(
                matches!(&out[..], [CoordinatorOutput::Idleness(s)] if *s == Stamp::ZERO),
                "{out:?}"
            );
            out.clear();
            for k in order {
                match k {
                    0 => n.handle(CoordinatorInput::Poses(&moved), &mut out),
                    1 => n.handle(CoordinatorInput::Tick(&tick), &mut out),
                    2 => n.handle(
                        CoordinatorInput::Estimate {
                            stamp: t,
                            mean: &estimate,
                        },
                        &mut out,
                    ),
                    3 => {
                        for s in &samples[..2] {
                            n.handle(CoordinatorInput::Sample(s), &mut out);
                        }
                    }
                    _ => n.handle(CoordinatorInput::Sample(&samples[2]), &mut out),
                }
            }
            assert_eq!(n.idleness().asv(), reference.asv(), "order {order:?}");
            assert_eq!(n.idleness().total(), reference.total());
            assert_eq!(n.rewards(), &rewards);
            let paid: Vec<(AgentId, f64)> = out
                .iter()
                .filter_map(|o| match o {
                    CoordinatorOutput::Reward { agent, reward, .. } => Some((*agent, *reward)),
                    _ => None,
                })
                .collect();
            assert_eq!(
                paid,
                vec![(a0, rewards.asv[0].unwrap()), (a1, rewards.asv[1].unwrap())]
            );
            let m = n.metrics();
            assert_eq!(m.stamp, t);
            assert_eq!(m.event_index, 1);
            assert!((m.coverage - 3.0 / 36.0).abs() < 1e-9);
            assert!(m.estimate_mse.is_nan(), "no truth known");
            assert_eq!((m.asvs_online, m.drones_online), (2, 1));
        }
    }

    #[test]
    fn free_running_ages_per_second_and_pays_on_arrival() {
        let mut n = node(false);
        let mut out = Vec::new();
        let a0 = AgentId::asv(0);
        n.handle(CoordinatorInput::Time(Stamp::ZERO), &mut out);
        assert!(matches!(out[0], CoordinatorOutput::Idleness(_)));
        n.handle(CoordinatorInput::Poses(&[pose(a0, 0.0, 2, 2)]), &mut out);
        // All 5 disk cells at 1: reward 5 · (0 + λ) / 1, then reset.
        assert!(out.iter().any(|o| matches!(o, CoordinatorOutput::Reward { agent, reward, .. } if *agent == a0 && (*reward - 5.0).abs() < 1e-9)));
        assert_eq!(n.idleness().asv()[2 * 6 + 2], 0.0);
        out.clear();
        // Ten seconds later the disk has aged by 10 · 0.01 and 10 · 0.02.
        n.handle(CoordinatorInput::Time(Stamp::from_secs_f64(10.0)), &mut out);
        assert!((n.idleness().asv()[2 * 6 + 2] - 0.1).abs() < 1e-6);
        assert!((n.idleness().total()[2 * 6 + 2] - 0.2).abs() < 1e-6);
        // The same cell again pays nothing new; a drone photo resets its square in total.
        n.handle(CoordinatorInput::Poses(&[pose(a0, 10.0, 2, 2)]), &mut out);
        assert!(!out
            .iter()
            .any(|o| matches!(o, CoordinatorOutput::Reward { .. })));
        let snap = SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::from_secs_f64(10.0),
            sequence: 0,
            filter: NoiseKind::NoNoise,
            patch: Patch {
                centre: Cell::new(4, 4),
                side: 3,
                values: vec![0.5; 9],
                valid: vec![true; 9],
            },
        };
        n.handle(CoordinatorInput::Snapshot(&snap), &mut out);
        assert!(out.iter().any(
            |o| matches!(o, CoordinatorOutput::Reward { agent, .. } if *agent == AgentId::drone(0))
        ));
        assert_eq!(n.idleness().total()[4 * 6 + 4], 0.0);
        assert!(
            n.idleness().asv()[4 * 6 + 4] > 0.9,
            "drones do not reset ASV idleness"
        );
    }

    #[test]
    fn a_lost_vehicle_rejoins_once_its_claims_and_poses_both_come_again() {
        // Free running, asv_1 is lost when both its claims and its poses stop. After a
        // partition its claims come back first: it stays lost, and is not counted in and out
        // again at every turn, until its poses come too.
        let mut n = node(false);
        let mut out = Vec::new();
        let a1 = AgentId::asv(1);
        let claim = |t: f64| Claim {
            agent: a1,
            stamp: Stamp::from_secs_f64(t),
            cell: Cell::new(3, 3),
            score: 0.0,
        };
        n.handle(CoordinatorInput::Time(Stamp::ZERO), &mut out);
        n.handle(CoordinatorInput::Wall(1.0), &mut out);
        n.handle(CoordinatorInput::Poses(&[pose(a1, 1.0, 3, 3)]), &mut out);
        n.handle(CoordinatorInput::Claim(&claim(1.0)), &mut out);
        for k in 1..=60 {
            n.handle(CoordinatorInput::Wall(1.0 + 0.1 * f64::from(k)), &mut out);
        }
        assert_eq!(
            out.iter()
                .filter(|o| **o == CoordinatorOutput::Lost(a1))
                .count(),
            1
        );
        out.clear();
        // Claims alone, one a turn for 2 s: still lost, no flapping.
        for k in 1..=20 {
            let t = 7.0 + 0.1 * f64::from(k);
            n.handle(CoordinatorInput::Claim(&claim(t)), &mut out);
            n.handle(CoordinatorInput::Wall(t), &mut out);
        }
        assert!(n.lost().contains(&a1));
        assert!(
            out.iter().all(|o| !matches!(
                o,
                CoordinatorOutput::Lost(_) | CoordinatorOutput::Rejoined(_)
            )),
            "{out:?}"
        );
        // Its pose: back.
        n.handle(CoordinatorInput::Poses(&[pose(a1, 9.0, 3, 4)]), &mut out);
        assert!(out.contains(&CoordinatorOutput::Rejoined(a1)));
        assert!(!n.lost().contains(&a1));
    }

    #[test]
    fn silent_vehicles_are_dropped_and_rejoin() {
        let mut n = node(false);
        let mut out = Vec::new();
        let a1 = AgentId::asv(1);
        n.handle(CoordinatorInput::Time(Stamp::ZERO), &mut out);
        n.handle(CoordinatorInput::Wall(1.0), &mut out);
        n.handle(CoordinatorInput::Poses(&[pose(a1, 1.0, 3, 3)]), &mut out);
        // The coordinator's own process frozen for 20 s is not 20 s of a vehicle's silence
        // (one second of it counts).
        n.handle(CoordinatorInput::Wall(21.0), &mut out);
        assert!(!out.contains(&CoordinatorOutput::Lost(a1)));
        // The wall as a running loop gives it, a tenth of a second at a time.
        let walk = |n: &mut CoordinatorNode, from: f64, to: f64, out: &mut Vec<_>| {
            for k in 1..=((to - from) * 10.0).round() as usize {
                n.handle(CoordinatorInput::Wall(from + 0.1 * k as f64), out);
            }
        };
        walk(&mut n, 21.0, 24.5, &mut out);
        assert!(
            !out.contains(&CoordinatorOutput::Lost(a1)),
            "4.5 s of silence"
        );
        walk(&mut n, 24.5, 25.5, &mut out);
        assert!(
            out.contains(&CoordinatorOutput::Lost(a1)),
            "5.5 s of silence"
        );
        assert!(n.lost().contains(&a1));
        n.handle(CoordinatorInput::Poses(&[pose(a1, 7.0, 3, 4)]), &mut out);
        assert!(out.contains(&CoordinatorOutput::Rejoined(a1)));
        // Bad reports change nothing.
        out.clear();
        n.handle(
            CoordinatorInput::Poses(&[pose(AgentId::asv(9), 7.0, 1, 1)]),
            &mut out,
        );
        n.handle(CoordinatorInput::Poses(&[pose(a1, 7.0, 30, 1)]), &mut out);
        n.handle(
            CoordinatorInput::Estimate {
                stamp: Stamp::ZERO,
                mean: &[f32::NAN; 36],
            },
            &mut out,
        );
        n.handle(
            CoordinatorInput::Estimate {
                stamp: Stamp::ZERO,
                mean: &[0.5; 3],
            },
            &mut out,
        );
        let kinds: Vec<RejectKind> = out
            .iter()
            .filter_map(|o| match o {
                CoordinatorOutput::Rejected(r) => Some(r.kind),
                _ => None,
            })
            .collect();
        assert_eq!(
            kinds,
            vec![
                RejectKind::UnknownAgent,
                RejectKind::OffMap,
                RejectKind::OutOfRange,
                RejectKind::WrongSize
            ]
        );
    }

    /// A well-formed input the coordinator must refuse, for the fuzzing below.
    #[derive(Clone, Copy, Debug)]
    enum Bad {
        /// A pose of a vehicle the fleet does not have.
        StrangerPose,
        /// A pose off the map.
        PoseOffMap,
        /// A sample of a vehicle the fleet does not have.
        StrangerSample,
        /// A sample off the map.
        SampleOffMap,
        /// A sample stamped beyond the horizon of the newest time.
        FutureSample,
        /// The previous sample, delivered again.
        Replay,
        /// A claim of a vehicle the fleet does not have.
        StrangerClaim,
    }

    fn bad() -> impl proptest::strategy::Strategy<Value = Bad> {
        use proptest::prelude::*;
        prop_oneof![
            Just(Bad::StrangerPose),
            Just(Bad::PoseOffMap),
            Just(Bad::StrangerSample),
            Just(Bad::SampleOffMap),
            Just(Bad::FutureSample),
            Just(Bad::Replay),
            Just(Bad::StrangerClaim),
        ]
    }

    /// The refusals among `out`.
    fn refusals(out: &[CoordinatorOutput]) -> Vec<RejectKind> {
        out.iter()
            .filter_map(|o| match o {
                CoordinatorOutput::Rejected(r) => Some(r.kind),
                _ => None,
            })
            .collect()
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// A free-running coordinator fed a clean stream of poses and samples, and the same
        /// stream with bad inputs mixed in: each bad input refused, for its own reason, and
        /// the idleness maps, the visited mask and the metrics bit-identical to the clean
        /// run's.
        #[test]
        fn bad_input_leaves_the_idleness_maps_identical(
            clean in proptest::collection::vec(0usize..36, 1..30),
            noise in proptest::collection::vec((bad(), 0usize..30), 0..30),
        ) {
            let a0 = AgentId::asv(0);
            let feed = |n: &mut CoordinatorNode, i: usize, cell: usize, out: &mut Vec<_>| {
                let t = 1.0 + i as f64;
                let (r, c) = ((cell / 6) as i32, (cell % 6) as i32);
                n.handle(CoordinatorInput::Poses(&[pose(a0, t, r, c)]), out);
                n.handle(CoordinatorInput::Sample(&sample(0, i as u32, t, r, c)), out);
                n.handle(CoordinatorInput::Time(Stamp::from_secs_f64(t)), out);
            };
            let mut out = Vec::new();
            let mut reference = node(false);
            for (i, &cell) in clean.iter().enumerate() {
                feed(&mut reference, i, cell, &mut out);
            }
            proptest::prop_assert_eq!(refusals(&out), vec![]);

            let mut fuzzed = node(false);
            // Every refusal the bad inputs must get. One that comes before any time reference
            // is held, and refused when the time comes: compare the whole run's refusals.
            let mut want = Vec::new();
            let mut got = Vec::new();
            for (i, &cell) in clean.iter().enumerate() {
                for (k, &(b, _)) in noise.iter().enumerate().filter(|(_, n)| n.1 % clean.len() == i) {
                    let t = 1.0 + i as f64;
                    want.push(match b {
                        Bad::StrangerPose => {
                            fuzzed.handle(CoordinatorInput::Poses(&[pose(AgentId::asv(7), t, 1, 1)]), &mut got);
                            RejectKind::UnknownAgent
                        }
                        Bad::PoseOffMap => {
                            fuzzed.handle(CoordinatorInput::Poses(&[pose(a0, t, 9, 2)]), &mut got);
                            RejectKind::OffMap
                        }
                        Bad::StrangerSample => {
                            fuzzed.handle(CoordinatorInput::Sample(&sample(5, 0, t, 1, 1)), &mut got);
                            RejectKind::UnknownAgent
                        }
                        Bad::SampleOffMap => {
                            fuzzed.handle(CoordinatorInput::Sample(&sample(0, 9_999, t, -1, 2)), &mut got);
                            RejectKind::OffMap
                        }
                        Bad::FutureSample => {
                            // Each its own message: one sent twice before any time is known
                            // is a repeat (`TimeGate::hold_once`), not a second future one.
                            let seq = 9_000 + k as u32;
                            fuzzed.handle(CoordinatorInput::Sample(&sample(0, seq, t + 1e5, 1, 1)), &mut got);
                            RejectKind::Future
                        }
                        Bad::Replay if i > 0 => {
                            let c = clean[i - 1];
                            let again = sample(0, (i - 1) as u32, t - 1.0, (c / 6) as i32, (c % 6) as i32);
                            fuzzed.handle(CoordinatorInput::Sample(&again), &mut got);
                            RejectKind::Duplicate
                        }
                        Bad::Replay => continue,
                        Bad::StrangerClaim => {
                            let claim = Claim {
                                agent: AgentId::drone(4),
                                stamp: Stamp::from_secs_f64(t),
                                cell: Cell::new(1, 1),
                                score: 0.0,
                            };
                            fuzzed.handle(CoordinatorInput::Claim(&claim), &mut got);
                            RejectKind::UnknownAgent
                        }
                    });
                }
                feed(&mut fuzzed, i, cell, &mut got);
            }
            let sorted = |mut v: Vec<RejectKind>| {
                v.sort_by_key(|k| format!("{k:?}"));
                v
            };
            proptest::prop_assert_eq!(sorted(refusals(&got)), sorted(want));
            proptest::prop_assert_eq!(fuzzed.idleness().asv(), reference.idleness().asv());
            proptest::prop_assert_eq!(fuzzed.idleness().total(), reference.idleness().total());
            proptest::prop_assert_eq!(fuzzed.visited().as_slice(), reference.visited().as_slice());
            // Bit for bit: the estimate errors are NaN without a ground truth, so compare the
            // metrics' debug text rather than with NaN != NaN.
            proptest::prop_assert_eq!(
                format!("{:?}", fuzzed.metrics()),
                format!("{:?}", reference.metrics())
            );
        }
    }
}
