/*!
The `.msg` definitions of every message type on the suite's topics, and the `ros2msg` schema
text a bag gives each: the type's definition followed by every type it uses, each under a
`MSG: package/Type` line, as `ros2 bag record` writes MCAP schemas. A bag reader (Foxglove,
`mcap-ros2-support`, `rosbags`) decodes the CDR messages of a recording with these alone.

The standard definitions are those the ROS 2 Kilted interface packages ship
(std_msgs/geometry_msgs/nav_msgs/sensor_msgs/diagnostic_msgs/visualization_msgs 5.5.1, builtin_interfaces and
rosgraph_msgs 2.3.0, tf2_msgs of geometry2) and MAVROS 2 documents for `mavros_msgs`, most
comments dropped; fields, defaults and constants kept. The crate's tests check every Rust struct
against its definition here, so a schema cannot describe another layout than the one sent.
`hetpatrol_msgs` comes from the package's own files under `msgs/ros/`.
*/

use crate::MsgError;

/// The ROS 2 primitive type names.
pub(crate) const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

pub(crate) const TIME: &str = "int32 sec\nuint32 nanosec\n";
pub(crate) const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
pub(crate) const DIMENSION: &str = "string label\nuint32 size\nuint32 stride\n";
pub(crate) const LAYOUT: &str = "MultiArrayDimension[] dim\nuint32 data_offset\n";
pub(crate) const FLOAT32_MULTI_ARRAY: &str = "MultiArrayLayout layout\nfloat32[] data\n";
pub(crate) const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
pub(crate) const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
pub(crate) const POSE: &str = "Point position\nQuaternion orientation\n";
pub(crate) const POSE_STAMPED: &str = "std_msgs/Header header\nPose pose\n";
pub(crate) const MAP_META_DATA: &str =
    "builtin_interfaces/Time map_load_time\nfloat32 resolution\n\
    uint32 width\nuint32 height\ngeometry_msgs/Pose origin\n";
pub(crate) const OCCUPANCY_GRID: &str = "std_msgs/Header header\nMapMetaData info\nint8[] data\n";
pub(crate) const NAV_SAT_STATUS: &str = "\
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
pub(crate) const NAV_SAT_FIX: &str = "\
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
pub(crate) const IMAGE: &str =
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
    uint8 is_bigendian\nuint32 step\nuint8[] data\n";
pub(crate) const CLOCK: &str = "builtin_interfaces/Time clock\n";
pub(crate) const KEY_VALUE: &str = "string key\nstring value\n";
pub(crate) const DIAGNOSTIC_STATUS: &str = "\
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

byte level
string name
string message
string hardware_id
KeyValue[] values
";
pub(crate) const DIAGNOSTIC_ARRAY: &str = "\
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
";
pub(crate) const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
pub(crate) const TRANSFORM: &str = "Vector3 translation\nQuaternion rotation\n";
pub(crate) const TRANSFORM_STAMPED: &str =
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
pub(crate) const COLOR_RGBA: &str = "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n";
pub(crate) const PATH: &str = "std_msgs/Header header\n\ngeometry_msgs/PoseStamped[] poses\n";
pub(crate) const COMPRESSED_IMAGE: &str = "std_msgs/Header header\nstring format\nuint8[] data\n";
pub(crate) const UV_COORDINATE: &str = "float32 u\nfloat32 v\n";
pub(crate) const MESH_FILE: &str = "string filename\nuint8[] data\n";
pub(crate) const MARKER: &str = "\
int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
";
pub(crate) const MARKER_ARRAY: &str = "Marker[] markers\n";

macro_rules! hetpatrol_msg {
    ($name:literal) => {
        (
            concat!("hetpatrol_msgs/", $name),
            include_str!(concat!("../ros/hetpatrol_msgs/msg/", $name, ".msg")),
        )
    };
}

/// `package/Type` → its `.msg` text, for every type a topic of the suite carries and every
/// type those use.
const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", TIME),
    ("builtin_interfaces/Duration", TIME),
    ("std_msgs/ColorRGBA", COLOR_RGBA),
    ("nav_msgs/Path", PATH),
    ("sensor_msgs/CompressedImage", COMPRESSED_IMAGE),
    ("visualization_msgs/UVCoordinate", UV_COORDINATE),
    ("visualization_msgs/MeshFile", MESH_FILE),
    ("visualization_msgs/Marker", MARKER),
    ("visualization_msgs/MarkerArray", MARKER_ARRAY),
    ("std_msgs/Header", HEADER),
    ("std_msgs/MultiArrayDimension", DIMENSION),
    ("std_msgs/MultiArrayLayout", LAYOUT),
    ("std_msgs/Float32MultiArray", FLOAT32_MULTI_ARRAY),
    ("geometry_msgs/Point", POINT),
    ("geometry_msgs/Quaternion", QUATERNION),
    ("geometry_msgs/Pose", POSE),
    ("geometry_msgs/PoseStamped", POSE_STAMPED),
    ("geometry_msgs/Vector3", VECTOR3),
    ("geometry_msgs/Transform", TRANSFORM),
    ("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
    ("nav_msgs/MapMetaData", MAP_META_DATA),
    ("nav_msgs/OccupancyGrid", OCCUPANCY_GRID),
    ("sensor_msgs/NavSatStatus", NAV_SAT_STATUS),
    ("sensor_msgs/NavSatFix", NAV_SAT_FIX),
    ("sensor_msgs/Image", IMAGE),
    ("rosgraph_msgs/Clock", CLOCK),
    ("tf2_msgs/TFMessage", TF_MESSAGE),
    ("mavros_msgs/GlobalPositionTarget", GLOBAL_POSITION_TARGET),
    ("diagnostic_msgs/KeyValue", KEY_VALUE),
    ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/DiagnosticArray", DIAGNOSTIC_ARRAY),
    hetpatrol_msg!("AgentReward"),
    hetpatrol_msg!("DroneSnapshot"),
    hetpatrol_msg!("FleetMetrics"),
    hetpatrol_msg!("GoalClaim"),
    hetpatrol_msg!("LockstepTick"),
    hetpatrol_msg!("MapDatum"),
    hetpatrol_msg!("WaterSample"),
];

/// The `.msg` text of `package/Type` (`package/msg/Type` is read too).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let key = type_name.replacen("/msg/", "/", 1);
    DEFINITIONS
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, text)| *text)
}

/// The types a definition's fields use, as `package/Type` (a bare name is in `package`).
fn uses(package: &str, text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or_default().trim();
        // Constants (`int8 FIX = 0`) use no type of their own.
        if line.is_empty() || line.contains('=') {
            continue;
        }
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        let base = ty.split('[').next().unwrap_or(ty);
        let base = base.split("<=").next().unwrap_or(base);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let full = if base.contains('/') {
            base.to_owned()
        } else {
            format!("{package}/{base}")
        };
        if !out.contains(&full) {
            out.push(full);
        }
    }
    out
}

/// The `ros2msg` schema of `package/Type` for a bag: its definition, then each type it uses
/// (depth first, once each) after a line of 80 `=` and `MSG: package/Type`.
///
/// # Errors
/// [`MsgError::UnknownType`] naming a type with no definition here.
pub fn schema(type_name: &str) -> Result<String, MsgError> {
    let key = type_name.replacen("/msg/", "/", 1);
    let root = definition(&key).ok_or_else(|| MsgError::UnknownType(key.clone()))?;
    let mut text = root.trim_end().to_owned();
    text.push('\n');
    let mut seen = vec![key.clone()];
    let package = key.split('/').next().unwrap_or_default();
    let mut stack: Vec<String> = uses(package, root).into_iter().rev().collect();
    while let Some(t) = stack.pop() {
        if seen.contains(&t) {
            continue;
        }
        let body = definition(&t).ok_or_else(|| MsgError::UnknownType(t.clone()))?;
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {t}\n{}\n", body.trim_end()));
        let package = t.split('/').next().unwrap_or_default().to_owned();
        stack.extend(uses(&package, body).into_iter().rev());
        seen.push(t);
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schema_holds_every_type_used_once_depth_first() {
        let s = schema("nav_msgs/msg/OccupancyGrid").unwrap();
        let heads: Vec<&str> = s.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            heads,
            [
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: nav_msgs/MapMetaData",
                "MSG: geometry_msgs/Pose",
                "MSG: geometry_msgs/Point",
                "MSG: geometry_msgs/Quaternion",
            ]
        );
        assert!(s.starts_with("std_msgs/Header header\nMapMetaData info\nint8[] data\n"));
        assert_eq!(s.matches(&"=".repeat(80)).count(), heads.len());
        // Constants name no type.
        let fix = schema("sensor_msgs/NavSatFix").unwrap();
        assert!(fix.contains("MSG: sensor_msgs/NavSatStatus"));
        assert!(matches!(
            schema("std_msgs/String"),
            Err(MsgError::UnknownType(_))
        ));
    }

    #[test]
    fn every_topic_has_a_schema() {
        for t in crate::topics::ALL {
            schema(&t.ros_type()).unwrap_or_else(|e| panic!("{}: {e}", t.name));
        }
    }
}
