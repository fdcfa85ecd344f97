//! `hetpatrol bench`: the simulator's speed, as a table.
//!
//! Rows: headless events per second on one thread for the default fleet (4 ASVs + 1 drone),
//! the ASV-only fleet and a large fleet (40 ASVs + 10 drones); a dynamic ground truth; and
//! the time to write a dataset (frames encoded and streamed to disk) with every core.
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;

use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{GridMap, LoadedMap, MapSource, NoiseKind};

use hetpatrol_fleet::simulate::run_episode;
use hetpatrol_learn::dataset::{DatasetJob, Split};

#[derive(Serialize)]
struct Row {
    case: String,
    events: u64,
    seconds: f64,
    events_per_second: f64,
}

fn time_fleet(
    case: &str,
    params: &FleetParams,
    loaded: &LoadedMap,
    episodes: usize,
) -> Result<Row> {
    let (mut fleet, _) = HeadlessBus::with_miopic(loaded.clone(), params, 10_000)?;
    let steps = 321;
    let t0 = Instant::now();
    for k in 0..episodes {
        run_episode(&mut fleet, 10_000 + k as u64, steps, |_, _| {})?;
    }
    let seconds = t0.elapsed().as_secs_f64();
    let events = (episodes * steps) as u64;
    Ok(Row {
        case: case.to_owned(),
        events,
        seconds,
        events_per_second: events as f64 / seconds,
    })
}

/// Spreads `n` starts over the water cells of `map`, deterministically.
pub fn spread(map: &GridMap, n: usize, offset: usize) -> Vec<[i32; 2]> {
    let w = map.water_cells();
    (0..n)
        .map(|k| {
            let c = w[(offset + k * w.len() / n.max(1)) % w.len()];
            [c.row, c.col]
        })
        .collect()
}

/// Runs the benchmark and prints the table (or JSON rows).
pub fn run(
    map: Option<&Path>,
    episodes: usize,
    dataset_episodes: usize,
    json: bool,
) -> Result<ExitCode> {
    let base = FleetParams::defaults()?;
    let loaded = MapSource {
        file: map.map(|p| p.display().to_string()).unwrap_or_default(),
        cell_size_m: base.world.cell_size_m,
    }
    .load()?;
    let (map, source) = (&loaded.map, loaded.description.clone());
    let mut rows = Vec::new();
    rows.push(time_fleet(
        "4 ASV + 1 drone, nonoise, one thread",
        &base,
        &loaded,
        episodes,
    )?);
    let mut square = base.clone();
    square.estimator.influence_drone_visited_map = true;
    square.drone.noise = NoiseKind::FishEye;
    rows.push(time_fleet(
        "4 ASV + 1 drone, fisheye + square, one thread",
        &square,
        &loaded,
        episodes,
    )?);
    rows.push(time_fleet(
        "4 ASV only, one thread",
        &base.clone().without_drones(),
        &loaded,
        episodes,
    )?);
    let mut dynamic = base.clone();
    dynamic.world.ground_truth.dynamic = true;
    rows.push(time_fleet(
        "4 ASV + 1 drone, dynamic truth, one thread",
        &dynamic,
        &loaded,
        (episodes / 4).max(1),
    )?);
    let mut large = base.clone();
    large.world.asv_starts = spread(map, 40, 0);
    large.world.drone_starts = spread(map, 10, 7);
    rows.push(time_fleet(
        "40 ASV + 10 drones, one thread",
        &large,
        &loaded,
        (episodes / 4).max(1),
    )?);
    if dataset_episodes > 0 {
        let dir = tempfile_dir()?;
        let job = DatasetJob {
            split: Split::Train,
            episodes: dataset_episodes,
            steps: 321,
            out: dir.clone(),
            map_source: source.clone(),
        };
        let w = hetpatrol_learn::dataset::write(&loaded, &base, &job, false)?;
        let events = (dataset_episodes * 321) as u64;
        rows.push(Row {
            case: format!(
                "dataset train, {dataset_episodes} episodes, {} threads, disk included",
                rayon::current_num_threads()
            ),
            events,
            seconds: w.seconds,
            events_per_second: events as f64 / w.seconds,
        });
        let _ = std::fs::remove_dir_all(&dir);
    }
    let mut out = std::io::stdout().lock();
    if json {
        for r in &rows {
            writeln!(out, "{}", serde_json::to_string(r)?)?;
        }
    } else {
        writeln!(
            out,
            "map: {source} ({}×{}, {} water cells)",
            map.rows(),
            map.cols(),
            map.water_count()
        )?;
        writeln!(
            out,
            "{:<62} {:>10} {:>9} {:>12}",
            "case", "events", "seconds", "events/s"
        )?;
        for r in &rows {
            writeln!(
                out,
                "{:<62} {:>10} {:>9.3} {:>12.0}",
                r.case, r.events, r.seconds, r.events_per_second
            )?;
        }
        if let Some(d) = rows.iter().find(|r| r.case.starts_with("dataset")) {
            let full = 3000.0 * 321.0 / d.events_per_second;
            writeln!(
                out,
                "projected full train split (3000 × 321 frames): {full:.0} s"
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("hetpatrol-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
