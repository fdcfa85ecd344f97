use super::*;
use crate::builtin_interfaces::Time;
use crate::ros_packages::HETPATROL_MSGS;
use crate::schema::{assert_matches_msg, MsgDef};
use crate::RosType;

fn msg_text(file: &str) -> &'static str {
    HETPATROL_MSGS.msg(file)
}

fn msg_of<T: RosType>() -> &'static str {
    msg_text(&format!("{}.msg", T::NAME))
}

fn sample() -> WaterSample {
    WaterSample {
        header: Header::map(Time { sec: 4, nanosec: 0 }),
        agent_id: "asv_0".into(),
        position: Point {
            x: 160.0,
            y: 70.0,
            z: 0.0,
        },
        latitude: -25.3,
        longitude: -57.1,
        value: 0.75,
        sequence: 7,
    }
}

fn snapshot() -> DroneSnapshot {
    DroneSnapshot {
        header: Header::map(Time {
            sec: 2,
            nanosec: 500_000_000,
        }),
        agent_id: "drone_0".into(),
        centre_row: 16,
        centre_col: 24,
        side: 3,
        noise_filter: DroneSnapshot::NOISE_FILTER_FISHEYE.into(),
        values: vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
        valid: vec![false, true, true, true, true, true, true, true, true],
        sequence: 1,
    }
}

fn metrics() -> FleetMetrics {
    FleetMetrics {
        header: Header::map(Time {
            sec: 10,
            nanosec: 0,
        }),
        event_index: 5,
        sim_time: 10.0,
        coverage: 0.2,
        mean_asv_idleness: 0.9,
        mean_total_idleness: 0.8,
        weighted_idleness: 0.3,
        asvs_online: 3,
        drones_online: 1,
        ..FleetMetrics::default()
    }
}

fn claim() -> GoalClaim {
    GoalClaim {
        header: Header::map(Time { sec: 6, nanosec: 0 }),
        agent_id: "asv_1".into(),
        goal: Point {
            x: 412.5,
            y: 82.5,
            z: 0.0,
        },
        latitude: -25.36,
        longitude: -57.35,
        promised_reward: 2.5,
    }
}

/// Two agents, so the schema check sees each element type.
fn tick() -> LockstepTick {
    LockstepTick {
        header: Header::map(Time { sec: 6, nanosec: 0 }),
        agent_ids: vec!["asv_0".into(), "drone_0".into()],
        next_sequence: vec![12, 3],
    }
}

fn datum() -> MapDatum {
    MapDatum {
        header: Header::map(Time::ZERO),
        latitude: -25.37,
        longitude: -57.37,
        altitude: 64.0,
        cell_size_m: 165.0,
        rotation: 0.0,
        rows: 95,
        cols: 40,
        georeferenced: true,
    }
}

fn reward() -> AgentReward {
    AgentReward {
        header: Header::map(Time::ZERO),
        agent_id: "asv_0".into(),
        reward: 1.25,
        event_index: 3,
    }
}

#[test]
fn every_struct_matches_its_msg_file() {
    assert_matches_msg(&sample(), msg_of::<WaterSample>());
    assert_matches_msg(&snapshot(), msg_of::<DroneSnapshot>());
    assert_matches_msg(&reward(), msg_of::<AgentReward>());
    assert_matches_msg(&metrics(), msg_of::<FleetMetrics>());
    assert_matches_msg(&claim(), msg_of::<GoalClaim>());
    assert_matches_msg(&tick(), msg_of::<LockstepTick>());
    assert_matches_msg(&datum(), msg_of::<MapDatum>());
}

#[test]
fn every_msg_file_has_its_struct() {
    let structs = [
        WaterSample::NAME,
        DroneSnapshot::NAME,
        AgentReward::NAME,
        FleetMetrics::NAME,
        GoalClaim::NAME,
        LockstepTick::NAME,
        MapDatum::NAME,
    ];
    let mut files: Vec<String> = HETPATROL_MSGS
        .msg_files
        .iter()
        .map(|(name, _)| name.trim_end_matches(".msg").to_owned())
        .collect();
    files.sort();
    let mut structs: Vec<String> = structs.iter().map(|s| (*s).to_owned()).collect();
    structs.sort();
    assert_eq!(files, structs);
}

#[test]
fn default_instances_serialise_in_msg_field_order() {
    // serde_json writes fields in serialisation order, which is the CDR order too.
    fn keys<T: Serialize>(value: &T) -> Vec<String> {
        let json = serde_json::to_string(value).unwrap();
        let mut de = serde_json::Deserializer::from_str(&json);
        let map: Vec<(String, serde::de::IgnoredAny)> =
            serde::Deserializer::deserialize_map(&mut de, KeysInOrder).unwrap();
        map.into_iter().map(|(k, _)| k).collect()
    }
    fn msg_names<T: RosType>() -> Vec<String> {
        let def = MsgDef::parse(msg_of::<T>()).unwrap();
        def.fields.into_iter().map(|f| f.name).collect()
    }
    assert_eq!(keys(&WaterSample::default()), msg_names::<WaterSample>());
    assert_eq!(
        keys(&DroneSnapshot::default()),
        msg_names::<DroneSnapshot>()
    );
    assert_eq!(keys(&AgentReward::default()), msg_names::<AgentReward>());
    assert_eq!(keys(&FleetMetrics::default()), msg_names::<FleetMetrics>());
    assert_eq!(keys(&GoalClaim::default()), msg_names::<GoalClaim>());
    assert_eq!(keys(&LockstepTick::default()), msg_names::<LockstepTick>());
    assert_eq!(keys(&MapDatum::default()), msg_names::<MapDatum>());
}

/// Reads a JSON object's keys in document order (`serde_json::Value` would sort them).
struct KeysInOrder;

impl<'de> serde::de::Visitor<'de> for KeysInOrder {
    type Value = Vec<(String, serde::de::IgnoredAny)>;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("an object")
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        while let Some(entry) = map.next_entry()? {
            out.push(entry);
        }
        Ok(out)
    }
}

#[test]
fn msg_constants_equal_rust_constants() {
    let consts = |file: &str| -> Vec<(String, String, String)> {
        match MsgDef::parse(msg_text(file)) {
            Ok(def) => def
                .constants
                .into_iter()
                .map(|c| (c.ty, c.name, c.value))
                .collect(),
            Err(e) => panic!("{e}"),
        }
    };
    let s = |ty: &str, name: &str, value: &str| (ty.to_owned(), name.to_owned(), value.to_owned());
    assert_eq!(
        consts("DroneSnapshot.msg"),
        [
            s(
                "string",
                "NOISE_FILTER_NONE",
                DroneSnapshot::NOISE_FILTER_NONE
            ),
            s(
                "string",
                "NOISE_FILTER_MEAN",
                DroneSnapshot::NOISE_FILTER_MEAN
            ),
            s(
                "string",
                "NOISE_FILTER_FISHEYE",
                DroneSnapshot::NOISE_FILTER_FISHEYE
            ),
        ]
    );
    for file in [
        "WaterSample.msg",
        "AgentReward.msg",
        "FleetMetrics.msg",
        "GoalClaim.msg",
        "LockstepTick.msg",
        "MapDatum.msg",
    ] {
        assert_eq!(consts(file), [], "{file}");
    }
}

#[test]
fn json_round_trip_keeps_every_field() {
    fn round_trip<T: Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(v: T) {
        let json = serde_json::to_string(&v).unwrap();
        let back: T = serde_json::from_str(&json).unwrap();
        assert_eq!(back, v);
    }
    round_trip(sample());
    round_trip(snapshot());
    round_trip(reward());
    round_trip(claim());
    round_trip(tick());
    round_trip(datum());
    let finite = FleetMetrics {
        estimate_mse: 0.01,
        estimate_rmse: 0.1,
        estimate_w_rmse: 0.2,
        ..metrics()
    };
    round_trip(finite);
}

#[test]
fn type_names() {
    assert_eq!(WaterSample::type_name(), "hetpatrol_msgs/msg/WaterSample");
    assert_eq!(
        DroneSnapshot::dds_type_name(),
        "hetpatrol_msgs::msg::dds_::DroneSnapshot_"
    );
    assert_eq!(MapDatum::type_name(), "hetpatrol_msgs/msg/MapDatum");
}

#[test]
fn valid_messages_pass() {
    assert_eq!(sample().validate(), Ok(()));
    assert_eq!(snapshot().validate(), Ok(()));
    assert_eq!(snapshot().validate_in_grid(57, 60), Ok(()));
    assert_eq!(reward().validate(), Ok(()));
    assert_eq!(metrics().validate(), Ok(()));
    assert_eq!(claim().validate(), Ok(()));
    assert_eq!(tick().validate(), Ok(()));
    assert_eq!(datum().validate(), Ok(()));
}

#[test]
fn water_sample_rejections() {
    let mut s = sample();
    s.value = f32::NAN;
    assert!(matches!(
        s.validate(),
        Err(MsgError::NonFinite { field: "value", .. })
    ));
    let mut s = sample();
    s.value = f32::INFINITY;
    assert!(matches!(
        s.validate(),
        Err(MsgError::NonFinite { field: "value", .. })
    ));
    let mut s = sample();
    s.position.y = f64::NAN;
    assert!(matches!(
        s.validate(),
        Err(MsgError::NonFinite {
            field: "position.y",
            ..
        })
    ));
    let mut s = sample();
    s.agent_id.clear();
    assert_eq!(s.validate(), Err(MsgError::EmptyAgentId));
    let mut s = sample();
    s.agent_id = "asv 0".into();
    assert_eq!(s.validate(), Err(MsgError::InvalidAgentId("asv 0".into())));
    let mut s = sample();
    s.header.stamp.nanosec = 1_000_000_000;
    assert_eq!(
        s.validate(),
        Err(MsgError::NanosecNotNormalised(1_000_000_000))
    );
    // Out of the nominal range but finite: accepted, see WaterSample::validate.
    let mut s = sample();
    s.value = 1.2;
    assert_eq!(s.validate(), Ok(()));
}

#[test]
fn water_sample_frame_is_left_to_the_receiver() {
    let mut s = sample();
    s.header.frame_id = "asv_0/odom".into();
    assert_eq!(s.validate(), Ok(()));
    s.header.frame_id.clear();
    assert_eq!(s.validate(), Ok(()));
}

#[test]
fn water_sample_lat_lon_both_or_neither() {
    // Neither: position says where.
    let mut s = sample();
    s.latitude = f64::NAN;
    s.longitude = f64::NAN;
    assert_eq!(s.validate(), Ok(()));
    assert_eq!(s.lat_lon(), None);
    assert_eq!(sample().lat_lon(), Some((-25.3, -57.1)));
    assert_eq!(WaterSample::default().lat_lon(), None);
    // Half given.
    for (lat, lon) in [(f64::NAN, -57.1), (-25.3, f64::NAN)] {
        let mut s = sample();
        s.latitude = lat;
        s.longitude = lon;
        assert!(
            matches!(s.validate(), Err(MsgError::LatLon { .. })),
            "{lat}, {lon}"
        );
    }
    // Out of range, on the edge, not finite.
    for (lat, lon) in [(90.5, 0.0), (-91.0, 0.0), (0.0, 180.5), (0.0, -200.0)] {
        let mut s = sample();
        s.latitude = lat;
        s.longitude = lon;
        assert_eq!(
            s.validate(),
            Err(MsgError::LatLon {
                latitude: lat,
                longitude: lon
            })
        );
    }
    for (lat, lon) in [(90.0, 180.0), (-90.0, -180.0)] {
        let mut s = sample();
        s.latitude = lat;
        s.longitude = lon;
        assert_eq!(s.validate(), Ok(()), "{lat}, {lon}");
    }
    let mut s = sample();
    s.longitude = f64::INFINITY;
    assert!(matches!(
        s.validate(),
        Err(MsgError::NonFinite {
            field: "longitude",
            ..
        })
    ));
}

#[test]
fn snapshot_rejections() {
    for side in [0, 2, 8] {
        let mut s = snapshot();
        s.side = side;
        assert_eq!(
            s.validate(),
            Err(MsgError::SnapshotSide(side)),
            "side {side}"
        );
    }
    let mut s = snapshot();
    s.values.pop();
    assert_eq!(
        s.validate(),
        Err(MsgError::Length {
            field: "values",
            expected: 9,
            found: 8
        })
    );
    let mut s = snapshot();
    s.valid.push(true);
    assert_eq!(
        s.validate(),
        Err(MsgError::Length {
            field: "valid",
            expected: 9,
            found: 10
        })
    );
    let mut s = snapshot();
    s.values[5] = f32::NAN;
    assert!(matches!(
        s.validate(),
        Err(MsgError::NonFiniteAt {
            field: "values",
            index: 5,
            ..
        })
    ));
    let mut s = snapshot();
    s.noise_filter = "FishEyeNoise".into();
    assert_eq!(
        s.validate(),
        Err(MsgError::UnknownNoiseFilter("FishEyeNoise".into()))
    );
    let mut s = snapshot();
    s.agent_id.clear();
    assert_eq!(s.validate(), Err(MsgError::EmptyAgentId));
    let mut s = snapshot();
    s.centre_row = -3;
    assert_eq!(
        s.validate(),
        Err(MsgError::NegativeCell {
            field: "centre_row",
            value: -3
        })
    );
    assert!(matches!(
        snapshot().validate_in_grid(16, 60),
        Err(MsgError::CellOutsideGrid { .. })
    ));
    // A huge side must not overflow the length check.
    let mut s = snapshot();
    s.side = u32::MAX;
    assert!(matches!(
        s.validate(),
        Err(MsgError::Length {
            field: "values",
            ..
        })
    ));
}

#[test]
fn snapshot_top_left_may_lie_off_the_grid() {
    let mut s = snapshot();
    assert_eq!(s.top_left(), (15, 23));
    s.side = 9;
    s.centre_row = 2;
    s.centre_col = 0;
    assert_eq!(s.top_left(), (-2, -4));
}

#[test]
fn metrics_rejections_and_nan_estimates() {
    let m = FleetMetrics::default();
    assert!(m.estimate_mse.is_nan() && m.estimate_rmse.is_nan() && m.estimate_w_rmse.is_nan());
    let m = FleetMetrics {
        header: Header::map(Time::ZERO),
        ..FleetMetrics::default()
    };
    assert_eq!(m.validate(), Ok(()), "unknown estimate errors are valid");
    let mut m = metrics();
    m.coverage = 1.5;
    assert_eq!(
        m.validate(),
        Err(MsgError::OutsideUnitRange {
            field: "coverage",
            value: 1.5
        })
    );
    let mut m = metrics();
    m.mean_total_idleness = f32::NAN;
    assert!(matches!(
        m.validate(),
        Err(MsgError::OutsideUnitRange {
            field: "mean_total_idleness",
            ..
        })
    ));
    let mut m = metrics();
    m.estimate_rmse = f32::INFINITY;
    assert!(matches!(
        m.validate(),
        Err(MsgError::OutsideUnitRange {
            field: "estimate_rmse",
            ..
        })
    ));
    // Vehicle counts are plain counts: any value is valid.
    let mut m = metrics();
    m.asvs_online = 0;
    m.drones_online = u32::MAX;
    assert_eq!(m.validate(), Ok(()));
    let mut m = metrics();
    m.sim_time = -1.0;
    assert_eq!(m.validate(), Err(MsgError::NegativeTime(-1.0)));
    let mut m = metrics();
    m.sim_time = f64::NAN;
    assert!(matches!(
        m.validate(),
        Err(MsgError::NonFinite {
            field: "sim_time",
            ..
        })
    ));
}

#[test]
fn claim_rejections() {
    let mut c = claim();
    c.promised_reward = f64::NEG_INFINITY;
    assert!(matches!(
        c.validate(),
        Err(MsgError::NonFinite {
            field: "promised_reward",
            ..
        })
    ));
    let mut c = claim();
    c.goal.x = f64::NAN;
    assert!(matches!(
        c.validate(),
        Err(MsgError::NonFinite {
            field: "goal.x",
            ..
        })
    ));
    // A claim always has its WGS-84 goal: NaN is not "not given" here.
    let mut c = claim();
    c.latitude = f64::NAN;
    assert!(matches!(
        c.validate(),
        Err(MsgError::NonFinite {
            field: "latitude",
            ..
        })
    ));
    let mut c = claim();
    c.longitude = 181.0;
    assert_eq!(
        c.validate(),
        Err(MsgError::LatLon {
            latitude: -25.36,
            longitude: 181.0
        })
    );
    let mut c = claim();
    c.agent_id.clear();
    assert_eq!(c.validate(), Err(MsgError::EmptyAgentId));
    let mut c = claim();
    c.header.frame_id = "asv_1/base_link".into();
    assert!(matches!(
        c.validate(),
        Err(MsgError::FrameId {
            expected: "map",
            ..
        })
    ));
}

#[test]
fn tick_rejections_and_lookup() {
    let t = tick();
    assert_eq!(t.next_sequence_of("asv_0"), Some(12));
    assert_eq!(t.next_sequence_of("drone_0"), Some(3));
    assert_eq!(t.next_sequence_of("asv_1"), None);
    assert_eq!(
        LockstepTick {
            header: Header::map(Time::ZERO),
            ..LockstepTick::default()
        }
        .validate(),
        Ok(()),
        "a run without agents is still a run"
    );
    let mut t = tick();
    t.next_sequence.pop();
    assert_eq!(
        t.validate(),
        Err(MsgError::Length {
            field: "next_sequence",
            expected: 2,
            found: 1
        })
    );
    let mut t = tick();
    t.agent_ids.push("asv_0".into());
    t.next_sequence.push(0);
    assert_eq!(
        t.validate(),
        Err(MsgError::DuplicateAgentId("asv_0".into()))
    );
    let mut t = tick();
    t.agent_ids[1] = "drone 0".into();
    assert_eq!(
        t.validate(),
        Err(MsgError::InvalidAgentId("drone 0".into()))
    );
    let mut t = tick();
    t.header.frame_id.clear();
    assert!(matches!(t.validate(), Err(MsgError::FrameId { .. })));
}

#[test]
fn datum_rejections() {
    let mut d = datum();
    d.latitude = 80.5;
    assert_eq!(d.validate(), Err(MsgError::DatumLatitude(80.5)));
    d.latitude = -80.0;
    assert_eq!(d.validate(), Ok(()));
    let mut d = datum();
    d.latitude = 95.0;
    assert!(matches!(d.validate(), Err(MsgError::LatLon { .. })));
    let mut d = datum();
    d.longitude = f64::NAN;
    assert!(matches!(
        d.validate(),
        Err(MsgError::NonFinite {
            field: "longitude",
            ..
        })
    ));
    for bad in [0.0, -5.0, f64::INFINITY] {
        let mut d = datum();
        d.cell_size_m = bad;
        assert_eq!(d.validate(), Err(MsgError::CellSize(bad)), "{bad}");
    }
    let mut d = datum();
    d.cell_size_m = f64::NAN;
    assert!(matches!(d.validate(), Err(MsgError::CellSize(v)) if v.is_nan()));
    let mut d = datum();
    d.cols = 0;
    assert_eq!(d.validate(), Err(MsgError::EmptyGrid { rows: 95, cols: 0 }));
    let mut d = datum();
    d.altitude = f64::NAN;
    assert!(matches!(
        d.validate(),
        Err(MsgError::NonFinite {
            field: "altitude",
            ..
        })
    ));
    let mut d = datum();
    d.rotation = f64::INFINITY;
    assert!(matches!(
        d.validate(),
        Err(MsgError::NonFinite {
            field: "rotation",
            ..
        })
    ));
    let mut d = datum();
    d.header.frame_id = "earth".into();
    assert!(matches!(d.validate(), Err(MsgError::FrameId { .. })));
    // A text map at 0°, 0° is valid, just not on Earth.
    let mut d = datum();
    d.latitude = 0.0;
    d.longitude = 0.0;
    d.georeferenced = false;
    assert_eq!(d.validate(), Ok(()));
}

#[test]
fn datum_cells_follow_the_row_north_convention() {
    let d = datum();
    let s = d.cell_size_m;
    // The south-west cell is next to the origin, the north-east one at the far corner.
    assert_eq!(
        d.cell_centre(94, 0),
        Point {
            x: 0.5 * s,
            y: 0.5 * s,
            z: 0.0
        }
    );
    assert_eq!(
        d.cell_centre(0, 39),
        Point {
            x: 39.5 * s,
            y: 94.5 * s,
            z: 0.0
        }
    );
    assert_eq!(d.cell_at(0.0, 0.0), Some((94, 0)));
    assert_eq!(d.cell_at(40.0 * s - 1e-6, 95.0 * s - 1e-6), Some((0, 39)));
    assert_eq!(d.cell_at(40.0 * s, 10.0), None);
    assert_eq!(d.cell_at(10.0, 95.0 * s), None);
    assert_eq!(d.cell_at(-1e-9, 10.0), None);
    assert_eq!(d.cell_at(10.0, -1e-9), None);
    assert_eq!(d.cell_at(f64::NAN, 10.0), None);
    let broken = MapDatum {
        cell_size_m: 0.0,
        ..datum()
    };
    assert_eq!(broken.cell_at(10.0, 10.0), None);
    for (row, col) in [(0, 0), (94, 39), (50, 17)] {
        let c = d.cell_centre(row, col);
        assert_eq!(d.cell_at(c.x, c.y), Some((row, col)));
    }
}

#[test]
fn datum_rotation_turns_the_grid_about_the_origin() {
    let d = MapDatum {
        rotation: std::f64::consts::FRAC_PI_2,
        rows: 2,
        cols: 3,
        cell_size_m: 10.0,
        ..datum()
    };
    // Columns now run north and rows run east: cell (1, 0) (south-west) centres at (-5, 5).
    let c = d.cell_centre(1, 0);
    assert!(
        (c.x + 5.0).abs() < 1e-9 && (c.y - 5.0).abs() < 1e-9,
        "{c:?}"
    );
    let c = d.cell_centre(0, 2);
    assert!(
        (c.x + 15.0).abs() < 1e-9 && (c.y - 25.0).abs() < 1e-9,
        "{c:?}"
    );
    for row in 0..2 {
        for col in 0..3 {
            let c = d.cell_centre(row, col);
            assert_eq!(d.cell_at(c.x, c.y), Some((row, col)), "({row}, {col})");
        }
    }
    assert_eq!(
        d.cell_at(5.0, 5.0),
        None,
        "east of the origin is off the turned grid"
    );
}

#[test]
fn error_messages_are_lower_case_and_carry_the_value() {
    let e = MsgError::Length {
        field: "values",
        expected: 81,
        found: 80,
    };
    assert_eq!(e.to_string(), "values has 80 entries, expected 81");
    let e = MsgError::UnknownNoiseFilter("blur".into());
    assert!(e.to_string().starts_with("unknown noise filter \"blur\""));
    let e = MsgError::LatLon {
        latitude: f64::NAN,
        longitude: 3.5,
    };
    assert!(e
        .to_string()
        .starts_with("latitude NaN, longitude 3.5 is no WGS-84 position"));
    assert_eq!(
        MsgError::DuplicateAgentId("asv_0".into()).to_string(),
        "agent id \"asv_0\" is listed twice"
    );
    assert_eq!(
        MsgError::NotVehicleTopic("/map").to_string(),
        "topic \"/map\" is global, it has no per-vehicle name"
    );
}
