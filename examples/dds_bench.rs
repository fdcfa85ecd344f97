//! Benchmarks of the live fleet over DDS (figures, not tests).
//!
//! ```text
//! cargo run --release --example dds_bench [-- EVENTS_SMALL EVENTS_LARGE SAMPLES] [CASE…]
//! ```
//!
//! A `CASE` word (`miopic`, `vae`, `4+1`, `40+10`, `wall`) keeps only the cases whose label
//! holds every word given.
//!
//! Two tables, both in one process with one loopback-only participant per node, each case on
//! a domain of its own (150–160):
//!
//! 1. **Deterministic mode** (lockstep, as fast as the fleet answers): for the default fleet
//!    (4 ASVs + 1 drone) and a large one (40 + 10) on the embedded lake, with the miopic map
//!    and the shipped VAE-UNet (one pass, `symmetries: none`), events/s of the headless bus
//!    (one thread) and of the DDS fleet. The DDS rate is measured by a subscriber between the
//!    first and the last estimate it sees, so start-up and discovery are left out.
//! 2. **Wall time**: a free-running estimator with the shipped VAE-UNet (one pass); a probe
//!    publishes water samples at 20 Hz, each with a value of its own at a new cell, and times
//!    each from its publication to the first `/importance_estimate` that holds it (measured
//!    cells are kept, so the value shows exactly): p50 and p99.
//!
//! The VAE cases need the `vae` feature and the shipped models (run from the repository root).
//! Run it inside a private network namespace to be sure nothing leaves the machine:
//! `unshare -n sh -c 'ip link set lo up && target/release/examples/dds_bench'`.
use std::ops::ControlFlow;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use hetpatrol::launch::{run_in_process, LaunchPlan};
use hetpatrol_fleet::HeadlessBus;
use hetpatrol_grid::Cell;
use hetpatrol_msgs::geometry_msgs::Point;
use hetpatrol_msgs::hetpatrol_msgs::WaterSample;
use hetpatrol_msgs::std_msgs::Header;
use hetpatrol_msgs::topics;
use hetpatrol_shell::{convert, Discovery, Incoming, Inputs, NodeSetup, Shutdown};

/// The allocator of the `hetpatrol` command, so that the figures are the command's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// `n` water cells spread over the lake, as a params list.
fn spread(map: &hetpatrol_grid::GridMap, n: usize, offset: usize) -> String {
    let w = map.water_cells();
    let cells: Vec<String> = (0..n)
        .map(|k| {
            let c = w[(offset + k * w.len() / n.max(1)) % w.len()];
            format!("{}, {}", c.row, c.col)
        })
        .collect();
    format!("[{}]", cells.join(", "))
}

/// Arrival times of every estimate image a subscriber sees, until `shutdown`.
fn watch_estimates(d: Discovery, shutdown: &Shutdown, seen: &Mutex<Vec<Instant>>) -> Result<()> {
    let setup = NodeSetup::new(
        d,
        hetpatrol_params::ParamsFile::empty(),
        "/",
        "bench_watcher",
        shutdown.clone(),
    )?;
    let mut node = setup.node()?;
    let images = node.subscription(&topics::IMPORTANCE_ESTIMATE_IMAGE, None)?;
    let mut inputs = Inputs::new();
    inputs.add(&images, |_| ());
    inputs.run(shutdown, |item| {
        if let Incoming::Msg(()) = item {
            seen.lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(Instant::now());
        }
        ControlFlow::Continue(Duration::from_millis(50))
    })?;
    Ok(())
}

/// One deterministic case: headless and DDS events/s.
fn lockstep_case(name: &str, overrides: &[String], events: u64, domain: u16) -> Result<()> {
    let mut o: Vec<String> = overrides.to_vec();
    o.extend([
        "world_sim:seed:=10000".to_owned(),
        format!("world_sim:max_events:={events}"),
        "world_sim:real_time_factor:=0".to_owned(),
    ]);
    let plan = LaunchPlan::load(None, &o)?;
    let (mut bus, _) = HeadlessBus::new(plan.loaded.clone(), &plan.params, 10_000)?;
    // At least half a second of stepping, so the figure is not a cold-cache blip.
    let t0 = Instant::now();
    let mut n = 0u64;
    while n < events || t0.elapsed() < Duration::from_millis(500) {
        if n % events == 0 {
            bus.reset(10_000);
        }
        bus.step()?;
        n += 1;
    }
    let headless = n as f64 / t0.elapsed().as_secs_f64();
    let d = Discovery::localhost(domain);
    let watcher_stop = Shutdown::new();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let watcher = {
        let (sd, seen) = (watcher_stop.clone(), seen.clone());
        std::thread::spawn(move || watch_estimates(d, &sd, &seen))
    };
    std::thread::sleep(Duration::from_millis(300));
    let live = run_in_process(&plan, d, &Shutdown::new(), true)?;
    std::thread::sleep(Duration::from_millis(300));
    watcher_stop.request();
    let _ = watcher.join();
    let times = seen.lock().unwrap_or_else(|p| p.into_inner()).clone();
    let span = match (times.first(), times.last()) {
        (Some(a), Some(b)) => b.duration_since(*a).as_secs_f64(),
        _ => f64::NAN,
    };
    // One estimate per state; the first is the initial state's.
    let dds = live.world.world().events() as f64 / span;
    let mut gaps: Vec<f64> = times
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).as_secs_f64() * 1e3)
        .collect();
    gaps.sort_by(f64::total_cmp);
    println!(
        "| {name} | {}+{} | {} | {headless:.0} | {dds:.0} | {:.2} / {:.2} / {:.1} ms | {:.1} s |",
        plan.roster.asvs,
        plan.roster.drones,
        live.world.world().events(),
        percentile(&gaps, 0.5),
        percentile(&gaps, 0.99),
        gaps.last().copied().unwrap_or(f64::NAN),
        live.seconds
    );
    Ok(())
}

/// The wall-time case: sample → estimate latency with a free-running estimator.
fn wall_case(name: &str, estimator: &str, samples: usize, domain: u16) -> Result<()> {
    let plan = LaunchPlan::load(
        None,
        &[
            format!("estimator:estimator:={estimator}"),
            "estimator:symmetries:=none".to_owned(),
            "lockstep:=false".to_owned(),
            "use_sim_time:=false".to_owned(),
        ],
    )?;
    let d = Discovery::localhost(domain);
    let sd = Shutdown::new();
    let setup = NodeSetup::new(d, plan.file.clone(), "/", "estimator", sd.clone())?;
    let est = std::thread::spawn(move || hetpatrol_estimator::ros::run(&setup));
    let probe_sd = Shutdown::new();
    let mut node = NodeSetup::new(
        d,
        hetpatrol_params::ParamsFile::empty(),
        "/",
        "bench_probe",
        probe_sd.clone(),
    )?
    .node()?;
    let pub_ = node.publisher(&topics::WATER_SAMPLE, Some("asv_0"))?;
    let sub = node.subscription(&topics::IMPORTANCE_ESTIMATE, None)?;
    let map = plan.loaded.map.clone();
    let georef = plan.loaded.georef.clone();
    let water = map.water_cells();
    // Let discovery finish and the first estimate (of nothing) come.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) {
        if let Ok(Some(_)) = sub.inner().take() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut sent: Vec<(Cell, f32, Instant)> = Vec::new();
    let mut latency: Vec<f64> = Vec::new();
    let mut next_send = Instant::now();
    let mut k = 0usize;
    let deadline = Instant::now() + Duration::from_secs_f64(samples as f64 / 20.0 + 5.0);
    while (latency.len() < samples) && Instant::now() < deadline {
        if k < samples && Instant::now() >= next_send {
            let c = water[(k * 37) % water.len()];
            // A value no other sample has, exactly representable.
            let value = 0.25 + (k as f32) / 4096.0;
            let e = georef.cell_to_enu(c);
            let now = hetpatrol_shell::wall_stamp();
            pub_.publish(WaterSample {
                header: Header::map(convert::time_of(now)),
                agent_id: "asv_0".into(),
                position: Point {
                    x: e.x,
                    y: e.y,
                    z: 0.0,
                },
                latitude: f64::NAN,
                longitude: f64::NAN,
                value,
                sequence: k as u32,
            });
            sent.push((c, value, Instant::now()));
            k += 1;
            next_send += Duration::from_millis(50);
        }
        while let Ok(Some((m, _))) = sub.inner().take() {
            let at = Instant::now();
            sent.retain(|&(c, v, t)| {
                let i = map.index(c).unwrap_or(0);
                if m.data.get(i) == Some(&v) {
                    latency.push(at.duration_since(t).as_secs_f64() * 1e3);
                    false
                } else {
                    true
                }
            });
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    sd.request();
    est.join()
        .map_err(|_| anyhow::anyhow!("the estimator panicked"))?
        .context("the estimator")?;
    latency.sort_by(f64::total_cmp);
    println!(
        "| {name} | {} of {samples} | {:.1} ms | {:.1} ms | {:.1} ms |",
        latency.len(),
        percentile(&latency, 0.5),
        percentile(&latency, 0.99),
        latency.last().copied().unwrap_or(f64::NAN)
    );
    Ok(())
}

fn main() -> Result<()> {
    hetpatrol_shell::init_logging("warn");
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<usize> = raw.iter().filter_map(|a| a.parse().ok()).collect();
    let words: Vec<&str> = raw
        .iter()
        .filter(|a| a.parse::<usize>().is_err())
        .map(String::as_str)
        .collect();
    let wanted = |label: &str| words.iter().all(|w| label.contains(w));
    let small = args.first().copied().unwrap_or(2000) as u64;
    let large = args.get(1).copied().unwrap_or(300) as u64;
    let samples = args.get(2).copied().unwrap_or(200);
    let map = hetpatrol_grid::default_lake();
    let large_fleet = [
        format!("world_sim:asv_starts:={}", spread(map, 40, 0)),
        format!("world_sim:drone_starts:={}", spread(map, 10, 7)),
    ];
    let vae_available = cfg!(feature = "vae");
    println!("| deterministic case | fleet | events | headless events/s | DDS events/s | event p50 / p99 / max | wall incl. start |");
    println!("|---|---|---|---|---|---|---|");
    let mut domain = 150;
    for estimator in ["miopic", "vae"] {
        if estimator == "vae" && !vae_available {
            println!("| vae | — | built without the `vae` feature | | | |");
            continue;
        }
        let pick = [
            format!("estimator:estimator:={estimator}"),
            "estimator:symmetries:=none".to_owned(),
        ];
        // The VAE sets the pace (one imagine(10) per state): fewer events for the same time.
        let scale = if estimator == "vae" { 10 } else { 1 };
        if wanted(&format!("{estimator} 4+1")) {
            lockstep_case(estimator, &pick, (small / scale).max(20), domain)?;
        }
        if wanted(&format!("{estimator} 40+10")) {
            let o: Vec<String> = large_fleet.iter().chain(&pick).cloned().collect();
            lockstep_case(estimator, &o, (large / scale).max(20), domain + 1)?;
        }
        domain += 2;
    }
    println!();
    println!("| wall-time estimator | samples timed | sample → estimate p50 | p99 | max |");
    println!("|---|---|---|---|---|");
    if wanted("wall miopic") {
        wall_case("miopic", "miopic", samples, domain)?;
    }
    if vae_available && wanted("wall vae") {
        wall_case("vae, one pass", "vae", samples, domain + 1)?;
    }
    Ok(())
}
