//! Benchmarks of the live fleet over DDS against the headless bus (figures, not tests).
//!
//! ```text
//! cargo run --release --example dds_bench [-- EVENTS_SMALL EVENTS_LARGE]
//! ```
//!
//! For the default fleet (4 ASVs + 1 drone) and a large one (40 ASVs + 10 drones), each on
//! the embedded lake, in one process with one loopback-only participant per node, lockstep
//! as fast as the fleet answers (rtf 0), it prints:
//!
//! * headless events/s (the same cores on the in-process bus, one thread, at least 0.5 s);
//! * DDS events/s, measured between the first and the last estimate (startup and discovery
//!   excluded);
//! * the estimate publish rate seen by a subscriber (one estimate per world state);
//! * end-to-end latency from a water sample's arrival at a subscriber to the arrival of the
//!   first estimate that includes it (same stamp), p50 and p99, over every ASV event.
//!
//! Each fleet runs with the miopic, KNN and VAE estimators (`vae`: the shipped model for the
//! fleet under `models/`, so run it from the repository root), each case on a domain of its
//! own (150–155). Run it inside a private network namespace to be sure nothing leaves the
//! machine:
//! `unshare -n sh -c 'ip link set lo up && target/release/examples/dds_bench'`.
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Result;
use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol::fleet::Fleet;
use hetpatrol::launch::{run_in_process, FleetPlan};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::hetpatrol_msgs::WaterSample;
use hetpatrol_msgs::sensor_msgs::Image;
use hetpatrol_shell::{qos, Discovery, NodeSetup, Shutdown};
use hetpatrol_world::ros::WorldConfig;

#[derive(Default)]
struct Arrivals {
    first_sample: BTreeMap<Time, Instant>,
    estimate: BTreeMap<Time, Instant>,
}

fn observer(plan: &FleetPlan, d: Discovery, sd: &Shutdown, seen: &Mutex<Arrivals>) -> Result<()> {
    let setup = NodeSetup::new(d, plan.file.clone(), "/", "bench_observer", sd.clone())?;
    let mut node = setup.node()?;
    let (n_asv, _) = plan.fleet_size();
    let mut subs = Vec::new();
    for k in 0..n_asv {
        subs.push(node.subscription::<WaterSample>(
            &format!("/asv_{k}/water_sample"),
            qos::sensor_best_effort(),
        )?);
    }
    let est = node.subscription::<Image>("/importance_estimate/image", qos::map())?;
    enum In {
        Sample(Time),
        Estimate(Time),
        Tick,
    }
    let mut streams: Vec<LocalBoxStream<'_, In>> = subs
        .iter()
        .map(|s| {
            s.async_stream()
                .filter_map(|r| async move { r.ok().map(|(m, _)| In::Sample(m.header.stamp)) })
                .boxed_local()
        })
        .collect();
    streams.push(
        est.async_stream()
            .filter_map(|r| async move { r.ok().map(|(m, _)| In::Estimate(m.header.stamp)) })
            .boxed_local(),
    );
    streams.push(
        smol::Timer::interval(Duration::from_millis(50))
            .map(|_| In::Tick)
            .boxed_local(),
    );
    let mut inputs = select_all(streams);
    smol::block_on(async {
        while let Some(i) = inputs.next().await {
            let now = Instant::now();
            let mut s = seen.lock().unwrap_or_else(|p| p.into_inner());
            match i {
                In::Sample(t) => {
                    s.first_sample.entry(t).or_insert(now);
                }
                In::Estimate(t) => {
                    s.estimate.entry(t).or_insert(now);
                }
                In::Tick => {
                    if sd.requested() {
                        break;
                    }
                }
            }
        }
    });
    Ok(())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn spread(map: &hetpatrol_grid::GridMap, n: usize, offset: usize) -> String {
    let w = map.water_cells();
    let cells: Vec<String> = (0..n)
        .map(|k| {
            let c = w[(offset + k * w.len() / n.max(1)) % w.len()];
            format!("[{}, {}]", c.row, c.col)
        })
        .collect();
    format!("[{}]", cells.join(", "))
}

fn case(name: &str, overrides: Vec<String>, events: u64, domain: u16) -> Result<()> {
    let plan = FleetPlan::load(None, &overrides, Some(10_000))?;
    // Headless.
    let (mut fleet, _) = Fleet::new(plan.map.clone(), &plan.params, 10_000)?;
    // At least half a second of stepping, so the figure is not a cold-cache blip.
    let t0 = Instant::now();
    let mut n = 0u64;
    while n < events || t0.elapsed() < Duration::from_millis(500) {
        fleet.step()?;
        n += 1;
    }
    let headless = n as f64 / t0.elapsed().as_secs_f64();
    // DDS.
    let d = Discovery::localhost(domain);
    let sd = Shutdown::new();
    let seen = Arc::new(Mutex::new(Arrivals::default()));
    let obs = {
        let (plan, sd, seen) = (plan.clone(), sd.clone(), seen.clone());
        std::thread::spawn(move || observer(&plan, d, &sd, &seen))
    };
    std::thread::sleep(Duration::from_millis(300));
    let cfg = WorldConfig {
        max_events: Some(events),
        ..WorldConfig::default()
    };
    let t0 = Instant::now();
    let live = run_in_process(&plan, d, &cfg, &Shutdown::new())?;
    let total = t0.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(300));
    sd.request();
    let _ = obs.join();
    let s = seen.lock().unwrap_or_else(|p| p.into_inner());
    let times: Vec<Instant> = s.estimate.values().copied().collect();
    let (first, last) = (times.iter().min(), times.iter().max());
    let span = match (first, last) {
        (Some(a), Some(b)) => b.duration_since(*a).as_secs_f64(),
        _ => f64::NAN,
    };
    let rate = (times.len().saturating_sub(1)) as f64 / span;
    let mut lat: Vec<f64> = s
        .first_sample
        .iter()
        .filter_map(|(t, a)| {
            s.estimate
                .get(t)
                .map(|e| e.duration_since(*a).as_secs_f64() * 1e3)
        })
        .collect();
    lat.sort_by(f64::total_cmp);
    let (n_asv, n_drone) = plan.fleet_size();
    println!(
        "{name:<15} {n_asv:>3}+{n_drone:<3} events {:>5}  headless {:>9.0} ev/s  DDS {:>7.1} ev/s (wall incl. start {:.1} s)  estimates {:>7.1} /s ({} seen)  sample→estimate p50 {:.2} ms p99 {:.2} ms ({} events)",
        live.world.events.len(),
        headless,
        rate,
        total,
        rate,
        times.len(),
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        lat.len()
    );
    Ok(())
}

fn main() -> Result<()> {
    hetpatrol_shell::init_logging("warn");
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let small = args.first().copied().unwrap_or(500);
    let large = args.get(1).copied().unwrap_or(200);
    let map = hetpatrol_grid::default_lake();
    let large_fleet = [
        format!("world_sim:asv_starts:={}", spread(map, 40, 0)),
        format!("world_sim:drone_starts:={}", spread(map, 10, 7)),
    ];
    // The estimator decides the latency: miopic is the bare transport, `vae` the shipped
    // VAE-UNet (imagine(10) per state), knn the libtorch-free fallback.
    let mut domain = 150;
    for estimator in ["miopic", "knn", "vae"] {
        let pick = format!("estimator:estimator:={estimator}");
        case(
            &format!("default/{estimator}"),
            vec![pick.clone()],
            small,
            domain,
        )?;
        let mut overrides = large_fleet.to_vec();
        overrides.push(pick);
        case(&format!("large/{estimator}"), overrides, large, domain + 1)?;
        domain += 2;
    }
    Ok(())
}
