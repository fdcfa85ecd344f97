//! The standard messages against their upstream `.msg` definitions, as the ROS 2 Kilted
//! interface packages ship them (std_msgs/geometry_msgs/nav_msgs/sensor_msgs 5.5.1,
//! builtin_interfaces/rosgraph_msgs 2.3.0, tf2_msgs of geometry2) and as MAVROS 2 documents
//! `mavros_msgs`; most comments dropped, fields, defaults and constants kept.

use crate::builtin_interfaces::{Duration, Time};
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

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const DIMENSION: &str = "string label\nuint32 size\nuint32 stride\n";
const LAYOUT: &str = "MultiArrayDimension[] dim\nuint32 data_offset\n";
const FLOAT32_MULTI_ARRAY: &str = "MultiArrayLayout layout\nfloat32[] data\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const POSE_STAMPED: &str = "std_msgs/Header header\nPose pose\n";
const MAP_META_DATA: &str = "builtin_interfaces/Time map_load_time\nfloat32 resolution\n\
    uint32 width\nuint32 height\ngeometry_msgs/Pose origin\n";
const OCCUPANCY_GRID: &str = "std_msgs/Header header\nMapMetaData info\nint8[] data\n";
const NAV_SAT_STATUS: &str = "\
int8 STATUS_UNKNOWN = -2        # status is not yet set
int8 STATUS_NO_FIX =  -1        # unable to fix position
int8 STATUS_FIX =      0        # unaugmented fix
int8 STATUS_SBAS_FIX = 1        # with satellite-based augmentation
int8 STATUS_GBAS_FIX = 2        # with ground-based augmentation
int8 status -2 # STATUS_UNKNOWN
uint16 SERVICE_UNKNOWN = 0
uint16 SERVICE_GPS =     1
uint16 SERVICE_GLONASS = 2
uint16 SERVICE_COMPASS = 4      # includes BeiDou.
uint16 SERVICE_GALILEO = 8
uint16 service
";
const NAV_SAT_FIX: &str = "\
std_msgs/Header header
NavSatStatus status
float64 latitude
float64 longitude
float64 altitude
float64[9] position_covariance
uint8 COVARIANCE_TYPE_UNKNOWN = 0
uint8 COVARIANCE_TYPE_APPROXIMATED = 1
uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
uint8 COVARIANCE_TYPE_KNOWN = 3
uint8 position_covariance_type
";
const IMAGE: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
    uint8 is_bigendian\nuint32 step\nuint8[] data\n";
const CLOCK: &str = "builtin_interfaces/Time clock\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const TRANSFORM: &str = "Vector3 translation\nQuaternion rotation\n";
const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n";
/// `tf2_msgs/msg/TFMessage.msg`; `msgs/ros/tf2_msgs` must define the same.
pub(crate) const TF_MESSAGE: &str = "geometry_msgs/TransformStamped[] transforms\n";
/// `mavros_msgs/msg/GlobalPositionTarget.msg`; `msgs/ros/mavros_msgs` must define the same.
pub(crate) const GLOBAL_POSITION_TARGET: &str = "\
std_msgs/Header header

uint8 coordinate_frame
uint8 FRAME_GLOBAL_INT = 5
uint8 FRAME_GLOBAL_REL_ALT = 6
uint8 FRAME_GLOBAL_TERRAIN_ALT = 11

uint16 type_mask
uint16 IGNORE_LATITUDE = 1
uint16 IGNORE_LONGITUDE = 2
uint16 IGNORE_ALTITUDE = 4
uint16 IGNORE_VX = 8
uint16 IGNORE_VY = 16
uint16 IGNORE_VZ = 32
uint16 IGNORE_AFX = 64
uint16 IGNORE_AFY = 128
uint16 IGNORE_AFZ = 256
uint16 FORCE = 512
uint16 IGNORE_YAW = 1024
uint16 IGNORE_YAW_RATE = 2048

float64 latitude
float64 longitude
float32 altitude
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration_or_force
float32 yaw
float32 yaw_rate
";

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
