//! Episodes of the headless fleet and the statistics `hetpatrol simulate` reports.
use std::time::Instant;

use crate::{FleetParams, HeadlessBus};
use anyhow::Result;
use hetpatrol_grid::LoadedMap;
use rayon::prelude::*;
use serde::Serialize;

/// What to run.
#[derive(Clone, Debug)]
pub struct SimulateJob {
    /// Episodes.
    pub episodes: usize,
    /// Events per episode (frames 0..steps).
    pub steps: usize,
    /// Seed of the first episode; episode k uses `seed + k`.
    pub seed: u64,
}

/// One episode's measurements.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeStats {
    /// Episode seed.
    pub seed: u64,
    /// Coverage after each event.
    pub coverage: Vec<f64>,
    /// Events in which the ASV fleet moved.
    pub asv_events: usize,
    /// Events in which a drone photographed.
    pub drone_events: usize,
    /// First event index with coverage ≥ 0.9, if reached.
    pub coverage90_step: Option<usize>,
    /// Ground-truth mean over water (at the first event).
    pub gt_mean: f64,
    /// Fraction of water cells with ground truth above 0.5.
    pub gt_fraction_above_half: f64,
    /// Mean ASV idleness after the last event.
    pub asv_idleness_final: f64,
    /// Mean total idleness after the last event.
    pub total_idleness_final: f64,
    /// Weighted idleness after the last event.
    pub weighted_idleness_final: f64,
    /// Mean ASV reward per ASV move (eq. 4).
    pub asv_reward_mean: f64,
    /// Mean drone reward per photo (eq. 9).
    pub drone_reward_mean: f64,
    /// Sim time at the end, seconds.
    pub sim_time: f64,
    /// Wall time of the episode's events, seconds (simulation only).
    pub seconds: f64,
}

/// Runs one episode on `fleet`, calling `frame(fleet, t)` after each event `t`.
pub fn run_episode(
    fleet: &mut HeadlessBus,
    seed: u64,
    steps: usize,
    mut frame: impl FnMut(&HeadlessBus, usize),
) -> Result<EpisodeStats> {
    fleet.reset(seed);
    let water = fleet.map().water_mask().to_vec();
    let truth = fleet.world().truth().values();
    let n = water.iter().filter(|&&w| w).count().max(1) as f64;
    let (sum, above) = truth
        .iter()
        .zip(&water)
        .filter(|(_, &w)| w)
        .fold((0.0, 0usize), |(s, a), (&v, _)| {
            (s + f64::from(v), a + usize::from(v > 0.5))
        });
    let mut stats = EpisodeStats {
        seed,
        coverage: Vec::with_capacity(steps),
        asv_events: 0,
        drone_events: 0,
        coverage90_step: None,
        gt_mean: sum / n,
        gt_fraction_above_half: above as f64 / n,
        asv_idleness_final: 0.0,
        total_idleness_final: 0.0,
        weighted_idleness_final: 0.0,
        asv_reward_mean: 0.0,
        drone_reward_mean: 0.0,
        sim_time: 0.0,
        seconds: 0.0,
    };
    let (mut asv_reward, mut asv_n, mut drone_reward, mut drone_n) = (0.0, 0usize, 0.0, 0usize);
    let start = Instant::now();
    let map = fleet.loaded().map.clone();
    for t in 0..steps {
        let ev = fleet.step()?;
        let asv_moved = ev.asv_moved;
        let drones = ev.captured_drones().count();
        stats.asv_events += usize::from(asv_moved);
        stats.drone_events += usize::from(drones > 0);
        for r in fleet.rewards().asv.iter().flatten() {
            asv_reward += r;
            asv_n += 1;
        }
        for r in fleet.rewards().drone.iter().flatten() {
            drone_reward += r;
            drone_n += 1;
        }
        let c = fleet.observations().visited().coverage(&map);
        if stats.coverage90_step.is_none() && c >= 0.9 {
            stats.coverage90_step = Some(t);
        }
        stats.coverage.push(c);
        frame(fleet, t);
    }
    stats.seconds = start.elapsed().as_secs_f64();
    let m = fleet.metrics();
    stats.asv_idleness_final = m.mean_asv_idleness;
    stats.total_idleness_final = m.mean_total_idleness;
    stats.weighted_idleness_final = m.weighted_idleness;
    stats.asv_reward_mean = asv_reward / asv_n.max(1) as f64;
    stats.drone_reward_mean = drone_reward / drone_n.max(1) as f64;
    stats.sim_time = fleet.world().time() * fleet.params().kinematics().unit_s();
    Ok(stats)
}

/// Runs `job` over all rayon threads, one fleet per thread; results are in seed order.
pub fn run(
    loaded: &LoadedMap,
    params: &FleetParams,
    job: &SimulateJob,
) -> Result<Vec<EpisodeStats>> {
    // Build once up front so configuration errors surface before the pool starts.
    HeadlessBus::new(loaded.clone(), params, job.seed)?;
    (0..job.episodes as u64)
        .into_par_iter()
        .map_init(
            || HeadlessBus::new(loaded.clone(), params, job.seed).map(|(f, _)| f),
            |fleet, k| match fleet {
                Ok(f) => run_episode(f, job.seed + k, job.steps, |_, _| {}),
                Err(e) => Err(anyhow::anyhow!("{e:#}")),
            },
        )
        .collect()
}

/// Summary of many episodes: the JSON object of `hetpatrol simulate --json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Events per second of one thread (total events over summed episode times).
    pub events_per_second: f64,
    /// Events per second of wall time, all threads together.
    pub wall_events_per_second: f64,
    /// Threads used.
    pub threads: usize,
    /// Episodes run.
    pub episodes: usize,
    /// Events per episode.
    pub steps: usize,
    /// First episode seed.
    pub seed: u64,
    /// Fraction of events that were ASV fleet moves.
    pub asv_event_fraction: f64,
    /// Mean coverage after each event.
    pub coverage_mean_by_step: Vec<f64>,
    /// Mean over episodes that reached it of the first event with ≥ 90% coverage.
    pub coverage90_step_mean: Option<f64>,
    /// Episodes that reached 90% coverage.
    pub coverage90_episodes: usize,
    /// Mean coverage after the last event.
    pub coverage_final: f64,
    /// Mean ground truth over water.
    pub gt_mean: f64,
    /// Mean fraction of water above 0.5.
    pub gt_fraction_above_half: f64,
    /// Mean ASV idleness after the last event.
    pub asv_idleness_mean_final: f64,
    /// Mean total idleness after the last event.
    pub total_idleness_mean_final: f64,
    /// Mean weighted idleness after the last event.
    pub weighted_idleness_final: f64,
    /// Mean ASV reward per move.
    pub asv_reward_mean: f64,
    /// Mean drone reward per photo.
    pub drone_reward_mean: f64,
    /// Mean sim time at the end, seconds.
    pub sim_time_mean: f64,
}

impl Summary {
    /// Aggregates episodes; `wall` is the wall time of the whole run.
    pub fn new(
        stats: &[EpisodeStats],
        steps: usize,
        seed: u64,
        wall: f64,
        threads: usize,
    ) -> Summary {
        let n = stats.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeStats) -> f64| stats.iter().map(f).sum::<f64>() / n;
        let events = (stats.len() * steps) as f64;
        let busy: f64 = stats.iter().map(|s| s.seconds).sum();
        let reached: Vec<f64> = stats
            .iter()
            .filter_map(|s| s.coverage90_step.map(|t| t as f64))
            .collect();
        Summary {
            events_per_second: events / busy.max(1e-12),
            wall_events_per_second: events / wall.max(1e-12),
            threads,
            episodes: stats.len(),
            steps,
            seed,
            asv_event_fraction: mean(&|s| s.asv_events as f64 / steps.max(1) as f64),
            coverage_mean_by_step: (0..steps)
                .map(|t| mean(&|s| s.coverage.get(t).copied().unwrap_or(f64::NAN)))
                .collect(),
            coverage90_step_mean: (!reached.is_empty())
                .then(|| reached.iter().sum::<f64>() / reached.len() as f64),
            coverage90_episodes: reached.len(),
            coverage_final: mean(&|s| s.coverage.last().copied().unwrap_or(0.0)),
            gt_mean: mean(&|s| s.gt_mean),
            gt_fraction_above_half: mean(&|s| s.gt_fraction_above_half),
            asv_idleness_mean_final: mean(&|s| s.asv_idleness_final),
            total_idleness_mean_final: mean(&|s| s.total_idleness_final),
            weighted_idleness_final: mean(&|s| s.weighted_idleness_final),
            asv_reward_mean: mean(&|s| s.asv_reward_mean),
            drone_reward_mean: mean(&|s| s.drone_reward_mean),
            sim_time_mean: mean(&|s| s.sim_time),
        }
    }
}
