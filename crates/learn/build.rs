// With the `vae` feature this crate's tests link libtorch through the estimator: give them an
// rpath to it (rpath link args never propagate from tch to dependents).
include!("../../nodes/estimator/libtorch-check/libtorch.rs");

fn main() {
    rpath_when_vae("../..");
}
