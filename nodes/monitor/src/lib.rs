//! The monitor node's core: what a person watching the fleet wants to see, collected from the
//! fleet's own topics.
//!
//! # Brief overview
//!
//! * [`Trails`] — every vehicle's path, cell by cell, from its poses: the one decoder of
//!   trails, for the live monitor and the headless renders alike.
//! * [`MonitorNode`] — metrics over time, the latest estimate, idleness maps and ground
//!   truth, the trails, every vehicle's latest pose and goal, and a progress line about once
//!   a second; [`csv`] turns the metrics into the run's CSV.
//! * [`markers`] — the fleet for rviz2: a `MarkerArray` and a `nav_msgs/Path` per vehicle.
//! * [`liveness`] — which nodes are alive, from their statuses on `/diagnostics`: a node
//!   silent for three seconds is reported lost.
//!
//! | direction | topic | what |
//! |---|---|---|
//! | in | `/fleet/metrics` | the coordinator's metrics |
//! | in | `/importance_estimate`, `/idleness/asv`, `/idleness/total`, `/world/ground_truth` | the latest maps |
//! | in | `/tf` | every vehicle's pose: the trails |
//! | in | `/<vehicle>/goal` | each planner's goal |
//! | in | `/diagnostics` | every node's status: their liveness |
//! | out | `/fleet/markers` | `visualization_msgs/MarkerArray`, about once a second and at the end |
//! | out | `/<vehicle>/path` | `nav_msgs/Path`, the same |
//!
//! ```
//! use hetpatrol_grid::{Cell, Enu};
//! use hetpatrol_monitor::Trails;
//! use hetpatrol_protocol::{AgentId, Stamp, VehiclePose};
//! let mut t = Trails::default();
//! let at = |c| VehiclePose { agent: AgentId::asv(0), stamp: Stamp::ZERO, cell: c, position: Enu::new(0.0, 0.0), yaw: 0.0 };
//! t.record(&[at(Cell::new(1, 1)), at(Cell::new(1, 1)), at(Cell::new(1, 3))]);
//! assert_eq!(t.of(AgentId::asv(0)), &[Cell::new(1, 1), Cell::new(1, 3)]);
//! ```
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod liveness;
pub mod markers;
#[cfg(feature = "ros")]
pub mod ros;

use std::collections::BTreeMap;
use std::sync::Arc;

use hetpatrol_coordinator::MetricsReport;
use hetpatrol_grid::{Cell, Enu, GridMap};
use hetpatrol_protocol::{AgentId, AgentKind, AwakeClock, Reject, RejectKind, Roster, VehiclePose};

/// Cells kept of each vehicle's trail: the newest, so that a mission of any length shows (and
/// sends in its `nav_msgs/Path`) a bounded trail.
pub const TRAIL_KEPT: usize = 5_000;

/// Metrics reports the monitor keeps: beyond this many, every other one is dropped and half
/// as many are kept from then on, so any mission keeps an evenly spaced series of at most
/// this many, and always the newest. (`--record` keeps every one.)
pub const METRICS_KEPT: usize = 20_000;

/// Every vehicle's path: the cells of its successive poses, repeats dropped; the newest
/// [`TRAIL_KEPT`] (to twice that) of each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trails {
    paths: BTreeMap<AgentId, Vec<Cell>>,
}

impl Trails {
    /// Adds poses.
    pub fn record(&mut self, poses: &[VehiclePose]) {
        for p in poses {
            let path = self.paths.entry(p.agent).or_default();
            if path.last() != Some(&p.cell) {
                path.push(p.cell);
                if path.len() >= 2 * TRAIL_KEPT {
                    path.drain(..TRAIL_KEPT);
                }
            }
        }
    }

    /// The path of one vehicle.
    pub fn of(&self, a: AgentId) -> &[Cell] {
        self.paths.get(&a).map_or(&[], Vec::as_slice)
    }

    /// The paths of every vehicle of `kind`, by index (empty for vehicles never seen).
    pub fn of_kind(&self, kind: AgentKind) -> Vec<Vec<Cell>> {
        let n = self
            .paths
            .keys()
            .filter(|a| a.kind == kind)
            .map(|a| a.index + 1)
            .max()
            .unwrap_or(0);
        (0..n)
            .map(|k| {
                let a = AgentId { kind, index: k };
                self.of(a).to_vec()
            })
            .collect()
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.paths.clear();
    }
}

/// What the monitor takes in.
#[derive(Clone, Copy, Debug)]
pub enum MonitorInput<'a> {
    /// The coordinator's metrics.
    Metrics(&'a MetricsReport),
    /// The latest estimate.
    Estimate(&'a [f32]),
    /// The latest ASV idleness.
    AsvIdleness(&'a [f32]),
    /// The latest total idleness.
    TotalIdleness(&'a [f32]),
    /// The ground truth (simulation).
    Truth(&'a [f32]),
    /// Vehicle poses.
    Poses(&'a [VehiclePose]),
    /// A planner's goal, in `map`.
    Goal(AgentId, hetpatrol_grid::Enu),
    /// A node's status came (its fully qualified name).
    Status(&'a str),
    /// The wall clock, seconds since start.
    Wall(f64),
}

/// What the monitor's handler gives back.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorOutput {
    /// A progress line (about once a second, on new metrics).
    Progress(String),
    /// A refused input: nothing of it was kept.
    Rejected(Reject),
}

/// The fleet a monitor watches: what it checks inputs against.
#[derive(Clone, Debug)]
struct Fleet {
    map: Arc<GridMap>,
    roster: Roster,
}

/// The monitor's handler.
///
/// Everything it keeps is shown to a person and sent to rviz2, so every input is checked
/// first: values finite, maps of the map's size, vehicles of the fleet and on the map
/// ([`MonitorNode::watch`] says which fleet; until then only finiteness is checked).
#[derive(Clone, Debug, Default)]
pub struct MonitorNode {
    /// The fleet, once known.
    fleet: Option<Fleet>,
    /// The metrics reports, in arrival order: every one up to [`METRICS_KEPT`], then evenly
    /// thinned, the newest always last.
    pub metrics: Vec<MetricsReport>,
    /// Metrics reports received.
    received: u64,
    /// Of the reports received, every `stride`-th is kept (the first included).
    stride: u64,
    /// The last kept report is the newest, not one on the stride.
    newest_extra: bool,
    /// The latest estimate.
    pub estimate: Option<Vec<f32>>,
    /// The latest ASV idleness.
    pub asv_idleness: Option<Vec<f32>>,
    /// The latest total idleness.
    pub total_idleness: Option<Vec<f32>>,
    /// The latest ground truth.
    pub truth: Option<Vec<f32>>,
    /// The vehicles' paths.
    pub trails: Trails,
    /// Each vehicle's latest pose.
    pub poses: BTreeMap<AgentId, VehiclePose>,
    /// Each vehicle's latest goal, in `map`.
    pub goals: BTreeMap<AgentId, hetpatrol_grid::Enu>,
    /// Which nodes are alive.
    pub liveness: liveness::Liveness,
    /// Liveness changes not yet taken ([`MonitorNode::take_changes`]).
    changes: Vec<liveness::Change>,
    wall: f64,
    /// What silence is judged by: the wall less this node's own stalls.
    awake: AwakeClock,
    last_print: f64,
}

impl MonitorNode {
    /// A monitor of the fleet `roster` on `map`.
    pub fn for_fleet(map: Arc<GridMap>, roster: Roster) -> MonitorNode {
        let mut n = MonitorNode::default();
        n.watch(map, roster);
        n
    }

    /// From now on, checks inputs against this fleet (a shared monitor made before its
    /// node had read the fleet's parameters).
    pub fn watch(&mut self, map: Arc<GridMap>, roster: Roster) {
        self.fleet = Some(Fleet { map, roster });
    }

    /// Handles one input: a progress line when one is due, a refusal for a bad input.
    pub fn handle(&mut self, input: MonitorInput<'_>, out: &mut Vec<MonitorOutput>) {
        let mut refuse = |r: Reject| out.push(MonitorOutput::Rejected(r));
        match input {
            MonitorInput::Metrics(m) => {
                if let Err(r) = self.check_metrics(m) {
                    return refuse(r);
                }
                self.keep(*m);
                if self.wall - self.last_print >= 1.0 || self.metrics.len() == 1 {
                    self.last_print = self.wall;
                    out.push(MonitorOutput::Progress(progress(m)));
                }
            }
            MonitorInput::Estimate(f) => match self.check_field(f, "the estimate") {
                Ok(()) => self.estimate = Some(f.to_vec()),
                Err(r) => refuse(r),
            },
            MonitorInput::AsvIdleness(f) => match self.check_field(f, "the ASV idleness") {
                Ok(()) => self.asv_idleness = Some(f.to_vec()),
                Err(r) => refuse(r),
            },
            MonitorInput::TotalIdleness(f) => match self.check_field(f, "the total idleness") {
                Ok(()) => self.total_idleness = Some(f.to_vec()),
                Err(r) => refuse(r),
            },
            MonitorInput::Truth(f) => match self.check_field(f, "the ground truth") {
                Ok(()) => self.truth = Some(f.to_vec()),
                Err(r) => refuse(r),
            },
            MonitorInput::Poses(p) => {
                let good: Vec<VehiclePose> = p
                    .iter()
                    .filter(|q| match self.check_pose(q) {
                        Ok(()) => true,
                        Err(r) => {
                            refuse(r);
                            false
                        }
                    })
                    .copied()
                    .collect();
                self.trails.record(&good);
                for q in good {
                    if self.poses.get(&q.agent).is_none_or(|o| o.stamp <= q.stamp) {
                        self.poses.insert(q.agent, q);
                    }
                }
            }
            MonitorInput::Goal(a, g) => match self.check_goal(a, g) {
                Ok(()) => {
                    self.goals.insert(a, g);
                }
                Err(r) => refuse(r),
            },
            MonitorInput::Wall(t) => {
                self.wall = self.wall.max(t);
                self.liveness.check(self.awake.tick(t), &mut self.changes);
            }
            MonitorInput::Status(node) => {
                self.liveness
                    .heard(node, self.awake.now(), &mut self.changes)
            }
        }
    }

    /// Metrics a coordinator can report: finite times and idleness, fractions in [0, 1],
    /// errors NaN (no truth) or finite and ≥ 0, no more vehicles online than the fleet has.
    fn check_metrics(&self, m: &MetricsReport) -> Result<(), Reject> {
        let finite = [
            ("sim_time", m.sim_time_s),
            ("mean_asv_idleness", m.mean_asv_idleness),
            ("mean_total_idleness", m.mean_total_idleness),
            ("weighted_idleness", m.weighted_idleness),
            ("coverage", m.coverage),
        ];
        if let Some((name, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("metrics: {name} is {v}"),
            ));
        }
        let fractions = [
            ("coverage", m.coverage),
            ("mean_asv_idleness", m.mean_asv_idleness),
            ("mean_total_idleness", m.mean_total_idleness),
        ];
        if let Some((name, v)) = fractions.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("metrics: {name} is {v}, outside [0, 1]"),
            ));
        }
        let errors = [
            ("weighted_idleness", m.weighted_idleness),
            ("estimate_mse", m.estimate_mse),
            ("estimate_rmse", m.estimate_rmse),
            ("estimate_w_rmse", m.estimate_w_rmse),
        ];
        if let Some((name, v)) = errors
            .iter()
            .find(|(_, v)| !(v.is_nan() || (v.is_finite() && *v >= 0.0)))
        {
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("metrics: {name} is {v}: it must be finite and ≥ 0"),
            ));
        }
        if let Some(f) = &self.fleet {
            if m.asvs_online > f.roster.asvs || m.drones_online > f.roster.drones {
                return Err(Reject::new(
                    RejectKind::OutOfRange,
                    format!(
                        "metrics: {}+{} vehicles online in a fleet of {}+{}",
                        m.asvs_online, m.drones_online, f.roster.asvs, f.roster.drones
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A map of the map's size, every value finite.
    fn check_field(&self, field: &[f32], what: &str) -> Result<(), Reject> {
        if let Some(f) = &self.fleet {
            if field.len() != f.map.rows() * f.map.cols() {
                return Err(Reject::new(
                    RejectKind::WrongSize,
                    format!(
                        "{what} has {} cells, the map {}",
                        field.len(),
                        f.map.rows() * f.map.cols()
                    ),
                ));
            }
        }
        if let Some(v) = field.iter().find(|v| !v.is_finite()) {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("{what} holds {v}"),
            ));
        }
        Ok(())
    }

    fn check_pose(&self, p: &VehiclePose) -> Result<(), Reject> {
        match &self.fleet {
            Some(f) => p.check(&f.roster, &f.map),
            None if ![p.position.x, p.position.y, p.yaw]
                .iter()
                .all(|v| v.is_finite()) =>
            {
                Err(Reject::new(
                    RejectKind::NonFinite,
                    format!("pose of {} is not finite", p.agent),
                ))
            }
            None => Ok(()),
        }
    }

    fn check_goal(&self, a: AgentId, g: Enu) -> Result<(), Reject> {
        if let Some(f) = self.fleet.as_ref().filter(|f| !f.roster.contains(a)) {
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!(
                    "goal of {a}, not one of the fleet's {}+{} vehicles",
                    f.roster.asvs, f.roster.drones
                ),
            ));
        }
        if !(g.x.is_finite() && g.y.is_finite()) {
            return Err(Reject::new(
                RejectKind::NonFinite,
                format!("goal of {a} is not finite"),
            ));
        }
        Ok(())
    }

    /// Metrics reports received so far (more than [`MonitorNode::metrics`] holds on a long
    /// mission).
    pub fn received(&self) -> u64 {
        self.received
    }

    fn keep(&mut self, m: MetricsReport) {
        let k = self.received;
        self.received += 1;
        let stride = self.stride.max(1);
        if self.newest_extra {
            self.metrics.pop();
        }
        self.metrics.push(m);
        self.newest_extra = k % stride != 0;
        if self.metrics.len() - usize::from(self.newest_extra) > METRICS_KEPT {
            // The kept reports sit at multiples of the stride; every other one of them sits
            // at a multiple of twice the stride. The newest (on the old stride) goes back on
            // top, as the newest.
            self.metrics.pop();
            let mut i = 0usize;
            self.metrics.retain(|_| {
                i += 1;
                i % 2 == 1
            });
            self.stride = 2 * stride;
            self.metrics.push(m);
            self.newest_extra = k % self.stride != 0;
        }
    }

    /// The liveness changes since the last call.
    pub fn take_changes(&mut self) -> Vec<liveness::Change> {
        std::mem::take(&mut self.changes)
    }

    /// The latest metrics.
    pub fn last(&self) -> Option<&MetricsReport> {
        self.metrics.last()
    }
}

/// One progress line.
pub fn progress(m: &MetricsReport) -> String {
    let err = if m.estimate_rmse.is_nan() {
        String::new()
    } else {
        format!("  estimate RMSE {:.4}", m.estimate_rmse)
    };
    format!(
        "t = {:9.1} s  events {:5}  vehicles {}+{}  coverage {:5.1}%  total idleness {:.3}{err}",
        m.sim_time_s,
        m.event_index,
        m.asvs_online,
        m.drones_online,
        100.0 * m.coverage,
        m.mean_total_idleness
    )
}

/// The metrics as CSV text, one row per report. `stamp_s` is the report's stamp: sim seconds,
/// or with wall time the Unix time, the same for every node of the fleet (`sim_time_s` counts
/// from the coordinator's start and restarts with it).
pub fn csv(rows: &[MetricsReport]) -> String {
    let mut s = String::from(
        "stamp_s,event_index,sim_time_s,coverage,mean_asv_idleness,mean_total_idleness,weighted_idleness,estimate_mse,estimate_rmse,estimate_w_rmse,asvs_online,drones_online\n",
    );
    for m in rows {
        s.push_str(&format!(
            "{:.3},{},{},{},{},{},{},{},{},{},{},{}\n",
            m.stamp.as_secs_f64(),
            m.event_index,
            m.sim_time_s,
            m.coverage,
            m.mean_asv_idleness,
            m.mean_total_idleness,
            m.weighted_idleness,
            m.estimate_mse,
            m.estimate_rmse,
            m.estimate_w_rmse,
            m.asvs_online,
            m.drones_online
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use hetpatrol_grid::Enu;
    use hetpatrol_protocol::Stamp;

    use super::*;

    fn pose(agent: AgentId, r: i32, c: i32) -> VehiclePose {
        VehiclePose {
            agent,
            stamp: Stamp::ZERO,
            cell: Cell::new(r, c),
            position: Enu { x: 0.0, y: 0.0 },
            yaw: 0.0,
        }
    }

    #[test]
    fn trails_keep_each_move_once_and_index_by_vehicle() {
        let mut t = Trails::default();
        let (a0, d1) = (AgentId::asv(0), AgentId::drone(1));
        t.record(&[pose(a0, 1, 1), pose(d1, 5, 5)]);
        t.record(&[pose(a0, 1, 1)]);
        t.record(&[pose(a0, 1, 2), pose(d1, 2, 2)]);
        assert_eq!(t.of(a0), [Cell::new(1, 1), Cell::new(1, 2)]);
        // drone_0 was never seen: an empty trail in its place.
        assert_eq!(
            t.of_kind(AgentKind::Drone),
            vec![vec![], vec![Cell::new(5, 5), Cell::new(2, 2)]]
        );
    }

    #[test]
    fn metrics_become_csv_rows_and_progress_lines_once_a_second() {
        let m = MetricsReport {
            stamp: Stamp::from_secs_f64(204.0),
            event_index: 2,
            sim_time_s: 204.0,
            coverage: 0.25,
            mean_asv_idleness: 0.5,
            mean_total_idleness: 0.75,
            weighted_idleness: 0.125,
            estimate_mse: 0.0625,
            estimate_rmse: 0.25,
            estimate_w_rmse: 0.5,
            asvs_online: 4,
            drones_online: 1,
        };
        let mut n = MonitorNode::default();
        let mut line_of = |input| {
            let mut out = Vec::new();
            n.handle(input, &mut out);
            match &out[..] {
                [] => None,
                [MonitorOutput::Progress(l)] => Some(l.clone()),
                other => panic!("{other:?}"),
            }
        };
        assert!(
            line_of(MonitorInput::Metrics(&m)).is_some(),
            "the first at once"
        );
        line_of(MonitorInput::Wall(0.5));
        assert!(line_of(MonitorInput::Metrics(&m)).is_none());
        line_of(MonitorInput::Wall(1.2));
        let line = line_of(MonitorInput::Metrics(&m)).expect("a second later");
        assert!(line.contains("coverage  25.0%"), "{line}");
        assert!(line.contains("vehicles 4+1"), "{line}");
        let text = csv(&n.metrics);
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("stamp_s,event_index,sim_time_s,coverage,mean_asv_idleness,mean_total_idleness,weighted_idleness,estimate_mse,estimate_rmse,estimate_w_rmse,asvs_online,drones_online")
        );
        assert_eq!(
            lines.next(),
            Some("204.000,2,204,0.25,0.5,0.75,0.125,0.0625,0.25,0.5,4,1")
        );
        assert_eq!(lines.count(), 2);
    }

    #[test]
    fn a_long_mission_keeps_an_evenly_thinned_series_and_the_newest() {
        let report = |k: u64| MetricsReport {
            stamp: Stamp::from_secs_f64(k as f64),
            event_index: k,
            sim_time_s: k as f64,
            coverage: 0.0,
            mean_asv_idleness: 0.0,
            mean_total_idleness: 0.0,
            weighted_idleness: 0.0,
            estimate_mse: 0.0,
            estimate_rmse: 0.0,
            estimate_w_rmse: 0.0,
            asvs_online: 0,
            drones_online: 0,
        };
        let mut n = MonitorNode::default();
        let mut out = Vec::new();
        for k in 0..METRICS_KEPT as u64 {
            n.handle(MonitorInput::Metrics(&report(k)), &mut out);
        }
        assert_eq!(n.metrics.len(), METRICS_KEPT, "every one so far");
        // By hand, with 20,000 kept: the 20,001st report (index 20,000) halves the series to
        // 0, 2, …, 20,000; index 40,000 halves it again to 0, 4, …, 40,000. After index
        // 60,006 the series is 0, 4, …, 60,004 (15,002 reports) and 60,006 as the newest.
        for k in METRICS_KEPT as u64..60_007 {
            n.handle(MonitorInput::Metrics(&report(k)), &mut out);
        }
        assert!(out.iter().all(|o| matches!(o, MonitorOutput::Progress(_))));
        let idx: Vec<u64> = n.metrics.iter().map(|m| m.event_index).collect();
        assert_eq!(n.received(), 60_007);
        assert_eq!(idx.len(), 15_003);
        assert_eq!(idx[..3], [0, 4, 8]);
        assert_eq!(idx[idx.len() - 2..], [60_004, 60_006]);
        assert!(idx[..idx.len() - 1].windows(2).all(|w| w[1] - w[0] == 4));
    }

    #[test]
    fn a_trail_keeps_its_newest_cells() {
        let mut t = Trails::default();
        let a = AgentId::asv(0);
        for k in 0..(3 * TRAIL_KEPT) as i32 {
            t.record(&[pose(a, k % 2, k)]);
        }
        let trail = t.of(a);
        assert!(trail.len() >= TRAIL_KEPT && trail.len() < 2 * TRAIL_KEPT);
        assert_eq!(
            trail.last(),
            Some(&Cell::new(
                (3 * TRAIL_KEPT as i32 - 1) % 2,
                3 * TRAIL_KEPT as i32 - 1
            ))
        );
    }

    /// A well-formed input the monitor must refuse, for the fuzzing below.
    #[derive(Clone, Copy, Debug)]
    enum Bad {
        /// Metrics with a NaN coverage.
        NanCoverage,
        /// Metrics with an idleness above 1.
        IdlenessAbove1,
        /// Metrics with a negative RMSE.
        NegativeError,
        /// Metrics with more ASVs online than the fleet has.
        TooManyOnline,
        /// An estimate of the wrong size.
        ShortEstimate,
        /// A total idleness map holding infinity.
        InfiniteIdleness,
        /// A pose of a vehicle the fleet does not have.
        StrangerPose,
        /// A pose off the map.
        PoseOffMap,
        /// A pose with a NaN yaw.
        NanPose,
        /// A goal of a vehicle the fleet does not have.
        StrangerGoal,
        /// A goal at NaN.
        NanGoal,
    }

    fn bad() -> impl proptest::strategy::Strategy<Value = Bad> {
        use proptest::prelude::*;
        proptest::sample::select(vec![
            Bad::NanCoverage,
            Bad::IdlenessAbove1,
            Bad::NegativeError,
            Bad::TooManyOnline,
            Bad::ShortEstimate,
            Bad::InfiniteIdleness,
            Bad::StrangerPose,
            Bad::PoseOffMap,
            Bad::NanPose,
            Bad::StrangerGoal,
            Bad::NanGoal,
        ])
        .boxed()
    }

    fn metrics(i: usize) -> MetricsReport {
        let f = (i % 10) as f64 / 10.0;
        MetricsReport {
            stamp: Stamp::from_secs_f64(10.0 * i as f64),
            event_index: i as u64,
            sim_time_s: 10.0 * i as f64,
            coverage: f,
            mean_asv_idleness: 1.0 - f,
            mean_total_idleness: 0.5 * f,
            weighted_idleness: 0.25 * f,
            // The first states have no truth to score against.
            estimate_mse: if i < 3 { f64::NAN } else { f * f },
            estimate_rmse: if i < 3 { f64::NAN } else { f },
            estimate_w_rmse: if i < 3 { f64::NAN } else { 2.0 * f },
            asvs_online: 2,
            drones_online: 1,
        }
    }

    /// One state of the clean stream on the fuzzed fleet's 4×5 lake: the wall clock, every
    /// vehicle's pose, a goal, the maps, a status and the metrics.
    fn feed(n: &mut MonitorNode, i: usize, cell: usize, out: &mut Vec<MonitorOutput>) {
        let at = |a: AgentId, k: usize| VehiclePose {
            stamp: Stamp::from_secs_f64(10.0 * i as f64),
            cell: Cell::new((k % 20 / 5) as i32, (k % 5) as i32),
            ..pose(a, 0, 0)
        };
        n.handle(MonitorInput::Wall(0.4 * i as f64), out);
        let fleet = [AgentId::asv(0), AgentId::asv(1), AgentId::drone(0)];
        let poses: Vec<VehiclePose> = fleet
            .iter()
            .enumerate()
            .map(|(j, &a)| at(a, cell + 7 * j))
            .collect();
        n.handle(MonitorInput::Poses(&poses), out);
        n.handle(
            MonitorInput::Goal(fleet[i % 3], Enu::new(i as f64, 5.0)),
            out,
        );
        let field: Vec<f32> = (0..20).map(|k| ((k + i) % 4) as f32 / 3.0).collect();
        n.handle(MonitorInput::Estimate(&field), out);
        n.handle(MonitorInput::AsvIdleness(&field), out);
        n.handle(MonitorInput::TotalIdleness(&field), out);
        n.handle(MonitorInput::Truth(&field), out);
        n.handle(MonitorInput::Status("/estimator"), out);
        n.handle(MonitorInput::Metrics(&metrics(i)), out);
    }

    /// Sends `b` at state `i`; the refusal it must get.
    fn inject(n: &mut MonitorNode, b: Bad, i: usize, out: &mut Vec<MonitorOutput>) -> RejectKind {
        let good = metrics(i);
        let mut send = |input| n.handle(input, out);
        let p = VehiclePose {
            stamp: Stamp::from_secs_f64(10.0 * i as f64 + 1.0),
            ..pose(AgentId::asv(1), 2, 2)
        };
        match b {
            Bad::NanCoverage => {
                send(MonitorInput::Metrics(&MetricsReport {
                    coverage: f64::NAN,
                    ..good
                }));
                RejectKind::NonFinite
            }
            Bad::IdlenessAbove1 => {
                send(MonitorInput::Metrics(&MetricsReport {
                    mean_total_idleness: 1.5,
                    ..good
                }));
                RejectKind::OutOfRange
            }
            Bad::NegativeError => {
                send(MonitorInput::Metrics(&MetricsReport {
                    estimate_rmse: -0.1,
                    ..good
                }));
                RejectKind::OutOfRange
            }
            Bad::TooManyOnline => {
                send(MonitorInput::Metrics(&MetricsReport {
                    asvs_online: 3,
                    ..good
                }));
                RejectKind::OutOfRange
            }
            Bad::ShortEstimate => {
                send(MonitorInput::Estimate(&[0.5; 19]));
                RejectKind::WrongSize
            }
            Bad::InfiniteIdleness => {
                let mut f = vec![0.5; 20];
                f[3] = f32::INFINITY;
                send(MonitorInput::TotalIdleness(&f));
                RejectKind::NonFinite
            }
            Bad::StrangerPose => {
                send(MonitorInput::Poses(&[VehiclePose {
                    agent: AgentId::drone(4),
                    ..p
                }]));
                RejectKind::UnknownAgent
            }
            Bad::PoseOffMap => {
                send(MonitorInput::Poses(&[VehiclePose {
                    cell: Cell::new(4, 0),
                    ..p
                }]));
                RejectKind::OffMap
            }
            Bad::NanPose => {
                send(MonitorInput::Poses(&[VehiclePose { yaw: f64::NAN, ..p }]));
                RejectKind::NonFinite
            }
            Bad::StrangerGoal => {
                send(MonitorInput::Goal(AgentId::asv(2), Enu::new(1.0, 1.0)));
                RejectKind::UnknownAgent
            }
            Bad::NanGoal => {
                send(MonitorInput::Goal(AgentId::asv(0), Enu::new(f64::NAN, 1.0)));
                RejectKind::NonFinite
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// A monitor of two ASVs and a drone fed a clean stream, and the same stream with bad
        /// inputs mixed in: each bad input refused for its own reason, and the metrics,
        /// maps, trails, poses, goals and progress lines identical to the clean run's.
        #[test]
        fn bad_input_leaves_what_the_monitor_shows_identical(
            clean in proptest::collection::vec(0usize..20, 1..30),
            noise in proptest::collection::vec((bad(), 0usize..30), 0..30),
        ) {
            let lake = Arc::new(GridMap::from_text(&"1 1 1 1 1\n".repeat(4)).unwrap());
            let make = || MonitorNode::for_fleet(lake.clone(), Roster::simulated(2, 1));
            let mut reference = make();
            let mut clean_out = Vec::new();
            for (i, &cell) in clean.iter().enumerate() {
                feed(&mut reference, i, cell, &mut clean_out);
            }
            let refused = |out: &[MonitorOutput]| -> Vec<RejectKind> {
                let mut v: Vec<RejectKind> = out
                    .iter()
                    .filter_map(|o| match o {
                        MonitorOutput::Rejected(r) => Some(r.kind),
                        MonitorOutput::Progress(_) => None,
                    })
                    .collect();
                v.sort_by_key(|k| format!("{k:?}"));
                v
            };
            let lines = |out: &[MonitorOutput]| -> Vec<MonitorOutput> {
                out.iter().filter(|o| matches!(o, MonitorOutput::Progress(_))).cloned().collect()
            };
            proptest::prop_assert_eq!(refused(&clean_out), vec![]);

            let mut fuzzed = make();
            let (mut want, mut got) = (Vec::new(), Vec::new());
            for (i, &cell) in clean.iter().enumerate() {
                for &(b, _) in noise.iter().filter(|n| n.1 % clean.len() == i) {
                    want.push(inject(&mut fuzzed, b, i, &mut got));
                }
                feed(&mut fuzzed, i, cell, &mut got);
            }
            want.sort_by_key(|k| format!("{k:?}"));
            proptest::prop_assert_eq!(refused(&got), want);
            proptest::prop_assert_eq!(lines(&got), lines(&clean_out));
            // Bit for bit: NaN errors compare unequal, so compare their debug text.
            proptest::prop_assert_eq!(format!("{:?}", fuzzed.metrics), format!("{:?}", reference.metrics));
            proptest::prop_assert_eq!(&fuzzed.trails, &reference.trails);
            proptest::prop_assert_eq!(&fuzzed.poses, &reference.poses);
            proptest::prop_assert_eq!(format!("{:?}", fuzzed.goals), format!("{:?}", reference.goals));
            for (a, b) in [
                (&fuzzed.estimate, &reference.estimate),
                (&fuzzed.asv_idleness, &reference.asv_idleness),
                (&fuzzed.total_idleness, &reference.total_idleness),
                (&fuzzed.truth, &reference.truth),
            ] {
                proptest::prop_assert_eq!(a, b);
            }
        }
    }
}
