// With the `vae` feature the hetpatrol binary and tests link libtorch (through tch): give them
// an rpath to the libtorch that scripts/setup-libtorch installed, so they run without
// LD_LIBRARY_PATH. Without the feature this does nothing.
include!("nodes/estimator/libtorch-check/libtorch.rs");

fn main() {
    rpath_when_vae(".");
    reference_grid();
}

/// The tests that compare with the reference grid, `../shared/data/ypacarai_57x60.txt`, which
/// is not ours to ship, are ignored with that reason (`cfg(no_reference_grid)`) where a clone
/// has no `../shared` beside it: they neither pass nor fail there.
fn reference_grid() {
    println!("cargo::rustc-check-cfg=cfg(no_reference_grid)");
    let path = std::path::Path::new("../shared/data/ypacarai_57x60.txt");
    if path.is_file() {
        println!("cargo::rerun-if-changed={}", path.display());
    } else {
        // Watching a path that does not exist would rebuild on every run; a grid added later
        // is seen after `touch build.rs`, as the ignore message says.
        println!("cargo::rustc-cfg=no_reference_grid");
    }
}
