//! `hetpatrol launch`: the whole fleet as ROS 2 nodes over real DDS.
//!
//! Starts `world_sim`, one `asv` per ASV (`/asv_k`), one `drone_camera` per drone
//! (`/drone_k`), the `estimator` and the `coordinator` — in this process (one thread and one
//! DDS participant per node) or, with `--processes`, one child process per node — plus a
//! monitor node that prints progress (sim time, events, coverage, estimate error against the
//! ground truth) and collects what the end-of-run PNG and metrics CSV show.
//!
//! Every participant is loopback-only unless `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` is set;
//! the domain is `--domain`, else `ROS_DOMAIN_ID`, else 0. The run is lockstep (the world
//! waits for every command and for the coordinator's metrics of each state), so for the same
//! seed it reproduces `hetpatrol simulate`/`render` event for event, whatever the DDS latency.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_coordinator::ros::Coordinator;
use hetpatrol_estimator::Observations;
use hetpatrol_grid::{Cell, GridMap};
use hetpatrol_msgs::hetpatrol_msgs::{
    FleetMetrics, WorldEvent, FLEET_METRICS_TOPIC, WORLD_EVENT_TOPIC,
};
use hetpatrol_msgs::std_msgs::{
    Float32MultiArray, ASV_IDLENESS_TOPIC, GROUND_TRUTH_TOPIC, IMPORTANCE_ESTIMATE_TOPIC,
    TOTAL_IDLENESS_TOPIC,
};
use hetpatrol_msgs::topics::{asv_id, drone_id};
use hetpatrol_params::ParamsFile;
use hetpatrol_shell::{convert, qos, Discovery, NodeSetup, Rejects, Shutdown};
use hetpatrol_world::ros::{WorldConfig, WorldRun};

use crate::config::FleetParams;
use crate::render::{render_png, Scene};

/// `hetpatrol launch`.
#[derive(Args, Debug, Clone)]
pub struct LaunchArgs {
    /// ROS 2 params file (default: the shipped params/fleet_default.yaml).
    pub params: Option<PathBuf>,
    /// One process per node instead of one thread per node.
    #[arg(long)]
    pub processes: bool,
    /// Stop after the first event at or past this sim time (s; one second per ASV cell).
    #[arg(long, default_value_t = 600.0)]
    pub duration: f64,
    /// Stop after this many events instead (whichever comes first).
    #[arg(long)]
    pub events: Option<u64>,
    /// Real-time factor: sim seconds per wall second; 0 runs as fast as the fleet answers.
    #[arg(long, default_value_t = 10.0)]
    pub rtf: f64,
    /// Fleet seed (`world_sim` `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Parameter override `node:name:=value` (or `name:=value` for every node); repeatable.
    #[arg(short = 'p', long = "param", value_name = "NODE:NAME:=VALUE")]
    pub overrides: Vec<String>,
    /// The estimator node's estimator (`-p estimator:estimator:=NAME`): auto (default): the
    /// shipped VAE-UNet for this fleet, else miopic; knn is the fallback without libtorch;
    /// also miopic, gp, vae (the shipped model, an error if missing) or a .safetensors path.
    #[arg(long, value_name = "NAME")]
    pub estimator: Option<String>,
    /// DDS domain id (default: ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    pub domain: Option<u16>,
    /// PNG written at the end.
    #[arg(long, default_value = "hetpatrol_live.png")]
    pub png: PathBuf,
    /// CSV of the fleet metrics over time, written at the end.
    #[arg(long, default_value = "hetpatrol_live.csv")]
    pub csv: PathBuf,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Run only this node (what `--processes` starts): world_sim, asv, drone_camera,
    /// estimator or coordinator.
    #[arg(long, hide = true)]
    pub node: Option<String>,
    /// Namespace of `--node`.
    #[arg(long, hide = true, default_value = "/")]
    pub ns: String,
}

/// What the fleet's parameters say before any node starts.
#[derive(Clone, Debug)]
pub struct FleetPlan {
    /// The params file with every override applied (what each node reads).
    pub file: ParamsFile,
    /// The same, typed and checked.
    pub params: FleetParams,
    /// The map.
    pub map: Arc<GridMap>,
}

impl FleetPlan {
    /// Reads `path` (or the shipped defaults), applies `overrides` and the seed.
    ///
    /// # Errors
    /// Unreadable files, unknown names, values out of range.
    pub fn load(path: Option<&Path>, overrides: &[String], seed: Option<u64>) -> Result<FleetPlan> {
        let mut file = crate::config::params_file(path, overrides)?;
        if let Some(s) = seed {
            file.set_override("world_sim", &format!("seed:={s}"))?;
        }
        let params = FleetParams::from_file(&file).context("fleet parameters")?;
        if params.asv.planner != "random" || params.drone.planner != "random" {
            bail!("only the `random` planners run live so far");
        }
        let map = convert::load_map(&params.world.map_file, params.world.cell_size_m)?;
        Ok(FleetPlan { file, params, map })
    }

    /// Number of ASVs and drones.
    pub fn fleet_size(&self) -> (usize, usize) {
        (
            self.params.world.asv_starts.len(),
            self.params.world.drone_starts.len(),
        )
    }

    /// Every node of the fleet as `(namespace, node name)`: the hubs (world, estimator,
    /// coordinator) first, then the vehicles, which talk only to hubs.
    pub fn nodes(&self) -> Vec<(String, &'static str)> {
        let (a, d) = self.fleet_size();
        let mut v = vec![
            ("/".to_owned(), "world_sim"),
            ("/".to_owned(), "estimator"),
            ("/".to_owned(), "coordinator"),
        ];
        v.extend((0..a).map(|k| (format!("/{}", asv_id(k)), "asv")));
        v.extend((0..d).map(|k| (format!("/{}", drone_id(k)), "drone_camera")));
        v
    }
}

/// What an in-process run returns: each core's final state.
pub struct LiveRun {
    /// The world's event log and final state.
    pub world: WorldRun,
    /// The estimator's observations (their miopic map is the published estimate with
    /// `estimator: miopic`).
    pub observations: Observations,
    /// The coordinator (idleness maps, metrics history).
    pub coordinator: Coordinator,
    /// Messages refused by any node.
    pub rejects: Rejects,
    /// Wall time from the first node's start to the world's end.
    pub seconds: f64,
}

enum Done {
    World(Box<WorldRun>),
    Estimator(Observations),
    Coordinator(Box<Coordinator>),
    Vehicle,
}

fn spawn_node(
    setup: NodeSetup,
    cfg: WorldConfig,
) -> Result<JoinHandle<Result<Done, hetpatrol_shell::Error>>> {
    let name = setup.name.clone();
    let ns = setup.namespace.clone();
    std::thread::Builder::new()
        .name(format!("{ns}/{name}"))
        .spawn(move || {
            let r = match setup.name.as_str() {
                "world_sim" => {
                    hetpatrol_world::ros::run(&setup, &cfg).map(|w| Done::World(Box::new(w)))
                }
                "estimator" => hetpatrol_estimator::ros::run(&setup).map(Done::Estimator),
                "coordinator" => {
                    hetpatrol_coordinator::ros::run(&setup).map(|c| Done::Coordinator(Box::new(c)))
                }
                "asv" => hetpatrol_asv::ros::run(&setup).map(|()| Done::Vehicle),
                "drone_camera" => hetpatrol_drone::ros::run(&setup).map(|()| Done::Vehicle),
                other => Err(hetpatrol_shell::Error::Args(format!("no node {other:?}"))),
            };
            if r.is_err() {
                setup.shutdown.request();
            }
            r
        })
        .with_context(|| format!("starting {ns}/{name}"))
}

/// Runs the whole fleet in this process, one thread and one participant per node, until the
/// world's end (or `shutdown`); returns every core's final state.
///
/// # Errors
/// Any node's failure (the others are stopped).
pub fn run_in_process(
    plan: &FleetPlan,
    discovery: Discovery,
    cfg: &WorldConfig,
    shutdown: &Shutdown,
) -> Result<LiveRun> {
    let rejects = Rejects::default();
    let start = Instant::now();
    let mut handles = Vec::new();
    for (ns, name) in plan.nodes() {
        let mut setup = NodeSetup::new(discovery, plan.file.clone(), &ns, name, shutdown.clone())?;
        setup.rejects = rejects.clone();
        // Hubs get the low participant slots every participant announces itself to.
        let hub = ns == "/";
        let (tx, rx) = std::sync::mpsc::channel();
        if hub {
            setup.ready = Some(tx);
        }
        handles.push((format!("{ns} {name}"), spawn_node(setup, cfg.clone())?));
        if hub {
            let _ = rx.recv_timeout(Duration::from_secs(10));
        }
    }
    let (mut world, mut observations, mut coordinator) = (None, None, None);
    let mut first_error = None;
    for (what, h) in handles {
        match h.join() {
            Ok(Ok(Done::World(w))) => world = Some(*w),
            Ok(Ok(Done::Estimator(o))) => observations = Some(o),
            Ok(Ok(Done::Coordinator(c))) => coordinator = Some(*c),
            Ok(Ok(Done::Vehicle)) => {}
            Ok(Err(e)) => {
                shutdown.request();
                first_error.get_or_insert(anyhow!(e).context(what));
            }
            Err(_) => {
                shutdown.request();
                first_error.get_or_insert(anyhow!("{what} panicked"));
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    let seconds = start.elapsed().as_secs_f64();
    match (world, observations, coordinator) {
        (Some(world), Some(observations), Some(coordinator)) => Ok(LiveRun {
            world,
            observations,
            coordinator,
            rejects,
            seconds,
        }),
        _ => bail!("the fleet stopped before its end (shutdown requested)"),
    }
}

/// What the monitor node saw: progress, metrics over time, the latest maps, trails.
#[derive(Default)]
pub struct Seen {
    /// Every metrics message, in arrival order.
    pub metrics: Vec<FleetMetrics>,
    /// The latest estimate.
    pub estimate: Option<Vec<f32>>,
    /// The latest ASV idleness.
    pub asv_idleness: Option<Vec<f32>>,
    /// The latest total idleness.
    pub total_idleness: Option<Vec<f32>>,
    /// The latest ground truth.
    pub truth: Option<Vec<f32>>,
    /// ASV trails from the world's states.
    pub asv_trails: Vec<Vec<Cell>>,
    /// Drone photo cells from the world's states.
    pub drone_trails: Vec<Vec<Cell>>,
    /// Whether the world said it is done.
    pub done: bool,
}

enum MonitorInput {
    Metrics(FleetMetrics),
    Grid(u8, Float32MultiArray),
    Event(WorldEvent),
    Tick,
}

/// Runs a monitor node until the world's last state and its metrics (or `shutdown`),
/// printing a progress line about once a second unless `quiet`.
///
/// # Errors
/// DDS setup failures.
pub fn monitor(
    plan: &FleetPlan,
    discovery: Discovery,
    shutdown: &Shutdown,
    quiet: bool,
    seen: &Mutex<Seen>,
) -> Result<()> {
    let setup = NodeSetup::new(
        discovery,
        plan.file.clone(),
        "/",
        "launch_monitor",
        shutdown.clone(),
    )?;
    let mut node = setup.node()?;
    let metrics = node.subscription::<FleetMetrics>(FLEET_METRICS_TOPIC, qos::event())?;
    let est = node.subscription::<Float32MultiArray>(IMPORTANCE_ESTIMATE_TOPIC, qos::map())?;
    let ia = node.subscription::<Float32MultiArray>(ASV_IDLENESS_TOPIC, qos::map())?;
    let it = node.subscription::<Float32MultiArray>(TOTAL_IDLENESS_TOPIC, qos::map())?;
    let gt = node.subscription::<Float32MultiArray>(GROUND_TRUTH_TOPIC, qos::map())?;
    let ev = node.subscription::<WorldEvent>(WORLD_EVENT_TOPIC, qos::map())?;
    fn grid(
        s: &hetpatrol_shell::ros2_client::Subscription<Float32MultiArray>,
        k: u8,
    ) -> LocalBoxStream<'_, MonitorInput> {
        s.async_stream()
            .filter_map(move |r| async move { r.ok().map(|(m, _)| MonitorInput::Grid(k, m)) })
            .boxed_local()
    }
    let streams: Vec<LocalBoxStream<'_, MonitorInput>> = vec![
        metrics
            .async_stream()
            .filter_map(|r| async move { r.ok().map(|(m, _)| MonitorInput::Metrics(m)) })
            .boxed_local(),
        ev.async_stream()
            .filter_map(|r| async move { r.ok().map(|(m, _)| MonitorInput::Event(m)) })
            .boxed_local(),
        grid(&est, 0),
        grid(&ia, 1),
        grid(&it, 2),
        grid(&gt, 3),
        smol::Timer::interval(Duration::from_millis(100))
            .map(|_| MonitorInput::Tick)
            .boxed_local(),
    ];
    let mut inputs = select_all(streams);
    let map = plan.map.clone();
    let mut last_print = Instant::now();
    let mut last_event_count = 0u64;
    let mut final_stamp = None;
    smol::block_on(async {
        while let Some(input) = inputs.next().await {
            let mut s = match seen.lock() {
                Ok(s) => s,
                Err(p) => p.into_inner(),
            };
            match input {
                MonitorInput::Tick => {
                    if shutdown.requested() {
                        break;
                    }
                }
                MonitorInput::Metrics(m) => {
                    let stop = final_stamp == Some(m.header.stamp);
                    if !quiet && (last_print.elapsed() >= Duration::from_secs(1) || stop) {
                        last_print = Instant::now();
                        let err = if m.estimate_rmse.is_nan() {
                            String::new()
                        } else {
                            format!("  estimate RMSE {:.4}", m.estimate_rmse)
                        };
                        println!(
                            "t = {:7.1} s  events {:5}  coverage {:5.1}%  total idleness {:.3}{err}",
                            m.sim_time,
                            last_event_count,
                            100.0 * m.coverage,
                            m.mean_total_idleness
                        );
                    }
                    s.metrics.push(m);
                    if stop {
                        break;
                    }
                }
                MonitorInput::Grid(k, g) => {
                    if let Ok(f) = convert::field_from_array(&map, &g) {
                        match k {
                            0 => s.estimate = Some(f),
                            1 => s.asv_idleness = Some(f),
                            2 => s.total_idleness = Some(f),
                            _ => s.truth = Some(f),
                        }
                    }
                }
                MonitorInput::Event(e) => {
                    last_event_count = e.event_count;
                    if s.asv_trails.len() != e.asvs() {
                        s.asv_trails = (0..e.asvs())
                            .map(|k| vec![Cell::new(e.asv_rows[k], e.asv_cols[k])])
                            .collect();
                        s.drone_trails = (0..e.drones())
                            .map(|k| vec![Cell::new(e.drone_rows[k], e.drone_cols[k])])
                            .collect();
                    }
                    if e.asv_moved && e.check().is_ok() {
                        let mut i = 0;
                        for k in 0..e.asvs() {
                            for _ in 0..e.asv_samples[k] {
                                let c = Cell::new(e.sample_rows[i], e.sample_cols[i]);
                                s.asv_trails[k].push(c);
                                i += 1;
                            }
                        }
                    }
                    for k in 0..e.drones().min(s.drone_trails.len()) {
                        if e.drone_captured[k] {
                            s.drone_trails[k].push(Cell::new(e.drone_rows[k], e.drone_cols[k]));
                        }
                    }
                    if e.done {
                        s.done = true;
                        final_stamp = Some(e.header.stamp);
                        if s.metrics
                            .last()
                            .is_some_and(|m| m.header.stamp == e.header.stamp)
                        {
                            break;
                        }
                    }
                }
            }
        }
    });
    Ok(())
}

/// Writes the metrics CSV.
///
/// # Errors
/// When the file cannot be written.
pub fn write_csv(path: &Path, metrics: &[FleetMetrics]) -> Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    writeln!(
        f,
        "event_index,sim_time,coverage,mean_asv_idleness,mean_total_idleness,weighted_idleness,estimate_mse,estimate_rmse,estimate_w_rmse"
    )?;
    for m in metrics {
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{}",
            m.event_index,
            m.sim_time,
            m.coverage,
            m.mean_asv_idleness,
            m.mean_total_idleness,
            m.weighted_idleness,
            m.estimate_mse,
            m.estimate_rmse,
            m.estimate_w_rmse
        )?;
    }
    f.flush()?;
    Ok(())
}

fn world_config(a: &LaunchArgs) -> WorldConfig {
    WorldConfig {
        max_sim_time: Some(a.duration),
        max_events: a.events,
        rtf: a.rtf,
        ..WorldConfig::default()
    }
}

fn discovery(a: &LaunchArgs) -> Result<Discovery> {
    let mut d = Discovery::from_env()?;
    if let Some(id) = a.domain {
        if id > hetpatrol_shell::MAX_DOMAIN_ID {
            bail!("--domain {id} is not in 0..=232");
        }
        d.domain_id = id;
    }
    Ok(d)
}

/// `hetpatrol launch`.
///
/// # Errors
/// Bad parameters, a node that fails, or outputs that cannot be written.
pub fn run(mut a: LaunchArgs) -> Result<ExitCode> {
    if let Some(e) = a.estimator.take() {
        // An override like any other: `--processes` passes it on to the children as `-p`.
        a.overrides.push(format!("estimator:estimator:={e}"));
    }
    if a.duration.is_nan() || a.duration <= 0.0 || a.rtf.is_nan() || a.rtf < 0.0 {
        bail!("--duration must be > 0 and --rtf >= 0");
    }
    hetpatrol_shell::quiet_dds_logs();
    let plan = FleetPlan::load(a.params.as_deref(), &a.overrides, a.seed)?;
    let disco = discovery(&a)?;
    let shutdown = Shutdown::on_ctrl_c();
    if let Some(name) = &a.node {
        let setup = NodeSetup::new(disco, plan.file.clone(), &a.ns, name, shutdown)?;
        let h = spawn_node(setup, world_config(&a))?;
        return match h.join() {
            Ok(Ok(_)) => Ok(ExitCode::SUCCESS),
            Ok(Err(e)) => Err(anyhow!(e).context(format!("node {name}"))),
            Err(_) => bail!("node {name} panicked"),
        };
    }
    let (n_asv, n_drone) = plan.fleet_size();
    tracing::info!(
        "launching {n_asv} ASVs + {n_drone} drones ({}) on domain {} ({:?} discovery), {} s of sim time at rtf {}",
        if a.processes { "one process per node" } else { "one thread per node" },
        disco.domain_id,
        disco.range,
        a.duration,
        a.rtf
    );
    let seen = Arc::new(Mutex::new(Seen::default()));
    let mon = {
        let (plan, seen, sd, quiet) = (plan.clone(), seen.clone(), shutdown.clone(), a.quiet);
        std::thread::spawn(move || monitor(&plan, disco, &sd, quiet, &seen))
    };
    let t0 = Instant::now();
    let exact = if a.processes {
        run_processes(&a, &plan, &shutdown)?;
        None
    } else {
        Some(run_in_process(&plan, disco, &world_config(&a), &shutdown)?)
    };
    let wall = t0.elapsed().as_secs_f64();
    // The monitor ends with the last metrics; give it a moment, then stop it.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !mon.is_finished() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    if !mon.is_finished() {
        shutdown.request();
    }
    match mon.join() {
        Ok(r) => r?,
        Err(_) => bail!("the monitor panicked"),
    }
    let seen = match Arc::try_unwrap(seen) {
        Ok(m) => m.into_inner().unwrap_or_else(|p| p.into_inner()),
        Err(_) => bail!("monitor state still shared"),
    };
    write_outputs(&a, &plan, exact.as_ref(), &seen, wall)?;
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(
    a: &LaunchArgs,
    plan: &FleetPlan,
    exact: Option<&LiveRun>,
    seen: &Seen,
    wall: f64,
) -> Result<()> {
    let map = &plan.map;
    let n = map.rows() * map.cols();
    let zeros = vec![0.0f32; n];
    let ones: Vec<f32> = map
        .water_mask()
        .iter()
        .map(|&w| f32::from(u8::from(w)))
        .collect();
    let (metrics, events, sim_time) = match exact {
        Some(r) => (
            r.coordinator.history.as_slice(),
            r.world.events.len(),
            r.world.world.time(),
        ),
        None => (
            seen.metrics.as_slice(),
            seen.metrics.len().saturating_sub(1),
            seen.metrics.last().map_or(0.0, |m| m.sim_time),
        ),
    };
    write_csv(&a.csv, metrics)?;
    let mut asv_trails = seen.asv_trails.clone();
    let mut drone_trails = seen.drone_trails.clone();
    let visited_from_trails;
    type Fields<'a> = (
        &'a [f32],
        Option<&'a [f32]>,
        &'a [f32],
        &'a [f32],
        &'a [bool],
    );
    let (truth, miopic, ia, it, visited): Fields<'_> = match exact {
        Some(r) => {
            let w = &r.world;
            asv_trails = trails_from_events(&w.events);
            drone_trails = drone_trails_from_events(&w.events, &plan.params);
            (
                w.world.truth().values(),
                Some(r.observations.miopic()),
                r.coordinator.idleness().asv(),
                r.coordinator.idleness().total(),
                r.observations.visited().as_slice(),
            )
        }
        None => {
            let mut mask = hetpatrol_grid::VisitedMask::new(map, None);
            for t in &asv_trails {
                for &c in t.iter().skip(1) {
                    mask.mark_sample(map, c);
                }
            }
            for t in &drone_trails {
                for &c in t.iter().skip(1) {
                    mask.mark_snapshot(map, c);
                }
            }
            visited_from_trails = mask;
            (
                seen.truth.as_deref().unwrap_or(&zeros),
                None,
                seen.asv_idleness.as_deref().unwrap_or(&ones),
                seen.total_idleness.as_deref().unwrap_or(&ones),
                visited_from_trails.as_slice(),
            )
        }
    };
    let last = metrics.last();
    let scene = Scene {
        map,
        title: format!(
            "live (DDS) · seed {} · {events} events · t = {sim_time:.1} · noise {} · coverage {:.1}% · estimate RMSE {:.4}",
            plan.params.world.seed,
            plan.params.drone.noise,
            100.0 * last.map_or(0.0, |m| m.coverage),
            last.map_or(f32::NAN, |m| m.estimate_rmse),
        ),
        truth,
        asv_trails: &asv_trails,
        drone_trails: &drone_trails,
        asv_idleness: ia,
        total_idleness: it,
        miopic,
        visited,
        camera_side: plan.params.world.influence_side,
        estimate: seen.estimate.as_deref(),
    };
    render_png(&scene, &a.png)?;
    if let Some(r) = exact {
        if r.rejects.total() > 0 {
            tracing::warn!("refused messages: {:?}", r.rejects.counts());
        }
    }
    println!(
        "{events} events, sim time {sim_time:.1} s in {wall:.1} s wall ({:.0} events/s); wrote {} and {}",
        events as f64 / wall.max(1e-9),
        a.png.display(),
        a.csv.display()
    );
    Ok(())
}

/// ASV trails (start cell, then every sampled cell) from the world's event log.
pub fn trails_from_events(events: &[hetpatrol_world::ros::EventRecord]) -> Vec<Vec<Cell>> {
    let Some(first) = events.first() else {
        return Vec::new();
    };
    let mut trails: Vec<Vec<Cell>> = first.asv_starts.iter().map(|&c| vec![c]).collect();
    for e in events.iter().filter(|e| e.asv_moved) {
        for (t, s) in trails.iter_mut().zip(&e.samples) {
            t.extend(s.iter().map(|s| s.cell));
        }
    }
    trails
}

/// Drone trails (start, then every photo cell) from the world's event log.
pub fn drone_trails_from_events(
    events: &[hetpatrol_world::ros::EventRecord],
    params: &FleetParams,
) -> Vec<Vec<Cell>> {
    let mut trails: Vec<Vec<Cell>> = params
        .world
        .drone_starts
        .iter()
        .map(|c| vec![Cell::new(c[0], c[1])])
        .collect();
    for e in events {
        for (k, &cap) in e.captured.iter().enumerate() {
            if cap {
                if let Some(t) = trails.get_mut(k) {
                    t.push(e.drones[k]);
                }
            }
        }
    }
    trails
}

fn run_processes(a: &LaunchArgs, plan: &FleetPlan, shutdown: &Shutdown) -> Result<()> {
    let exe = std::env::current_exe().context("finding the hetpatrol executable")?;
    let mut children: Vec<(String, Child)> = Vec::new();
    for (ns, name) in plan.nodes() {
        let mut cmd = Command::new(&exe);
        cmd.arg("launch");
        if let Some(p) = &a.params {
            cmd.arg(p);
        }
        cmd.args(["--node", name, "--ns", &ns, "--duration"])
            .arg(a.duration.to_string())
            .arg("--rtf")
            .arg(a.rtf.to_string());
        if let Some(e) = a.events {
            cmd.arg("--events").arg(e.to_string());
        }
        if let Some(s) = a.seed {
            cmd.arg("--seed").arg(s.to_string());
        }
        if let Some(d) = a.domain {
            cmd.arg("--domain").arg(d.to_string());
        }
        for o in &a.overrides {
            cmd.arg("-p").arg(o);
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("starting {ns} {name}"))?;
        children.push((format!("{ns} {name}"), child));
        if ns == "/" {
            // Let each hub take a low participant slot (see `NodeSetup::node`).
            std::thread::sleep(Duration::from_millis(300));
        }
    }
    let mut failed = Vec::new();
    loop {
        let mut running = 0;
        for (what, c) in &mut children {
            match c.try_wait() {
                Ok(Some(status)) if !status.success() => {
                    if !failed.contains(what) {
                        failed.push(what.clone());
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => running += 1,
                Err(e) => bail!("waiting for {what}: {e}"),
            }
        }
        if running == 0 {
            break;
        }
        if !failed.is_empty() || shutdown.requested() {
            for (_, c) in &mut children {
                let _ = c.kill();
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    if !failed.is_empty() {
        bail!("nodes failed: {}", failed.join(", "));
    }
    Ok(())
}
