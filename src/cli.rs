//! The command line: argument definitions and the glue from arguments to the library.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::LoadedMap;
use hetpatrol_protocol::AgentKind;

use hetpatrol_fleet::simulate::{SimulateJob, Summary};
use hetpatrol_fleet::ScenarioArgs;
use hetpatrol_learn::dataset::{DatasetJob, Split};
use hetpatrol_render::{render_png, Scene};

/// Water-quality monitoring by a heterogeneous fleet of ASVs and drones.
#[derive(Parser, Debug)]
#[command(name = "hetpatrol", version, about, long_about = None)]
pub struct Cli {
    /// Log filter (tracing syntax), e.g. `info`, `hetpatrol=debug`.
    #[arg(long, global = true, default_value = "info")]
    pub log: String,
    /// Worker threads (0 = every core).
    #[arg(long, global = true, default_value_t = 0)]
    pub threads: usize,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run headless episodes of the whole fleet and report coverage, idleness and speed.
    Simulate(SimulateArgs),
    /// Write an estimator dataset (NPY frames and ground truths) for one split.
    Dataset(DatasetArgs),
    /// Run one episode and render its final state to a PNG.
    Render(RenderArgs),
    /// Measure the simulator's speed and print a table.
    Bench(BenchArgs),
    /// Compare planner pairs in closed loop (the estimate guiding the fleet) on test episodes.
    Patrol(crate::patrol::PatrolArgs),
    /// Run the whole fleet as ROS 2 nodes over DDS (loopback-only unless
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET), then write a PNG and a metrics CSV.
    Launch(crate::launch::LaunchArgs),
    /// Record every topic of a fleet running elsewhere to an MCAP file, until Ctrl-C.
    Record(crate::record::RecordArgs),
    /// Play a recorded mission (MCAP) to a fresh estimator and coordinator over DDS, then
    /// write a PNG and a metrics CSV (and an MCAP of the replay with --out).
    Replay(crate::replay::ReplayArgs),
    /// Train a VAE-UNet estimator (feature `vae`).
    #[cfg(feature = "vae")]
    Train(hetpatrol_learn::train::TrainArgs),
    /// Evaluate estimators with the thesis's tests (feature `vae`).
    #[cfg(feature = "vae")]
    Evaluate(hetpatrol_learn::evaluate::EvaluateArgs),
    /// Train the learned ASV planner (`asv:planner: ddqn`) on the headless fleet (feature
    /// `vae`).
    #[cfg(feature = "vae")]
    TrainPlanner(hetpatrol_learn::planner::TrainPlannerArgs),
}

/// `hetpatrol simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    fleet: ScenarioArgs,
    /// Episodes.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Events per episode.
    #[arg(long, default_value_t = 321)]
    steps: usize,
    /// Seed of the first episode (episode k uses seed + k); 10000 is the test split.
    #[arg(long, default_value_t = 10_000)]
    seed: u64,
    /// Also render the first episode's final state to this PNG.
    #[arg(long)]
    render: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// `hetpatrol dataset`.
#[derive(Args, Debug)]
pub struct DatasetArgs {
    #[command(flatten)]
    fleet: ScenarioArgs,
    /// Split: train (seeds 0..), validation (20000..), test (10000..).
    #[arg(long = "set", value_enum)]
    split: Split,
    /// Episodes (default: 3000 train, 100 validation, 50 test).
    #[arg(long)]
    episodes: Option<usize>,
    /// Frames per episode.
    #[arg(long, default_value_t = 321)]
    steps: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// `hetpatrol render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    fleet: ScenarioArgs,
    /// Episode seed.
    #[arg(long, default_value_t = 10_000)]
    seed: u64,
    /// Events before the render.
    #[arg(long, default_value_t = 321)]
    steps: usize,
    /// Output PNG.
    #[arg(long, default_value = "hetpatrol.png")]
    out: PathBuf,
}

/// `hetpatrol bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Map to measure on (default: the embedded lake).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Params file for the fleet (default: the shipped params/fleet_default.yaml).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Episodes per measurement.
    #[arg(long, default_value_t = 40)]
    episodes: usize,
    /// Also time writing a dataset of this many episodes to a temporary folder.
    #[arg(long, default_value_t = 200)]
    dataset_episodes: usize,
    /// Print JSON rows instead of a table.
    #[arg(long)]
    json: bool,
}

/// Parses the process arguments.
pub fn parse() -> Cli {
    Cli::parse()
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode> {
    // The nodes `launch` starts log to /rosout as well as stderr.
    hetpatrol_shell::init_logging(&cli.log);
    if cli.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(cli.threads)
            .build_global()
            .context("starting the worker pool")?;
    }
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Dataset(a) => dataset(a),
        Command::Render(a) => render(a),
        Command::Bench(a) => {
            crate::bench::run(a.map.as_deref(), a.episodes, a.dataset_episodes, a.json)
        }
        Command::Launch(a) => crate::launch::run(a),
        Command::Record(a) => crate::record::run(a),
        Command::Replay(a) => crate::replay::run(a),
        Command::Patrol(a) => crate::patrol::run(a).map(|()| ExitCode::SUCCESS),
        #[cfg(feature = "vae")]
        Command::Train(a) => hetpatrol_learn::train::run(a).map(|()| ExitCode::SUCCESS),
        #[cfg(feature = "vae")]
        Command::Evaluate(a) => hetpatrol_learn::evaluate::run(a),
        #[cfg(feature = "vae")]
        Command::TrainPlanner(a) => hetpatrol_learn::planner::run(a).map(|_| ExitCode::SUCCESS),
    }
}

fn note_starts(notes: &[String]) {
    for n in notes {
        tracing::warn!("{n}");
    }
}

fn simulate(a: SimulateArgs) -> Result<ExitCode> {
    if a.episodes == 0 || a.steps == 0 {
        bail!("--episodes and --steps must be at least 1");
    }
    let params = a.fleet.params()?;
    let loaded = a.fleet.map(&params)?;
    let (bus, notes) = HeadlessBus::new(loaded.clone(), &params, a.seed)?;
    note_starts(&notes);
    let map = &loaded.map;
    tracing::info!(
        "simulating {} episodes × {} events on {} ({}×{}, {} water cells), estimator {}",
        a.episodes,
        a.steps,
        loaded.description,
        map.rows(),
        map.cols(),
        map.water_count(),
        bus.estimator().estimator_name()
    );
    let job = SimulateJob {
        episodes: a.episodes,
        steps: a.steps,
        seed: a.seed,
    };
    let t0 = Instant::now();
    let stats = hetpatrol_fleet::simulate::run(&loaded, &params, &job)?;
    let summary = Summary::new(
        &stats,
        a.steps,
        a.seed,
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
    );
    if let Some(path) = &a.render {
        render_episode(&loaded, &params, a.seed, a.steps, path)?;
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&mut out, &summary)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(out: &mut impl Write, s: &Summary) -> Result<()> {
    let at = |t: usize| s.coverage_mean_by_step.get(t).copied().unwrap_or(f64::NAN);
    writeln!(
        out,
        "episodes                     {} × {} events (seeds {}..)",
        s.episodes, s.steps, s.seed
    )?;
    writeln!(
        out,
        "events/s (one thread)        {:.0}",
        s.events_per_second
    )?;
    writeln!(
        out,
        "events/s (wall, {} threads)   {:.0}",
        s.threads, s.wall_events_per_second
    )?;
    writeln!(
        out,
        "ASV events                   {:.1}%",
        100.0 * s.asv_event_fraction
    )?;
    let last = s.steps.saturating_sub(1);
    let mut shown: Vec<usize> = [50, 100, 150, 200, 320]
        .into_iter()
        .filter(|&t| t < last)
        .collect();
    shown.push(last);
    for t in shown {
        {
            writeln!(out, "coverage at step {t:<4}        {:.3}", at(t))?;
        }
    }
    match s.coverage90_step_mean {
        Some(m) => writeln!(
            out,
            "first step with 90% coverage {m:.1} ({} of {} episodes)",
            s.coverage90_episodes, s.episodes
        )?,
        None => writeln!(out, "first step with 90% coverage not reached")?,
    }
    writeln!(out, "ground truth mean            {:.3}", s.gt_mean)?;
    writeln!(
        out,
        "ground truth > 0.5           {:.3}",
        s.gt_fraction_above_half
    )?;
    writeln!(
        out,
        "ASV idleness (final)         {:.3}",
        s.asv_idleness_mean_final
    )?;
    writeln!(
        out,
        "total idleness (final)       {:.3}",
        s.total_idleness_mean_final
    )?;
    writeln!(
        out,
        "weighted idleness (final)    {:.4}",
        s.weighted_idleness_final
    )?;
    writeln!(out, "ASV reward / move            {:.3}", s.asv_reward_mean)?;
    writeln!(
        out,
        "drone reward / photo         {:.3}",
        s.drone_reward_mean
    )?;
    Ok(())
}

fn dataset(a: DatasetArgs) -> Result<ExitCode> {
    let params = a.fleet.params()?;
    let loaded = a.fleet.map(&params)?;
    let episodes = a.episodes.unwrap_or(a.split.default_episodes());
    if episodes == 0 || a.steps == 0 {
        bail!("--episodes and --steps must be at least 1");
    }
    let (_, notes) = HeadlessBus::with_miopic(loaded.clone(), &params, 0)?;
    note_starts(&notes);
    let job = DatasetJob {
        split: a.split,
        episodes,
        steps: a.steps,
        out: a.out,
        map_source: loaded.description.clone(),
    };
    let w = hetpatrol_learn::dataset::write(&loaded, &params, &job, !a.quiet)?;
    tracing::info!(
        "wrote {} and {} in {:.1} s",
        w.trajectories.display(),
        w.ground_truths.display(),
        w.seconds
    );
    Ok(ExitCode::SUCCESS)
}

fn render(a: RenderArgs) -> Result<ExitCode> {
    let params = a.fleet.params()?;
    let loaded = a.fleet.map(&params)?;
    render_episode(&loaded, &params, a.seed, a.steps, &a.out)?;
    tracing::info!("wrote {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Runs episode `seed` for `steps` events and renders its final state.
pub fn render_episode(
    loaded: &LoadedMap,
    params: &FleetParams,
    seed: u64,
    steps: usize,
    path: &Path,
) -> Result<()> {
    let (mut fleet, notes) = HeadlessBus::new(loaded.clone(), params, seed)?;
    note_starts(&notes);
    hetpatrol_fleet::simulate::run_episode(&mut fleet, seed, steps, |_, _| {})?;
    let obs = fleet.observations();
    let m = fleet.metrics();
    let asv_trails = fleet.trails().of_kind(AgentKind::Asv);
    let drone_trails = fleet.trails().of_kind(AgentKind::Drone);
    let scene = Scene {
        map: &loaded.map,
        title: format!(
            "seed {seed} · {steps} events · {} · coverage {:.0}%",
            params.model_name(),
            100.0 * m.coverage
        ),
        truth: fleet.world().truth().values(),
        asv_trails: &asv_trails,
        drone_trails: &drone_trails,
        asv_idleness: fleet.idleness().asv(),
        total_idleness: fleet.idleness().total(),
        miopic: Some(obs.miopic()),
        visited: obs.visited().as_slice(),
        camera_side: params.world.influence_side,
        estimate: Some(&fleet.estimate().mean),
    };
    render_png(&scene, path)
}
