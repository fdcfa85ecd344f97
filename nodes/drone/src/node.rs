//! The `drone_camera` node's handler: the drone's camera filter and its planner.
//!
//! Each raw capture of the drone's camera (the world's, in simulation) goes through the
//! configured [`NoiseFilter`] and out as the snapshot the estimator folds in, labelled with
//! the filter's canonical name and keeping the capture's stamp and sequence. The planner
//! decides when the drone is due ([`Helm`]: it reached its photo position, or the flight's
//! time is up) and picks the next photo position. The guided planner (`idleness`) decides a
//! due state only once it holds that state's estimate and total idleness map (lockstep; free
//! running, the newest it has), and leaves the squares other drones claimed to them.
use std::collections::BTreeMap;

use hetpatrol_grid::{stream_seed, Cell, LatLon, LoadedMap, NoiseKind, Patch};
use hetpatrol_protocol::{
    AgentId, AgentKind, Claim, Goal, Guidance, GuideMap, Helm, Kinematics, PoseGate, Reject,
    RejectKind, RewardModel, Roster, SnapshotReport, Stamp, VehiclePose,
};

use crate::{DroneCamera, DroneParams, DronePlanner, IdlenessSeeker, RandomDronePlanner, Sky};

/// How the node runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneConfig {
    /// The drone.
    pub agent: AgentId,
    /// Deterministic mode (the goal timeout factor is 1).
    pub lockstep: bool,
    /// The fleet seed: the planner's random stream is `stream_seed(seed, "drone", k)`.
    pub seed: u64,
    /// Vehicle speeds.
    pub kinematics: Kinematics,
    /// How far ahead of the fleet's newest time a pose may be stamped, seconds.
    pub horizon_s: f64,
    /// The camera square's side, cells.
    pub side: usize,
    /// The rewards a guided planner plans for (the coordinator's parameters).
    pub rewards: RewardModel,
}

/// What the node takes in.
#[derive(Clone, Copy, Debug)]
pub enum DroneInput<'a> {
    /// A raw capture of the drone's camera.
    Capture(&'a SnapshotReport),
    /// Vehicle poses (one TF message, or the drone's own `<ns>/pose`).
    Poses(&'a [VehiclePose]),
    /// A bridged autopilot's fix.
    Fix {
        /// When.
        stamp: Stamp,
        /// Where.
        at: LatLon,
    },
    /// Another planner's claim.
    Claim(&'a Claim),
    /// The wall clock, seconds since the node started (heartbeat).
    Wall(f64),
    /// The fleet's time: lockstep ticks, `/clock`, or the wall clock. Poses are checked
    /// against it ([`PoseGate`]).
    Time(Stamp),
    /// A map of a state for guided planners (row-major): the importance estimate, or the
    /// total idleness map `w_T`.
    Guidance {
        /// Which.
        map: GuideMap,
        /// The state.
        stamp: Stamp,
        /// The values.
        field: &'a [f32],
    },
}

/// What the node sends out.
#[derive(Clone, Debug, PartialEq)]
pub enum DroneOutput {
    /// A filtered snapshot.
    Snapshot(SnapshotReport),
    /// The drone's next photo position.
    Goal(Goal),
    /// The claim of that goal (also re-sent as the heartbeat).
    Claim(Claim),
    /// The drone's pose from a bridged fix.
    Pose(VehiclePose),
    /// A refused input.
    Rejected(Reject),
}

/// The drone camera's handler.
#[derive(Debug)]
pub struct DroneNode {
    loaded: LoadedMap,
    roster: Roster,
    cfg: DroneConfig,
    camera: DroneCamera,
    planner: RandomDronePlanner,
    helm: Helm,
    gate: PoseGate,
    scratch: Patch,
    seeker: Option<IdlenessSeeker>,
    guidance: Guidance,
    pending: Option<VehiclePose>,
    claims: BTreeMap<AgentId, Cell>,
}

impl DroneNode {
    /// The camera and planner of `cfg.agent` over `loaded`.
    pub fn new(
        loaded: LoadedMap,
        roster: Roster,
        params: &DroneParams,
        cfg: DroneConfig,
    ) -> DroneNode {
        let mut planner = RandomDronePlanner::new(0);
        planner.reset(stream_seed(cfg.seed, "drone", u64::from(cfg.agent.index)));
        let factor = if cfg.lockstep {
            1.0
        } else {
            params.goal_timeout_factor
        };
        DroneNode {
            seeker: (params.planner == DronePlanner::Idleness).then_some(IdlenessSeeker),
            guidance: Guidance::new(loaded.map.water_mask()),
            pending: None,
            claims: BTreeMap::new(),
            helm: Helm::new(cfg.agent, factor, params.heartbeat_s),
            gate: PoseGate::new(cfg.horizon_s),
            camera: DroneCamera::new(params.filter()),
            scratch: Patch {
                centre: Cell::default(),
                side: 0,
                values: Vec::new(),
                valid: Vec::new(),
            },
            loaded,
            roster,
            cfg,
            planner,
        }
    }

    /// Starts a new episode of `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.cfg.seed = seed;
        self.planner
            .reset(stream_seed(seed, "drone", u64::from(self.cfg.agent.index)));
        self.helm.reset();
        self.gate.reset();
        self.guidance.reset();
        self.pending = None;
        self.claims.clear();
    }

    /// Whether the planner reads the estimate and the idleness map.
    pub fn guided(&self) -> bool {
        self.seeker.is_some()
    }

    /// The drone.
    pub fn agent(&self) -> AgentId {
        self.cfg.agent
    }

    /// The camera.
    pub fn camera(&self) -> DroneCamera {
        self.camera
    }

    /// The map and its georeference.
    pub fn map(&self) -> &LoadedMap {
        &self.loaded
    }

    /// Handles one input.
    pub fn handle(&mut self, input: DroneInput<'_>, out: &mut Vec<DroneOutput>) {
        match input {
            DroneInput::Time(now) => {
                for poses in self.gate.time(now) {
                    self.handle(DroneInput::Poses(&poses), out);
                }
            }
            DroneInput::Capture(c) => match self.filter(c) {
                Ok(s) => out.push(DroneOutput::Snapshot(s)),
                Err(r) => out.push(DroneOutput::Rejected(r)),
            },
            DroneInput::Poses(poses) => {
                let mut refused = Vec::new();
                let poses = match self.gate.admit(poses, &mut refused) {
                    Ok(Some(p)) => p,
                    Ok(None) => return,
                    Err(r) => {
                        out.push(DroneOutput::Rejected(r));
                        return;
                    }
                };
                out.extend(refused.into_iter().map(DroneOutput::Rejected));
                for p in &poses {
                    if p.agent != self.cfg.agent {
                        continue;
                    }
                    if !self.loaded.map.contains(p.cell) {
                        out.push(DroneOutput::Rejected(Reject::new(
                            RejectKind::OffMap,
                            format!("pose of {} at {} is off the map", p.agent, p.cell),
                        )));
                        continue;
                    }
                    self.own_pose(*p, out);
                }
            }
            DroneInput::Fix { stamp, at } => match self.helm.fix(&self.loaded.georef, stamp, at) {
                Ok(p) => {
                    out.push(DroneOutput::Pose(p));
                    self.own_pose(p, out);
                }
                Err(r) => out.push(DroneOutput::Rejected(r)),
            },
            DroneInput::Claim(c) => {
                if c.agent.kind == AgentKind::Drone && c.agent != self.cfg.agent {
                    self.claims.insert(c.agent, c.cell);
                }
            }
            DroneInput::Guidance { map, stamp, field } => {
                if self.guided() {
                    match self.guidance.take(map, stamp, field) {
                        Ok(()) => self.decide_guided(out),
                        Err(r) => out.push(DroneOutput::Rejected(r)),
                    }
                }
            }
            DroneInput::Wall(t) => {
                if let Some(c) = self.helm.wall(t) {
                    out.push(DroneOutput::Claim(c));
                }
            }
        }
    }

    fn filter(&mut self, c: &SnapshotReport) -> Result<SnapshotReport, Reject> {
        if c.agent != self.cfg.agent {
            let known = self.roster.contains(c.agent);
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!(
                    "a capture of {} on {}'s camera{}",
                    c.agent,
                    self.cfg.agent,
                    if known { "" } else { " (not in this fleet)" }
                ),
            ));
        }
        let p = &c.patch;
        if c.filter != NoiseKind::NoNoise {
            return Err(Reject::new(
                RejectKind::WrongFilter,
                format!("a capture must be raw (nonoise), this one is {}", c.filter),
            ));
        }
        if p.side != self.cfg.side
            || p.values.len() != p.side * p.side
            || p.valid.len() != p.values.len()
        {
            return Err(Reject::new(
                RejectKind::WrongSize,
                format!(
                    "a {}×{} capture with {} values for a {}×{} camera",
                    p.side,
                    p.side,
                    p.values.len(),
                    self.cfg.side,
                    self.cfg.side
                ),
            ));
        }
        if !self.loaded.map.contains(p.centre) {
            return Err(Reject::new(
                RejectKind::OffMap,
                format!("capture centred off the map at {}", p.centre),
            ));
        }
        if let Some(v) = p
            .values
            .iter()
            .find(|v| !v.is_finite() || !(0.0..=1.0).contains(*v))
        {
            return Err(Reject::new(
                RejectKind::OutOfRange,
                format!("capture value {v} is not in [0, 1]"),
            ));
        }
        self.camera.snapshot(p, &mut self.scratch);
        Ok(SnapshotReport {
            agent: c.agent,
            stamp: c.stamp,
            sequence: c.sequence,
            filter: self.camera.filter().kind(),
            patch: self.scratch.clone(),
        })
    }

    fn own_pose(&mut self, p: VehiclePose, out: &mut Vec<DroneOutput>) {
        if !self.helm.pose_in(p) {
            return;
        }
        if self.guided() {
            self.pending = Some(p);
            self.decide_guided(out);
            return;
        }
        let target = self.planner.plan(&self.loaded.map, p.cell);
        let expected = self.cfg.kinematics.flight_s(p.cell.distance(target));
        let (goal, claim) = self.helm.decide(target, expected, 0.0);
        out.push(DroneOutput::Goal(goal));
        out.push(DroneOutput::Claim(claim));
    }

    /// The guided decision of the pending pose, once its state's maps are in.
    fn decide_guided(&mut self, out: &mut Vec<DroneOutput>) {
        let (Some(seeker), Some(p)) = (self.seeker, self.pending) else {
            return;
        };
        if !self.guidance.ready(p.stamp, self.cfg.lockstep) {
            return;
        }
        self.pending = None;
        let map = &self.loaded.map;
        let (importance, idleness) = self.guidance.maps();
        let sky = Sky {
            map,
            idleness,
            importance,
            lambda: self.cfg.rewards.min_information_importance,
            side: self.cfg.side,
        };
        let taken: Vec<Cell> = self.claims.values().copied().collect();
        let kin = self.cfg.kinematics;
        let target = seeker.plan(&sky, p.cell, &taken, |d| kin.flight_s(d));
        let expected = kin.flight_s(p.cell.distance(target));
        let (goal, claim) = self.helm.decide(target, expected, 0.0);
        out.push(DroneOutput::Goal(goal));
        out.push(DroneOutput::Claim(claim));
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::NoiseFilter;
    use hetpatrol_grid::{Enu, Georeference, GridMap, Square};
    use std::sync::Arc;

    fn node(noise: NoiseKind) -> DroneNode {
        let map = GridMap::from_text(&"1 1 1 1 1\n".repeat(5)).unwrap();
        let loaded = LoadedMap {
            georef: Georeference::unreferenced(10.0, 5, 5).unwrap(),
            map: Arc::new(map),
            description: "pond".into(),
        };
        let params = DroneParams {
            noise,
            ..DroneParams::default()
        };
        let mut n = DroneNode::new(
            loaded,
            Roster::simulated(1, 1),
            &params,
            DroneConfig {
                agent: AgentId::drone(0),
                lockstep: true,
                seed: 1,
                kinematics: Kinematics::default(),
                horizon_s: 1e6,
                side: 3,
                rewards: RewardModel::default(),
            },
        );
        n.handle(DroneInput::Time(Stamp::ZERO), &mut Vec::new());
        n
    }

    #[test]
    fn filters_captures_like_the_camera_core_with_the_canonical_label() {
        let mut n = node(NoiseKind::parse("MeanNoise").unwrap());
        let map = n.map().map.clone();
        let field: Vec<f32> = (0..25).map(|v| v as f32 / 25.0).collect();
        let raw = Patch::read(&map, &field, Square::new(3).unwrap(), Cell::new(0, 0));
        let capture = SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::from_secs_f64(1.0),
            sequence: 7,
            filter: NoiseKind::NoNoise,
            patch: raw.clone(),
        };
        let mut out = Vec::new();
        n.handle(DroneInput::Capture(&capture), &mut out);
        let mut want = raw.clone();
        DroneCamera::new(NoiseFilter::Mean).snapshot(&raw, &mut want);
        match &out[..] {
            [DroneOutput::Snapshot(s)] => {
                assert_eq!(s.patch, want);
                assert_eq!(s.filter, NoiseKind::Mean);
                assert_eq!(s.filter.name(), "mean", "never the alias");
                assert_eq!((s.sequence, s.stamp), (7, capture.stamp));
            }
            other => panic!("{other:?}"),
        }
        out.clear();
        for (bad, kind) in [
            (
                SnapshotReport {
                    agent: AgentId::drone(1),
                    ..capture.clone()
                },
                RejectKind::UnknownAgent,
            ),
            (
                SnapshotReport {
                    filter: NoiseKind::Mean,
                    ..capture.clone()
                },
                RejectKind::WrongFilter,
            ),
            (
                SnapshotReport {
                    patch: Patch {
                        side: 5,
                        ..raw.clone()
                    },
                    ..capture.clone()
                },
                RejectKind::WrongSize,
            ),
        ] {
            n.handle(DroneInput::Capture(&bad), &mut out);
            assert!(matches!(out.pop(), Some(DroneOutput::Rejected(r)) if r.kind == kind));
        }
    }

    #[test]
    fn plans_the_next_photo_when_it_lands() {
        let mut n = node(NoiseKind::NoNoise);
        let mut out = Vec::new();
        let at = |t: f64, c: Cell| VehiclePose {
            agent: AgentId::drone(0),
            stamp: Stamp::from_secs_f64(t),
            cell: c,
            position: Enu::new(0.0, 0.0),
            yaw: 0.0,
        };
        n.handle(DroneInput::Poses(&[at(0.0, Cell::new(2, 2))]), &mut out);
        let goal = match out[0] {
            DroneOutput::Goal(g) => g,
            ref o => panic!("{o:?}"),
        };
        assert_ne!(goal.cell, Cell::new(2, 2), "another cell");
        let flight = Kinematics::default().flight_s(Cell::new(2, 2).distance(goal.cell));
        out.clear();
        n.handle(DroneInput::Poses(&[at(flight * 0.5, goal.cell)]), &mut out);
        assert!(out.is_empty(), "not before the flight's time");
        n.handle(DroneInput::Poses(&[at(flight, goal.cell)]), &mut out);
        assert!(matches!(out[0], DroneOutput::Goal(_)));
    }
}
