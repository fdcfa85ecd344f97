/*!
Pure translations between ROS messages and the core types of `hetpatrol_protocol`, with every
check a message gets at the edge. Nothing here touches DDS, so every conversion is unit-tested
directly; a message that fails becomes a [`Reject`] with its reason and never reaches a core.

Frames and grids:

* Positions are in the `map` frame (ENU, metres, origin the grid's south-west corner) or in
  WGS-84; a position in a vehicle's `<agent>/base_link` frame is resolved through that
  vehicle's latest pose. Anything else is [`RejectKind::WrongFrame`].
* Each vehicle's pose on `/tf` is the transform `map → <agent>/base_link`.
* `std_msgs/Float32MultiArray` grids are row-major over the grid, row 0 = north, dims labelled
  `rows`, `cols`.
* `nav_msgs/OccupancyGrid` data is row-major from the **south-west** corner (the `map` frame
  origin), x (east, columns) fastest, so its first row is the grid's last row.
* `sensor_msgs/Image` (`32FC1`, little endian) is row-major from the top, like the grid.
*/
use hetpatrol_grid::{Cell, Enu, Georeference, GridMap, LatLon, NoiseKind, Patch};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::geometry_msgs::{
    Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use hetpatrol_msgs::hetpatrol_msgs::{
    DroneSnapshot, GoalClaim, LockstepTick, MapDatum, WaterSample,
};
use hetpatrol_msgs::mavros_msgs::GlobalPositionTarget;
use hetpatrol_msgs::nav_msgs::{
    occupancy_from_fraction, MapMetaData, OccupancyGrid, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED,
    OCCUPANCY_UNKNOWN,
};
use hetpatrol_msgs::sensor_msgs::{Image, NavSatFix, NavSatStatus};
use hetpatrol_msgs::std_msgs::{Float32MultiArray, Header, FRAME_MAP};
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::MsgError;
use hetpatrol_protocol::{
    AgentId, Claim, Goal, Reject, RejectKind, SampleReport, SnapshotReport, Stamp, VehiclePose,
    Watermarks,
};

/// A message validator's error as a reject, with the counter label of its kind.
pub fn malformed(e: MsgError) -> Reject {
    let kind = match &e {
        MsgError::NonFinite { .. } | MsgError::NonFiniteAt { .. } | MsgError::NonFiniteTime(_) => {
            RejectKind::NonFinite
        }
        MsgError::Length { .. } | MsgError::SnapshotSide(_) => RejectKind::WrongSize,
        MsgError::CellOutsideGrid { .. } | MsgError::NegativeCell { .. } => RejectKind::OffMap,
        MsgError::EmptyAgentId | MsgError::InvalidAgentId(_) => RejectKind::UnknownAgent,
        MsgError::UnknownNoiseFilter(_) => RejectKind::WrongFilter,
        MsgError::FrameId { .. } => RejectKind::WrongFrame,
        MsgError::OutsideUnitRange { .. } | MsgError::LatLon { .. } => RejectKind::OutOfRange,
        _ => RejectKind::Malformed,
    };
    Reject::new(kind, e.to_string())
}

/// A message stamp as a core stamp.
pub fn stamp_of(t: Time) -> Stamp {
    Stamp::from_nanos(t.as_nanos())
}

/// A core stamp as a message stamp (negative stamps, which no core makes, become 0).
pub fn time_of(s: Stamp) -> Time {
    Time::from_nanos(s.nanos().max(0)).unwrap_or(Time {
        sec: i32::MAX,
        nanosec: 0,
    })
}

fn header(frame: &str, s: Stamp) -> Header {
    Header {
        stamp: time_of(s),
        frame_id: frame.to_owned(),
    }
}

/// The agent a topic belongs to, checked against the id a message carries.
///
/// # Errors
/// [`RejectKind::UnknownAgent`] when they differ or the id is not an agent's.
pub fn agent_on_topic(expected: AgentId, found: &str) -> Result<AgentId, Reject> {
    let a = AgentId::parse(found)?;
    if a == expected {
        Ok(a)
    } else {
        Err(Reject::new(
            RejectKind::UnknownAgent,
            format!("agent id {found:?} on a topic of {expected}"),
        ))
    }
}

fn finite_point(p: &Point) -> Result<(), Reject> {
    for (field, value) in [
        ("position.x", p.x),
        ("position.y", p.y),
        ("position.z", p.z),
    ] {
        if !value.is_finite() {
            return Err(malformed(MsgError::NonFinite { field, value }));
        }
    }
    Ok(())
}

/// The cell of a `map`-frame position.
///
/// # Errors
/// [`RejectKind::NonFinite`], or [`RejectKind::OffMap`] for a point off the grid.
pub fn cell_at(georef: &Georeference, p: Enu) -> Result<Cell, Reject> {
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err(Reject::new(
            RejectKind::NonFinite,
            format!("position ({}, {}) m is not finite", p.x, p.y),
        ));
    }
    georef.enu_to_cell(p).ok_or_else(|| {
        Reject::new(
            RejectKind::OffMap,
            format!("position ({:.1}, {:.1}) m is off the map", p.x, p.y),
        )
    })
}

/// Where a position given in `frame` is in `map`: `map` itself, or a vehicle's body frame
/// (`asv_0/base_link`) resolved through `vehicle_pose`, that vehicle's latest pose.
///
/// # Errors
/// [`RejectKind::WrongFrame`] for a frame neither resolves.
pub fn resolve_frame(
    frame: &str,
    p: &Point,
    vehicle_pose: impl Fn(AgentId) -> Option<VehiclePose>,
) -> Result<Enu, Reject> {
    finite_point(p)?;
    if frame == FRAME_MAP {
        return Ok(Enu::new(p.x, p.y));
    }
    let vehicle = frame
        .strip_suffix("/base_link")
        .and_then(|a| AgentId::parse(a).ok());
    match vehicle.and_then(vehicle_pose) {
        Some(v) => {
            let (s, c) = v.yaw.sin_cos();
            Ok(Enu::new(
                v.position.x + c * p.x - s * p.y,
                v.position.y + s * p.x + c * p.y,
            ))
        }
        None => Err(Reject::new(
            RejectKind::WrongFrame,
            format!("frame {frame:?} is neither `map` nor a known vehicle's base_link"),
        )),
    }
}

/// A vehicle's `<ns>/pose` as its pose.
///
/// # Errors
/// A bad stamp or frame, a non-finite or off-map position.
pub fn pose_from_msg(
    georef: &Georeference,
    agent: AgentId,
    msg: &PoseStamped,
) -> Result<VehiclePose, Reject> {
    msg.header.stamp.validate().map_err(malformed)?;
    if msg.header.frame_id != FRAME_MAP {
        return Err(Reject::new(
            RejectKind::WrongFrame,
            format!(
                "pose of {agent} in frame {:?}, not `map`",
                msg.header.frame_id
            ),
        ));
    }
    finite_point(&msg.pose.position)?;
    let q = msg.pose.orientation;
    if ![q.x, q.y, q.z, q.w].iter().all(|v| v.is_finite()) {
        return Err(Reject::new(
            RejectKind::NonFinite,
            format!("orientation of {agent} is not finite"),
        ));
    }
    let position = Enu::new(msg.pose.position.x, msg.pose.position.y);
    Ok(VehiclePose {
        agent,
        stamp: stamp_of(msg.header.stamp),
        cell: cell_at(georef, position)?,
        position,
        yaw: q.yaw(),
    })
}

/// A vehicle's pose as `<ns>/pose`.
pub fn pose_msg(p: &VehiclePose) -> PoseStamped {
    PoseStamped {
        header: header(FRAME_MAP, p.stamp),
        pose: Pose {
            position: Point {
                x: p.position.x,
                y: p.position.y,
                z: 0.0,
            },
            orientation: Quaternion::from_yaw(p.yaw),
        },
    }
}

/// Vehicle poses as one TF message: `map → <agent>/base_link` each.
pub fn tf_msg(poses: &[VehiclePose]) -> TFMessage {
    TFMessage {
        transforms: poses
            .iter()
            .map(|p| TransformStamped {
                header: header(FRAME_MAP, p.stamp),
                child_frame_id: p.agent.base_link(),
                transform: Transform {
                    translation: Vector3 {
                        x: p.position.x,
                        y: p.position.y,
                        z: 0.0,
                    },
                    rotation: Quaternion::from_yaw(p.yaw),
                },
            })
            .collect(),
    }
}

/// The vehicle poses in a TF message. Transforms that are not `map → <agent>/base_link` are
/// other tools' and skipped; malformed vehicle transforms are refused one by one.
pub fn poses_from_tf(georef: &Georeference, msg: &TFMessage) -> (Vec<VehiclePose>, Vec<Reject>) {
    let mut poses = Vec::with_capacity(msg.transforms.len());
    let mut rejects = Vec::new();
    for t in &msg.transforms {
        let Some(agent) = t
            .child_frame_id
            .strip_suffix("/base_link")
            .and_then(|a| AgentId::parse(a).ok())
        else {
            continue;
        };
        if t.header.frame_id != FRAME_MAP {
            continue;
        }
        let r = (|| {
            t.header.stamp.validate().map_err(malformed)?;
            let v = t.transform.translation;
            let q = t.transform.rotation;
            if ![v.x, v.y, q.x, q.y, q.z, q.w].iter().all(|x| x.is_finite()) {
                return Err(Reject::new(
                    RejectKind::NonFinite,
                    format!("transform of {agent} is not finite"),
                ));
            }
            let position = Enu::new(v.x, v.y);
            Ok(VehiclePose {
                agent,
                stamp: stamp_of(t.header.stamp),
                cell: cell_at(georef, position)?,
                position,
                yaw: q.yaw(),
            })
        })();
        match r {
            Ok(p) => poses.push(p),
            Err(e) => rejects.push(e),
        }
    }
    (poses, rejects)
}

/// A vehicle's pose as its `<ns>/fix`, stamped in its own frame.
pub fn fix_msg(georef: &Georeference, p: &VehiclePose) -> NavSatFix {
    navsat(
        &p.agent.base_link(),
        p.stamp,
        georef.enu_to_latlon(p.position),
    )
}

/// A GNSS fix at `ll`, altitude 0, covariance unknown.
fn navsat(frame: &str, stamp: Stamp, ll: LatLon) -> NavSatFix {
    NavSatFix {
        header: header(frame, stamp),
        status: NavSatStatus {
            status: NavSatStatus::STATUS_FIX,
            service: NavSatStatus::SERVICE_GPS,
        },
        latitude: ll.lat,
        longitude: ll.lon,
        altitude: 0.0,
        position_covariance: [0.0; 9],
        position_covariance_type: NavSatFix::COVARIANCE_TYPE_UNKNOWN,
    }
}

/// Where a fix says the vehicle is.
///
/// # Errors
/// [`RejectKind::NoFix`] for a fix without a fix, or with no position.
pub fn latlon_from_fix(msg: &NavSatFix) -> Result<(Stamp, LatLon), Reject> {
    msg.header.stamp.validate().map_err(malformed)?;
    let at = LatLon::new(msg.latitude, msg.longitude);
    if !msg.status.has_fix() || !at.is_valid() {
        return Err(Reject::new(
            RejectKind::NoFix,
            format!(
                "fix with status {} at {}, {}: no position",
                msg.status.status, msg.latitude, msg.longitude
            ),
        ));
    }
    Ok((stamp_of(msg.header.stamp), at))
}

/// A vehicle's fix as its pose (heading unknown: 0).
///
/// # Errors
/// As [`latlon_from_fix`], or a position off the map.
pub fn pose_from_fix(
    georef: &Georeference,
    agent: AgentId,
    msg: &NavSatFix,
) -> Result<VehiclePose, Reject> {
    let (stamp, at) = latlon_from_fix(msg)?;
    let position = georef.latlon_to_enu(at);
    Ok(VehiclePose {
        agent,
        stamp,
        cell: cell_at(georef, position)?,
        position,
        yaw: 0.0,
    })
}

/// A water sample message as a report, its cell derived from where it was taken (WGS-84 when
/// given, else its position in its frame).
///
/// # Errors
/// The message's own faults, an agent that does not own the topic, a frame that does not
/// resolve, a position off the map.
pub fn sample_from_msg(
    georef: &Georeference,
    msg: &WaterSample,
    topic_agent: AgentId,
    vehicle_pose: impl Fn(AgentId) -> Option<VehiclePose>,
) -> Result<SampleReport, Reject> {
    msg.validate().map_err(malformed)?;
    let agent = agent_on_topic(topic_agent, &msg.agent_id)?;
    let position = match msg.lat_lon() {
        Some((lat, lon)) => georef.latlon_to_enu(LatLon::new(lat, lon)),
        None => resolve_frame(&msg.header.frame_id, &msg.position, vehicle_pose)?,
    };
    Ok(SampleReport {
        agent,
        stamp: stamp_of(msg.header.stamp),
        sequence: msg.sequence,
        sample: hetpatrol_grid::Sample {
            cell: cell_at(georef, position)?,
            value: msg.value,
        },
    })
}

/// A sample report as a message: position at its cell's centre in `map`, and its WGS-84.
pub fn sample_msg(georef: &Georeference, s: &SampleReport) -> WaterSample {
    let p = georef.cell_to_enu(s.sample.cell);
    let ll = georef.enu_to_latlon(p);
    WaterSample {
        header: header(FRAME_MAP, s.stamp),
        agent_id: s.agent.to_string(),
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        latitude: ll.lat,
        longitude: ll.lon,
        value: s.sample.value,
        sequence: s.sequence,
    }
}

/// A raw capture or filtered snapshot as a message.
pub fn snapshot_msg(s: &SnapshotReport) -> DroneSnapshot {
    DroneSnapshot {
        header: header(FRAME_MAP, s.stamp),
        agent_id: s.agent.to_string(),
        centre_row: s.patch.centre.row,
        centre_col: s.patch.centre.col,
        side: s.patch.side as u32,
        noise_filter: s.filter.name().to_owned(),
        values: s.patch.values.clone(),
        valid: s.patch.valid.clone(),
        sequence: s.sequence,
    }
}

/// A snapshot message as a report.
///
/// # Errors
/// The message's own faults, an agent that does not own the topic, a centre off the map.
pub fn snapshot_from_msg(
    map: &GridMap,
    msg: &DroneSnapshot,
    topic_agent: AgentId,
) -> Result<SnapshotReport, Reject> {
    msg.validate_in_grid(map.rows(), map.cols())
        .map_err(malformed)?;
    let agent = agent_on_topic(topic_agent, &msg.agent_id)?;
    let filter = NoiseKind::parse(&msg.noise_filter)
        .map_err(|e| Reject::new(RejectKind::WrongFilter, e.to_string()))?;
    Ok(SnapshotReport {
        agent,
        stamp: stamp_of(msg.header.stamp),
        sequence: msg.sequence,
        filter,
        patch: Patch {
            centre: Cell::new(msg.centre_row, msg.centre_col),
            side: msg.side as usize,
            values: msg.values.clone(),
            valid: msg.valid.clone(),
        },
    })
}

/// A goal as `<ns>/goal`: the centre of its cell in `map`.
pub fn goal_msg(georef: &Georeference, g: &Goal) -> PoseStamped {
    let p = georef.cell_to_enu(g.cell);
    PoseStamped {
        header: header(FRAME_MAP, g.stamp),
        pose: Pose {
            position: Point {
                x: p.x,
                y: p.y,
                z: 0.0,
            },
            orientation: Quaternion::IDENTITY,
        },
    }
}

/// A goal in WGS-84, as `<ns>/goal/fix`.
pub fn goal_fix_msg(georef: &Georeference, g: &Goal) -> NavSatFix {
    navsat(FRAME_MAP, g.stamp, georef.cell_to_latlon(g.cell))
}

/// A goal as a MAVROS position setpoint (`<ns>/mavros/setpoint_raw/global`).
pub fn setpoint_msg(georef: &Georeference, g: &Goal) -> GlobalPositionTarget {
    let ll = georef.cell_to_latlon(g.cell);
    GlobalPositionTarget::position(time_of(g.stamp), ll.lat, ll.lon, 0.0)
}

/// A `<ns>/goal` message as a goal for `agent`.
///
/// # Errors
/// A bad stamp or frame, a position that is not finite or off the map.
pub fn goal_from_msg(
    georef: &Georeference,
    agent: AgentId,
    msg: &PoseStamped,
) -> Result<Goal, Reject> {
    let p = pose_from_msg(georef, agent, msg)?;
    Ok(Goal {
        agent,
        stamp: p.stamp,
        cell: p.cell,
    })
}

/// A claim as a message.
pub fn claim_msg(georef: &Georeference, c: &Claim) -> GoalClaim {
    let p = georef.cell_to_enu(c.cell);
    let ll = georef.enu_to_latlon(p);
    GoalClaim {
        header: header(FRAME_MAP, c.stamp),
        agent_id: c.agent.to_string(),
        goal: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        latitude: ll.lat,
        longitude: ll.lon,
        promised_reward: c.score,
    }
}

/// A claim message as a claim.
///
/// # Errors
/// The message's own faults, an unknown agent, a goal off the map.
pub fn claim_from_msg(georef: &Georeference, msg: &GoalClaim) -> Result<Claim, Reject> {
    msg.validate().map_err(malformed)?;
    let agent = AgentId::parse(&msg.agent_id)?;
    Ok(Claim {
        agent,
        stamp: stamp_of(msg.header.stamp),
        cell: cell_at(georef, Enu::new(msg.goal.x, msg.goal.y))?,
        score: msg.promised_reward,
    })
}

/// Watermarks as a lockstep tick.
pub fn tick_msg(w: &Watermarks) -> LockstepTick {
    LockstepTick {
        header: header(FRAME_MAP, w.stamp),
        agent_ids: w.next.iter().map(|(a, _)| a.to_string()).collect(),
        next_sequence: w.next.iter().map(|&(_, n)| n).collect(),
    }
}

/// A lockstep tick as watermarks.
///
/// # Errors
/// The message's own faults, an id that is not an agent's.
pub fn watermarks_from_msg(msg: &LockstepTick) -> Result<Watermarks, Reject> {
    msg.validate().map_err(malformed)?;
    let mut next = Vec::with_capacity(msg.agent_ids.len());
    for (a, &n) in msg.agent_ids.iter().zip(&msg.next_sequence) {
        next.push((AgentId::parse(a)?, n));
    }
    Ok(Watermarks {
        stamp: stamp_of(msg.header.stamp),
        next,
    })
}

/// The map's datum, latched on `/map/datum`.
pub fn datum_msg(map: &GridMap, georef: &Georeference, stamp: Stamp) -> MapDatum {
    let sw = georef.south_west();
    MapDatum {
        header: header(FRAME_MAP, stamp),
        latitude: sw.lat,
        longitude: sw.lon,
        altitude: 0.0,
        cell_size_m: georef.cell_size_m(),
        rotation: 0.0,
        rows: map.rows() as u32,
        cols: map.cols() as u32,
        georeferenced: map.georeference().is_some(),
    }
}

/// A field over `map` as a labelled `rows`×`cols` array.
pub fn grid_array(map: &GridMap, field: &[f32]) -> Float32MultiArray {
    Float32MultiArray::grid(map.rows(), map.cols(), field.to_vec()).unwrap_or_default()
}

/// A labelled grid array back to a field over `map`.
///
/// # Errors
/// [`RejectKind::Malformed`] for a bad layout, [`RejectKind::NonFinite`],
/// [`RejectKind::WrongSize`] for another shape than the map's.
pub fn field_from_array(map: &GridMap, msg: &Float32MultiArray) -> Result<Vec<f32>, Reject> {
    let shape = msg.grid_shape().map_err(malformed)?;
    if shape != map.shape() {
        return Err(Reject::new(
            RejectKind::WrongSize,
            format!("a {shape:?} grid for a {:?} map", map.shape()),
        ));
    }
    msg.check_finite().map_err(malformed)?;
    Ok(msg.data.clone())
}

fn meta(map: &GridMap, georef: &Georeference) -> MapMetaData {
    MapMetaData {
        map_load_time: Time::ZERO,
        resolution: georef.cell_size_m() as f32,
        width: map.cols() as u32,
        height: map.rows() as u32,
        origin: Pose {
            position: Point::default(),
            orientation: Quaternion::IDENTITY,
        },
    }
}

/// Occupancy data of a per-cell function, rows flipped so the first row is the south row.
fn occupancy_data(map: &GridMap, mut f: impl FnMut(usize) -> i8) -> Vec<i8> {
    let (rows, cols) = map.shape();
    let mut data = Vec::with_capacity(rows * cols);
    for y in 0..rows {
        let row = rows - 1 - y;
        for col in 0..cols {
            data.push(f(row * cols + col));
        }
    }
    data
}

/// The navigation map as an occupancy grid: water free (0), land occupied (100).
pub fn map_grid(map: &GridMap, georef: &Georeference, stamp: Stamp) -> OccupancyGrid {
    let water = map.water_mask();
    OccupancyGrid {
        header: header(FRAME_MAP, stamp),
        info: meta(map, georef),
        data: occupancy_data(map, |i| {
            if water[i] {
                OCCUPANCY_FREE
            } else {
                OCCUPANCY_OCCUPIED
            }
        }),
    }
}

/// A `0..1` field as the rviz2-friendly occupancy twin: `round(100·v)` on water, −1 on land.
pub fn field_grid(
    map: &GridMap,
    georef: &Georeference,
    field: &[f32],
    stamp: Stamp,
) -> OccupancyGrid {
    let water = map.water_mask();
    OccupancyGrid {
        header: header(FRAME_MAP, stamp),
        info: meta(map, georef),
        data: occupancy_data(map, |i| {
            if water[i] {
                occupancy_from_fraction(field.get(i).copied().unwrap_or(f32::NAN))
            } else {
                OCCUPANCY_UNKNOWN
            }
        }),
    }
}

/// A field as a stamped `32FC1` image (exact floats, row 0 = north).
pub fn field_image(map: &GridMap, field: &[f32], stamp: Stamp) -> Image {
    let mut data = Vec::with_capacity(field.len() * 4);
    for v in field {
        data.extend_from_slice(&v.to_le_bytes());
    }
    Image {
        header: header(FRAME_MAP, stamp),
        height: map.rows() as u32,
        width: map.cols() as u32,
        encoding: Image::ENCODING_32FC1.to_owned(),
        is_bigendian: 0,
        step: map.cols() as u32 * 4,
        data,
    }
}

/// A `32FC1` image back to a stamped field over `map`.
///
/// # Errors
/// [`RejectKind::WrongSize`] for another shape, encoding or step; [`RejectKind::NonFinite`].
pub fn field_from_image(map: &GridMap, img: &Image) -> Result<(Stamp, Vec<f32>), Reject> {
    img.header.stamp.validate().map_err(malformed)?;
    let (rows, cols) = map.shape();
    let ok = img.encoding == Image::ENCODING_32FC1
        && img.height as usize == rows
        && img.width as usize == cols
        && img.step as usize == cols * 4
        && img.data.len() == rows * cols * 4;
    if !ok {
        return Err(Reject::new(
            RejectKind::WrongSize,
            format!(
                "a {}x{} {} image ({} bytes) for a {rows}x{cols} 32FC1 map",
                img.height,
                img.width,
                img.encoding,
                img.data.len()
            ),
        ));
    }
    let field: Vec<f32> = img
        .data
        .chunks_exact(4)
        .map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if img.is_bigendian != 0 {
                f32::from_be_bytes(b)
            } else {
                f32::from_le_bytes(b)
            }
        })
        .collect();
    if let Some(index) = field.iter().position(|v| !v.is_finite()) {
        return Err(malformed(MsgError::NonFiniteAt {
            field: "data",
            index,
            value: field[index],
        }));
    }
    Ok((stamp_of(img.header.stamp), field))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_grid::Square;

    fn lake() -> (GridMap, Georeference) {
        let map = GridMap::from_text("0 1 1\n1 1 0\n").unwrap();
        let g = Georeference::new(LatLon::new(-25.3, -57.3), 10.0, 2, 3).unwrap();
        (map, g)
    }

    #[test]
    fn occupancy_rows_start_in_the_south() {
        let (map, g) = lake();
        let occ = map_grid(&map, &g, Stamp::ZERO);
        assert_eq!(occ.grid_shape(), Ok((2, 3)));
        assert_eq!(occ.data, vec![0, 0, 100, 100, 0, 0]);
        assert_eq!(occ.info.resolution, 10.0);
        assert_eq!(occ.header.frame_id, "map");
        let twin = field_grid(&map, &g, &[0.0, 0.25, 1.0, 0.5, 0.75, 0.0], Stamp::ZERO);
        assert_eq!(twin.data, vec![50, 75, -1, -1, 25, 100]);
    }

    #[test]
    fn images_and_arrays_round_trip_exactly() {
        let (map, _) = lake();
        let field = vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.123_456_7];
        let s = Stamp::from_nanos(3_000_000_005);
        let img = field_image(&map, &field, s);
        assert_eq!(field_from_image(&map, &img), Ok((s, field.clone())));
        let arr = grid_array(&map, &field);
        assert_eq!(field_from_array(&map, &arr), Ok(field.clone()));
        let mut bad = img.clone();
        bad.width = 2;
        assert_eq!(
            field_from_image(&map, &bad).unwrap_err().kind,
            RejectKind::WrongSize
        );
        let mut nan = arr.clone();
        nan.data[2] = f32::NAN;
        assert_eq!(
            field_from_array(&map, &nan).unwrap_err().kind,
            RejectKind::NonFinite
        );
    }

    #[test]
    fn poses_tf_and_fixes_round_trip() {
        let (_, g) = lake();
        let p = VehiclePose {
            agent: AgentId::asv(2),
            stamp: Stamp::from_nanos(7),
            cell: Cell::new(1, 1),
            position: g.cell_to_enu(Cell::new(1, 1)),
            yaw: 0.5,
        };
        let back = pose_from_msg(&g, p.agent, &pose_msg(&p)).unwrap();
        assert_eq!((back.cell, back.stamp), (p.cell, p.stamp));
        assert!((back.yaw - 0.5).abs() < 1e-12);
        let (tf, bad) = poses_from_tf(&g, &tf_msg(&[p]));
        assert!(bad.is_empty());
        assert_eq!(tf[0].agent, p.agent);
        assert_eq!(tf_msg(&[p]).transforms[0].child_frame_id, "asv_2/base_link");
        let fix = fix_msg(&g, &p);
        assert_eq!(
            fix.header.frame_id, "asv_2/base_link",
            "a fix is in the vehicle's frame"
        );
        assert_eq!(pose_from_fix(&g, p.agent, &fix).unwrap().cell, p.cell);
        let mut nofix = fix.clone();
        nofix.status.status = NavSatStatus::STATUS_NO_FIX;
        assert_eq!(
            pose_from_fix(&g, p.agent, &nofix).unwrap_err().kind,
            RejectKind::NoFix
        );
        let mut odom = pose_msg(&p);
        odom.header.frame_id = "odom".into();
        assert_eq!(
            pose_from_msg(&g, p.agent, &odom).unwrap_err().kind,
            RejectKind::WrongFrame
        );
    }

    #[test]
    fn samples_take_lat_lon_or_a_position_in_a_frame() {
        let (map, g) = lake();
        let a = AgentId::asv(0);
        let s = SampleReport {
            agent: a,
            stamp: Stamp::from_nanos(1_000_000_000),
            sequence: 3,
            sample: hetpatrol_grid::Sample {
                cell: Cell::new(0, 2),
                value: 0.5,
            },
        };
        let msg = sample_msg(&g, &s);
        assert_eq!(sample_from_msg(&g, &msg, a, |_| None), Ok(s));
        // Position only, in map.
        let mut by_position = msg.clone();
        by_position.latitude = f64::NAN;
        by_position.longitude = f64::NAN;
        assert_eq!(sample_from_msg(&g, &by_position, a, |_| None), Ok(s));
        // In the vehicle's frame: at the vehicle.
        let mut at_vehicle = by_position.clone();
        at_vehicle.header.frame_id = "asv_0/base_link".into();
        at_vehicle.position = Point::default();
        let there = VehiclePose {
            agent: a,
            stamp: Stamp::ZERO,
            cell: Cell::new(0, 2),
            position: g.cell_to_enu(Cell::new(0, 2)),
            yaw: 1.0,
        };
        assert_eq!(sample_from_msg(&g, &at_vehicle, a, |_| Some(there)), Ok(s));
        assert_eq!(
            sample_from_msg(&g, &at_vehicle, a, |_| None)
                .unwrap_err()
                .kind,
            RejectKind::WrongFrame
        );
        // Another vehicle's topic, a far position, NaN.
        assert_eq!(
            sample_from_msg(&g, &msg, AgentId::asv(1), |_| None)
                .unwrap_err()
                .kind,
            RejectKind::UnknownAgent
        );
        let mut far = by_position.clone();
        far.position.x = -500.0;
        assert_eq!(
            sample_from_msg(&g, &far, a, |_| None).unwrap_err().kind,
            RejectKind::OffMap
        );
        let mut nan = msg.clone();
        nan.value = f32::NAN;
        assert_eq!(
            sample_from_msg(&g, &nan, a, |_| None).unwrap_err().kind,
            RejectKind::NonFinite
        );
        let _ = map;
    }

    #[test]
    fn snapshots_claims_and_ticks_round_trip() {
        let (map, g) = lake();
        let d = AgentId::drone(0);
        let patch = Patch::read(&map, &[0.5; 6], Square::new(3).unwrap(), Cell::new(1, 1));
        let s = SnapshotReport {
            agent: d,
            stamp: Stamp::ZERO,
            sequence: 4,
            filter: NoiseKind::FishEye,
            patch,
        };
        let msg = snapshot_msg(&s);
        assert_eq!(msg.noise_filter, "fisheye");
        assert_eq!(snapshot_from_msg(&map, &msg, d), Ok(s.clone()));
        let mut alias = msg.clone();
        alias.noise_filter = "FishEyeNoise".into();
        assert!(
            snapshot_from_msg(&map, &alias, d).is_err(),
            "the wire carries canonical names"
        );
        let c = Claim {
            agent: AgentId::asv(1),
            stamp: Stamp::from_nanos(5),
            cell: Cell::new(1, 0),
            score: 2.5,
        };
        assert_eq!(claim_from_msg(&g, &claim_msg(&g, &c)), Ok(c));
        let w = Watermarks {
            stamp: Stamp::from_nanos(9),
            next: vec![(AgentId::asv(0), 4), (d, 1)],
        };
        assert_eq!(watermarks_from_msg(&tick_msg(&w)), Ok(w));
        let goal = Goal {
            agent: AgentId::asv(0),
            stamp: Stamp::from_nanos(2),
            cell: Cell::new(0, 1),
        };
        assert_eq!(
            goal_from_msg(&g, goal.agent, &goal_msg(&g, &goal)),
            Ok(goal)
        );
        let sp = setpoint_msg(&g, &goal);
        let ll = g.cell_to_latlon(goal.cell);
        assert_eq!((sp.latitude, sp.longitude), (ll.lat, ll.lon));
        let datum = datum_msg(&map, &g, Stamp::ZERO);
        assert_eq!((datum.rows, datum.cols, datum.cell_size_m), (2, 3, 10.0));
        assert!(!datum.georeferenced, "a text map");
    }
}
