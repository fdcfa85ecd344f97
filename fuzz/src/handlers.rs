//! The node handlers under structured streams: one driver per handler, each turning any
//! bytes into a stream of that node's inputs and checking what must hold whatever comes in.
//! The libFuzzer targets of `fuzz_targets/` call these drivers, and the normal suite
//! (`tests/fuzz.rs`) replays every input libFuzzer kept in `corpus/` through the same ones,
//! so a kept input is a regression test. Only the crates of the nodes are used here, so the
//! suite can include this file as it is.
//!
//! | driver | handler | what it checks beyond "no panic" |
//! |---|---|---|
//! | [`estimator`] | the estimator's, behind its edge (CDR payloads) | the miopic map in [0, 1] |
//! | [`world`] | the world simulator's | reports numbered without a gap, stamps in order, truth in [0, 1] |
//! | [`coordinator`] | the coordinator's | idleness maps in [0, 1], rewards finite |
//! | [`planner`] | an ASV planner's (random, lawnmower, greedy) | goals on water, claims finite |
//! | [`camera`] | a drone camera's (every filter, both planners) | snapshots in [0, 1], goals on water |
//! | [`monitor`] | the monitor's | what it keeps to show finite and on the map |
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

use hetpatrol_asv::{AsvConfig, AsvInput, AsvNode, AsvOutput, AsvParams, AsvPlanner};
use hetpatrol_coordinator::{
    CoordinatorConfig, CoordinatorInput, CoordinatorNode, CoordinatorParams, IdlenessRates,
    MetricsReport,
};
use hetpatrol_drone::{DroneConfig, DroneInput, DroneNode, DroneOutput, DroneParams, DronePlanner};
use hetpatrol_estimator::{
    EstimatorConfig, EstimatorInput, EstimatorNode, EstimatorParams, Miopic,
};
use hetpatrol_grid::{
    Cell, Enu, Georeference, GridMap, LatLon, LoadedMap, MapSource, NoiseFilter, NoiseKind, Patch,
    Sample, Square, VisitedMask,
};
use hetpatrol_monitor::{MonitorInput, MonitorNode};
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
use hetpatrol_protocol::{
    AgentId, AgentKind, Claim, Goal, GuideMap, Kinematics, RewardModel, Roster, SampleReport,
    SnapshotReport, Stamp, VehiclePose, Watermarks,
};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::wire;
use hetpatrol_world::{TimeBase, WorldConfig, WorldInput, WorldNode, WorldOutput, WorldParams};

/// The embedded default lake, where every node runs by default (the estimator's driver and
/// the message-type targets run on it).
pub fn lake() -> &'static LoadedMap {
    static LAKE: OnceLock<LoadedMap> = OnceLock::new();
    LAKE.get_or_init(|| {
        MapSource::embedded()
            .load()
            .expect("the embedded lake loads")
    })
}

/// A small georeferenced pond for the handler targets: land around it and an island in it,
/// so inputs reach the off-map, on-land and on-water paths alike, and a node costs little
/// enough to build afresh for every input.
pub fn pond() -> &'static LoadedMap {
    static POND: OnceLock<LoadedMap> = OnceLock::new();
    POND.get_or_init(|| {
        let mut text = String::new();
        for r in 0..10 {
            let row: Vec<&str> = (0..12)
                .map(|c| {
                    let border = r == 0 || r == 9 || c == 0 || c == 11;
                    let island = (4..6).contains(&r) && (5..7).contains(&c);
                    if border || island {
                        "0"
                    } else {
                        "1"
                    }
                })
                .collect();
            text.push_str(&row.join(" "));
            text.push('\n');
        }
        let map = GridMap::from_text(&text).expect("the pond parses");
        LoadedMap {
            georef: Georeference::new(LatLon::new(-25.3, -57.3), 20.0, map.rows(), map.cols())
                .expect("the pond's georeference"),
            map: Arc::new(map),
            description: "fuzz pond".into(),
        }
    })
}

/// Structured inputs cut from a fuzzer's bytes. Each read takes what it needs; once the
/// bytes run out every read gives zeros, so any input is a whole, finite stream.
pub struct Bytes<'a>(&'a [u8]);

impl<'a> Bytes<'a> {
    /// The reader of `data`.
    pub fn new(data: &'a [u8]) -> Bytes<'a> {
        Bytes(data)
    }

    /// Whether every byte is read.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// One byte.
    pub fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    /// Four bytes, little-endian.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    /// Any `f64` (NaN, infinities and subnormals included), from its eight bytes.
    pub fn any_f64(&mut self) -> f64 {
        f64::from_bits(u64::from(self.u32()) | (u64::from(self.u32()) << 32))
    }

    /// A value the way a node sees them: mostly a fraction of [0, 1], sometimes any `f64`.
    pub fn value(&mut self) -> f64 {
        match self.u8() {
            0..=229 => f64::from(self.u8()) / 255.0,
            _ => self.any_f64(),
        }
    }

    /// A cell of a `rows`×`cols` grid, or (about one in eight) just off it.
    pub fn cell(&mut self, rows: usize, cols: usize) -> Cell {
        let r = i32::from(self.u8()) % (rows as i32 + 2) - 1;
        let c = i32::from(self.u8()) % (cols as i32 + 2) - 1;
        Cell::new(r, c)
    }

    /// An agent: ASVs and drones 0–5, more than the fleets under test have.
    pub fn agent(&mut self) -> AgentId {
        let b = self.u8();
        if b & 1 == 0 {
            AgentId::asv(u32::from(b >> 1) % 6)
        } else {
            AgentId::drone(u32::from(b >> 1) % 6)
        }
    }

    /// A stamp near `base` seconds: mostly a little after it, sometimes far either way.
    pub fn stamp(&mut self, base: f64) -> Stamp {
        match self.u8() {
            0..=239 => Stamp::from_secs_f64(base + f64::from(self.u8()) / 8.0),
            _ => Stamp::from_nanos(i64::from(self.u32() as i32) * 1_000_000_000),
        }
    }

    /// `n` values ([`Bytes::value`]) as `f32`, for a map or a patch.
    pub fn field(&mut self, n: usize) -> Vec<f32> {
        // A map is too long to take from the bytes cell by cell: a pattern from a few bytes,
        // with one cell of its own.
        let (a, b) = (self.u8() as usize, self.u8() as usize + 1);
        let mut f: Vec<f32> = (0..n).map(|k| ((k * b + a) % 256) as f32 / 255.0).collect();
        if let Some(k) = (n > 0).then(|| self.u8() as usize % n) {
            f[k] = self.value() as f32;
        }
        f
    }

    /// A pose of `agent` at a cell of `map`, its position the cell's centre, or any
    /// position (non-finite ones included).
    pub fn pose(&mut self, l: &LoadedMap, agent: AgentId, base: f64) -> VehiclePose {
        let cell = self.cell(l.map.rows(), l.map.cols());
        let stamp = self.stamp(base);
        let (position, yaw) = match self.u8() {
            0..=219 => (l.georef.cell_to_enu(cell), f64::from(self.u8()) / 40.0),
            _ => (Enu::new(self.any_f64(), self.any_f64()), self.any_f64()),
        };
        VehiclePose {
            agent,
            stamp,
            cell,
            position,
            yaw,
        }
    }

    /// Mostly `now` itself (an answer to the current state), sometimes [`Bytes::stamp`].
    pub fn now_or_stamp(&mut self, now: Stamp) -> Stamp {
        if self.u8() < 200 {
            now
        } else {
            self.stamp(now.as_secs_f64())
        }
    }

    /// One pose message of up to `max` poses near `base` (at least one with `own`): each
    /// mostly of `own`, when given, else of any agent.
    pub fn poses(
        &mut self,
        l: &LoadedMap,
        own: Option<AgentId>,
        max: u8,
        base: f64,
    ) -> Vec<VehiclePose> {
        let k = usize::from(self.u8() % max) + usize::from(own.is_some());
        (0..k)
            .map(|_| {
                let a = match own {
                    Some(a) if self.u8() < 160 => a,
                    _ => self.agent(),
                };
                self.pose(l, a, base)
            })
            .collect()
    }

    /// A bridged autopilot's fix: mostly a cell's centre (or just off the map), sometimes
    /// any latitude and longitude.
    pub fn fix(&mut self, l: &LoadedMap) -> LatLon {
        if self.u8() < 200 {
            l.georef
                .cell_to_latlon(self.cell(l.map.rows(), l.map.cols()))
        } else {
            LatLon::new(self.any_f64(), self.any_f64())
        }
    }

    /// A guidance map of `cells` cells (sometimes `wrong` instead), which map it is and
    /// its stamp near `now`.
    pub fn guidance(
        &mut self,
        cells: usize,
        wrong: usize,
        now: f64,
    ) -> (GuideMap, Vec<f32>, Stamp) {
        let map = if self.u8() & 1 == 0 {
            GuideMap::Estimate
        } else {
            GuideMap::Idleness
        };
        let n = if self.u8() < 230 { cells } else { wrong };
        let field = self.field(n);
        (map, field, self.now_or_stamp(Stamp::from_secs_f64(now)))
    }

    /// A claim of `agent`.
    pub fn claim(&mut self, l: &LoadedMap, agent: AgentId, base: f64) -> Claim {
        Claim {
            agent,
            stamp: self.stamp(base),
            cell: self.cell(l.map.rows(), l.map.cols()),
            score: self.value() * 10.0,
        }
    }
}

/// A free-running estimator with the miopic map over `map` for `roster`, refusing stamps
/// more than `horizon_s` ahead: the estimator under fuzzing, here and in `tests/fuzz.rs`.
pub fn miopic_estimator(map: Arc<GridMap>, roster: Roster, horizon_s: f64) -> EstimatorNode {
    let obs = EstimatorParams::default()
        .observations(&map)
        .expect("observations");
    EstimatorNode::new(
        map,
        roster,
        NoiseFilter::NoNoise,
        obs,
        Box::new(Miopic),
        EstimatorConfig {
            lockstep: false,
            period_s: 1.0,
            horizon_s,
            wait_s: hetpatrol_protocol::FREE_RUNNING_WAIT_S,
        },
    )
}

thread_local! {
    // Built once and reset per input: building the maps costs far more than an input.
    static NODE: RefCell<EstimatorNode> = RefCell::new(miopic_estimator(lake().map.clone(), Roster::simulated(4, 1), 600.0));
}

/// The estimator's handler behind its edge: a stream of sample and snapshot payloads and
/// time steps, cut from the input, into one node. Whatever the bytes, the handler never
/// panics and its miopic map holds only values in [0, 1].
pub fn estimator(data: &[u8]) {
    NODE.with_borrow_mut(|node| {
        node.reset();
        let lake = lake();
        let mut out = Vec::new();
        // Records: a tag byte, a length byte, then that many payload bytes.
        let mut rest = data;
        while let [tag, len, tail @ ..] = rest {
            let n = usize::from(*len).min(tail.len());
            let (payload, next) = tail.split_at(n);
            rest = next;
            match tag % 3 {
                0 => {
                    if let Ok(m) = wire::decode::<WaterSample>(payload) {
                        let asv = AgentId::asv(u32::from(tag / 3 % 4));
                        if let Ok(s) = cv::sample_from_msg(&lake.georef, &m, asv, |_| None) {
                            node.handle(EstimatorInput::Sample(&s), &mut out);
                        }
                    }
                }
                1 => {
                    if let Ok(m) = wire::decode::<DroneSnapshot>(payload) {
                        if let Ok(s) = cv::snapshot_from_msg(&lake.map, &m, AgentId::drone(0)) {
                            node.handle(EstimatorInput::Snapshot(&s), &mut out);
                        }
                    }
                }
                _ => {
                    let t = u64::from_le_bytes(
                        payload
                            .get(..8)
                            .and_then(|b| b.try_into().ok())
                            .unwrap_or([0; 8]),
                    );
                    node.handle(
                        EstimatorInput::Time(Stamp::from_nanos((t >> 2) as i64)),
                        &mut out,
                    );
                }
            }
            out.clear();
        }
        assert!(node
            .observations()
            .miopic()
            .iter()
            .all(|v| (0.0..=1.0).contains(v)));
    })
}

/// The world simulator's handler fed a stream of goals, claims, answers, external poses and
/// clock steps cut from the input, in lockstep or free running. Whatever comes in, it never
/// panics, each vehicle's samples and captures are numbered 0, 1, 2, … with no gap, stamps
/// never go back, and the truth stays in [0, 1].
pub fn world(data: &[u8]) {
    let mut b = Bytes::new(data);
    let lockstep = b.u8() & 1 == 0;
    let params = WorldParams {
        cell_size_m: 20.0,
        asv_starts: vec![[2, 2], [7, 9], [3, 8]],
        drone_starts: vec![[5, 3]],
        external_vehicles: if lockstep {
            vec![]
        } else {
            vec!["asv_2".into()]
        },
        influence_side: 3,
        ..WorldParams::default()
    };
    let cfg = WorldConfig {
        lockstep,
        time: TimeBase::Sim,
        rtf: if lockstep { 0.0 } else { 10.0 },
        ..WorldConfig::default()
    };
    let (mut n, _) = WorldNode::new(pond().clone(), &params, cfg).expect("a valid world");
    n.reset(u64::from(b.u8()));
    let mut out = Vec::new();
    n.start(&mut out);
    let mut next: BTreeMap<_, u32> = BTreeMap::new();
    let mut last = Stamp::ZERO;
    let mut wall = 0.0;
    let mut check = |out: &mut Vec<WorldOutput>, n: &WorldNode| {
        for o in out.drain(..) {
            let (agent, sequence, stamp) = match o {
                WorldOutput::Sample(s) => (s.agent, s.sequence, s.stamp),
                WorldOutput::Capture(c) => (c.agent, c.sequence, c.stamp),
                _ => continue,
            };
            let want = next.entry(agent).or_insert(0);
            assert_eq!(
                sequence, *want,
                "{agent}'s reports are numbered without a gap"
            );
            *want += 1;
            assert!(stamp >= last, "stamps never go back");
            last = stamp;
        }
        assert!(n.truth().iter().all(|v| (0.0..=1.0).contains(v)));
    };
    check(&mut out, &n);
    let l = pond();
    for _ in 0..256 {
        if b.is_empty() {
            break;
        }
        let base = n.stamp().as_secs_f64();
        let input = match b.u8() % 8 {
            0 | 1 => WorldInput::Goal(Goal {
                agent: b.agent(),
                stamp: b.now_or_stamp(n.stamp()),
                cell: b.cell(l.map.rows(), l.map.cols()),
            }),
            2 => {
                let agent = b.agent();
                let c = b.claim(l, agent, base);
                WorldInput::Claim(Claim {
                    stamp: b.now_or_stamp(n.stamp()),
                    ..c
                })
            }
            3 => WorldInput::Estimate(b.now_or_stamp(n.stamp())),
            4 => WorldInput::Idleness(b.now_or_stamp(n.stamp())),
            5 => {
                let agent = b.agent();
                WorldInput::ExternalPose(b.pose(l, agent, base))
            }
            6 => {
                wall += f64::from(b.u8()) / 16.0;
                WorldInput::Wall(wall)
            }
            _ => WorldInput::Advance,
        };
        n.handle(input, &mut out);
        check(&mut out, &n);
    }
}

/// The coordinator's handler fed a stream of poses, samples, snapshots, ticks, estimates,
/// truths, claims and clock steps cut from the input, in lockstep or free running. Whatever
/// comes in, it never panics, both idleness maps stay in [0, 1] and every reward is finite.
pub fn coordinator(data: &[u8]) {
    let mut b = Bytes::new(data);
    let l = pond();
    let map = l.map.clone();
    let params = CoordinatorParams {
        influence_side: 3,
        ..CoordinatorParams::default()
    };
    let lockstep = b.u8() & 1 == 0;
    let mut n = CoordinatorNode::new(
        map.clone(),
        Roster::simulated(2, 1),
        params.idleness(&map).expect("valid idleness parameters"),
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
    );
    let cells = map.rows() * map.cols();
    let mut out = Vec::new();
    let (mut t, mut wall, mut seq) = (0.0f64, 0.0f64, 0u32);
    for _ in 0..256 {
        if b.is_empty() {
            break;
        }
        match b.u8() % 9 {
            0 => {
                let poses = b.poses(l, None, 4, t);
                n.handle(CoordinatorInput::Poses(&poses), &mut out);
            }
            1 | 2 => {
                let agent = AgentId::asv(u32::from(b.u8() % 3));
                seq = if b.u8() < 220 {
                    seq.wrapping_add(1)
                } else {
                    b.u32()
                };
                let s = SampleReport {
                    agent,
                    stamp: b.stamp(t),
                    sequence: seq,
                    sample: Sample {
                        cell: b.cell(map.rows(), map.cols()),
                        value: b.value() as f32,
                    },
                };
                n.handle(CoordinatorInput::Sample(&s), &mut out);
            }
            3 => {
                let field = b.field(cells);
                let centre = b.cell(map.rows(), map.cols());
                let side = if b.u8() < 220 { 3 } else { 5 };
                let patch = Patch::read(&map, &field, Square::new(side).expect("odd"), centre);
                let s = SnapshotReport {
                    agent: AgentId::drone(u32::from(b.u8() % 2)),
                    stamp: b.stamp(t),
                    sequence: b.u32() % 64,
                    filter: if b.u8() < 230 {
                        NoiseKind::NoNoise
                    } else {
                        NoiseKind::Mean
                    },
                    patch,
                };
                n.handle(CoordinatorInput::Snapshot(&s), &mut out);
            }
            4 => {
                t += f64::from(b.u8()) / 4.0;
                let next = (0..3)
                    .map(|k| {
                        let a = if k < 2 {
                            AgentId::asv(k)
                        } else {
                            AgentId::drone(0)
                        };
                        (a, u32::from(b.u8() % 8))
                    })
                    .collect();
                let w = Watermarks {
                    stamp: Stamp::from_secs_f64(t),
                    next,
                };
                n.handle(CoordinatorInput::Tick(&w), &mut out);
            }
            5 => {
                let n_cells = if b.u8() < 230 { cells } else { cells / 2 };
                let mean = b.field(n_cells);
                let stamp = b.now_or_stamp(Stamp::from_secs_f64(t));
                n.handle(CoordinatorInput::Estimate { stamp, mean: &mean }, &mut out);
            }
            6 => {
                let n_cells = if b.u8() < 230 { cells } else { cells + 1 };
                let truth = b.field(n_cells);
                n.handle(CoordinatorInput::Truth(&truth), &mut out);
            }
            7 => {
                let a = b.agent();
                let c = b.claim(l, a, t);
                n.handle(CoordinatorInput::Claim(&c), &mut out);
            }
            _ => {
                if b.u8() & 1 == 0 {
                    wall += f64::from(b.u8()) / 16.0;
                    n.handle(CoordinatorInput::Wall(wall), &mut out);
                } else {
                    t += f64::from(b.u8()) / 4.0;
                    n.handle(CoordinatorInput::Time(Stamp::from_secs_f64(t)), &mut out);
                }
            }
        }
        out.clear();
        let unit = |v: &f32| (0.0..=1.0).contains(v);
        assert!(n.idleness().asv().iter().all(unit));
        assert!(n.idleness().total().iter().all(unit));
        assert!(n.reward_totals().values().all(|r| r.is_finite()));
    }
}

/// The ASV planner's handler (random, lawnmower or greedy) fed a stream of poses, fixes,
/// claims, guidance maps and clock steps cut from the input. Whatever comes in, it never
/// panics, every goal it sends is a water cell and every claim's reward is finite.
pub fn planner(data: &[u8]) {
    let mut b = Bytes::new(data);
    let l = pond();
    let planner = match b.u8() % 3 {
        0 => AsvPlanner::Random,
        1 => AsvPlanner::Lawnmower,
        _ => AsvPlanner::Greedy,
    };
    let mut n = AsvNode::new(
        l.clone(),
        Roster::simulated(3, 1),
        AsvParams {
            planner,
            ..AsvParams::default()
        },
        AsvConfig {
            agent: AgentId::asv(0),
            lockstep: b.u8() & 1 == 0,
            seed: u64::from(b.u8()),
            kinematics: Kinematics {
                cell_size_m: 20.0,
                ..Kinematics::default()
            },
            horizon_s: 600.0,
            rewards: RewardModel::default(),
        },
    );
    let cells = l.map.rows() * l.map.cols();
    let mut out = Vec::new();
    let (mut t, mut wall) = (0.0f64, 0.0f64);
    for _ in 0..192 {
        if b.is_empty() {
            break;
        }
        match b.u8() % 7 {
            0 | 1 => {
                let poses = b.poses(l, Some(AgentId::asv(0)), 4, t);
                n.handle(AsvInput::Poses(&poses), &mut out);
            }
            2 => {
                let at = b.fix(l);
                let stamp = b.stamp(t);
                n.handle(AsvInput::Fix { stamp, at }, &mut out);
            }
            3 => {
                let a = b.agent();
                let c = b.claim(l, a, t);
                n.handle(AsvInput::Claim(&c), &mut out);
            }
            4 => {
                let (map, field, stamp) = b.guidance(cells, cells - 1, t);
                n.handle(
                    AsvInput::Guidance {
                        map,
                        stamp,
                        field: &field,
                    },
                    &mut out,
                );
            }
            5 => {
                wall += f64::from(b.u8()) / 16.0;
                n.handle(AsvInput::Wall(wall), &mut out);
            }
            _ => {
                t += f64::from(b.u8()) / 2.0;
                n.handle(AsvInput::Time(Stamp::from_secs_f64(t)), &mut out);
            }
        }
        for o in out.drain(..) {
            match o {
                AsvOutput::Goal(g) => assert!(l.map.is_water(g.cell), "a goal on water"),
                AsvOutput::Claim(c) => assert!(c.score.is_finite()),
                AsvOutput::Pose(_) | AsvOutput::Rejected(_) => {}
            }
        }
    }
}

/// The drone camera's handler (random or idleness planner, any filter) fed a stream of
/// captures, poses, fixes, claims, guidance maps and clock steps cut from the input.
/// Whatever comes in, it never panics, every snapshot it sends holds finite values in [0, 1]
/// and every goal is a water cell.
pub fn camera(data: &[u8]) {
    let mut b = Bytes::new(data);
    let l = pond();
    let noise = match b.u8() % 3 {
        0 => NoiseKind::NoNoise,
        1 => NoiseKind::Mean,
        _ => NoiseKind::FishEye,
    };
    let planner = if b.u8() & 1 == 0 {
        DronePlanner::Random
    } else {
        DronePlanner::Idleness
    };
    let mut n = DroneNode::new(
        l.clone(),
        Roster::simulated(1, 2),
        &DroneParams {
            noise,
            planner,
            ..DroneParams::default()
        },
        DroneConfig {
            agent: AgentId::drone(0),
            lockstep: b.u8() & 1 == 0,
            seed: u64::from(b.u8()),
            kinematics: Kinematics {
                cell_size_m: 20.0,
                ..Kinematics::default()
            },
            horizon_s: 600.0,
            side: 5,
            rewards: RewardModel::default(),
        },
    );
    let cells = l.map.rows() * l.map.cols();
    let mut out = Vec::new();
    let (mut t, mut wall) = (0.0f64, 0.0f64);
    for _ in 0..192 {
        if b.is_empty() {
            break;
        }
        match b.u8() % 7 {
            0 | 1 => {
                let field = b.field(cells);
                let centre = b.cell(l.map.rows(), l.map.cols());
                let side = if b.u8() < 220 { 5 } else { 3 };
                let mut patch =
                    Patch::read(&l.map, &field, Square::new(side).expect("odd"), centre);
                if b.u8() > 240 {
                    patch.values.pop();
                }
                let c = SnapshotReport {
                    agent: if b.u8() < 220 {
                        AgentId::drone(0)
                    } else {
                        b.agent()
                    },
                    stamp: b.stamp(t),
                    sequence: b.u32(),
                    filter: if b.u8() < 230 {
                        NoiseKind::NoNoise
                    } else {
                        NoiseKind::FishEye
                    },
                    patch,
                };
                n.handle(DroneInput::Capture(&c), &mut out);
            }
            2 => {
                let poses = b.poses(l, Some(AgentId::drone(0)), 3, t);
                n.handle(DroneInput::Poses(&poses), &mut out);
            }
            3 => {
                let at = b.fix(l);
                let stamp = b.stamp(t);
                n.handle(DroneInput::Fix { stamp, at }, &mut out);
            }
            4 => {
                let a = b.agent();
                let c = b.claim(l, a, t);
                n.handle(DroneInput::Claim(&c), &mut out);
            }
            5 => {
                let (map, field, stamp) = b.guidance(cells, cells + 3, t);
                n.handle(
                    DroneInput::Guidance {
                        map,
                        stamp,
                        field: &field,
                    },
                    &mut out,
                );
            }
            _ => {
                if b.u8() & 1 == 0 {
                    wall += f64::from(b.u8()) / 16.0;
                    n.handle(DroneInput::Wall(wall), &mut out);
                } else {
                    t += f64::from(b.u8()) / 2.0;
                    n.handle(DroneInput::Time(Stamp::from_secs_f64(t)), &mut out);
                }
            }
        }
        for o in out.drain(..) {
            match o {
                DroneOutput::Snapshot(s) => {
                    assert!(s.patch.values.iter().all(|v| (0.0..=1.0).contains(v)))
                }
                DroneOutput::Goal(g) => assert!(l.map.is_water(g.cell), "a goal on water"),
                DroneOutput::Claim(_) | DroneOutput::Pose(_) | DroneOutput::Rejected(_) => {}
            }
        }
    }
}

/// The monitor's handler fed a stream of metrics, maps, poses, goals, statuses and clock
/// steps cut from the input. Whatever comes in, it never panics, and what it keeps to show
/// is finite: every kept map value, pose and goal, every trail cell on the map.
pub fn monitor(data: &[u8]) {
    let mut b = Bytes::new(data);
    let l = pond();
    let mut n = MonitorNode::for_fleet(l.map.clone(), Roster::simulated(2, 1));
    let cells = l.map.rows() * l.map.cols();
    let mut out = Vec::new();
    let (mut t, mut wall) = (0.0f64, 0.0f64);
    for _ in 0..192 {
        if b.is_empty() {
            break;
        }
        match b.u8() % 6 {
            0 => {
                t += f64::from(b.u8());
                let m = MetricsReport {
                    stamp: b.stamp(t),
                    event_index: u64::from(b.u32()),
                    sim_time_s: if b.u8() < 230 { t } else { b.any_f64() },
                    coverage: b.value(),
                    mean_asv_idleness: b.value(),
                    mean_total_idleness: b.value(),
                    weighted_idleness: b.value(),
                    estimate_mse: b.value(),
                    estimate_rmse: b.value(),
                    estimate_w_rmse: if b.u8() < 128 { f64::NAN } else { b.value() },
                    asvs_online: u32::from(b.u8() % 4),
                    drones_online: u32::from(b.u8() % 3),
                };
                n.handle(MonitorInput::Metrics(&m), &mut out);
            }
            1 => {
                let n_cells = if b.u8() < 230 { cells } else { cells / 3 };
                let f = b.field(n_cells);
                let input = match b.u8() % 4 {
                    0 => MonitorInput::Estimate(&f),
                    1 => MonitorInput::AsvIdleness(&f),
                    2 => MonitorInput::TotalIdleness(&f),
                    _ => MonitorInput::Truth(&f),
                };
                n.handle(input, &mut out);
            }
            2 => {
                let poses = b.poses(l, None, 4, t);
                n.handle(MonitorInput::Poses(&poses), &mut out);
            }
            3 => {
                let a = b.agent();
                let g = Enu::new(b.value() * 200.0, b.value() * 200.0);
                n.handle(MonitorInput::Goal(a, g), &mut out);
            }
            4 => {
                let name =
                    ["/estimator", "/coordinator", "/world_sim", ""][usize::from(b.u8() % 4)];
                n.handle(MonitorInput::Status(name), &mut out);
            }
            _ => {
                wall += if b.u8() < 240 {
                    f64::from(b.u8()) / 16.0
                } else {
                    b.any_f64()
                };
                n.handle(MonitorInput::Wall(wall), &mut out);
            }
        }
        out.clear();
    }
    for f in [&n.estimate, &n.asv_idleness, &n.total_idleness, &n.truth]
        .into_iter()
        .flatten()
    {
        assert_eq!(f.len(), cells);
        assert!(f.iter().all(|v| v.is_finite()));
    }
    for p in n.poses.values() {
        assert!(p.position.x.is_finite() && p.position.y.is_finite() && p.yaw.is_finite());
    }
    assert!(n.goals.values().all(|g| g.x.is_finite() && g.y.is_finite()));
    for kind in [AgentKind::Asv, AgentKind::Drone] {
        for trail in n.trails.of_kind(kind) {
            assert!(trail.iter().all(|&c| l.map.contains(c)));
        }
    }
    assert!(n.metrics.iter().all(|m| (0.0..=1.0).contains(&m.coverage)));
}
