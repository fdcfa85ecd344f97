//! Every inbound message type from its payload bytes, through the decode its subscription
//! runs ([`crate::wire`]) and the conversion its node runs ([`crate::convert`]): the whole
//! edge a byte from the network crosses before a core sees it, callable without DDS. The
//! fuzz targets (`fuzz/`) and the intake tests drive it; [`Edge::example`] gives each type a
//! valid payload to mutate.
use hetpatrol_grid::{Cell, Georeference, GridMap, NoiseKind, Patch, Sample};
use hetpatrol_msgs::geometry_msgs::PoseStamped;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, GoalClaim, LockstepTick, WaterSample};
use hetpatrol_msgs::rosgraph_msgs::Clock;
use hetpatrol_msgs::sensor_msgs::{Image, NavSatFix};
use hetpatrol_msgs::std_msgs::Float32MultiArray;
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_protocol::{
    AgentId, Claim, Goal, Reject, RejectKind, SampleReport, SnapshotReport, Stamp, VehiclePose,
    Watermarks,
};
use serde::de::DeserializeOwned;

use crate::convert as cv;
use crate::wire;

/// Every inbound message type, by the topics that carry it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inbound {
    /// `<asv>/water_sample` (estimator, coordinator).
    Sample,
    /// `<drone>/snapshot` (estimator, coordinator).
    Snapshot,
    /// `/tf` (every node).
    Tf,
    /// `<vehicle>/pose` from a real vehicle (world, planners).
    Pose,
    /// `<vehicle>/fix` from a real vehicle.
    Fix,
    /// `<vehicle>/goal` (world, vehicle bridges).
    Goal,
    /// `/goal_claims` (planners, world).
    Claim,
    /// `/lockstep/tick`.
    Tick,
    /// `/clock`.
    Clock,
    /// `/importance_estimate` and `/idleness/*` arrays (planners, world).
    Array,
    /// `/importance_estimate/image`, `/ground_truth/image` (coordinator, planners).
    Image,
}

impl Inbound {
    /// All of them.
    pub const ALL: [Inbound; 11] = [
        Inbound::Sample,
        Inbound::Snapshot,
        Inbound::Tf,
        Inbound::Pose,
        Inbound::Fix,
        Inbound::Goal,
        Inbound::Claim,
        Inbound::Tick,
        Inbound::Clock,
        Inbound::Array,
        Inbound::Image,
    ];

    /// Its fuzz target's name (`fuzz/fuzz_targets/<name>.rs`, `fuzz/corpus/<name>/`).
    pub fn name(self) -> &'static str {
        match self {
            Inbound::Sample => "sample",
            Inbound::Snapshot => "snapshot",
            Inbound::Tf => "tf",
            Inbound::Pose => "pose",
            Inbound::Fix => "fix",
            Inbound::Goal => "goal",
            Inbound::Claim => "claim",
            Inbound::Tick => "tick",
            Inbound::Clock => "clock",
            Inbound::Array => "array",
            Inbound::Image => "image",
        }
    }
}

/// What the edge made of one payload.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Not a message of the type: the subscription drops it.
    Undecodable,
    /// Decoded, and refused for this reason.
    Refused(RejectKind),
    /// Decoded and converted: a core would see it.
    Accepted,
}

fn outcome<T>(r: Result<T, Reject>) -> Outcome {
    match r {
        Ok(_) => Outcome::Accepted,
        Err(e) => Outcome::Refused(e.kind),
    }
}

/// The edge of a node on one lake. Topic-owned messages are taken as arriving on the topics
/// of `asv_0` and `drone_0`.
#[derive(Clone, Copy, Debug)]
pub struct Edge<'a> {
    /// The lake.
    pub map: &'a GridMap,
    /// Its georeference.
    pub georef: &'a Georeference,
}

impl Edge<'_> {
    /// Runs `payload` through the decode and the conversion of `kind`.
    pub fn intake(&self, kind: Inbound, payload: &[u8]) -> Outcome {
        fn decoded<T: DeserializeOwned>(p: &[u8]) -> Option<T> {
            wire::decode::<T>(p).ok()
        }
        let (asv, drone) = (AgentId::asv(0), AgentId::drone(0));
        let (g, map) = (self.georef, self.map);
        let out = match kind {
            Inbound::Sample => decoded::<WaterSample>(payload)
                .map(|m| outcome(cv::sample_from_msg(g, &m, asv, |_| None))),
            Inbound::Snapshot => decoded::<DroneSnapshot>(payload)
                .map(|m| outcome(cv::snapshot_from_msg(map, &m, drone))),
            Inbound::Tf => decoded::<TFMessage>(payload).map(|m| {
                let (poses, rejects) = cv::poses_from_tf(g, &m);
                // A transform becomes a pose or a refusal, never both.
                debug_assert!(poses.len() + rejects.len() <= m.transforms.len());
                match rejects.first() {
                    Some(r) => Outcome::Refused(r.kind),
                    None => Outcome::Accepted,
                }
            }),
            Inbound::Pose => {
                decoded::<PoseStamped>(payload).map(|m| outcome(cv::pose_from_msg(g, asv, &m)))
            }
            Inbound::Fix => {
                decoded::<NavSatFix>(payload).map(|m| outcome(cv::pose_from_fix(g, drone, &m)))
            }
            Inbound::Goal => {
                decoded::<PoseStamped>(payload).map(|m| outcome(cv::goal_from_msg(g, asv, &m)))
            }
            Inbound::Claim => {
                decoded::<GoalClaim>(payload).map(|m| outcome(cv::claim_from_msg(g, &m)))
            }
            Inbound::Tick => {
                decoded::<LockstepTick>(payload).map(|m| outcome(cv::watermarks_from_msg(&m)))
            }
            Inbound::Clock => decoded::<Clock>(payload).map(|m| {
                outcome(
                    m.clock
                        .validate()
                        .map_err(cv::malformed)
                        .map(|()| cv::stamp_of(m.clock)),
                )
            }),
            Inbound::Array => decoded::<Float32MultiArray>(payload)
                .map(|m| outcome(cv::field_from_array(map, &m))),
            Inbound::Image => {
                decoded::<Image>(payload).map(|m| outcome(cv::field_from_image(map, &m)))
            }
        };
        out.unwrap_or(Outcome::Undecodable)
    }

    /// A water cell, picked by `k`.
    fn water(&self, k: usize) -> Cell {
        let cells = self.map.water_cells();
        cells[k % cells.len().max(1)]
    }

    /// A valid payload of `kind`, as our own publishers send it.
    pub fn example(&self, kind: Inbound) -> Vec<u8> {
        let g = self.georef;
        let at = Stamp::from_secs_f64(3.0);
        let cell = self.water(17);
        let pose = VehiclePose {
            agent: AgentId::asv(0),
            stamp: at,
            cell,
            position: g.cell_to_enu(cell),
            yaw: 0.5,
        };
        let field = |v: f32| vec![v; self.map.rows() * self.map.cols()];
        match kind {
            Inbound::Sample => wire::encode(&cv::sample_msg(
                g,
                &SampleReport {
                    agent: AgentId::asv(0),
                    stamp: at,
                    sequence: 4,
                    sample: Sample {
                        cell: self.water(11),
                        value: 0.4,
                    },
                },
            )),
            Inbound::Snapshot => wire::encode(&cv::snapshot_msg(&SnapshotReport {
                agent: AgentId::drone(0),
                stamp: at,
                sequence: 2,
                filter: NoiseKind::NoNoise,
                patch: Patch {
                    centre: self.water(90),
                    side: 9,
                    values: vec![0.7; 81],
                    valid: vec![true; 81],
                },
            })),
            Inbound::Tf => wire::encode(&cv::tf_msg(&[pose])),
            Inbound::Pose => wire::encode(&cv::pose_msg(&pose)),
            Inbound::Fix => wire::encode(&cv::fix_msg(
                g,
                &VehiclePose {
                    agent: AgentId::drone(0),
                    ..pose
                },
            )),
            Inbound::Goal => wire::encode(&cv::goal_msg(
                g,
                &Goal {
                    agent: AgentId::asv(0),
                    stamp: at,
                    cell: self.water(40),
                },
            )),
            Inbound::Claim => wire::encode(&cv::claim_msg(
                g,
                &Claim {
                    agent: AgentId::asv(1),
                    stamp: at,
                    cell: self.water(5),
                    score: 1.5,
                },
            )),
            Inbound::Tick => wire::encode(&cv::tick_msg(&Watermarks {
                stamp: at,
                next: vec![(AgentId::asv(0), 5), (AgentId::drone(0), 3)],
            })),
            Inbound::Clock => wire::encode(&Clock {
                clock: cv::time_of(at),
            }),
            Inbound::Array => wire::encode(&cv::grid_array(self.map, &field(0.25))),
            Inbound::Image => wire::encode(&cv::field_image(self.map, &field(0.5), at)),
        }
    }
}
