//! The estimator's handler behind its edge: a stream of sample and snapshot payloads and
//! time steps, cut from the input, into one node. Whatever the bytes, the handler never
//! panics and its miopic map holds only values in [0, 1].
#![no_main]
use std::cell::RefCell;

use hetpatrol_estimator::{
    EstimatorConfig, EstimatorInput, EstimatorNode, EstimatorParams, Miopic,
};
use hetpatrol_grid::NoiseFilter;
use hetpatrol_msgs::hetpatrol_msgs::{DroneSnapshot, WaterSample};
use hetpatrol_protocol::{AgentId, Roster, Stamp};
use hetpatrol_shell::convert as cv;
use hetpatrol_shell::wire;
use libfuzzer_sys::fuzz_target;

fn node() -> EstimatorNode {
    let lake = hetpatrol_fuzz::lake();
    let obs = EstimatorParams::default()
        .observations(&lake.map)
        .expect("observations");
    EstimatorNode::new(
        lake.map.clone(),
        Roster::simulated(4, 1),
        NoiseFilter::NoNoise,
        obs,
        Box::new(Miopic),
        EstimatorConfig {
            lockstep: false,
            period_s: 1.0,
            horizon_s: 600.0,
        },
    )
}

thread_local! {
    // Built once and reset per input: building the maps costs far more than an input.
    static NODE: RefCell<EstimatorNode> = RefCell::new(node());
}

fuzz_target!(|data: &[u8]| NODE.with_borrow_mut(|node| {
    node.reset();
    let lake = hetpatrol_fuzz::lake();
    let mut out = Vec::new();
    // Records: a tag byte, a length byte, then that many payload bytes.
    let mut rest = data;
    while let [tag, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (payload, next) = tail.split_at(n);
        rest = next;
        match tag % 3 {
            0 => {
                if let Ok(m) = wire::decode::<WaterSample>(payload) {
                    let asv = AgentId::asv(u32::from(tag / 3 % 4));
                    if let Ok(s) = cv::sample_from_msg(&lake.georef, &m, asv, |_| None) {
                        node.handle(EstimatorInput::Sample(&s), &mut out);
                    }
                }
            }
            1 => {
                if let Ok(m) = wire::decode::<DroneSnapshot>(payload) {
                    if let Ok(s) = cv::snapshot_from_msg(&lake.map, &m, AgentId::drone(0)) {
                        node.handle(EstimatorInput::Snapshot(&s), &mut out);
                    }
                }
            }
            _ => {
                let t = u64::from_le_bytes(payload.get(..8).and_then(|b| b.try_into().ok()).unwrap_or([0; 8]));
                node.handle(EstimatorInput::Time(Stamp::from_nanos((t >> 2) as i64)), &mut out);
            }
        }
        out.clear();
    }
    assert!(node
        .observations()
        .miopic()
        .iter()
        .all(|v| (0.0..=1.0).contains(v)));
}));
