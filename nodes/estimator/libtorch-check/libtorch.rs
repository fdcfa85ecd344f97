// Shared by the build scripts of hetpatrol-libtorch-check, hetpatrol-estimator, hetpatrol-asv,
// hetpatrol-fleet and hetpatrol (included with `include!`): finds libtorch, checks its version, returns its lib
// folder.

/// torch version for tch 0.24.0; keep in sync with scripts/setup-libtorch.
const TORCH_VERSION: &str = "2.11.0";

/// The libtorch root: $LIBTORCH (set by .cargo/config.toml to .libtorch/torch) or, when unset,
/// `<workspace>/.libtorch/torch`. Panics with the fix when it is missing or of another version.
fn libtorch_lib_dir(workspace: &std::path::Path) -> std::path::PathBuf {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let root = match std::env::var_os("LIBTORCH") {
        Some(p) => std::path::PathBuf::from(p),
        None => workspace.join(".libtorch/torch"),
    };
    let fix = "run `scripts/setup-libtorch` (it installs torch 2.11.0 into .libtorch/), \
               or build without `--features vae`";
    let version_py = root.join("version.py");
    println!("cargo:rerun-if-changed={}", version_py.display());
    let text = std::fs::read_to_string(&version_py).unwrap_or_else(|e| {
        panic!(
            "\n\nlibtorch not found: cannot read {}: {e}.\nThe `vae` feature needs libtorch \
             {TORCH_VERSION}; {fix}.\n\n",
            version_py.display()
        )
    });
    let found = text
        .lines()
        .find_map(|l| l.strip_prefix("__version__ = "))
        .map(|v| v.trim().trim_matches('\'').trim_matches('"').to_owned())
        .unwrap_or_default();
    if found.split('+').next() != Some(TORCH_VERSION) {
        panic!(
            "\n\nwrong libtorch: {} is torch `{found}`, but tch 0.24.0 needs torch \
             {TORCH_VERSION} (another version links but computes garbage); {fix}.\n\n",
            root.display()
        );
    }
    let lib = root.join("lib");
    if !lib.join("libtorch_cpu.so").exists() {
        panic!(
            "\n\nlibtorch incomplete: {} has no libtorch_cpu.so; {fix}.\n\n",
            lib.display()
        );
    }
    lib.canonicalize().unwrap_or(lib)
}

/// The build script of a crate that links libtorch when its `vae` (or the ASV's `ddqn`)
/// feature is on: gives its
/// binaries and tests an rpath to libtorch (rpath link args never propagate from tch to
/// dependents). `workspace` is the workspace root relative to the crate's manifest folder.
#[allow(dead_code)] // included by the check crate too, which has no rpath to emit
fn rpath_when_vae(workspace: &str) {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_VAE").is_none()
        && std::env::var_os("CARGO_FEATURE_DDQN").is_none()
    {
        return;
    }
    let manifest =
        std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let lib = libtorch_lib_dir(&manifest.join(workspace));
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
}
