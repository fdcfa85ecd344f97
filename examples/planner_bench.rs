//! Decision time of the guided planners (greedy, mcts, ddqn, the drone's idleness seeker)
//! (figures, not tests), one thread.
//!
//! ```text
//! cargo run --release --example planner_bench [-- DECISIONS]
//! ```
//!
//! The maps are those of a real episode: the default fleet on the embedded lake runs 150
//! events with the miopic estimate, then every planner decides from each ASV's and the
//! drone's cell of every later event. Prints p50 / p99 / max per planner call. The ddqn rows
//! (feature `vae`) ask the shipped network (`models/ddqn.safetensors`), libtorch on one thread;
//! a node's cache of network outputs is emptied before every timed call.
use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::Result;
use hetpatrol_asv::{Claimed, Greedy, Mcts, PathPlanner, Scene};
use hetpatrol_drone::{IdlenessSeeker, Sky};
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{Disk, MapSource};
use hetpatrol_protocol::AgentId;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn row(name: &str, mut us: Vec<f64>) {
    us.sort_by(f64::total_cmp);
    println!(
        "| {name} | {} | {:.0} µs | {:.0} µs | {:.0} µs |",
        us.len(),
        percentile(&us, 0.5),
        percentile(&us, 0.99),
        us.last().copied().unwrap_or(f64::NAN)
    );
}

fn main() -> Result<()> {
    let decisions: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let loaded = MapSource::embedded().load()?;
    let params = FleetParams::defaults()?;
    let (mut fleet, _) = HeadlessBus::with_miopic(loaded.clone(), &params, 10_000)?;
    for _ in 0..150 {
        fleet.step()?;
    }
    let map = loaded.map.clone();
    let rewards = params.coordinator.reward_model();
    let disk = Disk::new(rewards.influence_radius)?;
    let kin = params.world.kinematics();
    let (mut one, mut consensus, mut deep, mut seeker) = (vec![], vec![], vec![], vec![]);
    let (mut uct, mut uct_consensus) = (vec![], vec![]);
    let mcts = Mcts::new(params.asv.mcts_depth, params.asv.mcts_rollouts);
    #[cfg(feature = "vae")]
    let ddqn = {
        hetpatrol_estimator::vae::tch::set_num_threads(1);
        let values = std::sync::Arc::new(hetpatrol_asv::ddqn::network::NetworkValues::load(
            std::path::Path::new(hetpatrol_asv::DEFAULT_DDQN_WEIGHTS),
        )?);
        (
            std::sync::Arc::clone(&values),
            hetpatrol_asv::Ddqn::new(values),
        )
    };
    let (mut learned, mut learned_consensus) = (vec![], vec![]);
    for _ in 0..decisions {
        fleet.step()?;
        let importance = fleet.estimate().mean.clone();
        let idleness = fleet.idleness().asv().to_vec();
        let total = fleet.idleness().total().to_vec();
        let scene = Scene {
            map: &map,
            importance: &importance,
            idleness: &idleness,
            disk: &disk,
            tau: rewards.forgetting_factor as f32,
            lambda: rewards.min_information_importance,
            movement_length: kin.movement_length,
            tracks: None,
        };
        let asvs = fleet.world().asvs().to_vec();
        let nobody = Claimed::new(idleness.len());
        for (k, &c) in asvs.iter().enumerate() {
            let others: Vec<_> = asvs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .map(|(_, &o)| o)
                .collect();
            let t = Instant::now();
            std::hint::black_box(Greedy::new(2).plan(&scene, c, &nobody, &others));
            one.push(t.elapsed().as_secs_f64() * 1e6);
            let t = Instant::now();
            std::hint::black_box(Greedy::new(3).plan(&scene, c, &nobody, &others));
            deep.push(t.elapsed().as_secs_f64() * 1e6);
            let t = Instant::now();
            std::hint::black_box(mcts.plan(&scene, c, &nobody, &others));
            uct.push(t.elapsed().as_secs_f64() * 1e6);
            #[cfg(feature = "vae")]
            {
                ddqn.0.with_net(|_| ());
                let t = Instant::now();
                std::hint::black_box(ddqn.1.plan_path(&scene, c, &nobody, &others));
                learned.push(t.elapsed().as_secs_f64() * 1e6);
            }
        }
        let fleet_cells: BTreeMap<AgentId, _> = asvs
            .iter()
            .enumerate()
            .map(|(k, &c)| (AgentId::asv(k as u32), c))
            .collect();
        let due: Vec<AgentId> = fleet_cells.keys().copied().collect();
        let t = Instant::now();
        std::hint::black_box(Greedy::new(2).consensus(&scene, &fleet_cells, &due, &[]));
        consensus.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        std::hint::black_box(mcts.consensus(&scene, &fleet_cells, &due, &[]));
        uct_consensus.push(t.elapsed().as_secs_f64() * 1e6);
        #[cfg(feature = "vae")]
        {
            ddqn.0.with_net(|_| ());
            let t = Instant::now();
            std::hint::black_box(ddqn.1.consensus(&scene, &fleet_cells, &due, &[]));
            learned_consensus.push(t.elapsed().as_secs_f64() * 1e6);
        }
        let sky = Sky {
            map: &map,
            idleness: &total,
            importance: &importance,
            lambda: rewards.min_information_importance,
            side: params.world.influence_side,
            tau: rewards.forgetting_factor,
        };
        for &d in fleet.world().drones() {
            let t = Instant::now();
            std::hint::black_box(IdlenessSeeker.plan(&sky, d, &[], |x| kin.flight_s(x)));
            seeker.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    println!("| planner call | calls | p50 | p99 | max |");
    println!("|---|---|---|---|---|");
    row("greedy, horizon 2, one ASV", one);
    row("greedy, horizon 3, one ASV", deep);
    row(
        "greedy consensus of 4 ASVs, horizon 2 (what each ASV node runs)",
        consensus,
    );
    let uct_name = format!(
        "mcts, depth {}, {} rollouts, one ASV",
        mcts.depth(),
        mcts.rollouts()
    );
    row(&uct_name, uct);
    row(
        "mcts consensus of 4 ASVs (what each ASV node runs)",
        uct_consensus,
    );
    if !learned.is_empty() {
        row("ddqn, one ASV (one network call)", learned);
        row(
            "ddqn consensus of 4 ASVs (what each ASV node runs)",
            learned_consensus,
        );
    }
    row("drone idleness seeker", seeker);
    Ok(())
}
