/*!
Test support: the wire shape of a serde struct, and a `.msg` parser to compare it with.

ros2-client's CDR encoder is driven by serde, so the sequence of `serialize_*` calls a struct
makes *is* its wire layout. [`shape_of`] records those calls (field names, primitive types,
sequences and fixed arrays) with a serializer that writes nothing, and [`MsgDef::parse`] reads the
`.msg` text it must agree with. Comparing the two catches a reordered field or an `i32` that
should be `u32`, which a JSON round trip would not.
*/

use std::fmt;

use serde::ser::{self, Impossible, Serialize};

/// What a value serialises as.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    /// A ROS primitive type name (`int32`, `string`, …).
    Primitive(&'static str),
    /// A nested message: its Rust (= ROS) name and its fields in order.
    Struct {
        name: &'static str,
        fields: Vec<(&'static str, Shape)>,
    },
    /// A length-prefixed sequence; the element shape comes from the first element.
    Sequence(Option<Box<Shape>>),
    /// A fixed-size array (serde tuple), no length on the wire.
    Array(usize, Option<Box<Shape>>),
}

impl Shape {
    /// The ROS type this shape stands for, with nested messages resolved to `pkg/Name` by
    /// `package_of`.
    pub(crate) fn ros_type(&self, package_of: &dyn Fn(&str) -> String) -> String {
        let element = |e: &Option<Box<Shape>>| match e {
            Some(e) => e.ros_type(package_of),
            None => "<empty>".to_owned(),
        };
        match self {
            Shape::Primitive(p) => (*p).to_owned(),
            Shape::Struct { name, .. } => format!("{}/{}", package_of(name), name),
            Shape::Sequence(e) => format!("{}[]", element(e)),
            Shape::Array(n, e) => format!("{}[{n}]", element(e)),
        }
    }

    /// The fields of a struct shape.
    pub(crate) fn fields(&self) -> &[(&'static str, Shape)] {
        match self {
            Shape::Struct { fields, .. } => fields,
            _ => &[],
        }
    }
}

/// Why a value has no ROS shape.
#[derive(Debug)]
pub(crate) struct ShapeError(String);

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ShapeError {}

impl ser::Error for ShapeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        ShapeError(msg.to_string())
    }
}

/// The shape `value` serialises as.
pub(crate) fn shape_of<T: ?Sized + Serialize>(value: &T) -> Result<Shape, ShapeError> {
    value.serialize(ShapeSerializer)
}

struct ShapeSerializer;

fn unsupported(what: &str) -> ShapeError {
    ShapeError(format!("{what} has no ROS message equivalent"))
}

impl ser::Serializer for ShapeSerializer {
    type Ok = Shape;
    type Error = ShapeError;
    type SerializeSeq = Elements;
    type SerializeTuple = Elements;
    type SerializeTupleStruct = Impossible<Shape, ShapeError>;
    type SerializeTupleVariant = Impossible<Shape, ShapeError>;
    type SerializeMap = Impossible<Shape, ShapeError>;
    type SerializeStruct = Fields;
    type SerializeStructVariant = Impossible<Shape, ShapeError>;

    fn serialize_bool(self, _: bool) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("bool"))
    }
    fn serialize_i8(self, _: i8) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("int8"))
    }
    fn serialize_i16(self, _: i16) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("int16"))
    }
    fn serialize_i32(self, _: i32) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("int32"))
    }
    fn serialize_i64(self, _: i64) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("int64"))
    }
    fn serialize_u8(self, _: u8) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("uint8"))
    }
    fn serialize_u16(self, _: u16) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("uint16"))
    }
    fn serialize_u32(self, _: u32) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("uint32"))
    }
    fn serialize_u64(self, _: u64) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("uint64"))
    }
    fn serialize_f32(self, _: f32) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("float32"))
    }
    fn serialize_f64(self, _: f64) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("float64"))
    }
    fn serialize_char(self, _: char) -> Result<Shape, ShapeError> {
        Err(unsupported("a Rust char"))
    }
    fn serialize_str(self, _: &str) -> Result<Shape, ShapeError> {
        Ok(Shape::Primitive("string"))
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Shape, ShapeError> {
        Ok(Shape::Sequence(Some(Box::new(Shape::Primitive("uint8")))))
    }
    fn serialize_none(self) -> Result<Shape, ShapeError> {
        Err(unsupported("an Option"))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Shape, ShapeError> {
        Err(unsupported("an Option"))
    }
    fn serialize_unit(self) -> Result<Shape, ShapeError> {
        Err(unsupported("a unit"))
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<Shape, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Shape, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: &T,
    ) -> Result<Shape, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Shape, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Elements, ShapeError> {
        Ok(Elements {
            len: None,
            first: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Elements, ShapeError> {
        Ok(Elements {
            len: Some(len),
            first: None,
        })
    }
    fn serialize_tuple_struct(
        self,
        name: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, ShapeError> {
        Err(unsupported(name))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, ShapeError> {
        Err(unsupported("a map"))
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<Fields, ShapeError> {
        Ok(Fields {
            name,
            fields: Vec::new(),
        })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, ShapeError> {
        Err(unsupported(name))
    }
}

/// Collects a sequence or tuple; `len` is `Some` for fixed arrays.
struct Elements {
    len: Option<usize>,
    first: Option<Shape>,
}

impl Elements {
    fn push<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), ShapeError> {
        let shape = shape_of(value)?;
        match &self.first {
            None => self.first = Some(shape),
            Some(first) if *first != shape => {
                return Err(ShapeError(format!(
                    "mixed element shapes {first:?} and {shape:?}"
                )))
            }
            Some(_) => {}
        }
        Ok(())
    }

    fn finish(self) -> Shape {
        let element = self.first.map(Box::new);
        match self.len {
            Some(n) => Shape::Array(n, element),
            None => Shape::Sequence(element),
        }
    }
}

impl ser::SerializeSeq for Elements {
    type Ok = Shape;
    type Error = ShapeError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), ShapeError> {
        self.push(value)
    }
    fn end(self) -> Result<Shape, ShapeError> {
        Ok(self.finish())
    }
}

impl ser::SerializeTuple for Elements {
    type Ok = Shape;
    type Error = ShapeError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), ShapeError> {
        self.push(value)
    }
    fn end(self) -> Result<Shape, ShapeError> {
        Ok(self.finish())
    }
}

/// Collects a struct's fields in serialisation order.
struct Fields {
    name: &'static str,
    fields: Vec<(&'static str, Shape)>,
}

impl ser::SerializeStruct for Fields {
    type Ok = Shape;
    type Error = ShapeError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), ShapeError> {
        self.fields.push((key, shape_of(value)?));
        Ok(())
    }
    fn skip_field(&mut self, key: &'static str) -> Result<(), ShapeError> {
        // A skipped field would vanish from the wire and shift every later one.
        Err(ShapeError(format!("field {key} is skipped")))
    }
    fn end(self) -> Result<Shape, ShapeError> {
        Ok(Shape::Struct {
            name: self.name,
            fields: self.fields,
        })
    }
}

use crate::definitions::PRIMITIVES;

/// A field line of a `.msg` file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MsgField {
    pub(crate) ty: String,
    pub(crate) name: String,
    pub(crate) default: Option<String>,
}

/// A constant line of a `.msg` file; string values are unquoted.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MsgConstant {
    pub(crate) ty: String,
    pub(crate) name: String,
    pub(crate) value: String,
}

/// A parsed `.msg` file.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct MsgDef {
    pub(crate) fields: Vec<MsgField>,
    pub(crate) constants: Vec<MsgConstant>,
}

/// Strips a `#` comment, leaving `#` inside quotes alone.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (c, quote) {
            ('"' | '\'', None) => quote = Some(c),
            (q, Some(open)) if q == open => quote = None,
            ('#', None) => return &line[..i],
            _ => {}
        }
    }
    line
}

fn unquote(value: &str) -> String {
    let v = value.trim();
    for q in ['"', '\''] {
        if let Some(inner) = v.strip_prefix(q).and_then(|s| s.strip_suffix(q)) {
            return inner.to_owned();
        }
    }
    v.to_owned()
}

/// rosidl's rules for field names: lower case, digits, single inner underscores.
pub(crate) fn is_field_name(name: &str) -> bool {
    let mut c = name.chars();
    matches!(c.next(), Some(f) if f.is_ascii_lowercase())
        && c.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !name.contains("__")
        && !name.ends_with('_')
}

/// rosidl's rules for constant names: upper case, digits, underscores.
pub(crate) fn is_constant_name(name: &str) -> bool {
    let mut c = name.chars();
    matches!(c.next(), Some(f) if f.is_ascii_uppercase())
        && c.all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

/// Whether `ty` is a primitive or `[pkg/]Name`, with an optional `[]`, `[N]` or `[<=N]`.
pub(crate) fn is_type(ty: &str) -> bool {
    let base = match ty.find('[') {
        Some(open) => {
            let Some(inside) = ty[open + 1..].strip_suffix(']') else {
                return false;
            };
            let n = inside.strip_prefix("<=").unwrap_or(inside);
            if !(inside.is_empty() || n.parse::<usize>().is_ok_and(|n| n > 0)) {
                return false;
            }
            &ty[..open]
        }
        None => ty,
    };
    if PRIMITIVES.contains(&base) {
        return true;
    }
    let (package, name) = match base.split_once('/') {
        Some((p, n)) => (Some(p), n),
        None => (None, base),
    };
    let package_ok = package.is_none_or(is_field_name);
    let mut c = name.chars();
    package_ok
        && matches!(c.next(), Some(f) if f.is_ascii_uppercase())
        && c.all(|c| c.is_ascii_alphanumeric())
}

impl MsgDef {
    /// Parses `.msg` text, checking names and types as rosidl would.
    pub(crate) fn parse(text: &str) -> Result<MsgDef, String> {
        let mut def = MsgDef::default();
        for (n, raw) in text.lines().enumerate() {
            let line = strip_comment(raw).trim();
            if line.is_empty() {
                continue;
            }
            let lineno = n + 1;
            let (ty, rest) = line
                .split_once(char::is_whitespace)
                .ok_or_else(|| format!("line {lineno}: no name after type: {raw:?}"))?;
            let rest = rest.trim();
            if !is_type(ty) {
                return Err(format!("line {lineno}: bad type {ty:?}"));
            }
            if let Some((name, value)) = rest.split_once('=') {
                let name = name.trim();
                if !is_constant_name(name) {
                    return Err(format!("line {lineno}: bad constant name {name:?}"));
                }
                def.constants.push(MsgConstant {
                    ty: ty.to_owned(),
                    name: name.to_owned(),
                    value: unquote(value),
                });
            } else {
                let (name, default) = match rest.split_once(char::is_whitespace) {
                    Some((name, default)) => (name, Some(default.trim().to_owned())),
                    None => (rest, None),
                };
                if !is_field_name(name) {
                    return Err(format!("line {lineno}: bad field name {name:?}"));
                }
                if def.fields.iter().any(|f| f.name == name) {
                    return Err(format!("line {lineno}: duplicate field {name:?}"));
                }
                def.fields.push(MsgField {
                    ty: ty.to_owned(),
                    name: name.to_owned(),
                    default,
                });
            }
        }
        Ok(def)
    }

    /// Field types with a package prefix added to same-package message types, as rosidl
    /// resolves them.
    pub(crate) fn resolved_fields(&self, package: &str) -> Vec<(String, String)> {
        self.fields
            .iter()
            .map(|f| {
                let base_end = f.ty.find('[').unwrap_or(f.ty.len());
                let base = &f.ty[..base_end];
                let ty = if PRIMITIVES.contains(&base) || base.contains('/') {
                    f.ty.clone()
                } else {
                    format!("{package}/{}", f.ty)
                };
                (ty, f.name.clone())
            })
            .collect()
    }
}

/// The ROS package of a message struct, looked up by its serde (= Rust = ROS) name.
pub(crate) fn package_of(name: &str) -> String {
    use crate::builtin_interfaces::{Duration, Time};
    use crate::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
    use crate::geometry_msgs::{
        Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
    };
    use crate::hetpatrol_msgs::{
        AgentReward, DroneSnapshot, FleetMetrics, GoalClaim, LockstepTick, MapDatum, WaterSample,
    };
    use crate::mavros_msgs::GlobalPositionTarget;
    use crate::nav_msgs::Path;
    use crate::nav_msgs::{MapMetaData, OccupancyGrid};
    use crate::rosgraph_msgs::Clock;
    use crate::sensor_msgs::CompressedImage;
    use crate::sensor_msgs::{Image, NavSatFix, NavSatStatus};
    use crate::std_msgs::ColorRGBA;
    use crate::std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
    use crate::tf2_msgs::TFMessage;
    use crate::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
    use crate::RosType;

    macro_rules! lookup {
        ($($t:ty),+ $(,)?) => {
            $(
                if <$t as RosType>::NAME == name {
                    return <$t as RosType>::PACKAGE.to_owned();
                }
            )+
        };
    }
    lookup!(
        Time,
        Duration,
        Header,
        MultiArrayDimension,
        MultiArrayLayout,
        Float32MultiArray,
        Point,
        Quaternion,
        Pose,
        PoseStamped,
        Vector3,
        Transform,
        TransformStamped,
        TFMessage,
        GlobalPositionTarget,
        MapMetaData,
        OccupancyGrid,
        NavSatStatus,
        NavSatFix,
        Image,
        Clock,
        WaterSample,
        DroneSnapshot,
        AgentReward,
        FleetMetrics,
        GoalClaim,
        LockstepTick,
        MapDatum,
        KeyValue,
        DiagnosticStatus,
        DiagnosticArray,
        ColorRGBA,
        Path,
        CompressedImage,
        UVCoordinate,
        MeshFile,
        Marker,
        MarkerArray,
    );
    format!("<no package for {name}>")
}

/// Asserts that `value` (with every sequence non-empty) serialises exactly as `msg_text`
/// declares: same field names, same order, same ROS types. Returns the parsed definition.
pub(crate) fn assert_matches_msg<T: Serialize + crate::RosType>(
    value: &T,
    msg_text: &str,
) -> MsgDef {
    let def = match MsgDef::parse(msg_text) {
        Ok(def) => def,
        Err(e) => panic!("{}: {e}", T::type_name()),
    };
    let shape = match shape_of(value) {
        Ok(shape) => shape,
        Err(e) => panic!("{}: {e}", T::type_name()),
    };
    match &shape {
        Shape::Struct { name, .. } => assert_eq!(*name, T::NAME, "serde name of {}", T::NAME),
        other => panic!("{} is not a struct: {other:?}", T::type_name()),
    }
    let rust: Vec<(String, String)> = shape
        .fields()
        .iter()
        .map(|(name, s)| (s.ros_type(&package_of), (*name).to_owned()))
        .collect();
    assert_eq!(
        rust,
        def.resolved_fields(T::PACKAGE),
        "{} drifted from its .msg",
        T::type_name()
    );
    def
}

#[cfg(test)]
mod tests {
    use serde::Serialize;

    use super::*;

    #[test]
    fn parser_reads_fields_defaults_constants_and_comments() {
        let def = MsgDef::parse(
            "# header comment\n\
             string S = \"a#b\"  # trailing\n\
             uint8 K=3\n\
             std_msgs/Header header\n\
             float64[9] cov   # row-major\n\
             int8 status -2 # default\n\
             Local local\n",
        )
        .unwrap();
        assert_eq!(def.constants.len(), 2);
        assert_eq!(def.constants[0].value, "a#b");
        assert_eq!(def.constants[1].name, "K");
        assert_eq!(def.constants[1].value, "3");
        let names: Vec<_> = def.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["header", "cov", "status", "local"]);
        assert_eq!(def.fields[2].default.as_deref(), Some("-2"));
        assert_eq!(
            def.resolved_fields("pkg")[3],
            ("pkg/Local".to_owned(), "local".to_owned())
        );
        assert_eq!(def.resolved_fields("pkg")[1].0, "float64[9]");
    }

    #[test]
    fn parser_rejects_what_rosidl_rejects() {
        for bad in [
            "int32 Row",
            "int32 row_",
            "int32 a__b",
            "int32 2x",
            "int33 x",
            "float32[0] x",
            "float32[ x",
            "uint8 lower = 1",
            "int32 x\nint32 x",
            "header",
        ] {
            assert!(MsgDef::parse(bad).is_err(), "{bad:?} was accepted");
        }
        assert!(MsgDef::parse("float32[<=9] x\nbool[] y\ngeometry_msgs/Point p").is_ok());
    }

    #[test]
    fn shape_records_order_types_and_arrays() {
        #[derive(Serialize)]
        struct Inner {
            a: u16,
        }
        #[derive(Serialize)]
        struct Outer {
            x: i32,
            fixed: [f64; 3],
            seq: Vec<Inner>,
            empty: Vec<f32>,
            s: String,
        }
        let shape = shape_of(&Outer {
            x: 1,
            fixed: [0.0; 3],
            seq: vec![Inner { a: 1 }],
            empty: Vec::new(),
            s: String::new(),
        })
        .unwrap();
        let package_of = |_: &str| "p".to_owned();
        let got: Vec<_> = shape
            .fields()
            .iter()
            .map(|(n, s)| (*n, s.ros_type(&package_of)))
            .collect();
        assert_eq!(
            got,
            [
                ("x", "int32".to_owned()),
                ("fixed", "float64[3]".to_owned()),
                ("seq", "p/Inner[]".to_owned()),
                ("empty", "<empty>[]".to_owned()),
                ("s", "string".to_owned()),
            ]
        );
    }

    #[test]
    fn shape_refuses_options_and_skipped_fields() {
        #[derive(Serialize)]
        struct WithOption {
            a: Option<u8>,
        }
        assert!(shape_of(&WithOption { a: Some(1) }).is_err());
        #[derive(Serialize)]
        struct WithSkip {
            #[serde(skip_serializing_if = "Option::is_none")]
            a: Option<u8>,
        }
        assert!(shape_of(&WithSkip { a: None }).is_err());
    }
}
