//! What rviz2 shows of the fleet: each vehicle as a shape with its label, its trail, a drone's
//! camera square and the goal its planner sent, as one `MarkerArray`; and each vehicle's track
//! as a `nav_msgs/Path`. Everything is in the `map` frame (ENU, metres, REP-105).
//!
//! Each vehicle has its own namespace (its agent id) with fixed ids, so every array replaces
//! the last one in place: [`VEHICLE`], [`LABEL`], [`TRAIL`], [`CAMERA`], [`GOAL`].
use std::collections::BTreeMap;

use hetpatrol_grid::{Cell, Enu, Georeference};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion, Vector3};
use hetpatrol_msgs::nav_msgs::Path;
use hetpatrol_msgs::std_msgs::{ColorRGBA, Header, FRAME_MAP};
use hetpatrol_msgs::visualization_msgs::{Marker, MarkerArray};
use hetpatrol_protocol::{AgentId, AgentKind, VehiclePose};

use crate::Trails;

/// Marker id of the vehicle's shape: a sphere for an ASV, a cube for a drone.
pub const VEHICLE: i32 = 0;
/// Marker id of its label, its agent id.
pub const LABEL: i32 = 1;
/// Marker id of its trail, a line through the cells it stood on.
pub const TRAIL: i32 = 2;
/// Marker id of a drone's camera square.
pub const CAMERA: i32 = 3;
/// Marker id of the arrow to its goal.
pub const GOAL: i32 = 4;

/// What the markers are drawn from.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    /// The grid's place in `map`.
    pub georef: &'a Georeference,
    /// The trails.
    pub trails: &'a Trails,
    /// Each vehicle's latest pose.
    pub poses: &'a BTreeMap<AgentId, VehiclePose>,
    /// Each vehicle's latest goal, in `map`.
    pub goals: &'a BTreeMap<AgentId, Enu>,
    /// A drone camera's side, in cells.
    pub camera_side: usize,
    /// The stamp of the markers.
    pub stamp: Time,
}

/// A vehicle's colour: ASVs from a warm palette, drones from a cool one, by index.
pub fn colour(a: AgentId) -> ColorRGBA {
    const ASV: [[f32; 3]; 4] = [
        [1.0, 0.5, 0.05],
        [0.17, 0.63, 0.17],
        [0.84, 0.15, 0.16],
        [0.58, 0.4, 0.74],
    ];
    const DRONE: [[f32; 3]; 3] = [[0.12, 0.47, 0.71], [0.09, 0.75, 0.81], [0.0, 0.2, 0.55]];
    let [r, g, b] = match a.kind {
        AgentKind::Asv => ASV[a.index as usize % ASV.len()],
        AgentKind::Drone => DRONE[a.index as usize % DRONE.len()],
    };
    ColorRGBA { r, g, b, a: 1.0 }
}

fn point(p: Enu, z: f64) -> Point {
    Point { x: p.x, y: p.y, z }
}

/// Height of a drone's shape above the water, metres (for the view only).
const DRONE_Z_CELLS: f64 = 2.0;

/// The markers of every vehicle with a pose.
pub fn markers(v: &View<'_>) -> MarkerArray {
    let cell = v.georef.cell_size_m();
    let mut out = Vec::new();
    for (&a, pose) in v.poses {
        let ns = a.to_string();
        let z = match a.kind {
            AgentKind::Asv => 0.0,
            AgentKind::Drone => DRONE_Z_CELLS * cell,
        };
        let base = Marker {
            header: Header {
                stamp: v.stamp,
                frame_id: FRAME_MAP.to_owned(),
            },
            ns: ns.clone(),
            action: Marker::ADD,
            pose: Pose {
                orientation: Quaternion::default(),
                ..Pose::default()
            },
            color: colour(a),
            ..Marker::default()
        };
        let at = Pose {
            position: point(pose.position, z),
            orientation: Quaternion::default(),
        };
        out.push(Marker {
            id: VEHICLE,
            r#type: match a.kind {
                AgentKind::Asv => Marker::SPHERE,
                AgentKind::Drone => Marker::CUBE,
            },
            pose: at,
            scale: Vector3 {
                x: 1.5 * cell,
                y: 1.5 * cell,
                z: 0.5 * cell,
            },
            ..base.clone()
        });
        out.push(Marker {
            id: LABEL,
            r#type: Marker::TEXT_VIEW_FACING,
            pose: Pose {
                position: point(pose.position, z + 2.0 * cell),
                orientation: Quaternion::default(),
            },
            scale: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 1.5 * cell,
            },
            text: ns.clone(),
            ..base.clone()
        });
        let trail: Vec<Point> = sent(v.trails.of(a))
            .iter()
            .map(|&c| point(v.georef.cell_to_enu(c), z))
            .collect();
        if trail.len() >= 2 {
            out.push(Marker {
                id: TRAIL,
                r#type: Marker::LINE_STRIP,
                scale: Vector3 {
                    x: 0.3 * cell,
                    y: 0.0,
                    z: 0.0,
                },
                points: trail,
                ..base.clone()
            });
        }
        if a.kind == AgentKind::Drone {
            let c = v.georef.cell_to_enu(pose.cell);
            let h = v.camera_side as f64 * cell / 2.0;
            let corners = [(-h, -h), (h, -h), (h, h), (-h, h), (-h, -h)];
            out.push(Marker {
                id: CAMERA,
                r#type: Marker::LINE_STRIP,
                scale: Vector3 {
                    x: 0.3 * cell,
                    y: 0.0,
                    z: 0.0,
                },
                points: corners
                    .iter()
                    .map(|&(dx, dy)| Point {
                        x: c.x + dx,
                        y: c.y + dy,
                        z: 0.0,
                    })
                    .collect(),
                ..base.clone()
            });
        }
        if let Some(&g) = v.goals.get(&a) {
            out.push(Marker {
                id: GOAL,
                r#type: Marker::ARROW,
                scale: Vector3 {
                    x: 0.3 * cell,
                    y: 0.8 * cell,
                    z: 0.8 * cell,
                },
                points: vec![point(pose.position, z), point(g, z)],
                ..base.clone()
            });
        }
    }
    MarkerArray { markers: out }
}

/// Cells of a trail that a marker or a path carries: the newest.
///
/// Every message a writer sends stays in its history until its readers acknowledge it (up to
/// `hetpatrol_msgs::topics::VIEW_RETAINED` of them without any reader), and a late joiner
/// wants the newest stretch of track, not the whole patrol's, sent every second.
pub const TRAIL_SENT: usize = 1_000;

fn sent(trail: &[Cell]) -> &[Cell] {
    &trail[trail.len().saturating_sub(TRAIL_SENT)..]
}

/// Vehicle `a`'s track: the centres of the newest [`TRAIL_SENT`] cells it stood on, oldest
/// first.
pub fn path(v: &View<'_>, a: AgentId) -> Path {
    let header = Header {
        stamp: v.stamp,
        frame_id: FRAME_MAP.to_owned(),
    };
    Path {
        header: header.clone(),
        poses: sent(v.trails.of(a))
            .iter()
            .map(|&c| PoseStamped {
                header: header.clone(),
                pose: Pose {
                    position: point(v.georef.cell_to_enu(c), 0.0),
                    orientation: Quaternion::default(),
                },
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_grid::{Cell, LatLon};
    use hetpatrol_protocol::Stamp;

    #[test]
    fn each_vehicle_gets_its_shape_label_trail_camera_and_goal() {
        // 10 m cells: the centre of cell (row r, col c) of a 5×4 grid is at
        // x = 10·c + 5, y = 10·(rows − 1 − r) + 5 (rows counted from the north).
        let g = Georeference::new(LatLon::new(-25.3, -57.4), 10.0, 5, 4).unwrap();
        let mut trails = Trails::default();
        let (asv, drone) = (AgentId::asv(1), AgentId::drone(0));
        let pose = |a, c: Cell| VehiclePose {
            agent: a,
            stamp: Stamp::ZERO,
            cell: c,
            position: g.cell_to_enu(c),
            yaw: 0.0,
        };
        trails.record(&[pose(asv, Cell::new(4, 0)), pose(asv, Cell::new(3, 1))]);
        trails.record(&[pose(drone, Cell::new(2, 2))]);
        let poses = BTreeMap::from([
            (asv, pose(asv, Cell::new(3, 1))),
            (drone, pose(drone, Cell::new(2, 2))),
        ]);
        let goals = BTreeMap::from([(asv, Enu::new(35.0, 45.0))]);
        let v = View {
            georef: &g,
            trails: &trails,
            poses: &poses,
            goals: &goals,
            camera_side: 3,
            stamp: Time { sec: 7, nanosec: 0 },
        };
        let m = markers(&v).markers;
        let of = |ns: &str| -> Vec<(i32, i32)> {
            m.iter()
                .filter(|k| k.ns == ns)
                .map(|k| (k.id, k.r#type))
                .collect()
        };
        assert_eq!(
            of("asv_1"),
            [
                (VEHICLE, Marker::SPHERE),
                (LABEL, Marker::TEXT_VIEW_FACING),
                (TRAIL, Marker::LINE_STRIP),
                (GOAL, Marker::ARROW)
            ]
        );
        // One cell of trail draws no line; the camera square is drawn.
        assert_eq!(
            of("drone_0"),
            [
                (VEHICLE, Marker::CUBE),
                (LABEL, Marker::TEXT_VIEW_FACING),
                (CAMERA, Marker::LINE_STRIP)
            ]
        );
        let trail = m.iter().find(|k| k.ns == "asv_1" && k.id == TRAIL).unwrap();
        let xy: Vec<(f64, f64)> = trail.points.iter().map(|p| (p.x, p.y)).collect();
        assert_eq!(xy, [(5.0, 5.0), (15.0, 15.0)]);
        let label = m.iter().find(|k| k.ns == "asv_1" && k.id == LABEL).unwrap();
        assert_eq!(label.text, "asv_1");
        let camera = m.iter().find(|k| k.id == CAMERA).unwrap();
        // Cell (2, 2) is centred at (25, 25); a 3-cell camera spans 15..35 both ways.
        let xy: Vec<(f64, f64)> = camera.points.iter().map(|p| (p.x, p.y)).collect();
        assert_eq!(
            xy,
            [
                (10.0, 10.0),
                (40.0, 10.0),
                (40.0, 40.0),
                (10.0, 40.0),
                (10.0, 10.0)
            ]
        );
        let goal = m.iter().find(|k| k.id == GOAL).unwrap();
        assert_eq!((goal.points[1].x, goal.points[1].y), (35.0, 45.0));
        assert!(m
            .iter()
            .all(|k| k.header.frame_id == "map" && k.header.stamp.sec == 7));
        let p = path(&v, asv);
        assert_eq!(p.poses.len(), 2);
        assert_eq!(p.header.frame_id, "map");
        assert_eq!(p.poses[1].pose.position.x, 15.0);
    }
}
