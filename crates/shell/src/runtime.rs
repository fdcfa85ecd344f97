/*!
Process-wide pieces: the shutdown signal, reject counters and logging.
*/
use std::collections::BTreeMap;
use std::fmt::Display;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// A shared stop flag. Every node loop polls it on its tick (every 50 ms) and then returns,
/// dropping its participant so peers learn it left.
#[derive(Clone, Debug, Default)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// A flag of its own (tests, one launch).
    pub fn new() -> Shutdown {
        Shutdown::default()
    }

    /// The process-wide flag set by Ctrl-C / SIGTERM; the handler is installed once.
    pub fn on_ctrl_c() -> Shutdown {
        static GLOBAL: OnceLock<Shutdown> = OnceLock::new();
        GLOBAL
            .get_or_init(|| {
                let s = Shutdown::new();
                let flag = s.clone();
                if let Err(e) = ctrlc::set_handler(move || {
                    tracing::info!("shutdown requested");
                    flag.request();
                }) {
                    tracing::warn!("cannot install the Ctrl-C handler: {e}");
                }
                s
            })
            .clone()
    }

    /// Asks every loop holding this flag to stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Counters of refused messages, per topic and kind of fault. Cheap to clone (shared).
///
/// The first few rejects of each topic are logged at `warn` with their reason; later ones
/// every hundredth, so a flood of garbage cannot drown the log.
///
/// A node counts into a [`Rejects::child`] of its launch's counters, so that its diagnostics
/// report its own refusals while the launch's summary sees every node's.
#[derive(Clone, Debug, Default)]
pub struct Rejects {
    counts: Arc<Mutex<BTreeMap<(String, String), u64>>>,
    parent: Option<Box<Rejects>>,
}

impl Rejects {
    /// Counters of their own that also count into these.
    pub fn child(&self) -> Rejects {
        Rejects {
            counts: Arc::default(),
            parent: Some(Box::new(self.clone())),
        }
    }

    fn bump(&self, topic: &str, kind: &str) -> u64 {
        if let Some(p) = &self.parent {
            p.bump(topic, kind);
        }
        let mut m = match self.counts.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        let c = m.entry((topic.to_owned(), kind.to_owned())).or_insert(0);
        *c += 1;
        *c
    }

    /// Records that a message on `topic` was refused; `kind` is a short stable label
    /// (`off_map`, `non_finite`…) and `reason` the full explanation.
    pub fn reject(&self, node: &str, topic: &str, kind: &str, reason: &dyn Display) {
        let n = self.bump(topic, kind);
        if n <= 5 || n % 100 == 0 {
            tracing::warn!(node, topic, kind, count = n, "rejected a message: {reason}");
        }
    }

    /// Records a refused message with its [`Reject`](hetpatrol_protocol::Reject).
    pub fn refuse(&self, node: &str, topic: &str, r: &hetpatrol_protocol::Reject) {
        self.reject(node, topic, r.label(), r);
    }

    /// How many messages on `topic` were refused as `kind`.
    pub fn count(&self, topic: &str, kind: &str) -> u64 {
        let m = match self.counts.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.get(&(topic.to_owned(), kind.to_owned()))
            .copied()
            .unwrap_or(0)
    }

    /// Total refused messages.
    pub fn total(&self) -> u64 {
        self.counts().iter().map(|c| c.2).sum()
    }

    /// `(topic, kind, count)` rows, sorted.
    pub fn counts(&self) -> Vec<(String, String, u64)> {
        let m = match self.counts.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.iter()
            .map(|((t, k), c)| (t.clone(), k.clone(), *c))
            .collect()
    }
}

/// Counters of the messages a node took in and sent out, per topic, for its diagnostics.
/// Cheap to clone (shared).
///
/// Each endpoint takes its topic's [`Counter`] once, when it is made, so counting a message is
/// one atomic increment: no lock and no allocation on the message path.
#[derive(Clone, Debug, Default)]
pub struct Traffic(Arc<Mutex<BTreeMap<(bool, String), Counter>>>);

/// The message count of one topic and direction of a node's [`Traffic`].
#[derive(Clone, Debug, Default)]
pub struct Counter(Arc<AtomicU64>);

impl Counter {
    /// Counts one message.
    pub fn bump(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

impl Traffic {
    /// The counter of `topic`, sent (`outgoing`) or taken in; endpoints of one topic share it.
    pub fn counter(&self, outgoing: bool, topic: &str) -> Counter {
        let mut m = match self.0.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.entry((outgoing, topic.to_owned())).or_default().clone()
    }

    /// Counts one message on `topic`, sent (`outgoing`) or taken in.
    pub fn count(&self, outgoing: bool, topic: &str) {
        self.counter(outgoing, topic).bump();
    }

    /// `(outgoing, topic)` → messages so far, for the topics that had any.
    pub fn counts(&self) -> BTreeMap<(bool, String), u64> {
        let m = match self.0.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.iter()
            .map(|(k, c)| (k.clone(), c.0.load(Ordering::Relaxed)))
            .filter(|&(_, n)| n > 0)
            .collect()
    }
}

/// Caps RustDDS's and ros2-client's own log records (they log through the `log` crate) at
/// `HETPATROL_DDS_LOG` (`off` by default; `error`, `warn`, `info`, `debug`, `trace`). On a
/// loopback without multicast RustDDS reports harmless multicast failures on every start and
/// stop, which would drown the node's own log.
pub fn quiet_dds_logs() {
    let level = match std::env::var("HETPATROL_DDS_LOG")
        .unwrap_or_default()
        .to_ascii_lowercase()
        .as_str()
    {
        "error" => log::LevelFilter::Error,
        "warn" => log::LevelFilter::Warn,
        "info" => log::LevelFilter::Info,
        "debug" => log::LevelFilter::Debug,
        "trace" => log::LevelFilter::Trace,
        _ => log::LevelFilter::Off,
    };
    log::set_max_level(level);
}

/// Installs a `tracing` subscriber on stderr and on every node's `/rosout`
/// ([`crate::rosout`]), once per process: `filter` in tracing syntax, `RUST_LOG` wins when
/// set; then [`quiet_dds_logs`].
pub fn init_logging(filter: &str) {
    install_logging(filter, false);
}

/// [`init_logging`] for tests: the stderr part goes through the test harness's capture, so a
/// failing test shows the nodes' warnings.
pub fn init_test_logging(filter: &str) {
    install_logging(filter, true);
}

fn install_logging(filter: &str, test_writer: bool) {
    use tracing_subscriber::layer::SubscriberExt as _;
    use tracing_subscriber::util::SubscriberInitExt as _;
    use tracing_subscriber::Layer as _;
    let filter = std::env::var("RUST_LOG").unwrap_or_else(|_| filter.to_owned());
    let filter = tracing_subscriber::EnvFilter::try_new(&filter)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let fmt = tracing_subscriber::fmt::layer();
    let fmt = if test_writer {
        fmt.with_test_writer().boxed()
    } else {
        fmt.with_writer(std::io::stderr).boxed()
    };
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(fmt)
        .with(crate::rosout::RosoutLayer)
        .try_init();
    quiet_dds_logs();
}

/// The whole `main` of a node binary that takes only ROS arguments: parses `--ros-args`,
/// starts logging, builds the node set-up (named `node`, in `default_namespace` unless
/// `-r __ns:=` says otherwise) and runs it. Errors are printed with their causes.
/// Exit codes: 0 at the end of the run or on Ctrl-C, 2 on an error.
pub fn node_main<T, E>(
    node: &str,
    default_namespace: &str,
    run: impl FnOnce(&crate::NodeSetup) -> Result<T, E>,
) -> std::process::ExitCode
where
    E: std::error::Error + 'static,
{
    node_main_with(node, default_namespace, 0, run)
}

/// [`node_main`] for a binary that takes `positional` arguments of its own before
/// `--ros-args` (it reads them itself).
pub fn node_main_with<T, E>(
    node: &str,
    default_namespace: &str,
    positional: usize,
    run: impl FnOnce(&crate::NodeSetup) -> Result<T, E>,
) -> std::process::ExitCode
where
    E: std::error::Error + 'static,
{
    let outcome = (|| -> Result<(), Box<dyn std::error::Error>> {
        let (own, ros) = crate::RosArgs::parse(std::env::args().skip(1))?;
        let names = ros.names_for(node);
        let (filter, notes) = ros.log_filter(
            names.node_name.as_deref().unwrap_or(node),
            names.namespace.as_deref().unwrap_or(default_namespace),
        );
        init_logging(&filter);
        for n in notes {
            tracing::warn!("{n}");
        }
        if let Some(a) = own.get(positional) {
            return Err(format!("unknown option {a:?} (ROS arguments go after --ros-args)").into());
        }
        let setup = crate::NodeSetup::from_ros_args(&ros, node, default_namespace)?;
        run(&setup)?;
        Ok(())
    })();
    match outcome {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let mut line = format!("{node}: error: {e}");
            let mut cause = e.source();
            while let Some(c) = cause {
                line.push_str(&format!(": {c}"));
                cause = c.source();
            }
            eprintln!("{line}");
            std::process::ExitCode::from(2)
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn counts_rejects_per_topic_and_kind() {
        let r = Rejects::default();
        r.reject("n", "/a", "nan", &"value is NaN");
        r.reject("n", "/a", "nan", &"value is NaN");
        r.clone().reject("n", "/b", "off_map", &"off");
        assert_eq!(r.total(), 3);
        assert_eq!(
            r.counts(),
            vec![
                ("/a".to_owned(), "nan".to_owned(), 2),
                ("/b".to_owned(), "off_map".to_owned(), 1)
            ]
        );
        let node = r.child();
        node.reject("n", "/a", "nan", &"value is NaN");
        assert_eq!(node.total(), 1, "a child counts its own");
        assert_eq!(r.count("/a", "nan"), 3, "and into its parent");
        let s = Shutdown::new();
        assert!(!s.requested());
        s.clone().request();
        assert!(s.requested());
    }
}
