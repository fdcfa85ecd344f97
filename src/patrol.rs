//! `hetpatrol patrol`: the closed-loop evaluation of planner pairs on the headless fleet.
//!
//! Each pair (`<asv planner>+<drone planner>`) runs the same test episodes (seeds from
//! 10000). A drone planner changes how much sim time an event holds, so every figure is
//! reported twice: at frames (events) 100, 200 and the last, and at equal sim time — the
//! random 4+1 fleet's mean sim time at those frames, on the same seeds (the command runs that
//! fleet itself when it is not among the pairs asked for). The targets are judged at equal
//! sim time.
//!
//! Figures, per pair, mean and sd over episodes:
//! * ASV weighted idleness `Σ w_A·GT / |water|` and total weighted idleness `Σ w_T·GT / |water|`;
//! * mean total idleness;
//! * the first frame (and sim time) with 90% coverage, where a drone's photo covers its whole
//!   camera square and an ASV the cells it sampled; an episode that never reaches it
//!   counts frame `frames + 1` and its last sim time, as the thesis's coverage script does;
//! * the W_RMSE of the fleet's own estimate against the truth, averaged over frames;
//! * the rewards paid so far (eq. 4 and eq. 9);
//! * at equal sim time, what no fleet of that capacity could beat on the same truth
//!   ([`hetpatrol_coordinator::bound`]): the least ASV weighted idleness at that instant, and
//!   the least long-run mean, for the fleet's every disk cell and for the cells its moves add.
use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{ensure, Context, Result};
use clap::Args;
use hetpatrol_asv::AsvPlanner;
use hetpatrol_coordinator::bound::{self, Capacity, Ranked};
use hetpatrol_drone::DronePlanner;
use hetpatrol_fleet::{FleetParams, HeadlessBus, ScenarioArgs};
use hetpatrol_grid::LoadedMap;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

/// Which ground truth the episodes use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TruthTest {
    /// Static peaks.
    Static,
    /// Peaks drift every event.
    Dynamic,
    /// A peak added or removed every 100 events.
    Peaks,
}

/// `hetpatrol patrol`.
#[derive(Args, Debug)]
pub struct PatrolArgs {
    #[command(flatten)]
    fleet: ScenarioArgs,
    /// ASV planners to compare (comma-separated): random, lawnmower, greedy, mcts, ddqn (the
    /// learned one, weights from `asv:ddqn_weights`).
    #[arg(long, value_delimiter = ',', default_value = "random,greedy")]
    asv_planners: Vec<String>,
    /// Drone planners to compare (comma-separated): random, idleness.
    #[arg(long, value_delimiter = ',', default_value = "random,idleness")]
    drone_planners: Vec<String>,
    /// The estimate the fleet makes and guided planners read: miopic, knn, gp, vae, auto or a
    /// weights file (default: the params' `estimator`); or `truth`, an oracle: the planners
    /// read the ground truth while the fleet's own estimate (the figures' W_RMSE) is miopic.
    #[arg(long)]
    estimator: Option<String>,
    /// Episodes per pair.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Seed of the first episode (10000: the test split).
    #[arg(long, default_value_t = 10_000)]
    seed: u64,
    /// Frames (events) per episode, the last report point.
    #[arg(long, default_value_t = 320)]
    frames: usize,
    /// Ground truth: static, dynamic or peaks.
    #[arg(long, value_enum, default_value = "static")]
    test: TruthTest,
    /// Print the JSON report instead of tables.
    #[arg(long)]
    json: bool,
    /// Write the curves (ASV weighted idleness against sim time) to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// `--estimator truth`: the planners read the ground truth.
const TRUTH: &str = "truth";

/// How many times `frames` events an episode may run to reach the random fleet's sim time.
pub const MAX_EVENTS_PER_FRAME: usize = 50;

/// One event's figures.
#[derive(Clone, Copy, Debug, Default)]
struct Sample {
    time_s: f64,
    asv_weighted: f64,
    total_weighted: f64,
    mean_idleness: f64,
    coverage: f64,
    w_rmse: f64,
    rewards: f64,
    bounds: Bounds,
}

/// Lower bounds on the ASV weighted idleness of one event's truth
/// ([`hetpatrol_coordinator::bound`]).
#[derive(Clone, Copy, Debug, Default)]
struct Bounds {
    /// At this instant, any fleet resetting every disk cell at every aging.
    snapshot: f64,
    /// Long-run mean, the same capacity.
    steady: f64,
    /// Long-run mean, counting only the cells each move adds to its own last disk.
    steady_fresh: f64,
}

/// What the bounds need of a fleet: its two capacities, and the water cells.
struct BoundInputs {
    every: Capacity,
    fresh: Capacity,
    water: Vec<usize>,
}

/// One truth ranked, with its long-run bounds: they change only when the truth does.
struct RankedTruth {
    ranked: Ranked,
    steady: f64,
    steady_fresh: f64,
}

impl BoundInputs {
    fn of(params: &FleetParams, map: &hetpatrol_grid::GridMap) -> Result<BoundInputs> {
        let rewards = params.coordinator.reward_model();
        let disk = hetpatrol_grid::Disk::new(rewards.influence_radius)?;
        let asvs = params.world.roster()?.asvs as usize;
        let tau = rewards.forgetting_factor;
        let movement = params.kinematics().movement_length;
        Ok(BoundInputs {
            every: Capacity::every_disk_cell(asvs, &disk, tau),
            fresh: Capacity::fresh_cells(asvs, &disk, movement, tau),
            water: (0..map.rows() * map.cols())
                .filter(|&i| map.water_mask()[i])
                .collect(),
        })
    }

    /// `truth` (row-major) ranked, and its long-run bounds.
    fn rank(&self, truth: &[f32]) -> RankedTruth {
        let ranked = Ranked::of(self.water.iter().map(|&i| truth[i]));
        RankedTruth {
            steady: bound::steady_bound(&ranked, self.every),
            steady_fresh: bound::steady_bound(&ranked, self.fresh),
            ranked,
        }
    }

    /// The bounds of a ranked truth after `agings` agings.
    fn bounds(&self, t: &RankedTruth, agings: u64) -> Bounds {
        Bounds {
            snapshot: bound::snapshot_bound(&t.ranked, agings, self.every),
            steady: t.steady,
            steady_fresh: t.steady_fresh,
        }
    }
}

/// One episode: a sample after every event.
#[derive(Clone, Debug)]
struct Episode {
    samples: Vec<Sample>,
}

impl Episode {
    /// The sample of frame `f` (1-based), or the last.
    fn frame(&self, f: usize) -> Sample {
        self.samples
            .get(f.saturating_sub(1))
            .or(self.samples.last())
            .copied()
            .unwrap_or_default()
    }

    /// The sample in force at sim time `t`: the last event at or before it.
    fn at_time(&self, t: f64) -> Sample {
        let n = self.samples.partition_point(|s| s.time_s <= t);
        self.samples[n.saturating_sub(1).min(self.samples.len() - 1)]
    }
}

/// Mean and sample standard deviation.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MeanSd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
}

fn mean_sd(v: impl IntoIterator<Item = f64>) -> MeanSd {
    let v: Vec<f64> = v.into_iter().collect();
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    MeanSd {
        mean,
        sd: var.sqrt(),
    }
}

/// The figures of one pair, as `--json` prints them.
#[derive(Clone, Debug, Serialize)]
pub struct PairReport {
    /// By frame label.
    pub asv_weighted_idleness: BTreeMap<String, MeanSd>,
    /// At the random fleet's mean sim time of each frame label.
    pub asv_weighted_idleness_at_time: BTreeMap<String, MeanSd>,
    /// By frame label.
    pub total_weighted_idleness: BTreeMap<String, MeanSd>,
    /// At equal sim time.
    pub total_weighted_idleness_at_time: BTreeMap<String, MeanSd>,
    /// Mean total idleness, by frame label.
    pub mean_idleness: BTreeMap<String, MeanSd>,
    /// Mean total idleness at equal sim time.
    pub mean_idleness_at_time: BTreeMap<String, MeanSd>,
    /// Rewards paid so far, by frame label.
    pub rewards: BTreeMap<String, MeanSd>,
    /// First frame with 90% coverage (`frames + 1` if never).
    pub coverage90_frame: MeanSd,
    /// Sim time of that frame (the last sim time if never), seconds.
    pub coverage90_time: MeanSd,
    /// The estimate's W_RMSE against the truth, averaged over frames.
    pub w_rmse_mean: MeanSd,
    /// What no fleet of this one's capacity could beat on the same truths, at equal sim
    /// time.
    pub asv_weighted_idleness_bounds_at_time: BoundsReport,
}

/// Lower bounds on the ASV weighted idleness at equal sim time, by frame label
/// ([`hetpatrol_coordinator::bound`]).
#[derive(Clone, Debug, Serialize)]
pub struct BoundsReport {
    /// At that instant, for a fleet resetting every cell of its disks at every aging.
    pub snapshot: BTreeMap<String, MeanSd>,
    /// On average over a long mission, the same capacity.
    pub steady: BTreeMap<String, MeanSd>,
    /// On average over a long mission, counting only the cells each move adds to its
    /// vehicle's last disk (an idealisation: a fleet without overlaps).
    pub steady_fresh_cells: BTreeMap<String, MeanSd>,
}

/// How the figures were made.
#[derive(Clone, Debug, Serialize)]
pub struct Protocol {
    /// The map.
    pub map: String,
    /// ASVs and drones.
    pub fleet: String,
    /// The estimator the fleet runs.
    pub estimator: String,
    /// What the guided planners read: `estimate` (the fleet's) or `truth` (the oracle).
    pub guidance: String,
    /// `min_information_importance` λ, which the coordinator pays and the guided planners
    /// score with.
    pub lambda: f64,
    /// Greedy look-ahead, moves.
    pub horizon: u32,
    /// MCTS depth.
    pub mcts_depth: u32,
    /// MCTS iterations per decision.
    pub mcts_rollouts: u32,
    /// The learned planner's weights and their SHA-256, when `ddqn` is among the planners.
    pub ddqn_weights: Option<String>,
    /// The ground truth.
    pub test: TruthTest,
    /// Episodes per pair.
    pub episodes: usize,
    /// First seed.
    pub seed: u64,
    /// Frames per episode.
    pub frames: usize,
    /// The frame labels reported.
    pub points: Vec<usize>,
    /// Cells the ASV fleet resets per aging at most: every disk cell, and the cells its
    /// moves add (the bounds' capacities).
    pub capacity_cells_per_aging: CapacityReport,
}

/// The two capacities the bounds assume, cells per aging.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CapacityReport {
    /// Every cell of every ASV's disk.
    pub every_disk_cell: f64,
    /// The cells each move adds to its vehicle's last disk, along the best heading.
    pub fresh_cells: f64,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// How it was made.
    pub protocol: Protocol,
    /// Per `<asv planner>+<drone planner>`.
    pub runs: BTreeMap<String, PairReport>,
    /// The random fleet's mean sim time at each frame label (and 80), seconds.
    pub random_frame_times: BTreeMap<String, f64>,
}

fn parse_asv(s: &str) -> Result<AsvPlanner> {
    serde_yaml::from_str(s.trim()).with_context(|| format!("unknown ASV planner {s:?}"))
}

fn parse_drone(s: &str) -> Result<DronePlanner> {
    serde_yaml::from_str(s.trim()).with_context(|| format!("unknown drone planner {s:?}"))
}

fn name_of<T: Serialize>(v: T) -> String {
    serde_yaml::to_string(&v)
        .unwrap_or_default()
        .trim()
        .to_owned()
}

/// Runs one episode of `fleet` for at least `frames` events and until `until_s` of sim time
/// (at most [`MAX_EVENTS_PER_FRAME`] times `frames` events: a fleet whose events are that much
/// denser in time than the random one's is reported at its last event, with a warning).
fn episode(fleet: &mut HeadlessBus, seed: u64, frames: usize, until_s: f64) -> Result<Episode> {
    fleet.reset(seed);
    let map = fleet.loaded().map.clone();
    let water = map.water_mask().to_vec();
    let unit = fleet.params().kinematics().unit_s();
    let mut samples = Vec::with_capacity(frames);
    let mut rewards = 0.0;
    let square = hetpatrol_grid::Square::new(fleet.params().world.influence_side)?;
    let mut covered = vec![false; water.len()];
    let mut n_covered = 0usize;
    let n_water = water.iter().filter(|&&w| w).count().max(1);
    let limits = BoundInputs::of(fleet.params(), &map)?;
    let changing = fleet.params().world.ground_truth.changes();
    let mut ranked: Option<RankedTruth> = None;
    let mut agings = 0u64;
    while samples.len() < frames
        || (samples.last().is_some_and(|s: &Sample| s.time_s < until_s)
            && samples.len() < MAX_EVENTS_PER_FRAME * frames)
    {
        let ev = fleet.step()?;
        agings += u64::from(ev.asvs.iter().any(|a| a.acted));
        let mut cover = |i: usize| {
            if water[i] && !covered[i] {
                covered[i] = true;
                n_covered += 1;
            }
        };
        for a in ev.asvs.iter().filter(|a| a.acted) {
            for smp in &a.samples {
                if let Some(i) = map.index(smp.cell) {
                    cover(i);
                }
            }
        }
        for k in ev.captured_drones() {
            for i in square.water_indices(&map, ev.drones[k].cell) {
                cover(i);
            }
        }
        rewards += fleet.rewards().asv.iter().flatten().sum::<f64>()
            + fleet.rewards().drone.iter().flatten().sum::<f64>();
        let truth = fleet.world().truth().values();
        let bounds = match &ranked {
            Some(t) if !changing => limits.bounds(t, agings),
            _ => limits.bounds(ranked.insert(limits.rank(truth)), agings),
        };
        let idleness = fleet.idleness();
        let m = fleet.metrics();
        samples.push(Sample {
            time_s: fleet.world().time() * unit,
            asv_weighted: idleness.weighted(idleness.asv(), truth),
            total_weighted: m.weighted_idleness,
            mean_idleness: m.mean_total_idleness,
            coverage: n_covered as f64 / n_water as f64,
            w_rmse: hetpatrol_grid::score(&fleet.estimate().mean, truth, &water).w_rmse,
            rewards,
            bounds,
        });
    }
    Ok(Episode { samples })
}

/// The episodes of one pair, in parallel; with `oracle` the guided planners read the truth.
fn run_pair(
    loaded: &LoadedMap,
    params: &FleetParams,
    a: &PatrolArgs,
    oracle: bool,
    until_s: f64,
    bar: &ProgressBar,
) -> Result<Vec<Episode>> {
    HeadlessBus::new(loaded.clone(), params, a.seed)?;
    (0..a.episodes as u64)
        .into_par_iter()
        .map_init(
            || {
                HeadlessBus::new(loaded.clone(), params, a.seed).map(|(mut f, _)| {
                    f.guide_with_truth(oracle);
                    f
                })
            },
            |fleet, k| {
                let r = match fleet {
                    Ok(f) => episode(f, a.seed + k, a.frames, until_s),
                    Err(e) => Err(anyhow::anyhow!("{e:#}")),
                };
                bar.inc(1);
                r
            },
        )
        .collect()
}

fn summarise(eps: &[Episode], frames: usize, points: &[(String, usize, f64)]) -> PairReport {
    let by_frame = |f: fn(&Sample) -> f64| -> BTreeMap<String, MeanSd> {
        points
            .iter()
            .map(|(label, frame, _)| {
                (
                    label.clone(),
                    mean_sd(eps.iter().map(|e| f(&e.frame(*frame)))),
                )
            })
            .collect()
    };
    let by_time = |f: fn(&Sample) -> f64| -> BTreeMap<String, MeanSd> {
        points
            .iter()
            .map(|(label, _, t)| {
                (
                    label.clone(),
                    mean_sd(eps.iter().map(|e| f(&e.at_time(*t)))),
                )
            })
            .collect()
    };
    let c90: Vec<(f64, f64)> = eps
        .iter()
        .map(|e| {
            let within = &e.samples[..frames.min(e.samples.len())];
            match within.iter().position(|s| s.coverage >= 0.9) {
                Some(i) => ((i + 1) as f64, within[i].time_s),
                None => ((frames + 1) as f64, within.last().map_or(0.0, |s| s.time_s)),
            }
        })
        .collect();
    PairReport {
        asv_weighted_idleness: by_frame(|s| s.asv_weighted),
        asv_weighted_idleness_at_time: by_time(|s| s.asv_weighted),
        total_weighted_idleness: by_frame(|s| s.total_weighted),
        total_weighted_idleness_at_time: by_time(|s| s.total_weighted),
        mean_idleness: by_frame(|s| s.mean_idleness),
        mean_idleness_at_time: by_time(|s| s.mean_idleness),
        rewards: by_frame(|s| s.rewards),
        coverage90_frame: mean_sd(c90.iter().map(|c| c.0)),
        coverage90_time: mean_sd(c90.iter().map(|c| c.1)),
        w_rmse_mean: mean_sd(eps.iter().map(|e| {
            let within = &e.samples[..frames.min(e.samples.len())];
            within.iter().map(|s| s.w_rmse).sum::<f64>() / within.len().max(1) as f64
        })),
        asv_weighted_idleness_bounds_at_time: BoundsReport {
            snapshot: by_time(|s| s.bounds.snapshot),
            steady: by_time(|s| s.bounds.steady),
            steady_fresh_cells: by_time(|s| s.bounds.steady_fresh),
        },
    }
}

/// Mean sim time over episodes at frame `f`.
fn mean_time(eps: &[Episode], f: usize) -> f64 {
    mean_sd(eps.iter().map(|e| e.frame(f).time_s)).mean
}

/// `path (sha256 …)`, or the path alone where it cannot be read (the run itself then fails
/// with the reason).
fn weights_with_hash(path: &str) -> String {
    #[cfg(feature = "vae")]
    if let Ok(h) = hetpatrol_learn::evaluate::sha256_hex(std::path::Path::new(path)) {
        return format!("{path} (sha256 {h})");
    }
    path.to_owned()
}

/// Runs `hetpatrol patrol`.
///
/// # Errors
/// Bad arguments or parameters, an estimator that cannot be built, a fleet that stalls.
pub fn run(a: PatrolArgs) -> Result<()> {
    ensure!(a.episodes > 0, "--episodes must be at least 1");
    ensure!(a.frames >= 2, "--frames must be at least 2");
    let asv: Vec<AsvPlanner> = a
        .asv_planners
        .iter()
        .map(|s| parse_asv(s))
        .collect::<Result<_>>()?;
    let drone: Vec<DronePlanner> = a
        .drone_planners
        .iter()
        .map(|s| parse_drone(s))
        .collect::<Result<_>>()?;
    ensure!(
        !asv.is_empty() && !drone.is_empty(),
        "no planners to compare"
    );
    let mut base = a.fleet.params()?;
    let oracle = a.estimator.as_deref() == Some(TRUTH);
    if oracle {
        base.estimator.estimator = hetpatrol_estimator::select::EstimatorChoice::Miopic;
    } else if let Some(e) = &a.estimator {
        base.estimator.estimator = hetpatrol_estimator::select::EstimatorChoice::parse(e)
            .with_context(|| format!("--estimator {e}"))?;
    }
    match a.test {
        TruthTest::Static => {
            base.world.ground_truth.dynamic = false;
            base.world.ground_truth.peak_change = 0;
        }
        TruthTest::Dynamic => base.world.ground_truth.dynamic = true,
        TruthTest::Peaks => base.world.ground_truth.peak_change = 100,
    }
    let loaded = a.fleet.map(&base)?;
    let mut labels: Vec<usize> = [100, 200, a.frames]
        .into_iter()
        .filter(|&f| f <= a.frames)
        .collect();
    labels.dedup();
    let with = |ap: AsvPlanner, dp: DronePlanner| {
        let mut p = base.clone();
        p.asv.planner = ap;
        p.drone.planner = dp;
        p
    };
    let mut pairs: Vec<(AsvPlanner, DronePlanner)> = Vec::new();
    for &ap in &asv {
        for &dp in &drone {
            pairs.push((ap, dp));
        }
    }
    let reference = (AsvPlanner::Random, DronePlanner::Random);
    let runs_reference = !pairs.contains(&reference);
    let bar = ProgressBar::new(((pairs.len() + usize::from(runs_reference)) * a.episodes) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes {msg} [{elapsed} < {eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    if a.json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    }
    // The random fleet first: its sim times are the equal-time axis.
    bar.set_message("random+random");
    // Only its sim times are used when it is not among the pairs, and random planners read
    // no estimate: the miopic map spares computing another.
    let mut reference_params = with(reference.0, reference.1);
    if runs_reference {
        reference_params.estimator.estimator = hetpatrol_estimator::select::EstimatorChoice::Miopic;
    }
    let random_eps = run_pair(&loaded, &reference_params, &a, oracle, 0.0, &bar)?;
    let mut times = BTreeMap::new();
    for f in std::iter::once(80).chain(labels.iter().copied()) {
        times.insert(f.to_string(), mean_time(&random_eps, f));
    }
    let points: Vec<(String, usize, f64)> = labels
        .iter()
        .map(|&f| (f.to_string(), f, times[&f.to_string()]))
        .collect();
    let until_s = points.iter().map(|p| p.2).fold(0.0, f64::max);
    let mut runs = BTreeMap::new();
    let mut curves = Vec::new();
    for &(ap, dp) in &pairs {
        let key = format!("{}+{}", name_of(ap), name_of(dp));
        let eps = if (ap, dp) == reference {
            random_eps.clone()
        } else {
            bar.set_message(key.clone());
            run_pair(&loaded, &with(ap, dp), &a, oracle, until_s, &bar)?
        };
        let short = eps
            .iter()
            .filter(|e| e.samples.last().is_some_and(|s| s.time_s < until_s))
            .count();
        // The random fleet's own episodes end at their last frame, around its mean time.
        if short > 0 && (ap, dp) != reference {
            tracing::warn!(
                "{key}: {short} episodes ended before the random fleet's sim time of frame {}",
                a.frames
            );
        }
        let n = eps.iter().map(|e| e.samples.len()).min().unwrap_or(0);
        curves.push((
            key.clone(),
            (1..=n)
                .map(|f| {
                    let s: Vec<Sample> = eps.iter().map(|e| e.frame(f)).collect();
                    (
                        mean_sd(s.iter().map(|x| x.time_s / 3600.0)).mean,
                        mean_sd(s.iter().map(|x| x.asv_weighted)).mean,
                    )
                })
                .collect::<Vec<_>>(),
        ));
        runs.insert(key, summarise(&eps, a.frames, &points));
    }
    bar.finish_and_clear();
    let roster = base.world.roster()?;
    let limits = BoundInputs::of(&base, &loaded.map)?;
    let report = Report {
        protocol: Protocol {
            map: loaded.description.clone(),
            fleet: format!("{} ASVs + {} drones", roster.asvs, roster.drones),
            estimator: base.estimator.estimator.to_string(),
            guidance: if oracle { "truth" } else { "estimate" }.to_owned(),
            lambda: base.coordinator.min_information_importance,
            horizon: base.asv.horizon,
            mcts_depth: base.asv.mcts_depth,
            mcts_rollouts: base.asv.mcts_rollouts,
            ddqn_weights: asv
                .contains(&AsvPlanner::Ddqn)
                .then(|| weights_with_hash(&base.asv.ddqn_weights)),
            test: a.test,
            episodes: a.episodes,
            seed: a.seed,
            frames: a.frames,
            points: labels.clone(),
            capacity_cells_per_aging: CapacityReport {
                every_disk_cell: limits.every.cells_per_aging,
                fresh_cells: limits.fresh.cells_per_aging,
            },
        },
        runs,
        random_frame_times: times,
    };
    if let Some(path) = &a.plot {
        hetpatrol_render::plot_lines(
            path,
            "ASV weighted idleness Σ w_A·GT / |water|",
            "sim time (h)",
            "ASV weighted idleness",
            &curves,
            false,
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_tables(&report);
    }
    Ok(())
}

fn print_tables(r: &Report) {
    let p = &r.protocol;
    println!(
        "{} · {} · estimator {} · planners read the {} · λ {} · greedy horizon {} · mcts \
         depth {}, {} rollouts · {:?} truth · {} episodes from seed {} · {} frames",
        p.map,
        p.fleet,
        p.estimator,
        p.guidance,
        p.lambda,
        p.horizon,
        p.mcts_depth,
        p.mcts_rollouts,
        p.test,
        p.episodes,
        p.seed,
        p.frames
    );
    if let Some(w) = &p.ddqn_weights {
        println!("ddqn weights {w}");
    }
    let last = p.points.last().map(|f| f.to_string()).unwrap_or_default();
    println!();
    println!(
        "At the random fleet's mean sim time of frame {last} ({:.1} h):",
        r.random_frame_times.get(&last).copied().unwrap_or(0.0) / 3600.0
    );
    println!();
    println!("| planners | ASV weighted idleness | total weighted idleness | mean idleness | 90% coverage frame | 90% coverage time (h) | W_RMSE (mean over frames) |");
    println!("|---|---|---|---|---|---|---|");
    let f =
        |m: Option<&MeanSd>| m.map_or("—".to_owned(), |m| format!("{:.4} ± {:.4}", m.mean, m.sd));
    for (k, v) in &r.runs {
        println!(
            "| {k} | {} | {} | {} | {:.1} ± {:.1} | {:.2} ± {:.2} | {:.4} ± {:.4} |",
            f(v.asv_weighted_idleness_at_time.get(&last)),
            f(v.total_weighted_idleness_at_time.get(&last)),
            f(v.mean_idleness_at_time.get(&last)),
            v.coverage90_frame.mean,
            v.coverage90_frame.sd,
            v.coverage90_time.mean / 3600.0,
            v.coverage90_time.sd / 3600.0,
            v.w_rmse_mean.mean,
            v.w_rmse_mean.sd,
        );
    }
    println!();
    let c = &p.capacity_cells_per_aging;
    println!(
        "What no fleet could hold less than on the same truths (the ASV weighted idleness's \
         lower bounds, at that time; capacity {} cells an aging, every disk cell, or {}, the \
         cells the moves add):",
        c.every_disk_cell, c.fresh_cells
    );
    println!();
    println!("| planners | at that instant | long-run mean | long-run mean, fresh cells only |");
    println!("|---|---|---|---|");
    for (k, v) in &r.runs {
        let b = &v.asv_weighted_idleness_bounds_at_time;
        println!(
            "| {k} | {} | {} | {} |",
            f(b.snapshot.get(&last)),
            f(b.steady.get(&last)),
            f(b.steady_fresh_cells.get(&last))
        );
    }
    println!();
    println!("ASV weighted idleness by frame:");
    println!();
    let header: Vec<String> = p.points.iter().map(|f| format!("frame {f}")).collect();
    println!("| planners | {} |", header.join(" | "));
    println!("|---|{}", "---|".repeat(p.points.len()));
    for (k, v) in &r.runs {
        let cells: Vec<String> = p
            .points
            .iter()
            .map(|k| f(v.asv_weighted_idleness.get(&k.to_string())))
            .collect();
        println!("| {k} | {} |", cells.join(" | "));
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_sd() {
        let m = mean_sd([1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m.mean, 2.5);
        // Σ (x − 2.5)² = 5, over n − 1 = 3.
        assert!((m.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_sd([7.0]).sd, 0.0);
    }

    #[test]
    fn values_at_a_time_are_the_last_event_before_it() {
        let e = Episode {
            samples: [10.0, 20.0, 30.0]
                .iter()
                .enumerate()
                .map(|(k, &t)| Sample {
                    time_s: t,
                    coverage: k as f64,
                    ..Sample::default()
                })
                .collect(),
        };
        assert_eq!(e.at_time(5.0).coverage, 0.0, "before the first: the first");
        assert_eq!(e.at_time(20.0).coverage, 1.0);
        assert_eq!(e.at_time(29.9).coverage, 1.0);
        assert_eq!(e.at_time(99.0).coverage, 2.0);
        assert_eq!(e.frame(2).coverage, 1.0);
        assert_eq!(e.frame(9).coverage, 2.0, "past the end: the last");
    }

    #[test]
    fn planner_names_parse_and_print() {
        assert_eq!(parse_asv("greedy").unwrap(), AsvPlanner::Greedy);
        assert_eq!(parse_drone(" idleness").unwrap(), DronePlanner::Idleness);
        assert!(parse_asv("mcts-ish").is_err());
        assert_eq!(name_of(AsvPlanner::Random), "random");
    }
}
