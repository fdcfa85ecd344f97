//! `hetpatrol train`: trains a VAE-UNet (SYSTEM.md §6, §8) on frames the headless simulator
//! generates on the fly — fresh episodes for every batch, on the embedded lake and on random
//! lakes, so one model serves any lake — or on NPY datasets written by `hetpatrol dataset`.
//!
//! Validation uses held-out seeds 20000.. (never trained on); the best model by validation
//! loss is `best.safetensors`, the last one `last.safetensors`, each with the optimiser's
//! moments beside it (`*.adam.safetensors`, [`crate::adam`]) and `state.json` for resume,
//! `loss.csv`/`loss.png` for the curve and `card.json` describing the run.
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};
use hetpatrol_estimator::vae::model::MIN_SIDE;
use hetpatrol_estimator::vae::tch::{self, Device, Tensor};
use hetpatrol_estimator::vae::{
    scale_of, trainable_parameters, vae_loss, InputEncoding, LossWeights, ModelConfig, Network,
    Vgg16Features,
};
use hetpatrol_estimator::{score, Scores, Staleness};
use hetpatrol_grid::{stream_seed, GridMap};
use hetpatrol_world::lakes::{random_lake_size, random_lake_sized, LakeShape};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tracing::{info, warn};

use hetpatrol_fleet::{FleetParams, HeadlessBus, ScenarioArgs};
use hetpatrol_grid::LoadedMap;
use hetpatrol_render::plot_lines;

use crate::adam::Adam;
use crate::evaluate::TestKind;
use crate::npy::{read_info, Dtype};

/// Frames of an episode are drawn from events 0..=320 (321 frames, SYSTEM.md §8).
pub const EPISODE_FRAMES: usize = 321;
/// First seed of generated training episodes: far from test (10000..) and validation
/// (20000..) seeds, and increasing forever, so no training episode repeats.
pub const TRAIN_SEED0: u64 = 1_000_000;
/// First validation seed (SYSTEM.md §8).
pub const VALIDATION_SEED0: u64 = 20_000;

/// `hetpatrol train`.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainArgs {
    /// The fleet: `--noise nonoise|fisheye|mean`, or `--no-drones`; `--drone-visited-square`.
    #[command(flatten)]
    pub fleet: ScenarioArgs,
    /// Lake shapes for generated data: `embedded`, `random`, or both (ignored with --map,
    /// which trains on that map only).
    #[arg(long, default_value = "embedded,random")]
    pub lakes: String,
    /// Train on NPY datasets in DIR (trajectories_train.npy, gts_train.npy; validation from
    /// *_validation.npy when present) instead of generated data; --map gives their lake.
    #[arg(long, value_name = "DIR")]
    pub dataset: Option<PathBuf>,
    /// Channel divisor: 2 is the thesis network (7.97 M parameters); 8 trains on a CPU.
    #[arg(long, default_value_t = 8)]
    pub scale: i64,
    /// Stop after this many minutes of training (wall clock, validation included).
    #[arg(long, conflicts_with = "epochs")]
    pub minutes: Option<f64>,
    /// Stop after this many epochs (an epoch is one pass over a dataset, or
    /// --epoch-batches generated batches).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Generated batches per epoch (validation and checkpoints after each).
    #[arg(long, default_value_t = 200)]
    pub epoch_batches: usize,
    /// Stop after this many optimiser steps in all (for smoke tests).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Batch size (the thesis: 64).
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Frames taken from each generated episode (batch / this = episodes per batch).
    #[arg(long, default_value_t = 8)]
    pub frames_per_episode: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// VGG-16-bn weights (torchvision names, .safetensors or .pt) for the perceptual loss;
    /// without it β2 = 0.
    #[arg(long, value_name = "FILE")]
    pub vgg16: Option<PathBuf>,
    /// Validation episodes (seeds 20000..), half on the embedded lake, half on random lakes.
    #[arg(long, default_value_t = 24)]
    pub val_episodes: usize,
    /// Resume from a checkpoint (`last.safetensors` or `best.safetensors`; `state.json` is
    /// read from its folder).
    #[arg(long, value_name = "CKPT", conflicts_with = "init")]
    pub resume: Option<PathBuf>,
    /// Start from another run's weights (fine-tuning, e.g. FishEye from NoNoise) with fresh
    /// progress; training episodes continue after the ones that run saw.
    #[arg(long, value_name = "CKPT")]
    pub init: Option<PathBuf>,
    /// Learning rate reached at the end of this run: the rate falls linearly to it over the
    /// last `--lr-decay-fraction` of the run's budget (--minutes, --max-steps or --epochs).
    #[arg(long)]
    pub lr_final: Option<f64>,
    /// Fraction of the run's budget over which the rate falls to --lr-final.
    #[arg(long, default_value_t = 0.3)]
    pub lr_decay_fraction: f64,
    /// Ground-truth dynamics of generated episodes, taken in turn batch by batch like the
    /// lakes: `static`, `peaks`, `dynamic`, `dynamic-peaks` (the four tests of `hetpatrol
    /// evaluate`). Frames of a changing truth come from its test's 3001 events. Default: the
    /// params' own ground truth.
    #[arg(long, value_name = "KINDS")]
    pub truths: Option<String>,
    /// Give the network a third input, how recent each cell's value is
    /// (`Observations::freshness`): the age-aware model for changing lakes. With --init from
    /// a two-input model, the new channel's weights start at zero.
    #[arg(long)]
    pub freshness: bool,
    /// Rows of generated random lakes, `MIN-MAX` (validation keeps 32-112).
    #[arg(long, value_name = "MIN-MAX", default_value = "32-112", value_parser = parse_range)]
    pub lake_rows: (usize, usize),
    /// Columns of generated random lakes, `MIN-MAX` (validation keeps 24-80).
    #[arg(long, value_name = "MIN-MAX", default_value = "24-80", value_parser = parse_range)]
    pub lake_cols: (usize, usize),
    /// libtorch threads.
    #[arg(long, default_value_t = 1)]
    pub torch_threads: i32,
    /// Model name for the card (default: from the fleet, e.g. `nonoise`).
    #[arg(long)]
    pub name: Option<String>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `MIN-MAX` with 16 ≤ MIN ≤ MAX (the backbone's smallest side).
pub(crate) fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once('-')
        .ok_or_else(|| format!("`{s}`: expected MIN-MAX, e.g. 32-72"))?;
    let parse = |x: &str| x.trim().parse::<usize>().map_err(|e| format!("`{s}`: {e}"));
    let (a, b) = (parse(a)?, parse(b)?);
    if a < MIN_SIDE as usize || a > b {
        return Err(format!("`{s}`: need {MIN_SIDE} ≤ MIN ≤ MAX"));
    }
    Ok((a, b))
}

/// Where a fine-tuned run started.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct InitInfo {
    /// The checkpoint.
    pub checkpoint: String,
    /// Optimiser steps of the run it came from, as the `state.json` beside it says (the
    /// run's latest progress, also for a `best.safetensors`; 0 without a state.json).
    pub steps: usize,
    /// Seconds of training of that run, likewise.
    pub seconds: f64,
}

/// The progress saved beside checkpoint `ckpt` (`state.json` in its folder): `None` when
/// there is none, an error when it cannot be read or parsed.
fn state_beside(ckpt: &Path) -> Result<Option<TrainState>> {
    let path = ckpt.with_file_name("state.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let state =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    Ok(Some(state))
}

/// Training progress, saved with every checkpoint for resume.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TrainState {
    /// Optimiser steps done.
    pub step: usize,
    /// Epochs done.
    pub epoch: usize,
    /// Training episodes generated so far (next seed = TRAIN_SEED0 + this).
    pub episodes: u64,
    /// Frames trained on.
    pub frames: u64,
    /// Seconds of training so far, over all runs.
    pub seconds: f64,
    /// Best validation loss (masked MSE, one prior sample).
    pub best_val: Option<f64>,
    /// Epoch of the best validation loss.
    pub best_epoch: usize,
    /// The model scale.
    pub scale: i64,
    /// The weights this run started from, when fine-tuned.
    #[serde(default)]
    pub init: Option<InitInfo>,
}

/// Frames with the lake each was taken on.
type Frames = Vec<(Frame, Arc<GridMap>)>;

/// Parses `--truths`.
pub fn parse_truths(spec: &str) -> Result<Vec<TestKind>> {
    let mut out = Vec::new();
    for part in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        out.push(
            <TestKind as clap::ValueEnum>::from_str(part, false).map_err(|_| {
                anyhow::anyhow!(
                    "--truths: unknown ground truth `{part}` (use static, peaks, dynamic, dynamic-peaks)"
                )
            })?,
        );
    }
    ensure!(!out.is_empty(), "--truths names no ground truth");
    Ok(out)
}

/// The fleet parameters of an episode with ground truth `truth` (`None`: as given).
fn with_truth(params: &FleetParams, truth: Option<TestKind>) -> FleetParams {
    let mut p = params.clone();
    if let Some(t) = truth {
        t.apply(&mut p.world.ground_truth);
    }
    p
}

/// Events an episode's frames are drawn from: 321 for a static truth (SYSTEM.md §8), a
/// changing truth's whole test, 3001, so that the model sees lakes long after they moved.
fn episode_events(truth: Option<TestKind>, params: &FleetParams) -> usize {
    match truth {
        Some(t) => t.defaults().1,
        None if params.world.ground_truth.changes() => TestKind::Dynamic.defaults().1,
        None => EPISODE_FRAMES,
    }
}

/// One frame: the input channels and the truth, row-major f32.
struct Frame {
    obs: Vec<f32>,
    truth: Vec<f32>,
}

/// A batch of frames on one grid size, with per-frame water masks.
struct Batch {
    obs: Tensor,
    truth: Tensor,
    mask: Tensor,
    /// The masks as bools (for scoring), per frame.
    water: Vec<Vec<bool>>,
}

fn to_batch(frames: &[(Frame, Arc<GridMap>)]) -> Batch {
    let (h, w) = frames[0].1.shape();
    let n = frames.len() as i64;
    let c = (frames[0].0.obs.len() / (h * w).max(1)) as i64;
    let mut obs = Vec::with_capacity(frames.len() * c as usize * h * w);
    let mut truth = Vec::with_capacity(frames.len() * h * w);
    let mut mask = Vec::with_capacity(frames.len() * h * w);
    let mut water = Vec::with_capacity(frames.len());
    for (f, m) in frames {
        obs.extend_from_slice(&f.obs);
        truth.extend_from_slice(&f.truth);
        mask.extend(m.water_mask().iter().map(|&b| f32::from(u8::from(b))));
        water.push(m.water_mask().to_vec());
    }
    let (h, w) = (h as i64, w as i64);
    Batch {
        obs: Tensor::from_slice(&obs).view([n, c, h, w]),
        truth: Tensor::from_slice(&truth).view([n, 1, h, w]),
        mask: Tensor::from_slice(&mask).view([n, 1, h, w]),
        water,
    }
}

/// Where generated episodes happen.
#[derive(Clone, Debug)]
pub enum LakeKind {
    /// A fixed map (the embedded lake or --map) with the params' starts.
    Fixed(Arc<GridMap>),
    /// A new random lake per episode; starts drawn on it.
    Random,
}

/// Parses `--lakes`.
pub fn parse_lakes(spec: &str, fixed: Arc<GridMap>) -> Result<Vec<LakeKind>> {
    let mut out = Vec::new();
    for part in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match part {
            "embedded" => out.push(LakeKind::Fixed(fixed.clone())),
            "random" => out.push(LakeKind::Random),
            other => bail!("--lakes: unknown lake kind `{other}` (use embedded, random)"),
        }
    }
    ensure!(!out.is_empty(), "--lakes names no lake kind");
    Ok(out)
}

/// Starts for a random lake: the ASVs clustered around one random water cell (as the
/// thesis fleet starts together), the drone at another; the world snaps them to water.
fn random_starts(map: &GridMap, params: &FleetParams, seed: u64) -> FleetParams {
    let mut p = params.clone();
    let cells = map.water_cells();
    let pick = |tag: &str| cells[(stream_seed(seed, tag, 0) % cells.len() as u64) as usize];
    let a = pick("asv-anchor");
    let offsets = [[0, 0], [6, 6], [1, 9], [-5, 10]];
    p.world.asv_starts = (0..params.world.asv_starts.len())
        .map(|k| {
            let o = offsets[k % offsets.len()];
            [a.row + o[0], a.col + o[1]]
        })
        .collect();
    if !p.world.drone_starts.is_empty() {
        let d = pick("drone-start");
        p.world.drone_starts = vec![[d.row, d.col]; params.world.drone_starts.len()];
    }
    p
}

/// Runs episode `seed` on `map` and returns the frames after the events in `steps` (sorted).
fn episode_frames(
    map: Arc<GridMap>,
    params: &FleetParams,
    seed: u64,
    steps: &[usize],
    enc: InputEncoding,
) -> Result<Vec<Frame>> {
    let loaded = LoadedMap::from_map(map, params.world.cell_size_m, "training lake")?;
    let (mut fleet, _) = HeadlessBus::with_miopic(loaded, params, seed)?;
    let mut out = Vec::with_capacity(steps.len());
    let staleness = Staleness::of(params.world.ground_truth.changes(), None);
    let last = steps.iter().copied().max().unwrap_or(0);
    let mut next = 0;
    for t in 0..=last {
        fleet.step()?;
        while next < steps.len() && steps[next] == t {
            let obs = fleet.observations();
            out.push(Frame {
                obs: enc.channels(obs, staleness),
                truth: fleet.world().truth().values().to_vec(),
            });
            next += 1;
        }
    }
    Ok(out)
}

/// The lake and parameters of episode `seed` for `kind`, a random lake at a size of its own.
pub(crate) fn lake_of_episode(
    kind: &LakeKind,
    params: &FleetParams,
    seed: u64,
    shape: &LakeShape,
) -> (Arc<GridMap>, FleetParams) {
    let size = random_lake_size(stream_seed(seed, "lake-size", 0), shape);
    episode_lake(kind, params, seed, size)
}

/// The lake and parameters of episode `seed` for `kind` on a grid of `size` (random lakes).
fn episode_lake(
    kind: &LakeKind,
    params: &FleetParams,
    seed: u64,
    size: (usize, usize),
) -> (Arc<GridMap>, FleetParams) {
    match kind {
        LakeKind::Fixed(m) => (m.clone(), params.clone()),
        LakeKind::Random => {
            let map = random_lake_sized(stream_seed(seed, "lake", 0), size.0, size.1, 0.25);
            let p = random_starts(&map, params, seed);
            (Arc::new(map), p)
        }
    }
}

/// The lake kind of generated batch `batch` (counted from the start of the run, so a resumed
/// run carries on the same rotation): the kinds take turns, one batch each.
fn batch_lake_kind(kinds: &[LakeKind], batch: u64) -> &LakeKind {
    &kinds[(batch % kinds.len() as u64) as usize]
}

/// The ground truth of generated batch `batch`: the truths take turns after each full round
/// of the lake kinds, so every lake kind meets every truth.
fn batch_truth(truths: &[TestKind], lakes: usize, batch: u64) -> Option<TestKind> {
    if truths.is_empty() {
        return None;
    }
    Some(truths[((batch / lakes.max(1) as u64) % truths.len() as u64) as usize])
}

/// A generated batch: `episodes` fresh episodes on one lake kind, `per_episode` frames each
/// at random events in 0..321.
#[allow(clippy::too_many_arguments)]
fn generate_batch(
    kind: &LakeKind,
    truth: Option<TestKind>,
    params: &FleetParams,
    shape: &LakeShape,
    first_seed: u64,
    episodes: usize,
    per_episode: usize,
    enc: InputEncoding,
) -> Result<Vec<(Frame, Arc<GridMap>)>> {
    let size = random_lake_size(stream_seed(first_seed, "lake-size", 0), shape);
    let params = &with_truth(params, truth);
    let events = episode_events(truth, params) as u64;
    let per = (0..episodes)
        .into_par_iter()
        .map(|k| {
            let seed = first_seed + k as u64;
            let (map, p) = episode_lake(kind, params, seed, size);
            let mut steps: Vec<usize> = (0..per_episode as u64)
                .map(|j| (stream_seed(seed, "frame", j) % events) as usize)
                .collect();
            steps.sort_unstable();
            let frames = episode_frames(map.clone(), &p, seed, &steps, enc)
                .with_context(|| format!("training episode {seed}"))?;
            Ok(frames
                .into_iter()
                .map(|f| (f, map.clone()))
                .collect::<Vec<_>>())
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(per.into_iter().flatten().collect())
}

/// The validation set: `episodes` episodes with seeds 20000.., alternating over the lake
/// kinds (and, after each round of them, over the truths), nine frames spread evenly over
/// the episode's events (after events 0, 40, …, 320 for a static truth); one batch per
/// episode.
fn validation_set(
    kinds: &[LakeKind],
    truths: &[TestKind],
    params: &FleetParams,
    episodes: usize,
    enc: InputEncoding,
) -> Result<Vec<Batch>> {
    (0..episodes)
        .into_par_iter()
        .map(|k| {
            let seed = VALIDATION_SEED0 + k as u64;
            let kind = &kinds[k % kinds.len()];
            let truth = batch_truth(truths, kinds.len(), k as u64);
            let params = &with_truth(params, truth);
            let events = episode_events(truth, params);
            let steps: Vec<usize> = (0..events).step_by((events - 1) / 8).collect();
            let size = random_lake_size(stream_seed(seed, "lake-size", 0), &LakeShape::default());
            let (map, p) = episode_lake(kind, params, seed, size);
            let frames = episode_frames(map.clone(), &p, seed, &steps, enc)
                .with_context(|| format!("validation episode {seed}"))?;
            let frames: Vec<_> = frames.into_iter().map(|f| (f, map.clone())).collect();
            Ok(to_batch(&frames))
        })
        .collect()
}

/// Frames read from an NPY dataset (`trajectories_<split>.npy`, `gts_<split>.npy`).
struct NpyFrames {
    traj: File,
    gts: File,
    traj_offset: u64,
    gts_offset: u64,
    episodes: usize,
    steps: usize,
    per_frame_truth: bool,
    map: Arc<GridMap>,
}

impl NpyFrames {
    fn open(dir: &Path, split: &str, map: Arc<GridMap>) -> Result<NpyFrames> {
        let tp = dir.join(format!("trajectories_{split}.npy"));
        let gp = dir.join(format!("gts_{split}.npy"));
        let ti = read_info(&tp).with_context(|| format!("reading {}", tp.display()))?;
        let gi = read_info(&gp).with_context(|| format!("reading {}", gp.display()))?;
        let (h, w) = map.shape();
        ensure!(
            ti.dtype == Dtype::U8 && gi.dtype == Dtype::U8,
            "{} / {}: expected uint8 data (⌊255·x⌋)",
            tp.display(),
            gp.display()
        );
        ensure!(
            ti.shape.len() == 5 && ti.shape[2] == 2 && ti.shape[3..] == [h, w],
            "{}: shape {:?} is not (N, T, 2, {h}, {w}) for the {h}×{w} map (pass the dataset's map with --map)",
            tp.display(),
            ti.shape
        );
        let (n, t) = (ti.shape[0], ti.shape[1]);
        let per_frame_truth = match gi.shape.as_slice() {
            [gn, gh, gw] if *gn == n && [*gh, *gw] == [h, w] => false,
            [gn, gt, gh, gw] if *gn == n && *gt == t && [*gh, *gw] == [h, w] => true,
            s => bail!(
                "{}: shape {s:?} does not match {} with {n} episodes of {t} frames",
                gp.display(),
                tp.display()
            ),
        };
        let check_len = |p: &Path, offset: usize, bytes: usize| -> Result<()> {
            let len = std::fs::metadata(p)?.len() as usize;
            ensure!(
                len >= offset + bytes,
                "{}: truncated ({len} bytes, the header promises {})",
                p.display(),
                offset + bytes
            );
            Ok(())
        };
        check_len(&tp, ti.data_offset, n * t * 2 * h * w)?;
        let gframes = if per_frame_truth { n * t } else { n };
        check_len(&gp, gi.data_offset, gframes * h * w)?;
        Ok(NpyFrames {
            traj: File::open(&tp)?,
            gts: File::open(&gp)?,
            traj_offset: ti.data_offset as u64,
            gts_offset: gi.data_offset as u64,
            episodes: n,
            steps: t,
            per_frame_truth,
            map,
        })
    }

    fn len(&self) -> usize {
        self.episodes * self.steps
    }

    fn frame(&mut self, idx: usize) -> Result<Frame> {
        let cells = self.map.water_mask().len();
        let mut raw = vec![0u8; 2 * cells];
        self.traj
            .seek(SeekFrom::Start(self.traj_offset + (idx * 2 * cells) as u64))?;
        self.traj.read_exact(&mut raw)?;
        let g = if self.per_frame_truth {
            idx
        } else {
            idx / self.steps
        };
        let mut graw = vec![0u8; cells];
        self.gts
            .seek(SeekFrom::Start(self.gts_offset + (g * cells) as u64))?;
        self.gts.read_exact(&mut graw)?;
        Ok(Frame {
            obs: raw.iter().map(|&b| f32::from(b) / 255.0).collect(),
            truth: graw.iter().map(|&b| f32::from(b) / 255.0).collect(),
        })
    }
}

/// An axis tick with three significant digits and no trailing zeros: log axes put ticks at
/// values like 0.010000000000001, which print as a smear over their neighbours.
/// Constant Adam rate, then a linear fall to `lr_final` over the last `fraction` of the run.
#[derive(Clone, Copy, Debug)]
struct LrSchedule {
    lr: f64,
    lr_final: Option<f64>,
    fraction: f64,
}

impl LrSchedule {
    fn at(&self, progress: f64) -> f64 {
        match self.lr_final {
            Some(end) if self.fraction > 0.0 => {
                let t = ((progress - (1.0 - self.fraction)) / self.fraction).clamp(0.0, 1.0);
                self.lr + (end - self.lr) * t
            }
            _ => self.lr,
        }
    }

    fn describe(&self) -> String {
        match self.lr_final {
            Some(end) if self.fraction > 0.0 => format!(
                "Adam lr {}, falling linearly to {end} over the last {:.0}% of the run (betas 0.9/0.999)",
                self.lr,
                100.0 * self.fraction
            ),
            _ => format!("Adam lr {} (betas 0.9/0.999)", self.lr),
        }
    }
}

/// How far this run is through its budget, in [0, 1]: the furthest of the time, step and
/// epoch budgets it has.
fn run_progress(time: Option<f64>, steps: Option<f64>, epochs: Option<f64>) -> f64 {
    [time, steps, epochs]
        .into_iter()
        .flatten()
        .fold(0.0f64, f64::max)
        .clamp(0.0, 1.0)
}

/// Validation: masked MSE with one prior sample (as the reference's model selection) and
/// the thesis metrics of `imagine(10)` when `full`.
fn validate(net: &Network, set: &[Batch], full: bool) -> (f64, Option<Scores>) {
    let mut mse = 0.0;
    let mut frames = 0usize;
    let mut acc = ScoreMean::default();
    for b in set {
        let n = b.obs.size()[0] as usize;
        let out = tch::no_grad(|| net.net.forward_t(&b.obs, None, &b.mask, false));
        mse += hetpatrol_estimator::vae::masked_mse(&out.prediction, &b.truth, &b.mask)
            .double_value(&[])
            * n as f64;
        frames += n;
        if full {
            let im = net.net.imagine(&b.obs, &b.mask, 10);
            let mean = Vec::<f32>::try_from(im.mean.contiguous().view([-1])).unwrap_or_default();
            let truth = Vec::<f32>::try_from(b.truth.contiguous().view([-1])).unwrap_or_default();
            let cells = mean.len() / n.max(1);
            for (k, water) in b.water.iter().enumerate() {
                let r = k * cells..(k + 1) * cells;
                acc.add(&score(&mean[r.clone()], &truth[r], water));
            }
        }
    }
    let mse = mse / frames.max(1) as f64;
    (mse, full.then(|| acc.mean()))
}

/// Mean of per-frame scores (the thesis averages per-frame metrics; NaN frames are skipped
/// per metric, e.g. R² of a flat truth).
#[derive(Clone, Copy, Debug, Default)]
pub struct ScoreMean {
    sum: [f64; 4],
    n: [usize; 4],
}

impl ScoreMean {
    /// Adds one frame.
    pub fn add(&mut self, s: &Scores) {
        for (k, v) in [s.mse, s.rmse, s.w_rmse, s.r2].into_iter().enumerate() {
            if v.is_finite() {
                self.sum[k] += v;
                self.n[k] += 1;
            }
        }
    }

    /// Adds another accumulator's frames.
    pub fn merge(&mut self, o: &ScoreMean) {
        for k in 0..4 {
            self.sum[k] += o.sum[k];
            self.n[k] += o.n[k];
        }
    }

    /// Frames added (those with a finite MSE).
    pub fn frames(&self) -> usize {
        self.n[0]
    }

    /// The means.
    pub fn mean(&self) -> Scores {
        let m = |k: usize| {
            if self.n[k] > 0 {
                self.sum[k] / self.n[k] as f64
            } else {
                f64::NAN
            }
        };
        Scores {
            mse: m(0),
            rmse: m(1),
            w_rmse: m(2),
            r2: m(3),
        }
    }
}

/// The card written beside the weights.
#[derive(Serialize)]
struct Card<'a> {
    name: &'a str,
    weights: &'a str,
    architecture: String,
    scale: i64,
    trainable_parameters: i64,
    /// The observation channels, in order.
    inputs: Vec<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    freshness_time_s: Option<f64>,
    fleet: CardFleet,
    training: TrainingInfo<'a>,
    validation: ValidationInfo,
    notes: Vec<String>,
}

#[derive(Serialize)]
struct CardFleet {
    asvs: usize,
    drones: usize,
    noise: String,
    influence_drone_visited_map: bool,
    miopic_mode: String,
}

#[derive(Serialize)]
struct TrainingInfo<'a> {
    data: String,
    lakes: &'a str,
    ground_truths: String,
    episodes_generated: u64,
    frames_seen: u64,
    optimiser_steps: usize,
    epochs: usize,
    batch: usize,
    frames_per_episode: usize,
    optimiser: String,
    loss_weights: LossWeights,
    perceptual: String,
    seconds: f64,
    hardware: String,
    torch_threads: i32,
    libtorch: &'static str,
    best_epoch: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    initialised_from: Option<InitInfo>,
}

#[derive(Serialize)]
struct ValidationInfo {
    seeds: String,
    episodes: usize,
    frames: usize,
    best_masked_mse_one_prior_sample: Option<f64>,
    imagine10: Option<Scores>,
}

fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|s| s.trim_start_matches([' ', '\t', ':']).to_owned())
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} cores visible (shared with other jobs), CPU only")
}

/// Runs `hetpatrol train`.
pub fn run(a: TrainArgs) -> Result<()> {
    tch::set_num_threads(a.torch_threads.max(1));
    let params = a.fleet.params()?;
    let loaded = a.fleet.map(&params)?;
    let (map, map_source) = (loaded.map.clone(), loaded.description.clone());
    let name = a
        .name
        .clone()
        .unwrap_or_else(|| params.model_name().to_owned());
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    ensure!(
        a.batch > 0 && a.frames_per_episode > 0,
        "--batch and --frames-per-episode must be > 0"
    );

    // Resume: weights from the checkpoint, progress from state.json beside it.
    let mut state = TrainState::default();
    let mut network = match &a.resume {
        Some(ckpt) => {
            let n = Network::load(ckpt, Device::Cpu)
                .with_context(|| format!("resuming from {}", ckpt.display()))?;
            state = state_beside(ckpt)?.with_context(|| {
                format!(
                    "reading {}: --resume needs the run's progress",
                    ckpt.with_file_name("state.json").display()
                )
            })?;
            info!(
                step = state.step,
                epoch = state.epoch,
                "resumed from {}",
                ckpt.display()
            );
            n
        }
        None => match &a.init {
            Some(ckpt) => {
                let cfg = scale_of(ckpt)?;
                let cfg = cfg.with_freshness(cfg.freshness || a.freshness);
                let n = Network::widened_from(ckpt, &cfg, Device::Cpu)
                    .with_context(|| format!("initialising from {}", ckpt.display()))?;
                // Its progress, when it has one, so that this run's episodes are new ones.
                let before = state_beside(ckpt)?.unwrap_or_default();
                state.episodes = before.episodes;
                state.init = Some(InitInfo {
                    checkpoint: ckpt.display().to_string(),
                    steps: before.step,
                    seconds: before.seconds,
                });
                info!(
                    steps = before.step,
                    "fine-tuning from {} (scale {})",
                    ckpt.display(),
                    n.net.config().scale
                );
                n
            }
            None => {
                tch::manual_seed(0);
                Network::new(
                    &ModelConfig::new(a.scale)?.with_freshness(a.freshness),
                    Device::Cpu,
                )
            }
        },
    };
    state.scale = network.net.config().scale;
    let enc = InputEncoding::of(&network.net);
    ensure!(
        !(a.dataset.is_some() && enc.cfg.freshness),
        "--dataset: NPY frames hold two channels (visited, miopic) and no measurement times, so they cannot train a model with the freshness channel"
    );
    let truths = match &a.truths {
        Some(spec) => parse_truths(spec)?,
        None => Vec::new(),
    };
    ensure!(
        truths.is_empty() || a.dataset.is_none(),
        "--truths sets generated episodes' ground truth; an NPY dataset holds its own"
    );
    let params_count = trainable_parameters(&network.vs);
    let mut opt = Adam::new(&network.vs, a.lr);
    if let Some(ckpt) = &a.resume {
        // Only a checkpoint from before moments were saved has none; a file that is there
        // but unreadable is an error, not a silent restart.
        let moments = Adam::path_beside(ckpt);
        if moments.exists() {
            opt.load(&moments)?;
            info!(
                steps = opt.steps(),
                "Adam moments from {}",
                moments.display()
            );
        } else {
            warn!(
                "no {} beside the checkpoint: Adam's moments restart from zero",
                moments.display()
            );
        }
    }

    let weights = LossWeights {
        perceptual: if a.vgg16.is_some() {
            LossWeights::default().perceptual
        } else {
            0.0
        },
        ..LossWeights::default()
    };
    let vgg = match &a.vgg16 {
        Some(p) => {
            let v = Vgg16Features::load(p, Device::Cpu)?;
            info!(
                "perceptual loss on, VGG-16-bn features 8/12/21/28 from {}",
                p.display()
            );
            Some(v)
        }
        None => {
            warn!("no --vgg16 weights file: the perceptual term is off (β2 = 0); loss = 6.68·MSE + 4.565·KL");
            None
        }
    };

    // Data: generated (default) or NPY.
    let fixed_map_given = !params.world.map_file.is_empty();
    let kinds = if fixed_map_given || a.dataset.is_some() {
        vec![LakeKind::Fixed(map.clone())]
    } else {
        parse_lakes(&a.lakes, map.clone())?
    };
    let lakes_label = if fixed_map_given {
        map_source.clone()
    } else if a.lakes.contains("random") {
        format!(
            "{} (random lakes {}-{} rows × {}-{} columns)",
            a.lakes, a.lake_rows.0, a.lake_rows.1, a.lake_cols.0, a.lake_cols.1
        )
    } else {
        a.lakes.clone()
    };
    let mut npy = match &a.dataset {
        Some(dir) => Some(NpyFrames::open(dir, "train", map.clone())?),
        None => None,
    };
    let val_set = match &a.dataset {
        Some(dir) if dir.join("trajectories_validation.npy").exists() => {
            let mut v = NpyFrames::open(dir, "validation", map.clone())?;
            let idx: Vec<usize> = (0..v.len()).step_by(40).collect();
            let mut batches = Vec::new();
            for chunk in idx.chunks(16) {
                let frames = chunk
                    .iter()
                    .map(|&i| Ok((v.frame(i)?, map.clone())))
                    .collect::<Result<Vec<_>>>()?;
                batches.push(to_batch(&frames));
            }
            batches
        }
        _ => validation_set(&kinds, &truths, &params, a.val_episodes, enc)?,
    };
    let val_frames: usize = val_set.iter().map(|b| b.obs.size()[0] as usize).sum();
    info!(
        name = %name, params = params_count, scale = state.scale, batch = a.batch,
        val_frames, "training on {}",
        if a.dataset.is_some() { "an NPY dataset" } else { "generated episodes" }
    );

    // Generated batches come from a background thread (rayon inside), one batch ahead.
    let per_batch_eps = a.batch.div_ceil(a.frames_per_episode);
    let rx: Option<Receiver<Result<Frames>>> = if npy.is_none() {
        let (tx, rx) = sync_channel(2);
        let (kinds, truths, params, fpe) = (
            kinds.clone(),
            truths.clone(),
            params.clone(),
            a.frames_per_episode,
        );
        let shape = LakeShape {
            rows: a.lake_rows,
            cols: a.lake_cols,
            ..LakeShape::default()
        };
        let mut next = state.episodes;
        let batch = a.batch;
        std::thread::spawn(move || loop {
            let b = next / per_batch_eps as u64;
            let r = generate_batch(
                batch_lake_kind(&kinds, b),
                batch_truth(&truths, kinds.len(), b),
                &params,
                &shape,
                TRAIN_SEED0 + next,
                per_batch_eps,
                fpe,
                enc,
            )
            .map(|mut f| {
                f.truncate(batch);
                f
            });
            next += per_batch_eps as u64;
            if tx.send(r).is_err() {
                break;
            }
        });
        Some(rx)
    } else {
        None
    };

    let csv_path = a.out.join("loss.csv");
    // A fresh run starts a new curve; a resumed one appends to it.
    let mut csv = std::fs::OpenOptions::new()
        .create(true)
        .append(a.resume.is_some())
        .write(true)
        .truncate(a.resume.is_none())
        .open(&csv_path)
        .with_context(|| format!("opening {}", csv_path.display()))?;
    if state.step == 0 {
        writeln!(
            csv,
            "epoch,step,seconds,train_loss,train_mse,train_kl,train_perceptual,val_mse"
        )?;
    }
    let started = Instant::now();
    let seconds0 = state.seconds;
    let deadline = a.minutes.map(|m| m * 60.0);
    let total_epochs = a.epochs;
    let epoch_batches = match &npy {
        Some(d) => d.len().div_ceil(a.batch),
        None => a.epoch_batches,
    };
    let bar = ProgressBar::new(epoch_batches as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let schedule = LrSchedule {
        lr: a.lr,
        lr_final: a.lr_final,
        fraction: a.lr_decay_fraction.clamp(0.0, 1.0),
    };
    let (step0, epoch0) = (state.step, state.epoch);
    let mut order: Vec<usize> = Vec::new();
    let mut done = false;
    let mut rng_state = 0x9e37_79b9_7f4a_7c15u64 ^ state.step as u64;
    while !done {
        if total_epochs.is_some_and(|e| state.epoch >= e) {
            break;
        }
        bar.reset();
        bar.set_prefix(format!("{name} epoch {}", state.epoch + 1));
        if let Some(d) = &npy {
            order = (0..d.len()).collect();
            // Fisher–Yates with SplitMix64: a new order every epoch, reproducible.
            for i in (1..order.len()).rev() {
                rng_state = stream_seed(rng_state, "shuffle", i as u64);
                order.swap(i, (rng_state % (i as u64 + 1)) as usize);
            }
        }
        let (mut sum, mut sum_mse, mut sum_kl, mut sum_pl, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
        network.net_train_mode();
        for bi in 0..epoch_batches {
            let frames = match (&rx, &mut npy) {
                (Some(rx), _) => rx.recv().context("the data generator stopped")??,
                (None, Some(d)) => {
                    let idx = &order[bi * a.batch..((bi + 1) * a.batch).min(order.len())];
                    idx.iter()
                        .map(|&i| Ok((d.frame(i)?, d.map.clone())))
                        .collect::<Result<Vec<_>>>()?
                }
                (None, None) => bail!("no data source"),
            };
            let progress = run_progress(
                deadline.map(|d| started.elapsed().as_secs_f64() / d),
                a.max_steps
                    .map(|m| (state.step - step0) as f64 / m.saturating_sub(step0).max(1) as f64),
                total_epochs.map(|e| {
                    ((state.epoch - epoch0) as f64 + bi as f64 / epoch_batches.max(1) as f64)
                        / e.saturating_sub(epoch0).max(1) as f64
                }),
            );
            opt.set_lr(schedule.at(progress));
            let batch = to_batch(&frames);
            let out = network
                .net
                .forward_t(&batch.obs, Some(&batch.truth), &batch.mask, true);
            let l = vae_loss(&out, &batch.truth, &batch.mask, &weights, vgg.as_ref());
            opt.backward_step(&l.total);
            let total = l.total.double_value(&[]);
            ensure!(
                total.is_finite(),
                "the loss diverged at step {}",
                state.step
            );
            sum += total;
            sum_mse += l.mse;
            sum_kl += l.kl;
            sum_pl += l.perceptual;
            n += 1;
            state.step += 1;
            state.frames += frames.len() as u64;
            if rx.is_some() {
                state.episodes += per_batch_eps as u64;
            }
            bar.inc(1);
            bar.set_message(format!(
                "loss {:.4} mse {:.5} kl {:.4} perc {:.4}",
                sum / n as f64,
                sum_mse / n as f64,
                sum_kl / n as f64,
                sum_pl / n as f64
            ));
            let elapsed = started.elapsed().as_secs_f64();
            if deadline.is_some_and(|d| elapsed >= d)
                || a.max_steps.is_some_and(|m| state.step >= m)
            {
                done = true;
                break;
            }
        }
        // End of an epoch (or of the run): validate, checkpoint, log.
        state.epoch += 1;
        state.seconds = seconds0 + started.elapsed().as_secs_f64();
        let (val, _) = validate(&network, &val_set, false);
        let improved = state.best_val.is_none_or(|b| val < b);
        let nf = n.max(1) as f64;
        writeln!(
            csv,
            "{},{},{:.1},{:.6},{:.6},{:.6},{:.6},{:.6}",
            state.epoch,
            state.step,
            state.seconds,
            sum / nf,
            sum_mse / nf,
            sum_kl / nf,
            sum_pl / nf,
            val
        )?;
        csv.flush()?;
        if improved {
            state.best_val = Some(val);
            state.best_epoch = state.epoch;
            let best = a.out.join("best.safetensors");
            network.save(&best)?;
            opt.save(&Adam::path_beside(&best))?;
        }
        let last = a.out.join("last.safetensors");
        network.save(&last)?;
        opt.save(&Adam::path_beside(&last))?;
        std::fs::write(
            a.out.join("state.json"),
            serde_json::to_string_pretty(&state)?,
        )?;
        bar.println(format!(
            "{name} epoch {} step {} ({:.0} s): train loss {:.4} (mse {:.5}, kl {:.4}), val mse {:.5}{}",
            state.epoch,
            state.step,
            state.seconds,
            sum / nf,
            sum_mse / nf,
            sum_kl / nf,
            val,
            if improved { " (best)" } else { "" }
        ));
        if let Err(e) = plot_loss_curve(&csv_path, &a.out.join("loss.png"), &name) {
            warn!("loss curve not drawn: {e:#}");
        }
    }
    bar.finish_and_clear();

    // Card: the best checkpoint's full validation metrics.
    let best = Network::load(&a.out.join("best.safetensors"), Device::Cpu)?;
    let (best_val, scores) = validate(&best, &val_set, true);
    let card = Card {
        name: &name,
        weights: "best.safetensors",
        architecture: format!(
            "VAE-UNet (SYSTEM.md §6), channels {}-{}-{}-{}-{}, latent {}",
            64 / state.scale,
            128 / state.scale,
            256 / state.scale,
            512 / state.scale,
            1024 / state.scale,
            64 / state.scale
        ),
        scale: state.scale,
        trainable_parameters: params_count,
        inputs: if enc.cfg.freshness {
            vec!["visited", "miopic", "freshness"]
        } else {
            vec!["visited", "miopic"]
        },
        freshness_time_s: enc.cfg.freshness.then_some(enc.freshness_time_s),
        fleet: CardFleet {
            asvs: params.world.asv_starts.len(),
            drones: params.world.drone_starts.len(),
            noise: params.drone.noise.name().to_owned(),
            influence_drone_visited_map: params.estimator.influence_drone_visited_map,
            miopic_mode: format!("{:?}", params.estimator.mode).to_lowercase(),
        },
        training: TrainingInfo {
            data: match &a.dataset {
                Some(d) => format!("NPY dataset {}", d.display()),
                None => format!(
                    "generated on the fly by the headless simulator: fresh episodes (seeds {TRAIN_SEED0}..) every batch, {} frames per episode at random events (0..320 of a static truth, 0..3000 of a changing one), Shekel ground truths",
                    a.frames_per_episode
                ),
            },
            lakes: &lakes_label,
            ground_truths: match &a.truths {
                Some(t) => format!("{t}, one batch each after every round of the lakes"),
                None => {
                    let gt = &params.world.ground_truth;
                    format!(
                        "the params' (dynamic {}, peak change every {} steps)",
                        gt.dynamic, gt.peak_change
                    )
                }
            },
            episodes_generated: state.episodes,
            frames_seen: state.frames,
            optimiser_steps: state.step,
            epochs: state.epoch,
            batch: a.batch,
            frames_per_episode: a.frames_per_episode,
            optimiser: schedule.describe(),
            initialised_from: state.init.clone(),
            loss_weights: weights,
            perceptual: match &a.vgg16 {
                Some(p) => format!("VGG-16-bn from {}", p.display()),
                None => "off (no VGG-16 weights available; β2 = 0)".into(),
            },
            seconds: state.seconds,
            hardware: cpu_model(),
            torch_threads: a.torch_threads,
            libtorch: "torch 2.11.0 (PyPI wheel, CPU) via tch 0.24.0",
            best_epoch: state.best_epoch,
        },
        validation: ValidationInfo {
            seeds: format!("{VALIDATION_SEED0}..{}", VALIDATION_SEED0 + a.val_episodes as u64),
            episodes: a.val_episodes,
            frames: val_frames,
            best_masked_mse_one_prior_sample: Some(best_val),
            imagine10: scores,
        },
        notes: vec![
            "resume restores weights, progress and Adam's moments (X.adam.safetensors beside X.safetensors)".into(),
        ],
    };
    let card_path = a.out.join("card.json");
    std::fs::write(&card_path, serde_json::to_string_pretty(&card)?)
        .with_context(|| format!("writing {}", card_path.display()))?;
    info!(
        "wrote {} and {}",
        a.out.join("best.safetensors").display(),
        card_path.display()
    );
    Ok(())
}

trait TrainMode {
    fn net_train_mode(&mut self);
}

impl TrainMode for Network {
    /// tch layers take `train` per call; nothing to switch. Kept so the loop reads like the
    /// reference (`model.train()`).
    fn net_train_mode(&mut self) {}
}

/// Redraws `loss.png` from `loss.csv`.
pub fn plot_loss_curve(csv: &Path, png: &Path, name: &str) -> Result<()> {
    let text = std::fs::read_to_string(csv)?;
    let mut train = Vec::new();
    let mut mse = Vec::new();
    let mut val = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').filter_map(|s| s.parse().ok()).collect();
        if f.len() == 8 {
            train.push((f[1], f[3]));
            mse.push((f[1], f[4]));
            val.push((f[1], f[7]));
        }
    }
    plot_lines(
        png,
        &format!("{name}: loss per epoch"),
        "optimiser step",
        "loss (log)",
        &[
            ("train loss (weighted)".into(), train),
            ("train masked MSE".into(), mse),
            ("validation masked MSE".into(), val),
        ],
        true,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_estimator::vae::FRESHNESS_TIME_S;

    fn two_inputs() -> InputEncoding {
        InputEncoding {
            cfg: ModelConfig::new(8).expect("valid"),
            freshness_time_s: FRESHNESS_TIME_S,
        }
    }

    #[test]
    fn every_lake_kind_meets_every_truth() {
        let truths = parse_truths("static,dynamic,dynamic-peaks").expect("valid");
        assert!(parse_truths("static,moving").is_err());
        assert!(parse_truths(" , ").is_err());
        let pairs: std::collections::BTreeSet<(u64, String)> = (0..6)
            .map(|b| {
                let t = batch_truth(&truths, 2, b).expect("some truth");
                (b % 2, format!("{t:?}"))
            })
            .collect();
        assert_eq!(pairs.len(), 6, "2 lakes × 3 truths in 6 batches: {pairs:?}");
        assert_eq!(batch_truth(&[], 2, 5), None);
    }

    #[test]
    fn changing_truths_give_frames_late_in_long_episodes_with_their_freshness() {
        let params = FleetParams::defaults().expect("shipped defaults");
        let shape = LakeShape {
            rows: (32, 32),
            cols: (32, 32),
            ..LakeShape::default()
        };
        let enc = InputEncoding {
            cfg: ModelConfig::new(8).expect("valid").with_freshness(true),
            freshness_time_s: FRESHNESS_TIME_S,
        };
        assert_eq!(episode_events(Some(TestKind::Static), &params), 321);
        assert_eq!(episode_events(Some(TestKind::DynamicPeaks), &params), 3001);
        let frames = generate_batch(
            &LakeKind::Random,
            Some(TestKind::Dynamic),
            &params,
            &shape,
            TRAIN_SEED0,
            1,
            2,
            enc,
        )
        .expect("batch");
        for (f, map) in &frames {
            let cells = map.rows() * map.cols();
            assert_eq!(f.obs.len(), 3 * cells, "three input channels");
            let (visited, fresh) = (&f.obs[..cells], &f.obs[2 * cells..]);
            // Every visited cell has a freshness in (0, 1] (a drone's square also gives
            // cells it does not mark visited one); some cell was measured by the newest
            // report.
            for (v, fr) in visited.iter().zip(fresh) {
                assert!((0.0..=1.0).contains(fr));
                if *v == 1.0 {
                    assert!(*fr > 0.0);
                }
            }
            assert!(fresh.contains(&1.0));
        }
    }

    #[test]
    fn the_rate_holds_then_falls_linearly_to_its_final_value() {
        let s = LrSchedule {
            lr: 1e-3,
            lr_final: Some(1e-4),
            fraction: 0.25,
        };
        assert_eq!(s.at(0.0), 1e-3);
        assert_eq!(s.at(0.75), 1e-3);
        assert!((s.at(0.875) - 5.5e-4).abs() < 1e-12);
        assert!((s.at(1.0) - 1e-4).abs() < 1e-12);
        assert!((s.at(2.0) - 1e-4).abs() < 1e-12, "clamped past the budget");
        let flat = LrSchedule {
            lr_final: None,
            ..s
        };
        assert_eq!(flat.at(1.0), 1e-3);
        assert!(flat.describe().starts_with("Adam lr 0.001 ("));
    }

    #[test]
    fn progress_is_the_furthest_budget() {
        assert_eq!(run_progress(None, None, None), 0.0);
        assert_eq!(run_progress(Some(0.2), Some(0.6), None), 0.6);
        assert_eq!(run_progress(Some(1.4), None, None), 1.0);
    }

    #[test]
    fn consecutive_batches_take_every_lake_kind_in_turn() {
        let fixed = Arc::new(hetpatrol_grid::default_lake().clone());
        for spec in ["embedded,random", "embedded,random,random", "random"] {
            let kinds = parse_lakes(spec, fixed.clone()).expect("valid");
            let names: Vec<&str> = (0..6)
                .map(|b| match batch_lake_kind(&kinds, b) {
                    LakeKind::Fixed(_) => "embedded",
                    LakeKind::Random => "random",
                })
                .collect();
            let expected: Vec<&str> = spec.split(',').cycle().take(6).collect();
            assert_eq!(names, expected, "--lakes {spec}");
        }
    }

    #[test]
    fn random_kind_batches_are_on_generated_lakes() {
        let fixed = Arc::new(hetpatrol_grid::default_lake().clone());
        let params = FleetParams::defaults().expect("shipped defaults");
        let shape = LakeShape {
            rows: (32, 40),
            cols: (32, 40),
            ..LakeShape::default()
        };
        let mut shapes = std::collections::BTreeSet::new();
        for first_seed in [TRAIN_SEED0, TRAIN_SEED0 + 2, TRAIN_SEED0 + 4] {
            let frames = generate_batch(
                &LakeKind::Random,
                None,
                &params,
                &shape,
                first_seed,
                2,
                1,
                two_inputs(),
            )
            .expect("batch");
            assert_eq!(frames.len(), 2);
            for (frame, map) in &frames {
                let (r, c) = map.shape();
                assert!((32..=40).contains(&r) && (32..=40).contains(&c), "{r}×{c}");
                assert_eq!(frame.truth.len(), r * c);
                shapes.insert((r, c));
            }
        }
        assert!(
            shapes.len() > 1,
            "lake sizes vary between batches: {shapes:?}"
        );
        let fixed_batch = generate_batch(
            &LakeKind::Fixed(fixed.clone()),
            None,
            &params,
            &shape,
            TRAIN_SEED0,
            1,
            1,
            two_inputs(),
        )
        .expect("batch");
        assert!(Arc::ptr_eq(&fixed_batch[0].1, &fixed));
    }

    #[test]
    fn lake_side_ranges_parse_and_reject_nonsense() {
        assert_eq!(parse_range("32-80"), Ok((32, 80)));
        assert_eq!(parse_range(" 40 - 40 "), Ok((40, 40)));
        for bad in ["80-32", "8-40", "40", "a-b", "-5"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
    }
}
