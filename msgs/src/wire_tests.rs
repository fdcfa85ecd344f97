//! The standard messages against their upstream `.msg` definitions, as the ROS 2 Kilted
//! interface packages ship them (std_msgs/geometry_msgs/nav_msgs/sensor_msgs 5.5.1,
//! builtin_interfaces/rosgraph_msgs 2.3.0, tf2_msgs of geometry2) and as MAVROS 2 documents
//! `mavros_msgs`; most comments dropped, fields, defaults and constants kept.

use crate::builtin_interfaces::{Duration, Time};
use crate::definitions::*;
use crate::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::geometry_msgs::{
    Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use crate::mavros_msgs::GlobalPositionTarget;
use crate::nav_msgs::{MapMetaData, OccupancyGrid};
use crate::rosgraph_msgs::Clock;
use crate::schema::{assert_matches_msg, MsgDef};
use crate::sensor_msgs::{Image, NavSatFix, NavSatStatus};
use crate::std_msgs::{Float32MultiArray, Header, MultiArrayDimension};
use crate::tf2_msgs::TFMessage;

#[test]
fn builtin_interfaces_match_upstream() {
    assert_matches_msg(&Time::default(), TIME);
    assert_matches_msg(&Duration::default(), TIME);
}

#[test]
fn std_msgs_match_upstream() {
    assert_matches_msg(&Header::default(), HEADER);
    assert_matches_msg(&MultiArrayDimension::default(), DIMENSION);
    let grid = Float32MultiArray::grid(1, 1, vec![0.5]).unwrap();
    assert_matches_msg(&grid.layout, LAYOUT);
    assert_matches_msg(&grid, FLOAT32_MULTI_ARRAY);
}

#[test]
fn geometry_msgs_match_upstream() {
    assert_matches_msg(&Point::default(), POINT);
    let def = assert_matches_msg(&Quaternion::default(), QUATERNION);
    let defaults: Vec<_> = def.fields.iter().map(|f| f.default.as_deref()).collect();
    assert_eq!(defaults, [Some("0"), Some("0"), Some("0"), Some("1")]);
    let q = Quaternion::default();
    assert_eq!([q.x, q.y, q.z, q.w], [0.0, 0.0, 0.0, 1.0]);
    assert_matches_msg(&Pose::default(), POSE);
    assert_matches_msg(&PoseStamped::default(), POSE_STAMPED);
    assert_matches_msg(&Vector3::default(), VECTOR3);
    assert_matches_msg(&Transform::default(), TRANSFORM);
    assert_matches_msg(&TransformStamped::default(), TRANSFORM_STAMPED);
}

#[test]
fn diagnostic_msgs_match_upstream_with_levels() {
    assert_matches_msg(&KeyValue::default(), KEY_VALUE);
    // `byte` is an octet on the wire, as `uint8` is: the Rust field is a `u8`.
    let status = DIAGNOSTIC_STATUS.replace("byte ", "uint8 ");
    let full = DiagnosticStatus {
        values: vec![KeyValue::default()],
        ..DiagnosticStatus::default()
    };
    let def = assert_matches_msg(&full, &status);
    let ours = [
        ("OK", DiagnosticStatus::OK),
        ("WARN", DiagnosticStatus::WARN),
        ("ERROR", DiagnosticStatus::ERROR),
        ("STALE", DiagnosticStatus::STALE),
    ]
    .map(|(n, v)| (n.to_owned(), i64::from(v)));
    assert_eq!(constants(&def), ours);
    let array = DiagnosticArray {
        status: vec![full],
        ..DiagnosticArray::default()
    };
    assert_matches_msg(&array, DIAGNOSTIC_ARRAY);
}

#[test]
fn visualization_msgs_and_paths_match_upstream() {
    use crate::geometry_msgs::{Point, PoseStamped};
    use crate::nav_msgs::Path;
    use crate::sensor_msgs::CompressedImage;
    use crate::std_msgs::ColorRGBA;
    use crate::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
    assert_matches_msg(&ColorRGBA::default(), COLOR_RGBA);
    let path = Path {
        poses: vec![PoseStamped::default()],
        ..Path::default()
    };
    assert_matches_msg(&path, PATH);
    let image = CompressedImage {
        data: vec![1],
        ..CompressedImage::default()
    };
    assert_matches_msg(&image, COMPRESSED_IMAGE);
    assert_matches_msg(&UVCoordinate::default(), UV_COORDINATE);
    let mesh = MeshFile {
        data: vec![1],
        ..MeshFile::default()
    };
    assert_matches_msg(&mesh, MESH_FILE);
    let marker = Marker {
        points: vec![Point::default()],
        colors: vec![ColorRGBA::default()],
        texture: image,
        uv_coordinates: vec![UVCoordinate::default()],
        mesh_file: mesh,
        ..Marker::default()
    };
    let def = assert_matches_msg(&marker, MARKER);
    let ours = [
        ("ARROW", Marker::ARROW),
        ("CUBE", Marker::CUBE),
        ("SPHERE", Marker::SPHERE),
        ("CYLINDER", Marker::CYLINDER),
        ("LINE_STRIP", Marker::LINE_STRIP),
        ("LINE_LIST", Marker::LINE_LIST),
        ("CUBE_LIST", Marker::CUBE_LIST),
        ("SPHERE_LIST", Marker::SPHERE_LIST),
        ("POINTS", Marker::POINTS),
        ("TEXT_VIEW_FACING", Marker::TEXT_VIEW_FACING),
        ("MESH_RESOURCE", Marker::MESH_RESOURCE),
        ("TRIANGLE_LIST", Marker::TRIANGLE_LIST),
        ("ARROW_STRIP", Marker::ARROW_STRIP),
        ("ADD", Marker::ADD),
        ("MODIFY", Marker::MODIFY),
        ("DELETE", Marker::DELETE),
        ("DELETEALL", Marker::DELETEALL),
    ]
    .map(|(n, v)| (n.to_owned(), i64::from(v)));
    assert_eq!(constants(&def), ours);
    let array = MarkerArray {
        markers: vec![marker],
    };
    assert_matches_msg(&array, MARKER_ARRAY);
}

#[test]
fn tf2_msgs_match_upstream() {
    let tf = TFMessage {
        transforms: vec![TransformStamped::default()],
    };
    assert_matches_msg(&tf, TF_MESSAGE);
}

#[test]
fn mavros_msgs_match_upstream_with_constants() {
    let def = assert_matches_msg(&GlobalPositionTarget::default(), GLOBAL_POSITION_TARGET);
    type T = GlobalPositionTarget;
    let expected: Vec<(String, i64)> = [
        ("FRAME_GLOBAL_INT", T::FRAME_GLOBAL_INT.into()),
        ("FRAME_GLOBAL_REL_ALT", T::FRAME_GLOBAL_REL_ALT.into()),
        (
            "FRAME_GLOBAL_TERRAIN_ALT",
            T::FRAME_GLOBAL_TERRAIN_ALT.into(),
        ),
        ("IGNORE_LATITUDE", T::IGNORE_LATITUDE.into()),
        ("IGNORE_LONGITUDE", T::IGNORE_LONGITUDE.into()),
        ("IGNORE_ALTITUDE", T::IGNORE_ALTITUDE.into()),
        ("IGNORE_VX", T::IGNORE_VX.into()),
        ("IGNORE_VY", T::IGNORE_VY.into()),
        ("IGNORE_VZ", T::IGNORE_VZ.into()),
        ("IGNORE_AFX", T::IGNORE_AFX.into()),
        ("IGNORE_AFY", T::IGNORE_AFY.into()),
        ("IGNORE_AFZ", T::IGNORE_AFZ.into()),
        ("FORCE", T::FORCE.into()),
        ("IGNORE_YAW", T::IGNORE_YAW.into()),
        ("IGNORE_YAW_RATE", T::IGNORE_YAW_RATE.into()),
    ]
    .into_iter()
    .map(|(n, v): (&str, i64)| (n.to_owned(), v))
    .collect();
    assert_eq!(constants(&def), expected);
    let types: Vec<&str> = def.constants.iter().map(|c| c.ty.as_str()).collect();
    assert_eq!(types[..3], ["uint8"; 3]);
    assert_eq!(types[3..], ["uint16"; 12]);
}

#[test]
fn nav_msgs_match_upstream() {
    assert_matches_msg(&MapMetaData::default(), MAP_META_DATA);
    let grid = OccupancyGrid {
        data: vec![-1],
        ..OccupancyGrid::default()
    };
    assert_matches_msg(&grid, OCCUPANCY_GRID);
}

fn constants(def: &MsgDef) -> Vec<(String, i64)> {
    def.constants
        .iter()
        .map(|c| match c.value.parse() {
            Ok(v) => (c.name.clone(), v),
            Err(e) => panic!("{}: {e}", c.name),
        })
        .collect()
}

#[test]
fn sensor_msgs_match_upstream_with_constants_and_defaults() {
    let def = assert_matches_msg(&NavSatStatus::default(), NAV_SAT_STATUS);
    let expected: Vec<(String, i64)> = [
        ("STATUS_UNKNOWN", NavSatStatus::STATUS_UNKNOWN.into()),
        ("STATUS_NO_FIX", NavSatStatus::STATUS_NO_FIX.into()),
        ("STATUS_FIX", NavSatStatus::STATUS_FIX.into()),
        ("STATUS_SBAS_FIX", NavSatStatus::STATUS_SBAS_FIX.into()),
        ("STATUS_GBAS_FIX", NavSatStatus::STATUS_GBAS_FIX.into()),
        ("SERVICE_UNKNOWN", NavSatStatus::SERVICE_UNKNOWN.into()),
        ("SERVICE_GPS", NavSatStatus::SERVICE_GPS.into()),
        ("SERVICE_GLONASS", NavSatStatus::SERVICE_GLONASS.into()),
        ("SERVICE_COMPASS", NavSatStatus::SERVICE_COMPASS.into()),
        ("SERVICE_GALILEO", NavSatStatus::SERVICE_GALILEO.into()),
    ]
    .into_iter()
    .map(|(n, v): (&str, i64)| (n.to_owned(), v))
    .collect();
    assert_eq!(constants(&def), expected);
    assert_eq!(def.fields[0].default.as_deref(), Some("-2"));
    assert_eq!(NavSatStatus::default().status, -2);

    let def = assert_matches_msg(&NavSatFix::default(), NAV_SAT_FIX);
    let expected: Vec<(String, i64)> = [
        (
            "COVARIANCE_TYPE_UNKNOWN",
            NavSatFix::COVARIANCE_TYPE_UNKNOWN,
        ),
        (
            "COVARIANCE_TYPE_APPROXIMATED",
            NavSatFix::COVARIANCE_TYPE_APPROXIMATED,
        ),
        (
            "COVARIANCE_TYPE_DIAGONAL_KNOWN",
            NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN,
        ),
        ("COVARIANCE_TYPE_KNOWN", NavSatFix::COVARIANCE_TYPE_KNOWN),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_owned(), i64::from(v)))
    .collect();
    assert_eq!(constants(&def), expected);

    let image = Image {
        data: vec![0],
        ..Image::default()
    };
    assert_matches_msg(&image, IMAGE);
}

#[test]
fn rosgraph_msgs_match_upstream() {
    assert_matches_msg(&Clock::default(), CLOCK);
}
