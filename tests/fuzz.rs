//! The intake under fuzzing. Every message type a node accepts goes through the decode a
//! subscription runs and the conversion its node runs (`hetpatrol_shell::edge`), as raw
//! bytes, as mutations of a valid payload, and as well-formed messages carrying bad values
//! (the same inputs `fuzz/` feeds libFuzzer for millions of runs). Nothing may panic; what the edge refuses
//! it refuses with a reason; and bad input, replays included, leaves the estimator's maps
//! bit-identical to a run without it. Every input libFuzzer kept, for the message types and
//! for the node handlers' streams, runs again here.
use std::sync::Arc;

use hetpatrol_estimator::{EstimatorInput, EstimatorNode, EstimatorOutput};
use hetpatrol_fleet::FleetParams;
use hetpatrol_grid::{Cell, Georeference, GridMap, Sample};
use hetpatrol_msgs::hetpatrol_msgs::WaterSample;
use hetpatrol_msgs::nav_msgs::OccupancyGrid;
use hetpatrol_protocol::{AgentId, RejectKind, Roster, SampleReport, Stamp};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::edge::{Edge, Inbound, Outcome};
use hetpatrol_shell::wire;
use proptest::prelude::*;

/// The embedded default lake, where every node runs by default.
struct Lake {
    map: Arc<GridMap>,
    georef: Georeference,
}

fn lake() -> Lake {
    let params = FleetParams::defaults().expect("shipped defaults");
    let loaded = params.world.map_source().load().expect("embedded lake");
    Lake {
        map: loaded.map.clone(),
        georef: loaded.georef.clone(),
    }
}

impl Lake {
    fn edge(&self) -> Edge<'_> {
        Edge {
            map: &self.map,
            georef: &self.georef,
        }
    }
}

/// A water cell of the lake, picked by `k`.
fn water(lake: &Lake, k: usize) -> Cell {
    let cells = lake.map.water_cells();
    cells[k % cells.len()]
}

fn sample_report(lake: &Lake, asv: u32, sequence: u32, k: usize, value: f32) -> SampleReport {
    SampleReport {
        agent: AgentId::asv(asv),
        stamp: Stamp::from_secs_f64(1.0 + f64::from(sequence)),
        sequence,
        sample: Sample {
            cell: water(lake, k),
            value,
        },
    }
}

#[test]
fn every_valid_payload_is_accepted() {
    // Without this the fuzzing below could pass by refusing everything.
    let lake = lake();
    let edge = lake.edge();
    for kind in Inbound::ALL {
        assert_eq!(
            edge.intake(kind, &edge.example(kind)),
            Outcome::Accepted,
            "{kind:?}"
        );
    }
    // An occupancy grid is only ever published, never read; it still decodes as itself.
    let grid = cv::map_grid(&lake.map, &lake.georef, Stamp::ZERO);
    let back: OccupancyGrid = wire::decode(&wire::encode(&grid)).expect("decodes");
    assert_eq!(back.data, grid.data);
}

/// Each fuzz target's seed (`fuzz/seeds/<target>/example`: our own valid payload, which must
/// stay what the publishers send; `HETPATROL_BLESS=1` rewrites it) and its corpus (every input
/// libFuzzer kept), which must still pass through the edge without a panic.
#[test]
fn the_fuzz_corpus_replays() {
    let lake = lake();
    let edge = lake.edge();
    let bless = std::env::var_os("HETPATROL_BLESS").is_some();
    let mut replayed = 0;
    for kind in Inbound::ALL {
        let fuzz = crate::util::root().join("fuzz");
        let seeds = fuzz.join("seeds").join(kind.name());
        let seed = seeds.join("example");
        let example = edge.example(kind);
        if bless {
            std::fs::create_dir_all(&seeds).expect("seed folder");
            std::fs::write(&seed, &example).expect("seed written");
        }
        let on_disk = std::fs::read(&seed)
            .unwrap_or_else(|e| panic!("{}: {e} (HETPATROL_BLESS=1 writes it)", seed.display()));
        assert_eq!(on_disk, example, "{} is stale", seed.display());
        for dir in [seeds, fuzz.join("corpus").join(kind.name())] {
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for entry in entries {
                let bytes = std::fs::read(entry.expect("entry").path()).expect("corpus file");
                let _ = edge.intake(kind, &bytes);
                replayed += 1;
            }
        }
    }
    assert!(replayed >= Inbound::ALL.len());
}

/// The node handlers' drivers of the libFuzzer handler targets, the same file.
#[path = "../fuzz/src/handlers.rs"]
mod handlers;

/// Every input libFuzzer kept for a handler target (`fuzz/corpus/<target>`, and any crash
/// reproducer in `fuzz/regressions/<target>`) runs through the same driver again: no panic,
/// and what the driver checks still holds.
#[test]
fn the_handler_corpora_replay() {
    type Driver = fn(&[u8]);
    let drivers: [(&str, Driver); 6] = [
        ("estimator", handlers::estimator),
        ("world", handlers::world),
        ("coordinator", handlers::coordinator),
        ("planner", handlers::planner),
        ("camera", handlers::camera),
        ("monitor", handlers::monitor),
    ];
    let fuzz = crate::util::root().join("fuzz");
    for (target, drive) in drivers {
        let mut replayed = 0;
        for dir in [
            fuzz.join("corpus").join(target),
            fuzz.join("regressions").join(target),
        ] {
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for entry in entries {
                let bytes = std::fs::read(entry.expect("entry").path()).expect("corpus file");
                drive(&bytes);
                replayed += 1;
            }
        }
        assert!(
            replayed >= 10,
            "{target}: only {replayed} kept inputs (run scripts/fuzz)"
        );
    }
}

/// One edit of a payload.
#[derive(Clone, Debug)]
enum Edit {
    /// Overwrite a byte (position taken modulo the length).
    Set(usize, u8),
    /// Flip one bit.
    Flip(usize, u8),
    /// Cut the payload to this fraction of its length.
    Truncate(u8),
    /// Insert bytes.
    Insert(usize, Vec<u8>),
}

fn apply(mut p: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = p.len().max(1);
        match e {
            Edit::Set(i, b) if !p.is_empty() => p[i % n] = *b,
            Edit::Flip(i, bit) if !p.is_empty() => p[i % n] ^= 1 << (bit % 8),
            Edit::Truncate(f) => p.truncate(p.len() * usize::from(*f) / 255),
            Edit::Insert(i, bytes) => {
                let at = i % (p.len() + 1);
                p.splice(at..at, bytes.iter().copied());
            }
            _ => {}
        }
    }
    p
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        4 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        1 => any::<u8>().prop_map(Edit::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Raw bytes behind a CDR header, through every type's decode and edge.
    #[test]
    fn raw_bytes_never_panic(big_endian: bool, body in prop::collection::vec(any::<u8>(), 0..400)) {
        let lake = LAKE.with(|l| l.clone());
        let mut payload = vec![0, u8::from(!big_endian), 0, 0];
        payload.extend(body);
        let edge = lake.edge();
        for kind in Inbound::ALL {
            let _ = edge.intake(kind, &payload);
        }
    }

    /// Valid payloads with a few bytes changed, cut or inserted: they decode far more often
    /// than raw bytes, so they reach the conversions' checks.
    #[test]
    fn mutated_payloads_never_panic(edits in prop::collection::vec(edit(), 1..6)) {
        let lake = LAKE.with(|l| l.clone());
        let edge = lake.edge();
        for kind in Inbound::ALL {
            let p = apply(edge.example(kind), &edits);
            let _ = edge.intake(kind, &p);
        }
    }
}

thread_local! {
    static LAKE: Arc<Lake> = Arc::new(lake());
}

/// A well-formed sample message with one bad value, and the reason it must be refused for.
fn bad_sample(lake: &Lake, which: u8, seq: u32) -> (WaterSample, RejectKind) {
    let mut m = cv::sample_msg(&lake.georef, &sample_report(lake, 0, seq, 3, 0.5));
    let kind = match which % 7 {
        0 => {
            m.value = f32::NAN;
            RejectKind::NonFinite
        }
        1 => {
            // Finite, so the edge passes it; the core's range check refuses it.
            m.value = 1.5;
            RejectKind::OutOfRange
        }
        2 => {
            // Far off the map, given by WGS-84.
            m.latitude = 10.0;
            RejectKind::OffMap
        }
        3 => {
            m.agent_id = "asv_1".into();
            RejectKind::UnknownAgent
        }
        4 => {
            m.header.frame_id = "odom".into();
            m.latitude = f64::NAN;
            m.longitude = f64::NAN;
            RejectKind::WrongFrame
        }
        5 => {
            m.header.stamp.nanosec = 2_000_000_000;
            RejectKind::Malformed
        }
        _ => {
            m.position.x = f64::INFINITY;
            m.latitude = f64::NAN;
            m.longitude = f64::NAN;
            RejectKind::NonFinite
        }
    };
    (m, kind)
}

fn estimator(lake: &Lake) -> EstimatorNode {
    handlers::miopic_estimator(lake.map.clone(), Roster::simulated(2, 1), 1e6)
}

/// Feeds one payload to the estimator the way its shell does; returns the refusal, by the
/// edge or by the core.
fn feed(lake: &Lake, node: &mut EstimatorNode, asv: AgentId, payload: &[u8]) -> Option<RejectKind> {
    let msg: WaterSample = wire::decode(payload).expect("a well-formed message");
    match cv::sample_from_msg(&lake.georef, &msg, asv, |_| None) {
        Ok(s) => {
            let mut out = Vec::new();
            node.handle(EstimatorInput::Sample(&s), &mut out);
            out.iter().find_map(|o| match o {
                EstimatorOutput::Rejected(r) => Some(r.kind),
                _ => None,
            })
        }
        Err(r) => Some(r.kind),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// A clean stream of samples, and the same stream with bad messages and replays of
    /// earlier samples mixed in: each bad one refused for its own reason, each replay
    /// refused by the exactly-once intake, and the maps bit-identical.
    #[test]
    fn bad_input_and_replays_leave_the_maps_identical(
        clean in prop::collection::vec((0usize..5000, 0.0f32..=1.0), 1..40),
        noise in prop::collection::vec((any::<u8>(), 0usize..40, any::<bool>()), 0..40),
    ) {
        let lake = LAKE.with(|l| l.clone());
        let asv = AgentId::asv(0);
        let payloads: Vec<Vec<u8>> = clean
            .iter()
            .enumerate()
            .map(|(seq, &(k, v))| {
                wire::encode(&cv::sample_msg(&lake.georef, &sample_report(&lake, 0, seq as u32, k, v)))
            })
            .collect();
        let mut out = Vec::new();
        let mut reference = estimator(&lake);
        reference.handle(EstimatorInput::Time(Stamp::ZERO), &mut out);
        for p in &payloads {
            prop_assert_eq!(feed(&lake, &mut reference, asv, p), None);
        }

        let mut node = estimator(&lake);
        node.handle(EstimatorInput::Time(Stamp::ZERO), &mut out);
        for (seq, p) in payloads.iter().enumerate() {
            for &(which, _, replay) in noise.iter().filter(|n| n.1 % payloads.len() == seq) {
                if replay && seq > 0 {
                    // An earlier sample delivered again (a DDS retransmission, a replayed log).
                    let again = feed(&lake, &mut node, asv, &payloads[seq - 1]);
                    prop_assert_eq!(again, Some(RejectKind::Duplicate));
                } else {
                    let (m, kind) = bad_sample(&lake, which, seq as u32);
                    prop_assert_eq!(feed(&lake, &mut node, asv, &wire::encode(&m)), Some(kind));
                }
            }
            prop_assert_eq!(feed(&lake, &mut node, asv, p), None);
        }
        prop_assert_eq!(node.observations().miopic(), reference.observations().miopic());
        prop_assert_eq!(node.observations().exact(), reference.observations().exact());
        prop_assert_eq!(
            node.observations().visited().as_slice(),
            reference.observations().visited().as_slice()
        );
        prop_assert_eq!(node.lost(), 0);
    }
}
