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
