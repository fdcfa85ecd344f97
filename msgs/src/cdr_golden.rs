//! Wire check against rclpy: every fixture of `msgs/tests/data/make_golden.py`, encoded here,
//! must equal the bytes rclpy (Fast CDR, ROS 2 Kilted) produced for it.
//!
//! The encoder below is a minimal, test-only reading of plain little-endian CDR (XCDR1), the
//! layout ros2-client's serde path writes: primitives aligned to their size from the start of
//! the payload, `u32` lengths before sequences and strings, strings NUL-terminated, fixed arrays
//! without a length. It records which bytes are padding, because Fast CDR leaves padding
//! uninitialised. The node shells still encode with ros2-client; this only pins our structs to
//! the layout real peers use.

use std::fmt;

use serde::ser::{self, Impossible, Serialize};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{
    Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use crate::hetpatrol_msgs::{
    AgentReward, DroneSnapshot, FleetMetrics, GoalClaim, LockstepTick, MapDatum, WaterSample,
};
use crate::mavros_msgs::GlobalPositionTarget;
use crate::nav_msgs::{MapMetaData, OccupancyGrid};
use crate::rosgraph_msgs::Clock;
use crate::sensor_msgs::{Image, NavSatFix, NavSatStatus};
use crate::std_msgs::{Float32MultiArray, Header};
use crate::tf2_msgs::TFMessage;
use crate::RosType;

#[derive(Debug)]
struct CdrError(String);

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CdrError {}

impl ser::Error for CdrError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        CdrError(msg.to_string())
    }
}

/// Payload bytes and, per byte, whether it is alignment padding.
#[derive(Default)]
struct Cdr {
    bytes: Vec<u8>,
    padding: Vec<bool>,
}

impl Cdr {
    fn align(&mut self, n: usize) {
        while self.bytes.len() % n != 0 {
            self.bytes.push(0);
            self.padding.push(true);
        }
    }

    fn put(&mut self, bytes: &[u8]) {
        self.bytes.extend_from_slice(bytes);
        self.padding.extend(std::iter::repeat_n(false, bytes.len()));
    }

    fn primitive<const N: usize>(&mut self, bytes: [u8; N]) {
        self.align(N);
        self.put(&bytes);
    }

    fn length(&mut self, len: usize) -> Result<(), CdrError> {
        let len = u32::try_from(len).map_err(|_| CdrError(format!("length {len} > u32")))?;
        self.primitive(len.to_le_bytes());
        Ok(())
    }
}

fn no(what: &str) -> CdrError {
    CdrError(format!("{what} is not used by any message"))
}

impl ser::Serializer for &mut Cdr {
    type Ok = ();
    type Error = CdrError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Impossible<(), CdrError>;
    type SerializeTupleVariant = Impossible<(), CdrError>;
    type SerializeMap = Impossible<(), CdrError>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), CdrError>;

    fn serialize_bool(self, v: bool) -> Result<(), CdrError> {
        self.put(&[u8::from(v)]);
        Ok(())
    }
    fn serialize_i8(self, v: i8) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i16(self, v: i16) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i32(self, v: i32) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_i64(self, v: i64) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u8(self, v: u8) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u16(self, v: u16) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u32(self, v: u32) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_u64(self, v: u64) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_f64(self, v: f64) -> Result<(), CdrError> {
        self.primitive(v.to_le_bytes());
        Ok(())
    }
    fn serialize_char(self, _: char) -> Result<(), CdrError> {
        Err(no("char"))
    }
    fn serialize_str(self, v: &str) -> Result<(), CdrError> {
        self.length(v.len() + 1)?;
        self.put(v.as_bytes());
        self.put(&[0]);
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), CdrError> {
        self.length(v.len())?;
        self.put(v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), CdrError> {
        Err(no("Option"))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), CdrError> {
        Err(no("Option"))
    }
    fn serialize_unit(self) -> Result<(), CdrError> {
        Err(no("unit"))
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<(), CdrError> {
        Err(no(name))
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<(), CdrError> {
        Err(no(name))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: &T,
    ) -> Result<(), CdrError> {
        Err(no(name))
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), CdrError> {
        Err(no(name))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, CdrError> {
        let len = len.ok_or_else(|| no("a sequence of unknown length"))?;
        self.length(len)?;
        Ok(self)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_tuple_struct(
        self,
        name: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, CdrError> {
        Err(no(name))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, CdrError> {
        Err(no(name))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, CdrError> {
        Err(no("map"))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, CdrError> {
        Err(no(name))
    }
}

impl ser::SerializeSeq for &mut Cdr {
    type Ok = ();
    type Error = CdrError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeTuple for &mut Cdr {
    type Ok = ();
    type Error = CdrError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeStruct for &mut Cdr {
    type Ok = ();
    type Error = CdrError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        _: &'static str,
        value: &T,
    ) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

fn encode<T: Serialize>(value: &T) -> Cdr {
    let mut cdr = Cdr::default();
    if let Err(e) = value.serialize(&mut cdr) {
        panic!("encoding failed: {e}");
    }
    cdr
}

/// CDR little-endian encapsulation, no options: what rclpy writes in front of the payload.
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Compares `value`'s encoding with rclpy's bytes, ignoring our padding positions.
fn compare_golden<T: Serialize + RosType>(value: &T, golden: &[u8]) -> Result<(), String> {
    let what = T::type_name();
    if golden.get(..4) != Some(&CDR_LE[..]) {
        return Err(format!(
            "{what}: not a CDR_LE encapsulation: {:02x?}",
            golden.get(..4)
        ));
    }
    let payload = &golden[4..];
    let ours = encode(value);
    let dump = || format!("\n ours: {:02x?}\nrclpy: {payload:02x?}", ours.bytes);
    if ours.bytes.len() != payload.len() {
        return Err(format!(
            "{what}: payload is {} bytes, rclpy's {}{}",
            ours.bytes.len(),
            payload.len(),
            dump()
        ));
    }
    let differs = ours
        .bytes
        .iter()
        .zip(payload)
        .zip(&ours.padding)
        .position(|((a, b), pad)| !pad && a != b);
    match differs {
        None => Ok(()),
        Some(i) => Err(format!("{what}: byte {i} differs{}", dump())),
    }
}

fn assert_golden<T: Serialize + RosType>(value: &T, golden: &[u8]) {
    if let Err(e) = compare_golden(value, golden) {
        panic!("{e}");
    }
}

macro_rules! golden {
    ($file:literal) => {
        include_bytes!(concat!("../tests/data/", $file, ".cdr"))
    };
}

const STAMP: Time = Time {
    sec: 7,
    nanosec: 250_000_000,
};

fn header(frame_id: &str) -> Header {
    Header {
        stamp: STAMP,
        frame_id: frame_id.to_owned(),
    }
}

/// The `WaterSample` fixture, with its WGS-84 position as given.
fn water_sample(latitude: f64, longitude: f64) -> WaterSample {
    WaterSample {
        header: header("map"),
        agent_id: "asv_0".into(),
        position: Point {
            x: 160.0,
            y: 70.0,
            z: 0.0,
        },
        latitude,
        longitude,
        value: 0.75,
        sequence: 7,
    }
}

#[test]
fn standard_messages_match_rclpy_bytes() {
    assert_golden(&header("map"), golden!("std_msgs__Header"));

    let grid = Float32MultiArray::grid(2, 3, vec![0.0, 0.25, 0.5, 0.75, 1.0, -3.5]).unwrap();
    assert_golden(&grid, golden!("std_msgs__Float32MultiArray"));

    let pose = PoseStamped {
        header: header("map"),
        pose: Pose {
            position: Point {
                x: 1.5,
                y: -2.25,
                z: 0.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.6,
                w: 0.8,
            },
        },
    };
    assert_golden(&pose, golden!("geometry_msgs__PoseStamped"));

    let occ = OccupancyGrid {
        header: header("map"),
        info: MapMetaData {
            map_load_time: Time { sec: 1, nanosec: 2 },
            resolution: 5.0,
            width: 3,
            height: 2,
            origin: Pose {
                position: Point {
                    x: -10.0,
                    y: 20.0,
                    z: 0.0,
                },
                orientation: Quaternion::IDENTITY,
            },
        },
        data: vec![0, 100, -1, 0, 0, 100],
    };
    assert_golden(&occ, golden!("nav_msgs__OccupancyGrid"));

    let fix = NavSatFix {
        header: header("asv_0/base_link"),
        status: NavSatStatus {
            status: NavSatStatus::STATUS_FIX,
            service: NavSatStatus::SERVICE_GPS,
        },
        latitude: -25.3,
        longitude: -57.1,
        altitude: 63.5,
        position_covariance: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0],
        position_covariance_type: NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN,
    };
    assert_golden(&fix, golden!("sensor_msgs__NavSatFix"));

    let image = Image {
        header: header("drone_0/camera_optical"),
        height: 2,
        width: 1,
        encoding: Image::ENCODING_32FC1.to_owned(),
        is_bigendian: 0,
        step: 4,
        data: vec![0, 0, 128, 63, 0, 0, 0, 63],
    };
    assert_golden(&image, golden!("sensor_msgs__Image"));

    let clock = Clock {
        clock: Time {
            sec: 12,
            nanosec: 500,
        },
    };
    assert_golden(&clock, golden!("rosgraph_msgs__Clock"));

    let tf = TFMessage {
        transforms: vec![
            TransformStamped {
                header: header("map"),
                child_frame_id: "asv_0/base_link".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: 1.5,
                        y: -2.25,
                        z: 0.0,
                    },
                    rotation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.6,
                        w: 0.8,
                    },
                },
            },
            TransformStamped {
                header: header("map"),
                child_frame_id: "drone_0/base_link".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: 10.0,
                        y: 20.0,
                        z: 30.5,
                    },
                    rotation: Quaternion::IDENTITY,
                },
            },
        ],
    };
    assert_golden(&tf, golden!("tf2_msgs__TFMessage"));

    let target = GlobalPositionTarget {
        velocity: Vector3 {
            x: 0.5,
            y: -0.25,
            z: 0.125,
        },
        acceleration_or_force: Vector3 {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        },
        yaw: 0.75,
        yaw_rate: -0.5,
        ..GlobalPositionTarget::position(STAMP, -25.3, -57.1, 1.5)
    };
    assert_golden(&target, golden!("mavros_msgs__GlobalPositionTarget"));
}

/// One fixture per `hetpatrol_msgs` message.
#[test]
fn hetpatrol_messages_match_rclpy_bytes() {
    assert_golden(
        &water_sample(-25.3, -57.1),
        golden!("hetpatrol_msgs__WaterSample"),
    );

    let snapshot = DroneSnapshot {
        header: header("map"),
        agent_id: "drone_0".into(),
        centre_row: 16,
        centre_col: 24,
        side: 3,
        noise_filter: DroneSnapshot::NOISE_FILTER_FISHEYE.into(),
        values: vec![0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0],
        valid: vec![false, true, true, true, true, true, true, true, true],
        sequence: 1,
    };
    assert_golden(&snapshot, golden!("hetpatrol_msgs__DroneSnapshot"));

    let reward = AgentReward {
        header: header("map"),
        agent_id: "asv_0".into(),
        reward: 1.25,
        event_index: 3,
    };
    assert_golden(&reward, golden!("hetpatrol_msgs__AgentReward"));

    let metrics = FleetMetrics {
        header: header("map"),
        event_index: 5,
        sim_time: 10.5,
        coverage: 0.25,
        mean_asv_idleness: 0.875,
        mean_total_idleness: 0.75,
        weighted_idleness: 0.375,
        asvs_online: 3,
        drones_online: 1,
        estimate_mse: 0.0625,
        estimate_rmse: 0.25,
        estimate_w_rmse: f32::NAN,
    };
    assert_golden(&metrics, golden!("hetpatrol_msgs__FleetMetrics"));

    let claim = GoalClaim {
        header: header("map"),
        agent_id: "asv_1".into(),
        goal: Point {
            x: 412.5,
            y: 82.5,
            z: 0.0,
        },
        latitude: -25.36,
        longitude: -57.35,
        promised_reward: 2.5,
    };
    assert_golden(&claim, golden!("hetpatrol_msgs__GoalClaim"));

    let tick = LockstepTick {
        header: header("map"),
        agent_ids: vec!["asv_0".into(), "drone_0".into()],
        next_sequence: vec![12, 3],
    };
    assert_golden(&tick, golden!("hetpatrol_msgs__LockstepTick"));

    let datum = MapDatum {
        header: header("map"),
        latitude: -25.37,
        longitude: -57.37,
        altitude: 64.0,
        cell_size_m: 165.0,
        rotation: 0.25,
        rows: 95,
        cols: 40,
        georeferenced: true,
    };
    assert_golden(&datum, golden!("hetpatrol_msgs__MapDatum"));
}

#[test]
fn a_swapped_value_is_caught() {
    let golden = golden!("hetpatrol_msgs__WaterSample");
    assert!(compare_golden(&water_sample(-25.3, -57.1), golden).is_ok());
    assert!(compare_golden(&water_sample(-57.1, -25.3), golden).is_err());
    assert!(compare_golden(&water_sample(f64::NAN, f64::NAN), golden).is_err());
    // A struct with one field fewer no longer lines up.
    assert!(compare_golden(&header("map"), golden).is_err());
}
