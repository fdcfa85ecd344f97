/*!
`visualization_msgs`: what rviz2 draws of the fleet, on [`crate::topics::MARKERS`].
*/

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::{Point, Pose, Vector3};
use crate::ros_type;
use crate::sensor_msgs::CompressedImage;
use crate::std_msgs::{ColorRGBA, Header};

/// A texture coordinate of a mesh marker.
///
/// Mirrors `visualization_msgs/msg/UVCoordinate.msg`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct UVCoordinate {
    /// Horizontal.
    pub u: f32,
    /// Vertical.
    pub v: f32,
}

/// A mesh carried in the message.
///
/// Mirrors `visualization_msgs/msg/MeshFile.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct MeshFile {
    /// Its file name, whose extension names the format.
    pub filename: String,
    /// The file's bytes.
    #[serde(with = "crate::octets")]
    pub data: Vec<u8>,
}

/// One shape for rviz2.
///
/// Mirrors `visualization_msgs/msg/Marker.msg` (ROS 2 Kilted, with the texture and mesh
/// fields).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Marker {
    /// Frame and stamp.
    pub header: Header,
    /// Namespace: with `id`, the marker's identity (a later one replaces it).
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// [`Marker::SPHERE`], [`Marker::LINE_STRIP`], …
    pub r#type: i32,
    /// [`Marker::ADD`], [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Where it is (lines and points are relative to it).
    pub pose: Pose,
    /// Size (m); for lines `x` is the width, for text `z` the height.
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRGBA,
    /// How long it stays; zero for ever.
    pub lifetime: Duration,
    /// Whether it follows its frame.
    pub frame_locked: bool,
    /// Points of lines, lists and point sets.
    pub points: Vec<Point>,
    /// Per-point colours (empty: `color` for all).
    pub colors: Vec<ColorRGBA>,
    /// Texture resource name (unused here).
    pub texture_resource: String,
    /// Texture (unused here).
    pub texture: CompressedImage,
    /// Texture coordinates (unused here).
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of a [`Marker::TEXT_VIEW_FACING`].
    pub text: String,
    /// Mesh resource name (unused here).
    pub mesh_resource: String,
    /// Embedded mesh (unused here).
    pub mesh_file: MeshFile,
    /// Whether a mesh uses its own materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// An arrow.
    pub const ARROW: i32 = 0;
    /// A box.
    pub const CUBE: i32 = 1;
    /// A sphere.
    pub const SPHERE: i32 = 2;
    /// A cylinder.
    pub const CYLINDER: i32 = 3;
    /// A polyline through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Segments between pairs of `points`.
    pub const LINE_LIST: i32 = 5;
    /// Boxes at `points`.
    pub const CUBE_LIST: i32 = 6;
    /// Spheres at `points`.
    pub const SPHERE_LIST: i32 = 7;
    /// Points.
    pub const POINTS: i32 = 8;
    /// Text that faces the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// A mesh from a resource.
    pub const MESH_RESOURCE: i32 = 10;
    /// Triangles through `points`.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Arrows along `points`.
    pub const ARROW_STRIP: i32 = 12;
    /// Adds (or replaces) the marker.
    pub const ADD: i32 = 0;
    /// The same as [`Marker::ADD`].
    pub const MODIFY: i32 = 0;
    /// Removes the marker.
    pub const DELETE: i32 = 2;
    /// Removes every marker of the namespace (all, with an empty one).
    pub const DELETEALL: i32 = 3;
}

/// Markers drawn together.
///
/// Mirrors `visualization_msgs/msg/MarkerArray.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

ros_type!("visualization_msgs": UVCoordinate, MeshFile, Marker, MarkerArray);
