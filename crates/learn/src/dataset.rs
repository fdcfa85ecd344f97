//! Datasets for the estimator (SYSTEM.md §8): NPY frames and ground truths, streamed to disk
//! from episodes run in parallel.
//!
//! * `trajectories_<set>.npy`: `(N, T, 2, H, W)` uint8 — channel 0 the visited mask (0/255),
//!   channel 1 the miopic map as ⌊255·x⌋, frame `t` recorded after event `t`;
//! * `gts_<set>.npy`: `(N, H, W)` uint8, or `(N, T, H, W)` when the truth moves;
//! * `dataset_<set>.json`: every parameter, the seeds and the shapes.
use std::path::{Path, PathBuf};
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use anyhow::{Context, Result};
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{uint8, LoadedMap};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use crate::npy::{Dtype, NpyWriter};
use hetpatrol_fleet::simulate::run_episode;

/// Which split: seeds 0.. (train), 20000.. (validation), 10000.. (test).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Seeds 0..N, 3000 episodes by default.
    Train,
    /// Seeds 20000.., 100 episodes by default.
    Validation,
    /// Seeds 10000.., 50 episodes by default.
    Test,
}

impl Split {
    /// First seed of the split.
    pub fn first_seed(self) -> u64 {
        match self {
            Split::Train => 0,
            Split::Validation => 20_000,
            Split::Test => 10_000,
        }
    }

    /// Default number of episodes.
    pub fn default_episodes(self) -> usize {
        match self {
            Split::Train => 3000,
            Split::Validation => 100,
            Split::Test => 50,
        }
    }

    /// Lower-case name, used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }
}

/// The JSON sidecar.
#[derive(Serialize)]
struct Sidecar<'a> {
    split: Split,
    episodes: usize,
    frames_per_episode: usize,
    seeds: [u64; 2],
    map: MapInfo<'a>,
    trajectories: FileInfo,
    ground_truths: FileInfo,
    params: &'a FleetParams,
    seconds: f64,
    generator: String,
}

#[derive(Serialize)]
struct MapInfo<'a> {
    source: &'a str,
    rows: usize,
    cols: usize,
    water_cells: usize,
}

#[derive(Serialize)]
struct FileInfo {
    file: String,
    dtype: &'static str,
    shape: Vec<usize>,
    encoding: &'static str,
}

/// A dataset to write.
#[derive(Clone, Debug)]
pub struct DatasetJob {
    /// The split.
    pub split: Split,
    /// Episodes.
    pub episodes: usize,
    /// Frames per episode.
    pub steps: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Label of the map's source, for the sidecar.
    pub map_source: String,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Written {
    /// Trajectory file.
    pub trajectories: PathBuf,
    /// Ground-truth file.
    pub ground_truths: PathBuf,
    /// Sidecar.
    pub sidecar: PathBuf,
    /// Seconds taken.
    pub seconds: f64,
}

/// One episode's frames and ground truths, encoded.
fn episode_bytes(
    fleet: &mut HeadlessBus,
    seed: u64,
    steps: usize,
    moving_truth: bool,
) -> Result<(Vec<u8>, Vec<u8>)> {
    let (h, w) = fleet.map().shape();
    let cells = h * w;
    let mut frames = Vec::with_capacity(steps * 2 * cells);
    let mut gts = Vec::with_capacity(if moving_truth { steps * cells } else { cells });
    run_episode(fleet, seed, steps, |f, t| {
        let obs = f.observations();
        frames.extend(
            obs.visited()
                .as_slice()
                .iter()
                .map(|&v| if v { 255u8 } else { 0 }),
        );
        frames.extend(obs.miopic().iter().map(|&x| uint8::encode(x)));
        if moving_truth || t == 0 {
            gts.extend(f.world().truth().values().iter().map(|&x| uint8::encode(x)));
        }
    })?;
    Ok((frames, gts))
}

/// Writes a dataset, generating episodes on every rayon thread and writing them in seed
/// order from one writer thread.
pub fn write(
    loaded: &LoadedMap,
    params: &FleetParams,
    job: &DatasetJob,
    progress: bool,
) -> Result<Written> {
    std::fs::create_dir_all(&job.out).with_context(|| format!("creating {}", job.out.display()))?;
    let start = Instant::now();
    let (h, w) = loaded.map.shape();
    let truth = &params.world.ground_truth;
    let moving_truth = truth.dynamic || truth.peak_change > 0;
    let traj_shape = vec![job.episodes, job.steps, 2, h, w];
    let gt_shape = if moving_truth {
        vec![job.episodes, job.steps, h, w]
    } else {
        vec![job.episodes, h, w]
    };
    let name = job.split.name();
    let traj_path = job.out.join(format!("trajectories_{name}.npy"));
    let gt_path = job.out.join(format!("gts_{name}.npy"));
    let mut traj = NpyWriter::create(&traj_path, Dtype::U8, &traj_shape)?;
    let mut gts = NpyWriter::create(&gt_path, Dtype::U8, &gt_shape)?;
    HeadlessBus::with_miopic(loaded.clone(), params, 0)?;

    let bar = if progress {
        ProgressBar::new(job.episodes as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {bar:40} {pos}/{len} episodes ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("dataset {name}"));

    let first = job.split.first_seed();
    let chunk = (rayon::current_num_threads() * 8).max(8);
    let (tx, rx) = sync_channel::<Vec<(Vec<u8>, Vec<u8>)>>(2);
    let writer = std::thread::spawn(move || -> Result<(NpyWriter, NpyWriter)> {
        for batch in rx {
            for (f, g) in batch {
                traj.write(&f)?;
                gts.write(&g)?;
            }
        }
        Ok((traj, gts))
    });
    let mut produced = Ok(());
    for lo in (0..job.episodes).step_by(chunk) {
        let hi = (lo + chunk).min(job.episodes);
        let batch: Result<Vec<_>> = (lo..hi)
            .into_par_iter()
            .map_init(
                || HeadlessBus::with_miopic(loaded.clone(), params, 0).map(|(f, _)| f),
                |fleet, k| match fleet {
                    Ok(f) => episode_bytes(f, first + k as u64, job.steps, moving_truth),
                    Err(e) => Err(anyhow::anyhow!("{e:#}")),
                },
            )
            .collect();
        match batch {
            Ok(b) => {
                if tx.send(b).is_err() {
                    break;
                }
            }
            Err(e) => {
                produced = Err(e);
                break;
            }
        }
        bar.set_position(hi as u64);
    }
    drop(tx);
    let written = writer
        .join()
        .map_err(|_| anyhow::anyhow!("the dataset writer thread panicked"))?;
    produced?;
    let (traj, gts) = written?;
    traj.finish()?;
    gts.finish()?;
    bar.finish();
    let seconds = start.elapsed().as_secs_f64();

    let sidecar_path = job.out.join(format!("dataset_{name}.json"));
    let sidecar = Sidecar {
        split: job.split,
        episodes: job.episodes,
        frames_per_episode: job.steps,
        seeds: [first, first + job.episodes as u64 - 1],
        map: MapInfo {
            source: &job.map_source,
            rows: h,
            cols: w,
            water_cells: loaded.map.water_count(),
        },
        trajectories: FileInfo {
            file: file_name(&traj_path),
            dtype: "uint8",
            shape: traj_shape,
            encoding: "channel 0: visited mask (0 or 255); channel 1: floor(255 * miopic value)",
        },
        ground_truths: FileInfo {
            file: file_name(&gt_path),
            dtype: "uint8",
            shape: gt_shape,
            encoding: "floor(255 * ground truth), land 0",
        },
        params,
        seconds,
        generator: format!("hetpatrol {}", env!("CARGO_PKG_VERSION")),
    };
    std::fs::write(&sidecar_path, serde_json::to_string_pretty(&sidecar)?)
        .with_context(|| format!("writing {}", sidecar_path.display()))?;
    Ok(Written {
        trajectories: traj_path,
        ground_truths: gt_path,
        sidecar: sidecar_path,
        seconds,
    })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
