//! The headless fleet reproduces the reference runs: 4 ASVs + 1 drone, NoNoise, static truth,
//! on the reference grid, seeds from 10000. Targets and tolerances are those of the
//! simulation-cores issue (#2), measured on the reference implementation.
use hetpatrol_estimator::EstimatorChoice;
use hetpatrol_fleet::simulate::{run, SimulateJob, Summary};
use hetpatrol_grid::LoadedMap;

use crate::util::{reference_map, reference_params};

fn summary(drone_visited_square: bool, episodes: usize) -> Summary {
    let mut params = reference_params();
    // The statistics are of the fleet's motion and sensing; the miopic map keeps the
    // estimator out of them (and fast).
    params.estimator.estimator = EstimatorChoice::Miopic;
    params.estimator.influence_drone_visited_map = drone_visited_square;
    let job = SimulateJob {
        episodes,
        steps: 321,
        seed: 10_000,
    };
    let loaded = LoadedMap::from_map(reference_map(), 1.0, "reference grid").expect("map");
    let stats = run(&loaded, &params, &job).expect("episodes run");
    Summary::new(&stats, 321, 10_000, 1.0, 1)
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn reference_map_loads() {
    let map = reference_map();
    assert_eq!(map.shape(), (57, 60));
    assert_eq!(map.water_count(), 2217);
}

/// Our own drawing of the lake, at its own cell size, holds about as much water as the
/// reference grid (within 15%).
#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn the_embedded_lake_holds_about_the_reference_water() {
    let ours = hetpatrol_grid::default_lake().water_count() as f64;
    let theirs = reference_map().water_count() as f64;
    assert!(
        (ours / theirs - 1.0).abs() < 0.15,
        "{ours} vs {theirs} water cells"
    );
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn coverage_with_the_drone_visited_square() {
    let s = summary(true, 50);
    let c90 = s.coverage90_step_mean.expect("90% coverage reached");
    assert_eq!(s.coverage90_episodes, 50, "every episode reaches 90%");
    assert!(
        (130.0..=146.0).contains(&c90),
        "first step with 90% coverage {c90} (138 ± 8)"
    );
    assert!(
        s.coverage_mean_by_step[320] >= 0.98,
        "coverage at 320: {}",
        s.coverage_mean_by_step[320]
    );
    assert!(
        (0.50..=0.54).contains(&s.asv_event_fraction),
        "ASV events {}",
        s.asv_event_fraction
    );
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn coverage_idleness_and_timing_without_the_square() {
    let s = summary(false, 50);
    let c = s.coverage_mean_by_step[320];
    assert!(
        (0.41..=0.47).contains(&c),
        "coverage at 320: {c} (0.44 ± 0.03)"
    );
    assert!(
        (0.50..=0.54).contains(&s.asv_event_fraction),
        "ASV events {} (52% ± 2%)",
        s.asv_event_fraction
    );
    let a = s.asv_idleness_mean_final;
    let t = s.total_idleness_mean_final;
    assert!(
        (0.47..=0.53).contains(&a),
        "ASV idleness at 320: {a} (0.50 ± 0.03)"
    );
    assert!(
        (0.35..=0.41).contains(&t),
        "total idleness at 320: {t} (0.38 ± 0.03)"
    );
    // Coverage only grows.
    assert!(s.coverage_mean_by_step.windows(2).all(|w| w[1] >= w[0]));
}

#[test]
#[cfg_attr(
    no_reference_grid,
    ignore = "needs ../shared/data/ypacarai_57x60.txt, the reference grid, absent beside this clone (touch build.rs once it is there)"
)]
fn ground_truth_statistics_over_200_seeds() {
    let s = summary(false, 200);
    assert!(
        (0.18..=0.22).contains(&s.gt_mean),
        "ground truth mean {} (0.20 ± 0.02)",
        s.gt_mean
    );
    let f = s.gt_fraction_above_half;
    assert!(
        (0.078..=0.108).contains(&f),
        "fraction above 0.5: {f} (0.093 ± 0.015)"
    );
}
