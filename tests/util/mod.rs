//! Test helpers.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use hetpatrol_fleet::FleetParams;
use hetpatrol_grid::GridMap;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The reference 57×60 Lake Ypacaraí grid, which lives beside the repository in `shared/`.
pub fn reference_map_path() -> PathBuf {
    root().join("../shared/data/ypacarai_57x60.txt")
}

/// The reference grid, loaded.
pub fn reference_map() -> Arc<GridMap> {
    let path = reference_map_path();
    Arc::new(GridMap::load(&path, 1.0).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// The thesis fleet on the reference grid (params/reference_ypacarai.yaml).
pub fn reference_params() -> FleetParams {
    FleetParams::load(Some(&root().join("params/reference_ypacarai.yaml")), &[])
        .expect("shipped reference params are valid")
        .0
}

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A fresh directory for one test.
pub fn tmp_dir(name: &str) -> PathBuf {
    let n = NEXT.fetch_add(1, Ordering::SeqCst);
    let dir =
        std::env::temp_dir().join(format!("hetpatrol-test-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Runs the `hetpatrol` binary.
pub fn hetpatrol(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hetpatrol"))
        .args(args)
        .env("HETPATROL_LOG", "warn")
        .output()
        .expect("run hetpatrol")
}

/// Runs the `hetpatrol` binary and asserts that it fails, saying `needle` on stderr.
pub fn refused(args: &[&str], needle: &str) {
    let out = hetpatrol(args);
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains(needle),
        "{args:?}: expected a failure saying {needle:?}, got {:?}: {err}",
        out.status.code()
    );
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A pond of about 200 m × 150 m near Lake Ypacaraí, a hexagon, as GeoJSON.
fn pond_geojson() -> String {
    let (lat0, lon0) = (-25.30, -57.35);
    let (dlat, dlon) = (150.0 / 111_320.0, 200.0 / 100_640.0);
    let ring: Vec<String> = [
        (0.25, 0.0),
        (0.75, 0.0),
        (1.0, 0.5),
        (0.75, 1.0),
        (0.25, 1.0),
        (0.0, 0.5),
        (0.25, 0.0),
    ]
    .iter()
    .map(|(x, y)| format!("[{}, {}]", lon0 + x * dlon, lat0 + y * dlat))
    .collect();
    format!(
        r#"{{"type": "Polygon", "coordinates": [[{}]]}}"#,
        ring.join(", ")
    )
}

/// The pond written to a fresh directory, and water cells at the given fractions of its
/// water cells (row-major order), for vehicle starts.
pub fn pond(at: &[f64]) -> (PathBuf, Vec<hetpatrol_grid::Cell>) {
    let dir = tmp_dir("pond");
    let path = dir.join("pond.geojson");
    std::fs::write(&path, pond_geojson()).expect("write the pond");
    let map = GridMap::from_geojson(&pond_geojson(), POND_CELL_M).expect("the pond rasterises");
    let water = map.water_cells();
    let starts = at
        .iter()
        .map(|f| water[((f * water.len() as f64) as usize).min(water.len() - 1)])
        .collect();
    (path, starts)
}

/// Cell size on the pond, metres: small, so that a vehicle at 2 m/s crosses a cell in 2.5 s.
pub const POND_CELL_M: f64 = 5.0;

/// Overrides that put a fleet on the pond with these starts, vehicles at 2 m/s.
pub fn pond_params(
    path: &std::path::Path,
    asvs: &[hetpatrol_grid::Cell],
    drones: &[hetpatrol_grid::Cell],
) -> Vec<String> {
    let list = |cs: &[hetpatrol_grid::Cell]| {
        let v: Vec<String> = cs.iter().map(|c| format!("{},{}", c.row, c.col)).collect();
        format!("[{}]", v.join(","))
    };
    vec![
        format!("world_sim:map_file:={}", path.display()),
        format!("world_sim:cell_size_m:={POND_CELL_M}"),
        format!("world_sim:asv_starts:={}", list(asvs)),
        format!("world_sim:drone_starts:={}", list(drones)),
        "world_sim:asv_speed_mps:=2.0".to_owned(),
    ]
}

/// A wall-time launch of the miopic 4 + 1 fleet on the pond, every node in one process, for
/// `duration_s` on `domain`, writing its metrics to `dir/run.csv` and its render to
/// `dir/run.png`. The caller adds the fault under test (processes and respawns, a lake host
/// and its link, a shorter vehicle timeout).
pub fn pond_launch(domain: u16, duration_s: u32, dir: &std::path::Path) -> Command {
    let (pond, starts) = pond(&[0.15, 0.35, 0.55, 0.75, 0.5]);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hetpatrol"));
    cmd.args(["launch", "--wall-time", "--quiet"])
        .args(["--estimator", "miopic", "--domain", &domain.to_string()])
        .args(["--duration", &duration_s.to_string(), "--csv"])
        .arg(dir.join("run.csv"))
        .arg("--png")
        .arg(dir.join("run.png"));
    for o in pond_params(&pond, &starts[..4], &starts[4..]) {
        cmd.args(["-p", &o]);
    }
    cmd
}

/// The processes of a [`pond_launch`] with vehicles silent for 2 s taken offline, so a
/// fault shows within seconds.
pub const PROCESSES_QUICK_TIMEOUT: [&str; 3] = ["--processes", "-p", "vehicle_timeout_s:=2.0"];

/// One row of a launch's metrics CSV: the columns the fault tests read.
#[derive(Clone, Debug)]
pub struct MetricsRow {
    /// Stamp (unix seconds in wall time).
    pub stamp_s: f64,
    /// Fraction of water visited.
    pub coverage: f64,
    /// Mean ASV idleness.
    pub mean_asv_idleness: f64,
    /// RMSE of the estimate against the truth.
    pub estimate_rmse: f64,
    /// ASVs the coordinator counts online.
    pub asvs_online: u32,
    /// Drones the coordinator counts online.
    pub drones_online: u32,
}

/// The rows of a launch's metrics CSV (`--csv`), by column name.
pub fn metrics_rows(text: &str) -> Vec<MetricsRow> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a CSV header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    let (t, c, i, r, a, d) = (
        col("stamp_s"),
        col("coverage"),
        col("mean_asv_idleness"),
        col("estimate_rmse"),
        col("asvs_online"),
        col("drones_online"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| -> f64 { f[k].parse().expect("a number") };
            MetricsRow {
                stamp_s: num(t),
                coverage: num(c),
                mean_asv_idleness: num(i),
                estimate_rmse: num(r),
                asvs_online: f[a].parse().expect("a count"),
                drones_online: f[d].parse().expect("a count"),
            }
        })
        .collect()
}

/// A `hetpatrol launch --processes` run whose `node <ns> <name> pid <pid>` lines are
/// followed, so that a test can `kill -9` a node by name (`"/asv_1 asv"`) at a given time.
pub struct Supervised {
    child: std::process::Child,
    pids: Arc<std::sync::Mutex<std::collections::BTreeMap<String, u32>>>,
    reader: std::thread::JoinHandle<Vec<String>>,
    t0: std::time::Instant,
}

impl Supervised {
    /// Starts `cmd` (a launch) with its stdout read here.
    pub fn spawn(cmd: &mut Command) -> Supervised {
        use std::io::{BufRead, BufReader};
        let t0 = std::time::Instant::now();
        let mut child = cmd
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("start the launch");
        let pids = Arc::new(std::sync::Mutex::new(std::collections::BTreeMap::new()));
        let out = child.stdout.take().expect("its stdout");
        let reader = {
            let pids = pids.clone();
            std::thread::spawn(move || {
                let mut lines = Vec::new();
                for l in BufReader::new(out).lines().map_while(Result::ok) {
                    let f: Vec<&str> = l.split_whitespace().collect();
                    if f.len() >= 5 && f[0] == "node" && f[3] == "pid" {
                        if let Ok(pid) = f[4].parse::<u32>() {
                            let mut m = pids.lock().unwrap_or_else(|p| p.into_inner());
                            m.insert(format!("{} {}", f[1], f[2]), pid);
                        }
                    }
                    lines.push(l);
                }
                lines
            })
        };
        Supervised {
            child,
            pids,
            reader,
            t0,
        }
    }

    /// Waits until `at_s` seconds after the start, then kills the latest process of `node`
    /// with SIGKILL; returns the wall-clock Unix time of the kill.
    pub fn kill_at(&self, node: &str, at_s: f64) -> f64 {
        self.wait_until(at_s);
        self.signal(node, "KILL")
    }

    /// Waits until `at_s` seconds after the start, then stops the latest process of `node`
    /// with SIGSTOP and continues it `for_s` seconds later, as a debugger or a suspend does;
    /// returns the wall-clock Unix time of the SIGCONT.
    pub fn stop_at(&self, node: &str, at_s: f64, for_s: f64) -> f64 {
        self.wait_until(at_s);
        self.signal(node, "STOP");
        std::thread::sleep(std::time::Duration::from_secs_f64(for_s));
        self.signal(node, "CONT")
    }

    fn wait_until(&self, at_s: f64) {
        while self.t0.elapsed().as_secs_f64() < at_s {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }

    /// Sends SIG`signal` to the latest process of `node`; returns the Unix time it was sent.
    fn signal(&self, node: &str, signal: &str) -> f64 {
        let pid = self.pids.lock().unwrap_or_else(|p| p.into_inner())[node];
        let ok = Command::new("kill")
            .args([&format!("-{signal}"), &pid.to_string()])
            .status()
            .expect("run kill");
        assert!(ok.success(), "kill -{signal} {pid} ({node})");
        hetpatrol_shell::wall_stamp().as_secs_f64()
    }

    /// Waits for the launch's end: its status, its stdout lines and its wall seconds.
    pub fn finish(mut self) -> (std::process::ExitStatus, Vec<String>, f64) {
        let status = self.child.wait().expect("wait for the launch");
        let wall = self.t0.elapsed().as_secs_f64();
        let lines = self.reader.join().expect("the stdout reader");
        (status, lines, wall)
    }
}

/// `(asvs_online, drones_online)` of the rows stamped in `a..b` (unix seconds).
pub fn online_between(rows: &[MetricsRow], a: f64, b: f64) -> Vec<(u32, u32)> {
    rows.iter()
        .filter(|r| (a..b).contains(&r.stamp_s))
        .map(|r| (r.asvs_online, r.drones_online))
        .collect()
}

/// The venv's interpreter, or `None` (with a note) when `HETPATROL_ROS_PYTHON` is unset.
pub fn ros_python() -> Option<PathBuf> {
    hetpatrol_shell::init_test_logging("warn");
    let Some(py) = std::env::var_os("HETPATROL_ROS_PYTHON") else {
        // CI runs scripts/test, which always provides the peer: a skip there would hide a
        // broken set-up.
        assert!(
            std::env::var_os("CI").is_none(),
            "HETPATROL_ROS_PYTHON is not set under CI: the interop tests must run there"
        );
        eprintln!(
            "skipping the rclpy interop test: HETPATROL_ROS_PYTHON is not set (run scripts/setup-ros-venv and export it)"
        );
        return None;
    };
    let py = PathBuf::from(py);
    let check = Command::new(&py)
        .args([
            "-c",
            "import rclpy, std_msgs.msg, nav_msgs.msg, geometry_msgs.msg, sensor_msgs.msg, hetpatrol_msgs.msg, mavros_msgs.msg",
        ])
        .output()
        .unwrap_or_else(|e| panic!("HETPATROL_ROS_PYTHON={} cannot run: {e}", py.display()));
    assert!(
        check.status.success(),
        "HETPATROL_ROS_PYTHON={} cannot import rclpy, hetpatrol_msgs and mavros_msgs (rerun scripts/setup-ros-venv): {}",
        py.display(),
        String::from_utf8_lossy(&check.stderr)
    );
    Some(py)
}

/// The rclpy peer running script `name` on `domain`, loopback only
/// (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`), with Fast DDS, whatever the caller's
/// environment says.
pub fn rclpy_command(py: &std::path::Path, domain: u16, name: &str) -> Command {
    let mut c = Command::new(py);
    c.arg(script(name))
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("RMW_IMPLEMENTATION");
    c
}

/// A script of the rclpy peer, under `tests/interop`.
pub fn script(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/interop")
        .join(name)
}

/// A process's stdout and stderr, as text.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}
