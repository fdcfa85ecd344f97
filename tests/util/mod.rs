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
