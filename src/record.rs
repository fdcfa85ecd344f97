//! Recording a fleet to MCAP: `hetpatrol record` (a recorder node for a fleet started
//! elsewhere) and `hetpatrol launch --record` (the same node beside the launched fleet).
//!
//! The recorder is the `fleet_recorder` node of `hetpatrol-recorder`; here it runs on a thread
//! of its own, with a stop flag of its own, so that it outlives the fleet it records long
//! enough to take the last messages.
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use hetpatrol_params::ParamsFile;
use hetpatrol_recorder::Counts;
use hetpatrol_shell::{Discovery, NodeSetup, Shutdown};

/// The fleet a command records or replays, and where it runs: what `record` and `replay`
/// both take.
#[derive(Args, Debug)]
pub struct FleetArgs {
    /// ROS 2 params file of the fleet (default: the shipped one): its map and its vehicles,
    /// whose topics are recorded or played.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Parameter override `node:name:=value`; repeatable (for a replay, those of the
    /// recorded launch).
    #[arg(short = 'p', long = "param", value_name = "NODE:NAME:=VALUE")]
    pub overrides: Vec<String>,
    /// DDS domain id (default: ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    pub domain: Option<u16>,
}

impl FleetArgs {
    /// The params file with the overrides applied.
    ///
    /// # Errors
    /// An unreadable file, a bad override.
    pub fn file(&self) -> Result<ParamsFile> {
        let mut params = ParamsFile::load_or_shipped(self.params.as_deref())?;
        for o in &self.overrides {
            params.apply_override(o)?;
        }
        Ok(params)
    }

    /// The fleet's plan, checked as a launch checks it.
    ///
    /// # Errors
    /// As [`LaunchPlan::load`].
    pub fn plan(&self) -> Result<crate::launch::LaunchPlan> {
        crate::launch::LaunchPlan::load(self.params.as_deref(), &self.overrides)
    }

    /// Its discovery ([`crate::launch::discovery`]).
    ///
    /// # Errors
    /// A bad environment, a domain out of range.
    pub fn discovery(&self) -> Result<Discovery> {
        crate::launch::discovery(self.domain)
    }
}

/// `hetpatrol record`.
#[derive(Args, Debug)]
pub struct RecordArgs {
    /// The MCAP file to write.
    pub out: PathBuf,
    /// The fleet and its domain.
    #[command(flatten)]
    pub fleet: FleetArgs,
    /// Stop after this many wall seconds (default: at Ctrl-C).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
}

/// A recorder running on a thread.
pub struct Recorder {
    stop: Shutdown,
    handle: JoinHandle<Result<Counts, hetpatrol_shell::Error>>,
    path: PathBuf,
}

impl Recorder {
    /// Starts recording the fleet of `params` on `discovery` into `path`; returns once the
    /// recorder's participant exists, so that a fleet started after it is announced to it.
    ///
    /// # Errors
    /// A recorder that cannot start.
    pub fn start(params: &ParamsFile, discovery: Discovery, path: &Path) -> Result<Recorder> {
        let stop = Shutdown::new();
        let mut setup = NodeSetup::new(
            discovery,
            params.clone(),
            "/",
            "fleet_recorder",
            stop.clone(),
        )?;
        let (tx, rx) = std::sync::mpsc::channel();
        setup.ready = Some(tx);
        let p = path.to_owned();
        let handle = std::thread::Builder::new()
            .name("/ fleet_recorder".into())
            .spawn(move || hetpatrol_recorder::ros::run(&setup, &p, None))?;
        let _ = rx.recv_timeout(Duration::from_secs(10));
        Ok(Recorder {
            stop,
            handle,
            path: path.to_owned(),
        })
    }

    /// Stops it (after it took what is still arriving) and writes the file; the messages
    /// recorded per topic.
    ///
    /// # Errors
    /// The recording failed.
    pub fn finish(self) -> Result<Counts> {
        self.stop.request();
        let counts = self
            .handle
            .join()
            .map_err(|_| anyhow!("the recorder panicked"))?
            .with_context(|| format!("recording {}", self.path.display()))?;
        tracing::info!(
            "recorded {} messages on {} topics to {}",
            counts.values().sum::<u64>(),
            counts.len(),
            self.path.display()
        );
        Ok(counts)
    }
}

/// `hetpatrol record`.
///
/// # Errors
/// Bad arguments, a recorder that cannot start or write.
pub fn run(a: RecordArgs) -> Result<ExitCode> {
    hetpatrol_shell::quiet_dds_logs();
    let params = a.fleet.file()?;
    let d = a.fleet.discovery()?;
    let duration = match a.duration {
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => anyhow::bail!("--duration must be a number of seconds > 0, not {s}"),
        None => None,
    };
    let setup = NodeSetup::new(d, params, "/", "fleet_recorder", Shutdown::on_ctrl_c())?;
    hetpatrol_recorder::ros::run(&setup, &a.out, duration)
        .with_context(|| format!("recording {}", a.out.display()))?;
    Ok(ExitCode::SUCCESS)
}
