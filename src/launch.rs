//! `hetpatrol launch`: the whole fleet as ROS 2 nodes over real DDS.
//!
//! Starts `world_sim`, the `estimator`, the `coordinator`, one `asv` per ASV (`/asv_k`) and
//! one `drone_camera` per drone (`/drone_k`), in this process (one thread and one DDS
//! participant per node) or, with `--processes`, one child process per node, plus the
//! `fleet_monitor` node that prints progress and collects what the end-of-run PNG and
//! metrics CSV show. The external vehicles of `world_sim` get their planner node too; the
//! world does not simulate them.
//!
//! Losing a node other than the world never stops the others: the launcher reports it, and
//! with `--respawn` starts it again (a vehicle's planner rejoins; the estimator and the
//! coordinator pick up the vehicles' latched history). The run ends with the world's end. A
//! world that dies is restarted too in wall time (`--wall-time --respawn`), for what is left
//! of the mission: its simulated vehicles start again from their start cells and count their
//! samples from 0, which the estimator recognises as a restart. In sim time the world is the
//! clock, and its death ends the run.
//!
//! Every participant is loopback-only unless `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` is set;
//! the domain is `--domain`, else `ROS_DOMAIN_ID`, else 0.
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use hetpatrol_coordinator::CoordinatorNode;
use hetpatrol_estimator::EstimatorNode;
use hetpatrol_fleet::FleetParams;
use hetpatrol_grid::LoadedMap;
use hetpatrol_monitor::MonitorNode;
use hetpatrol_params::ParamsFile;
use hetpatrol_protocol::{AgentKind, Roster};
use hetpatrol_shell::{Discovery, NodeSetup, Rejects, Shutdown};
use hetpatrol_world::WorldNode;

use hetpatrol_render::{render_png, Scene};

use crate::delivery::Summary;
use crate::lake::LakeHost;

/// A duration on the command line: seconds, or with a unit (`90s`, `30m`, `6h`).
pub fn parse_duration(s: &str) -> Result<f64, String> {
    let s = s.trim();
    let (num, unit) = match s.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => (&s[..i], &s[i..]),
        None => (s, "s"),
    };
    let factor = match unit {
        "s" => 1.0,
        "m" | "min" => 60.0,
        "h" => 3600.0,
        "d" => 86_400.0,
        _ => return Err(format!("unknown unit {unit:?} in {s:?} (use s, m, h or d)")),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a duration (e.g. 600, 90s, 30m, 6h)"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("{s:?} must be a positive duration"));
    }
    Ok(v * factor)
}

/// `hetpatrol launch`.
#[derive(Args, Debug, Clone)]
pub struct LaunchArgs {
    /// ROS 2 params file (default: the shipped params/fleet_default.yaml).
    pub params: Option<PathBuf>,
    /// One process per node instead of one thread per node.
    #[arg(long)]
    pub processes: bool,
    /// With --processes: start a node again when it dies (the world too, in wall time; the
    /// world's end still ends the run).
    #[arg(long)]
    pub respawn: bool,
    /// With --respawn: seconds to wait before starting a dead node again.
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS")]
    pub respawn_delay: f64,
    /// Sim time to run (seconds, or 90s, 30m, 6h): the run ends with the first event past it.
    #[arg(long, default_value = "6h", value_parser = parse_duration)]
    pub duration: f64,
    /// Stop after this many events instead (whichever comes first).
    #[arg(long)]
    pub events: Option<u64>,
    /// Real-time factor: sim seconds per wall second; 0 runs a lockstep fleet as fast as it
    /// answers.
    #[arg(long, default_value_t = 200.0)]
    pub rtf: f64,
    /// Wall time: no sim time, no lockstep, every node asynchronous in real time (what a
    /// fleet with real vehicles runs). --duration is then wall seconds.
    #[arg(long)]
    pub wall_time: bool,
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
    /// Serve the running fleet as a web page at this address (default 127.0.0.1:8080, on
    /// loopback): the estimate, the truth, the fleet with trails, the idleness maps and the
    /// metric curves, updated every second.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8080")]
    pub view: Option<std::net::SocketAddr>,
    /// Also record every topic to this MCAP file (CDR with ros2msg schemas, as
    /// `ros2 bag record -s mcap`).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// With --processes: run the world and every vehicle's node on a host of their own (a
    /// private network namespace; needs root), joined to this one, the shore (estimator,
    /// coordinator, monitor, recorder), by a radio link that --link can make faulty. At the
    /// end, the world's published samples and snapshots are checked against the
    /// estimator's, per vehicle.
    #[arg(long)]
    pub lake_host: bool,
    /// With --lake-host: what the link does, `[SECONDS:]SPEC`, repeatable; seconds count from
    /// the start. SPEC is comma-separated `loss=P`, `dup=P`, `reorder=P` (probabilities per
    /// datagram), `down`, `up` or `clear`, e.g. `--link loss=0.3 --link 20:down --link 50:up`.
    #[arg(long = "link", value_name = "[T:]SPEC", requires = "lake_host")]
    pub link: Vec<String>,
    /// With --lake-host: write the delivery account and the link's counters as JSON here.
    #[arg(long, value_name = "FILE.json", requires = "lake_host")]
    pub report: Option<PathBuf>,
    /// Enter this network namespace first (what --lake-host gives its children).
    #[arg(long, hide = true)]
    pub netns: Option<PathBuf>,
    /// Write the node's delivery summary here at its end (world_sim, estimator).
    #[arg(long, hide = true)]
    pub summary: Option<PathBuf>,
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
pub struct LaunchPlan {
    /// The params file with every override applied (what each node reads).
    pub file: ParamsFile,
    /// The same, typed and checked.
    pub params: FleetParams,
    /// The map.
    pub loaded: LoadedMap,
    /// The fleet.
    pub roster: Roster,
    /// Where the live view listens (`--view`), if anywhere.
    pub view: Option<std::net::SocketAddr>,
}

impl LaunchPlan {
    /// Reads `path` (or the shipped defaults) and applies `overrides`.
    ///
    /// # Errors
    /// Unreadable files, unknown names, values out of range, a map that does not load.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<LaunchPlan> {
        let (params, file) = FleetParams::load(path, overrides).context("fleet parameters")?;
        let loaded = params
            .world
            .map_source()
            .load()
            .context("loading the map")?;
        let roster = params.roster()?;
        // Refused here, before any node starts, rather than by world_sim once the others run.
        params
            .world
            .check_lockstep(file.lockstep("world_sim", "/"))
            .map_err(|e| anyhow!("world_sim: {e}"))?;
        Ok(LaunchPlan {
            file,
            params,
            loaded,
            roster,
            view: None,
        })
    }

    /// The plan of `hetpatrol launch` arguments: their params file, overrides, and the run's
    /// length, pace, seed and time mode as overrides of `world_sim` (so children read the
    /// same).
    ///
    /// # Errors
    /// As [`LaunchPlan::load`].
    pub fn of_args(a: &LaunchArgs) -> Result<LaunchPlan> {
        LaunchPlan::load(a.params.as_deref(), &a.run_overrides())
    }

    /// Every node as `(namespace, node name)`: the hubs (world, estimator, coordinator)
    /// first, then a planner for every vehicle.
    pub fn nodes(&self) -> Vec<(String, &'static str)> {
        let mut v = vec![
            ("/".to_owned(), "world_sim"),
            ("/".to_owned(), "estimator"),
            ("/".to_owned(), "coordinator"),
        ];
        for a in self.roster.agents() {
            v.push((
                a.namespace(),
                match a.kind {
                    AgentKind::Asv => "asv",
                    AgentKind::Drone => "drone_camera",
                },
            ));
        }
        v
    }
}

impl LaunchArgs {
    /// The overrides every node of this launch gets: the user's, then the run's.
    pub fn run_overrides(&self) -> Vec<String> {
        let mut o = self.overrides.clone();
        if let Some(e) = &self.estimator {
            o.push(format!("estimator:estimator:={e}"));
        }
        if let Some(s) = self.seed {
            o.push(format!("world_sim:seed:={s}"));
        }
        if self.wall_time {
            o.push("use_sim_time:=false".to_owned());
            o.push("lockstep:=false".to_owned());
        } else {
            o.push(format!("world_sim:real_time_factor:={}", self.rtf));
        }
        o.push(format!("world_sim:duration_s:={}", self.duration));
        if let Some(e) = self.events {
            o.push(format!("world_sim:max_events:={e}"));
        }
        o
    }
}

/// What an in-process run returns: each hub's final state.
pub struct LiveRun {
    /// The world as it ended.
    pub world: WorldNode,
    /// The estimator as it ended.
    pub estimator: EstimatorNode,
    /// The coordinator as it ended.
    pub coordinator: CoordinatorNode,
    /// What the monitor saw.
    pub monitor: MonitorNode,
    /// Messages refused by any node.
    pub rejects: Rejects,
    /// Wall time from the first node's start to the world's end.
    pub seconds: f64,
}

/// A node's thread, and what it ends with.
pub type NodeThread<T> = JoinHandle<Result<T, hetpatrol_shell::Error>>;

/// A node's thread's result.
pub enum Finished {
    /// The world.
    World(Box<WorldNode>),
    /// The estimator.
    Estimator(Box<EstimatorNode>),
    /// The coordinator.
    Coordinator(Box<CoordinatorNode>),
    /// A planner.
    Vehicle,
}

/// Runs node `setup.name` on a thread of its own.
///
/// # Errors
/// When the thread cannot be started.
pub fn spawn_node(setup: NodeSetup) -> Result<NodeThread<Finished>> {
    let what = format!("{} {}", setup.namespace, setup.name);
    std::thread::Builder::new()
        .name(what.clone())
        .spawn(move || {
            let r = run_node(&setup);
            if let Err(e) = &r {
                tracing::error!("{} {}: {e}", setup.namespace, setup.name);
            }
            r
        })
        .with_context(|| format!("starting {what}"))
}

/// [`spawn_node`] for a hub (world, estimator, coordinator): returns once its participant
/// exists, so that it gets one of the low participant slots every participant announces
/// itself to (see [`NodeSetup::node`]).
///
/// # Errors
/// When the thread cannot be started.
pub fn spawn_hub(mut setup: NodeSetup) -> Result<NodeThread<Finished>> {
    let (tx, rx) = std::sync::mpsc::channel();
    setup.ready = Some(tx);
    let h = spawn_node(setup)?;
    let _ = rx.recv_timeout(Duration::from_secs(10));
    Ok(h)
}

/// Runs one node on this thread.
///
/// # Errors
/// The node's failure.
pub fn run_node(setup: &NodeSetup) -> Result<Finished, hetpatrol_shell::Error> {
    match setup.name.as_str() {
        "world_sim" => hetpatrol_world::ros::run(setup).map(|w| Finished::World(Box::new(w))),
        "estimator" => {
            hetpatrol_estimator::ros::run(setup).map(|e| Finished::Estimator(Box::new(e)))
        }
        "coordinator" => {
            hetpatrol_coordinator::ros::run(setup).map(|c| Finished::Coordinator(Box::new(c)))
        }
        "asv" => hetpatrol_asv::ros::run(setup).map(|_| Finished::Vehicle),
        "drone_camera" => hetpatrol_drone::ros::run(setup).map(|()| Finished::Vehicle),
        other => Err(hetpatrol_shell::Error::Args(format!("no node {other:?}"))),
    }
}

/// Starts the monitor node on a thread; it shares what it saw through the returned handle.
///
/// # Errors
/// When the node cannot be set up.
pub fn spawn_monitor(
    plan: &LaunchPlan,
    discovery: Discovery,
    shutdown: &Shutdown,
    quiet: bool,
) -> Result<(Arc<Mutex<MonitorNode>>, NodeThread<()>)> {
    let seen = Arc::new(Mutex::new(MonitorNode::default()));
    let setup = NodeSetup::new(
        discovery,
        plan.file.clone(),
        "/",
        "fleet_monitor",
        shutdown.clone(),
    )?;
    let s = seen.clone();
    let h = std::thread::Builder::new()
        .name("/ fleet_monitor".into())
        .spawn(move || hetpatrol_monitor::ros::run(&setup, &s, quiet))?;
    Ok((seen, h))
}

/// Waits (up to `limit`) until the monitor has the metrics of the world's last state.
pub(crate) fn await_final_metrics(
    seen: &Mutex<MonitorNode>,
    stamp: hetpatrol_protocol::Stamp,
    limit: Duration,
) {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        let done = match seen.lock() {
            Ok(m) => m.last().is_some_and(|l| l.stamp >= stamp),
            Err(p) => p.into_inner().last().is_some_and(|l| l.stamp >= stamp),
        };
        if done {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs the whole fleet in this process, one thread and one participant per node, until the
/// world's end (or `shutdown`); returns every hub's final state. A node other than the world
/// that fails is reported and the rest go on.
///
/// # Errors
/// The world's failure, or a fleet stopped before its end.
pub fn run_in_process(
    plan: &LaunchPlan,
    discovery: Discovery,
    shutdown: &Shutdown,
    quiet: bool,
) -> Result<LiveRun> {
    match run_until_end_or_stop(plan, discovery, shutdown, quiet)? {
        (live, true) => Ok(live),
        (_, false) => bail!("the fleet stopped before its end (shutdown requested)"),
    }
}

/// [`run_in_process`], but a fleet stopped by `shutdown` before its end still returns what
/// it did, with `false`: an interrupted launch writes its products all the same.
fn run_until_end_or_stop(
    plan: &LaunchPlan,
    discovery: Discovery,
    shutdown: &Shutdown,
    quiet: bool,
) -> Result<(LiveRun, bool)> {
    let rejects = Rejects::default();
    let start = Instant::now();
    let (seen, monitor) = spawn_monitor(plan, discovery, shutdown, quiet)?;
    let view = plan
        .view
        .map(|addr| crate::view::Viewer::start(addr, plan, seen.clone(), shutdown.clone()))
        .transpose()?;
    let mut handles = Vec::new();
    for (ns, name) in plan.nodes() {
        let mut setup = NodeSetup::new(discovery, plan.file.clone(), &ns, name, shutdown.clone())?;
        setup.rejects = rejects.clone();
        // Hubs get the low participant slots every participant announces itself to.
        let h = if ns == "/" {
            spawn_hub(setup)?
        } else {
            spawn_node(setup)?
        };
        handles.push((format!("{ns} {name}"), h));
    }
    // The world is the first; its end is the fleet's.
    let mut handles = handles.into_iter();
    let (_, world_handle) = handles.next().ok_or_else(|| anyhow!("no world node"))?;
    let mut handles: Vec<_> = handles.collect();
    // A node that stops before the world ends the launch at once: nothing restarts a thread,
    // and a lockstep world would wait for it until interrupted.
    while !world_handle.is_finished() {
        if !shutdown.requested() {
            if let Some(k) = handles.iter().position(|(_, h)| h.is_finished()) {
                shutdown.request();
                let (what, h) = handles.swap_remove(k);
                return Err(match h.join() {
                    Ok(Err(e)) => anyhow!(e).context(format!("{what} stopped before the end")),
                    Ok(Ok(_)) => anyhow!("{what} stopped before the end"),
                    Err(_) => anyhow!("{what} panicked"),
                });
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let world = world_handle.join();
    let world = match world {
        Ok(Ok(Finished::World(w))) => Some(w),
        Ok(Ok(_)) => None,
        Ok(Err(e)) => {
            shutdown.request();
            return Err(anyhow!(e).context("world_sim"));
        }
        Err(_) => {
            shutdown.request();
            bail!("world_sim panicked");
        }
    };
    if let Some(w) = &world {
        await_final_metrics(&seen, w.stamp(), Duration::from_secs(5));
    }
    shutdown.request();
    let (mut estimator, mut coordinator) = (None, None);
    for (what, h) in handles {
        match h.join() {
            Ok(Ok(Finished::Estimator(e))) => estimator = Some(e),
            Ok(Ok(Finished::Coordinator(c))) => coordinator = Some(c),
            Ok(Ok(_)) => {}
            Ok(Err(e)) => tracing::warn!("{what} had stopped: {e}"),
            Err(_) => tracing::warn!("{what} panicked"),
        }
    }
    match monitor.join() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::warn!("the monitor stopped: {e}"),
        Err(_) => tracing::warn!("the monitor panicked"),
    }
    if let Some(v) = view {
        v.join();
    }
    let seconds = start.elapsed().as_secs_f64();
    let monitor = std::mem::take(&mut *seen.lock().unwrap_or_else(|p| p.into_inner()));
    match (world, estimator, coordinator) {
        (Some(world), Some(estimator), Some(coordinator)) => {
            let complete = world.done();
            let live = LiveRun {
                world: *world,
                estimator: *estimator,
                coordinator: *coordinator,
                monitor,
                rejects,
                seconds,
            };
            Ok((live, complete))
        }
        _ => bail!("a hub (world, estimator or coordinator) stopped before the end"),
    }
}

/// The discovery of the environment (`ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`), with
/// the domain a `--domain` gives instead.
///
/// # Errors
/// A bad environment, a domain id out of range.
pub fn discovery(domain: Option<u16>) -> Result<Discovery> {
    let mut d = Discovery::from_env()?;
    if let Some(id) = domain {
        if id > hetpatrol_shell::MAX_DOMAIN_ID {
            bail!("--domain {id} is not in 0..=232");
        }
        d.domain_id = id;
    }
    Ok(d)
}

/// Ends the process's node loops when standard input closes: a child of `--processes` stops
/// cleanly (its participant says goodbye) when the launcher drops its pipe.
fn stop_on_stdin_close(shutdown: Shutdown) {
    std::thread::spawn(move || {
        let mut sink = [0u8; 64];
        let mut stdin = std::io::stdin();
        while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
        shutdown.request();
    });
}

/// `hetpatrol launch`.
///
/// # Errors
/// Bad parameters, the world failing, or outputs that cannot be written.
pub fn run(a: LaunchArgs) -> Result<ExitCode> {
    // Before any thread or socket, so that everything of this node is on its host.
    if let Some(ns) = &a.netns {
        hetpatrol_radio::enter(ns).context("--netns")?;
    }
    if a.rtf.is_nan() || a.rtf < 0.0 {
        bail!("--rtf must be >= 0");
    }
    if !(a.respawn_delay.is_finite() && a.respawn_delay >= 0.0) {
        bail!("--respawn-delay must be a number of seconds >= 0");
    }
    hetpatrol_shell::quiet_dds_logs();
    let mut plan = LaunchPlan::of_args(&a)?;
    plan.view = a.view;
    let disco = discovery(a.domain)?;
    let shutdown = Shutdown::on_ctrl_c();
    if let Some(name) = &a.node {
        stop_on_stdin_close(shutdown.clone());
        let setup = NodeSetup::new(disco, plan.file.clone(), &a.ns, name, shutdown)?;
        let finished =
            run_node(&setup).map_err(|e| anyhow!(e).context(format!("node {} {name}", a.ns)))?;
        if let Some(p) = &a.summary {
            match &finished {
                Finished::World(w) => Summary::of_world(w).write(p)?,
                Finished::Estimator(e) => Summary::of_estimator(e, &setup.rejects).write(p)?,
                _ => {}
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    tracing::info!(
        "launching {} ASVs + {} drones ({}) on domain {} ({:?} discovery), {} s of {} time{}",
        plan.roster.asvs,
        plan.roster.drones,
        if a.processes {
            "one process per node"
        } else {
            "one thread per node"
        },
        disco.domain_id,
        disco.range,
        a.duration,
        if a.wall_time { "wall" } else { "sim" },
        if a.wall_time {
            String::new()
        } else {
            format!(" at rtf {}", a.rtf)
        }
    );
    let lake = if a.lake_host {
        Some(LakeHost::start(&a, &plan, disco)?)
    } else {
        None
    };
    let recorder = a
        .record
        .as_deref()
        .map(|p| crate::record::Recorder::start(&plan.file, disco, p))
        .transpose()?;
    let t0 = Instant::now();
    let fleet = if a.processes {
        run_processes(&a, &plan, disco, &shutdown, lake.as_ref())
            .map(|(seen, complete)| (None, seen, complete))
    } else {
        run_until_end_or_stop(&plan, disco, &shutdown, a.quiet)
            .map(|(live, complete)| (Some((live.world, live.estimator)), live.monitor, complete))
    };
    let wall = t0.elapsed().as_secs_f64();
    // The recording is written whatever became of the fleet: it is what shows why.
    if let Some(r) = recorder {
        r.finish()?;
    }
    let (exact, seen, complete): (Option<(WorldNode, EstimatorNode)>, MonitorNode, bool) = fleet?;
    if let Some(l) = lake {
        l.finish(&a, &plan, &seen)?;
    }
    write_outputs(
        &plan,
        (
            &format!("live (DDS) · seed {}", plan.params.world.seed),
            &a.png,
            &a.csv,
        ),
        exact.as_ref().map(|(_, e)| e),
        exact.as_ref().map(|(w, _)| w),
        &seen,
        wall,
    )?;
    if !complete {
        // What the fleet did is written; the run itself did not reach its end.
        bail!("interrupted before the end: the CSV and the PNG hold what the fleet did until then");
    }
    Ok(ExitCode::SUCCESS)
}

/// One supervised child.
struct ChildNode {
    what: String,
    ns: String,
    name: &'static str,
    child: Option<Child>,
    restarts: u32,
    next_start: Option<Instant>,
}

fn start_child(
    a: &LaunchArgs,
    exe: &Path,
    ns: &str,
    name: &str,
    lake: Option<&LakeHost>,
    duration: f64,
) -> Result<Child> {
    let mut cmd = Command::new(exe);
    cmd.arg("launch");
    if let Some(p) = &a.params {
        cmd.arg(p);
    }
    cmd.args(["--node", name, "--ns", ns, "--duration"])
        .arg(duration.to_string())
        .arg("--rtf")
        .arg(a.rtf.to_string());
    if a.wall_time {
        cmd.arg("--wall-time");
    }
    if let Some(e) = a.events {
        cmd.arg("--events").arg(e.to_string());
    }
    if let Some(s) = a.seed {
        cmd.arg("--seed").arg(s.to_string());
    }
    if let Some(d) = a.domain {
        cmd.arg("--domain").arg(d.to_string());
    }
    if let Some(e) = &a.estimator {
        cmd.arg("--estimator").arg(e);
    }
    for o in &a.overrides {
        cmd.arg("-p").arg(o);
    }
    if let Some(l) = lake {
        if LakeHost::is_on_lake(name) {
            cmd.arg("--netns").arg(l.host.path());
        }
        if let Some(p) = l.summary_of(name) {
            cmd.arg("--summary").arg(p);
        }
    }
    cmd.stdin(Stdio::piped());
    cmd.spawn().with_context(|| format!("starting {ns} {name}"))
}

/// Runs one child process per node (the monitor in this process) until the world's child
/// ends; supervises the others: a node that dies is reported and, with `--respawn`, started
/// again after `--respawn-delay`. Returns what the monitor saw, and whether the world ran to
/// its end (`false`: interrupted).
fn run_processes(
    a: &LaunchArgs,
    plan: &LaunchPlan,
    disco: Discovery,
    shutdown: &Shutdown,
    lake: Option<&LakeHost>,
) -> Result<(MonitorNode, bool)> {
    let exe = std::env::current_exe().context("finding the hetpatrol executable")?;
    let (seen, monitor) = spawn_monitor(plan, disco, shutdown, a.quiet)?;
    let _view = plan
        .view
        .map(|addr| crate::view::Viewer::start(addr, plan, seen.clone(), shutdown.clone()))
        .transpose()?;
    let mut children: Vec<ChildNode> = Vec::new();
    for (ns, name) in plan.nodes() {
        let child = start_child(a, &exe, &ns, name, lake, a.duration)?;
        println!("node {ns} {name} pid {}", child.id());
        children.push(ChildNode {
            what: format!("{ns} {name}"),
            ns: ns.clone(),
            name,
            child: Some(child),
            restarts: 0,
            next_start: None,
        });
        if ns == "/" {
            // Let each hub take a low participant slot (see `NodeSetup::node`).
            std::thread::sleep(Duration::from_millis(300));
        }
    }
    // A world that dies is started again only in wall time: in sim time it is the clock,
    // and a clock that starts over would take every node's time back.
    let world_restarts = a.respawn && a.wall_time;
    let started = Instant::now();
    // How the world's child ended: Ok(true) at its end, Ok(false) interrupted here.
    let mut world_ok = None;
    while world_ok.is_none() {
        if shutdown.requested() {
            world_ok = Some(Ok(false));
            break;
        }
        for c in &mut children {
            if let Some(ch) = &mut c.child {
                match ch.try_wait() {
                    Ok(Some(status)) => {
                        c.child = None;
                        if c.name == "world_sim" && (status.success() || !world_restarts) {
                            world_ok = Some(if status.success() {
                                Ok(true)
                            } else {
                                Err(anyhow!("world_sim exited with {status}"))
                            });
                        } else {
                            tracing::warn!(
                                "{} stopped ({status}); the rest of the fleet goes on",
                                c.what
                            );
                            if a.respawn {
                                c.next_start =
                                    Some(Instant::now() + Duration::from_secs_f64(a.respawn_delay));
                            }
                        }
                    }
                    Ok(None) => {}
                    Err(e) => tracing::warn!("waiting for {}: {e}", c.what),
                }
            } else if c.next_start.is_some_and(|t| Instant::now() >= t) {
                c.next_start = None;
                // A restarted world runs what is left of the mission (wall time only).
                let left = if c.name == "world_sim" {
                    (a.duration - started.elapsed().as_secs_f64()).max(1.0)
                } else {
                    a.duration
                };
                match start_child(a, &exe, &c.ns, c.name, lake, left) {
                    Ok(ch) => {
                        c.restarts += 1;
                        println!(
                            "node {} {} pid {} (restart {})",
                            c.ns,
                            c.name,
                            ch.id(),
                            c.restarts
                        );
                        c.child = Some(ch);
                    }
                    Err(e) => tracing::warn!("restarting {}: {e:#}", c.what),
                }
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    if let Some(Ok(true)) = &world_ok {
        // The world's last stamp is the monitor's last metrics' (allow it to arrive).
        let last = seen
            .lock()
            .map(|m| m.last().map(|l| l.stamp))
            .unwrap_or(None);
        if let Some(s) = last {
            await_final_metrics(&seen, s, Duration::from_secs(2));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    // Closing their stdin ends the children cleanly; kill what lingers.
    for c in &mut children {
        if let Some(ch) = &mut c.child {
            drop(ch.stdin.take());
        }
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    for c in &mut children {
        if let Some(ch) = &mut c.child {
            while Instant::now() < deadline && matches!(ch.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = ch.kill();
            let _ = ch.wait();
        }
    }
    shutdown.request();
    let _ = monitor.join();
    let seen = std::mem::take(&mut *seen.lock().unwrap_or_else(|p| p.into_inner()));
    world_ok
        .unwrap_or(Ok(true))
        .map(|complete| (seen, complete))
}

/// Writes the end-of-run PNG and the metrics CSV of a live run (or a replay), titled by the
/// label: the truth from
/// the world when it ran here, else the monitor's; the estimator's own observations when it
/// ran here, else the cells under the monitor's trails.
///
/// # Errors
/// Files that cannot be written.
pub fn write_outputs(
    plan: &LaunchPlan,
    (label, png, csv): (&str, &Path, &Path),
    estimator: Option<&EstimatorNode>,
    world: Option<&WorldNode>,
    seen: &MonitorNode,
    wall: f64,
) -> Result<()> {
    std::fs::write(csv, hetpatrol_monitor::csv(&seen.metrics))
        .with_context(|| format!("writing {}", csv.display()))?;
    render_state(plan, label, estimator, world, seen, png)?;
    let last = seen.last();
    let events = last.map_or(0, |m| m.event_index);
    let sim_time = last.map_or(0.0, |m| m.sim_time_s);
    println!(
        "{events} events, sim time {sim_time:.1} s in {wall:.1} s wall ({:.0} events/s); wrote {} and {}",
        events as f64 / wall.max(1e-9),
        png.display(),
        csv.display()
    );
    Ok(())
}

/// Renders what `seen` (and, when they ran in this process, the world and the estimator)
/// holds to the PNG `png`, titled by `label`.
///
/// # Errors
/// A file that cannot be written.
pub fn render_state(
    plan: &LaunchPlan,
    label: &str,
    estimator: Option<&EstimatorNode>,
    world: Option<&WorldNode>,
    seen: &MonitorNode,
    png: &Path,
) -> Result<()> {
    let map = &plan.loaded.map;
    let n = map.rows() * map.cols();
    let zeros = vec![0.0f32; n];
    let ones: Vec<f32> = map
        .water_mask()
        .iter()
        .map(|&w| f32::from(u8::from(w)))
        .collect();
    let asv_trails = seen.trails.of_kind(AgentKind::Asv);
    let drone_trails = seen.trails.of_kind(AgentKind::Drone);
    // In one process the estimator's own inputs are at hand; across processes the monitor
    // only has the trails, which give the cells the vehicles stood on.
    let mut visited = hetpatrol_grid::VisitedMask::new(map, None);
    if estimator.is_none() {
        for t in &asv_trails {
            for &c in t.iter().skip(1) {
                visited.mark_sample(map, c);
            }
        }
        for t in &drone_trails {
            for &c in t.iter().skip(1) {
                visited.mark_snapshot(map, c);
            }
        }
    }
    let truth = match world {
        Some(w) => w.truth(),
        None => seen.truth.as_deref().unwrap_or(&zeros),
    };
    let (miopic, visited) = match estimator {
        Some(e) => (
            Some(e.observations().miopic()),
            e.observations().visited().as_slice(),
        ),
        None => (None, visited.as_slice()),
    };
    let last = seen.last();
    let events = last.map_or(0, |m| m.event_index);
    let sim_time = last.map_or(0.0, |m| m.sim_time_s);
    let scene = Scene {
        map,
        title: format!(
            "{label} · {events} events · t = {sim_time:.0} s · {} · coverage {:.1}% · estimate RMSE {:.4}",
            plan.params.model_name(),
            100.0 * last.map_or(0.0, |m| m.coverage),
            last.map_or(f64::NAN, |m| m.estimate_rmse),
        ),
        truth,
        asv_trails: &asv_trails,
        drone_trails: &drone_trails,
        asv_idleness: seen.asv_idleness.as_deref().unwrap_or(&ones),
        total_idleness: seen.total_idleness.as_deref().unwrap_or(&ones),
        miopic,
        visited,
        camera_side: plan.params.world.influence_side,
        estimate: seen.estimate.as_deref(),
    };
    render_png(&scene, png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_take_units() {
        assert_eq!(parse_duration("600"), Ok(600.0));
        assert_eq!(parse_duration("90s"), Ok(90.0));
        assert_eq!(parse_duration("30m"), Ok(1800.0));
        assert_eq!(parse_duration("6h"), Ok(21_600.0));
        assert_eq!(parse_duration("1.5h"), Ok(5400.0));
        for bad in ["", "h", "-1", "0", "5 fortnights", "nan"] {
            assert!(parse_duration(bad).is_err(), "{bad}");
        }
    }
}
