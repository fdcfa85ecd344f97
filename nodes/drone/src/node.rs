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
    /// The seeker costs a photo's own event (`event_cost`).
    event_cost: bool,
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
            event_cost: params.event_cost,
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
                    if let Err(r) = p.check(&self.roster, &self.loaded.map) {
                        out.push(DroneOutput::Rejected(r));
                        continue;
                    }
                    if p.agent == self.cfg.agent {
                        self.own_pose(*p, out);
                    }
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
                // Its own claim (a bus that echoes) is no news.
                if c.agent == self.cfg.agent {
                    return;
                }
                match c.check(&self.roster, &self.loaded.map) {
                    // Only the other drones' goals are taken: ASVs see other cells.
                    Ok(()) if c.agent.kind == AgentKind::Drone => {
                        self.claims.insert(c.agent, c.cell);
                    }
                    Ok(()) => {}
                    Err(r) => out.push(DroneOutput::Rejected(r)),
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
            // Where drone-only events do not age the lake, a photo's event costs nothing.
            tau: if self.event_cost && !self.cfg.rewards.update_only_with_asv {
                self.cfg.rewards.forgetting_factor
            } else {
                0.0
            },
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
        let params = DroneParams {
            noise,
            ..DroneParams::default()
        };
        node_of(&params, Roster::simulated(1, 1))
    }

    /// `drone_0`'s node of `roster` on a 5×5 pond, its fleet's time known to be 0.
    fn node_of(params: &DroneParams, roster: Roster) -> DroneNode {
        let map = GridMap::from_text(&"1 1 1 1 1\n".repeat(5)).unwrap();
        let loaded = LoadedMap {
            georef: Georeference::unreferenced(10.0, 5, 5).unwrap(),
            map: Arc::new(map),
            description: "pond".into(),
        };
        let mut n = DroneNode::new(
            loaded,
            roster,
            params,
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

    /// A well-formed input the camera node must refuse, for the fuzzing below.
    #[derive(Clone, Copy, Debug)]
    enum Bad {
        /// A capture of another drone on this drone's camera.
        OtherCapture,
        /// A capture already filtered.
        FilteredCapture,
        /// A capture of the wrong footprint.
        WrongSize,
        /// A capture centred off the map.
        CaptureOffMap,
        /// A capture holding a value above 1.
        BrightCapture,
        /// A capture holding a NaN.
        NanCapture,
        /// The drone's pose off the map.
        PoseOffMap,
        /// The drone's pose stamped beyond the horizon.
        FuturePose,
        /// A pose of a vehicle the fleet does not have.
        StrangerPose,
        /// A pose with a NaN position.
        NanPose,
        /// A claim of a vehicle the fleet does not have.
        StrangerClaim,
        /// The other drone's claim promising infinity.
        InfiniteClaim,
        /// The other drone's claim of a goal off the map.
        ClaimOffMap,
        /// An estimate of the wrong size (guided planners only).
        ShortMap,
        /// A total idleness map holding a negative value (guided planners only).
        NegativeMap,
    }

    fn bad() -> impl proptest::strategy::Strategy<Value = Bad> {
        use proptest::prelude::*;
        proptest::sample::select(vec![
            Bad::OtherCapture,
            Bad::FilteredCapture,
            Bad::WrongSize,
            Bad::CaptureOffMap,
            Bad::BrightCapture,
            Bad::NanCapture,
            Bad::PoseOffMap,
            Bad::FuturePose,
            Bad::StrangerPose,
            Bad::NanPose,
            Bad::StrangerClaim,
            Bad::InfiniteClaim,
            Bad::ClaimOffMap,
            Bad::ShortMap,
            Bad::NegativeMap,
        ])
        .boxed()
    }

    /// The fuzzed node: two drones on a 5×5 pond, fog on the camera, random or guided.
    fn fleet_node(guided: bool) -> DroneNode {
        let params = DroneParams {
            noise: NoiseKind::Mean,
            planner: if guided {
                DronePlanner::Idleness
            } else {
                DronePlanner::Random
            },
            ..DroneParams::default()
        };
        node_of(&params, Roster::simulated(1, 2))
    }

    fn at(a: AgentId, t: f64, c: Cell) -> VehiclePose {
        VehiclePose {
            agent: a,
            stamp: Stamp::from_secs_f64(t),
            cell: c,
            position: Enu::new(0.0, 0.0),
            yaw: 0.0,
        }
    }

    fn capture(n: &DroneNode, i: usize, centre: Cell) -> SnapshotReport {
        let field: Vec<f32> = (0..25).map(|k| ((k * 3 + i) % 10) as f32 / 9.0).collect();
        SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::from_secs_f64(1000.0 * i as f64),
            sequence: i as u32,
            filter: NoiseKind::NoNoise,
            patch: Patch::read(&n.map().map, &field, Square::new(3).unwrap(), centre),
        }
    }

    /// One state of the clean stream, 1,000 s apart so that the drone is due at each: the
    /// time, its capture, the other drone's claim, its pose and, guided, the state's maps.
    fn feed(n: &mut DroneNode, i: usize, cells: (usize, usize), out: &mut Vec<DroneOutput>) {
        let t = 1000.0 * i as f64;
        let (own, other) = (
            Cell::new((cells.0 / 5) as i32, (cells.0 % 5) as i32),
            Cell::new((cells.1 / 5) as i32, (cells.1 % 5) as i32),
        );
        n.handle(DroneInput::Time(Stamp::from_secs_f64(t)), out);
        let c = capture(n, i, own);
        n.handle(DroneInput::Capture(&c), out);
        n.handle(
            DroneInput::Claim(&Claim {
                agent: AgentId::drone(1),
                stamp: Stamp::from_secs_f64(t),
                cell: other,
                score: 0.0,
            }),
            out,
        );
        n.handle(
            DroneInput::Poses(&[at(AgentId::asv(0), t, other), at(AgentId::drone(0), t, own)]),
            out,
        );
        if n.guided() {
            let importance: Vec<f32> = (0..25).map(|k| ((k * 7 + i) % 11) as f32 / 10.0).collect();
            let idleness: Vec<f32> = (0..25).map(|k| ((k + 2 * i) % 5) as f32 / 4.0).collect();
            for (map, field) in [
                (GuideMap::Estimate, &importance),
                (GuideMap::Idleness, &idleness),
            ] {
                n.handle(
                    DroneInput::Guidance {
                        map,
                        stamp: Stamp::from_secs_f64(t),
                        field,
                    },
                    out,
                );
            }
        }
    }

    /// Sends `b` at state `i`; the refusal it must get, if the node reads that input.
    fn inject(
        n: &mut DroneNode,
        b: Bad,
        i: usize,
        out: &mut Vec<DroneOutput>,
    ) -> Option<RejectKind> {
        let t = 1000.0 * i as f64;
        let (d0, d1) = (AgentId::drone(0), AgentId::drone(1));
        let good = capture(n, i, Cell::new(2, 2));
        let claim = |agent, cell, score| Claim {
            agent,
            stamp: Stamp::from_secs_f64(t),
            cell,
            score,
        };
        let kind = match b {
            Bad::OtherCapture => {
                n.handle(
                    DroneInput::Capture(&SnapshotReport { agent: d1, ..good }),
                    out,
                );
                RejectKind::UnknownAgent
            }
            Bad::FilteredCapture => {
                n.handle(
                    DroneInput::Capture(&SnapshotReport {
                        filter: NoiseKind::Mean,
                        ..good
                    }),
                    out,
                );
                RejectKind::WrongFilter
            }
            Bad::WrongSize => {
                let mut c = good;
                c.patch.values.pop();
                n.handle(DroneInput::Capture(&c), out);
                RejectKind::WrongSize
            }
            Bad::CaptureOffMap => {
                let mut c = good;
                c.patch.centre = Cell::new(7, 2);
                n.handle(DroneInput::Capture(&c), out);
                RejectKind::OffMap
            }
            Bad::BrightCapture | Bad::NanCapture => {
                let mut c = good;
                c.patch.values[4] = if matches!(b, Bad::NanCapture) {
                    f32::NAN
                } else {
                    2.0
                };
                n.handle(DroneInput::Capture(&c), out);
                RejectKind::OutOfRange
            }
            Bad::PoseOffMap => {
                n.handle(DroneInput::Poses(&[at(d0, t, Cell::new(0, -1))]), out);
                RejectKind::OffMap
            }
            Bad::FuturePose => {
                n.handle(DroneInput::Poses(&[at(d0, t + 2e6, Cell::new(1, 1))]), out);
                RejectKind::Future
            }
            Bad::StrangerPose => {
                n.handle(
                    DroneInput::Poses(&[at(AgentId::drone(6), t, Cell::new(1, 1))]),
                    out,
                );
                RejectKind::UnknownAgent
            }
            Bad::NanPose => {
                let mut p = at(d0, t, Cell::new(1, 1));
                p.position.x = f64::NAN;
                n.handle(DroneInput::Poses(&[p]), out);
                RejectKind::NonFinite
            }
            Bad::StrangerClaim => {
                n.handle(
                    DroneInput::Claim(&claim(AgentId::drone(3), Cell::new(1, 1), 0.0)),
                    out,
                );
                RejectKind::UnknownAgent
            }
            Bad::InfiniteClaim => {
                n.handle(
                    DroneInput::Claim(&claim(d1, Cell::new(1, 1), f64::INFINITY)),
                    out,
                );
                RejectKind::NonFinite
            }
            Bad::ClaimOffMap => {
                n.handle(DroneInput::Claim(&claim(d1, Cell::new(5, 0), 0.0)), out);
                RejectKind::OffMap
            }
            Bad::ShortMap | Bad::NegativeMap => {
                let field = if matches!(b, Bad::ShortMap) {
                    vec![0.5; 24]
                } else {
                    vec![-0.5; 25]
                };
                let map = if matches!(b, Bad::ShortMap) {
                    GuideMap::Estimate
                } else {
                    GuideMap::Idleness
                };
                n.handle(
                    DroneInput::Guidance {
                        map,
                        stamp: Stamp::from_secs_f64(t),
                        field: &field,
                    },
                    out,
                );
                if !n.guided() {
                    return None; // an unguided planner does not read the maps
                }
                if matches!(b, Bad::ShortMap) {
                    RejectKind::Malformed
                } else {
                    RejectKind::OutOfRange
                }
            }
        };
        Some(kind)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// A lockstep camera node (random or idleness planner) fed a clean stream, and the
        /// same stream with bad inputs mixed in: each bad input refused for its own reason,
        /// and the snapshots, goals and claims identical to the clean run's.
        #[test]
        fn bad_input_leaves_the_snapshots_and_decisions_identical(
            guided in proptest::bool::ANY,
            clean in proptest::collection::vec((0usize..25, 0usize..25), 1..25),
            noise in proptest::collection::vec((bad(), 0usize..25), 0..25),
        ) {
            let kept = |out: &[DroneOutput]| -> Vec<DroneOutput> {
                out.iter().filter(|o| !matches!(o, DroneOutput::Rejected(_))).cloned().collect()
            };
            let mut reference = fleet_node(guided);
            let mut clean_out = Vec::new();
            for (i, &cells) in clean.iter().enumerate() {
                feed(&mut reference, i, cells, &mut clean_out);
            }
            proptest::prop_assert_eq!(kept(&clean_out).len(), clean_out.len(), "a clean run refuses nothing");
            let decided = clean_out.iter().filter(|o| matches!(o, DroneOutput::Goal(_))).count();
            proptest::prop_assert_eq!(decided, clean.len(), "a goal every state");

            let mut fuzzed = fleet_node(guided);
            let (mut want, mut got) = (Vec::new(), Vec::new());
            for (i, &cells) in clean.iter().enumerate() {
                for &(b, _) in noise.iter().filter(|n| n.1 % clean.len() == i) {
                    want.extend(inject(&mut fuzzed, b, i, &mut got));
                }
                feed(&mut fuzzed, i, cells, &mut got);
            }
            let mut refused: Vec<RejectKind> = got
                .iter()
                .filter_map(|o| match o {
                    DroneOutput::Rejected(r) => Some(r.kind),
                    _ => None,
                })
                .collect();
            let key = |k: &RejectKind| format!("{k:?}");
            refused.sort_by_key(key);
            want.sort_by_key(key);
            proptest::prop_assert_eq!(refused, want);
            proptest::prop_assert_eq!(kept(&got), kept(&clean_out));
        }
    }
}
