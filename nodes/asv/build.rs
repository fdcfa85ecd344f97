// With the `ddqn` feature the ASV core's own tests link libtorch: give them an rpath to it
// (rpath link args never propagate from tch to dependents).
include!("../estimator/libtorch-check/libtorch.rs");

fn main() {
    rpath_when_vae("../..");
}
