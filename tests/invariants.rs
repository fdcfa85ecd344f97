//! Invariants of the headless fleet, for arbitrary seeds and fleet options.
use hetpatrol_estimator::EstimatorChoice;
use hetpatrol_fleet::{FleetParams, HeadlessBus};
use hetpatrol_grid::{LoadedMap, NoiseKind};
use proptest::prelude::*;

fn lake() -> LoadedMap {
    hetpatrol_grid::MapSource::embedded()
        .load()
        .expect("the embedded lake")
}

fn params(noise: NoiseKind, square: bool, dynamic: bool) -> FleetParams {
    let mut p = FleetParams::defaults().expect("defaults");
    p.drone.noise = noise;
    p.estimator.estimator = EstimatorChoice::Miopic;
    p.estimator.influence_drone_visited_map = square;
    p.world.ground_truth.dynamic = dynamic;
    p.world.ground_truth.peak_change = if dynamic { 17 } else { 0 };
    p
}

fn bus(seed: u64, noise: NoiseKind, square: bool, dynamic: bool) -> HeadlessBus {
    HeadlessBus::new(lake(), &params(noise, square, dynamic), seed)
        .expect("fleet")
        .0
}

fn any_noise() -> impl Strategy<Value = NoiseKind> {
    prop::sample::select(vec![
        NoiseKind::NoNoise,
        NoiseKind::Mean,
        NoiseKind::FishEye,
    ])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn agents_on_water_maps_bounded_and_time_in_seconds(seed in 0u64..1_000_000, noise in any_noise(), square: bool, dynamic: bool) {
        let mut f = bus(seed, noise, square, dynamic);
        let map = f.map().clone();
        let unit_s = f.params().kinematics().unit_s();
        let mut last_time = 0.0;
        for _ in 0..120 {
            f.step().expect("step");
            let w = f.world();
            for (k, &c) in w.asvs().iter().enumerate() {
                prop_assert!(map.is_water(c), "ASV {k} at {c} is not on water");
                prop_assert!(!w.asvs()[..k].contains(&c), "two ASVs share {c}");
            }
            for &c in w.drones() {
                prop_assert!(map.is_water(c));
            }
            prop_assert!(w.time() > last_time, "every event takes time");
            last_time = w.time();
            // The live protocol speaks seconds: the state's stamp is its time in thesis
            // units times the seconds one unit takes (cell size / ASV speed).
            let secs = f.world_node().stamp().as_secs_f64();
            prop_assert!((secs - w.time() * unit_s).abs() < 1e-6, "{secs} s for {} units", w.time());
            let idl = f.idleness();
            prop_assert!(idl.asv().iter().chain(idl.total()).all(|v| (0.0..=1.0).contains(v)));
            prop_assert!(f.observations().miopic().iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
            prop_assert!(w.truth().values().iter().all(|v| (0.0..=1.0).contains(v)));
            // Land stays at zero in both idleness maps.
            for (i, &water) in map.water_mask().iter().enumerate() {
                if !water {
                    prop_assert_eq!(idl.asv()[i], 0.0);
                    prop_assert_eq!(idl.total()[i], 0.0);
                }
            }
        }
        prop_assert!(f.rejects().is_empty(), "{:?}", f.rejects());
    }

    #[test]
    fn deterministic_for_a_seed(seed in 0u64..1_000_000) {
        let mut a = bus(seed, NoiseKind::FishEye, true, true);
        let mut b = bus(seed, NoiseKind::FishEye, true, true);
        for _ in 0..80 {
            let ea = a.step().expect("step").clone();
            let eb = b.step().expect("step").clone();
            prop_assert_eq!(ea, eb);
        }
        prop_assert_eq!(a.observations().miopic(), b.observations().miopic());
        prop_assert_eq!(a.idleness().total(), b.idleness().total());
        prop_assert_eq!(a.world().truth().values(), b.world().truth().values());
    }
}

#[test]
fn reset_replays_an_episode_exactly() {
    let mut f = bus(5, NoiseKind::NoNoise, false, false);
    let run = |f: &mut HeadlessBus| -> Vec<_> {
        (0..50).map(|_| f.step().expect("step").clone()).collect()
    };
    let first = run(&mut f);
    let trails = f.trails().clone();
    f.reset(5);
    assert_eq!(run(&mut f), first);
    assert_eq!(f.trails(), &trails);
    f.reset(6);
    assert_ne!(run(&mut f), first, "another seed gives another episode");
}

/// Where drone-only events age nothing (`update_only_with_asv`), the idleness drone's photo
/// costs nothing, so `event_cost` changes nothing; where they age the lake, it changes where
/// the drone flies.
#[test]
fn a_photos_event_costs_only_where_drone_events_age_the_lake() {
    let run = |only_asv: bool, cost: bool| {
        let mut p = params(NoiseKind::NoNoise, false, false);
        p.drone.planner = hetpatrol_drone::DronePlanner::Idleness;
        p.drone.event_cost = cost;
        p.coordinator.update_only_with_asv = only_asv;
        let (mut f, _) = HeadlessBus::new(lake(), &p, 11).expect("fleet");
        for _ in 0..120 {
            f.step().expect("step");
        }
        f.trails().clone()
    };
    assert_eq!(run(true, true), run(true, false));
    assert_ne!(run(false, true), run(false, false));
}

#[test]
fn no_drone_fleet_moves_asvs_every_event() {
    let p = params(NoiseKind::NoNoise, false, false).without_drones();
    let (mut f, _) = HeadlessBus::new(lake(), &p, 3).expect("fleet");
    for t in 0..30 {
        let ev = f.step().expect("step");
        assert!(ev.asv_moved, "event {t}");
        assert!(ev.drones.is_empty());
    }
    assert!(
        (f.world().time() - 60.0).abs() < 1e-9,
        "30 moves of 2 time units"
    );
    // 30 moves of 2 cells of 170 m at 6 km/h: 30 · 2 · 102 s.
    let secs = f.world_node().stamp().as_secs_f64();
    assert!((secs - 6120.0).abs() < 1e-6, "{secs} s");
}

#[test]
fn camera_names_parse_in_any_case_and_alias() {
    // The thesis and the reference code spell the filters differently; all of these name the
    // same three filters.
    for (text, kind) in [
        ("FishEye", NoiseKind::FishEye),
        ("fish_eye", NoiseKind::FishEye),
        ("MEAN", NoiseKind::Mean),
        ("fog", NoiseKind::Mean),
        ("NoNoise", NoiseKind::NoNoise),
        ("none", NoiseKind::NoNoise),
    ] {
        let (p, _) = FleetParams::load(None, &[format!("drone_camera:noise:={text}")])
            .unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(p.drone.noise, kind, "{text}");
        assert_eq!(p.drones(), Some(kind));
    }
    let err = FleetParams::load(None, &["drone_camera:noise:=infrared".to_owned()])
        .expect_err("no such filter");
    assert!(format!("{err:#}").contains("infrared"), "{err:#}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// Every planner on the embedded lake: every goal is water and no two ASVs sit on one
    /// cell; the guided ones (in consensus) never give two ASVs one goal.
    #[test]
    fn planners_never_command_land_or_a_taken_cell(seed in 10_000u64..11_000) {
        use hetpatrol_asv::AsvPlanner;
        for planner in [AsvPlanner::Lawnmower, AsvPlanner::Greedy, AsvPlanner::Mcts, AsvPlanner::Ddqn] {
            let mut p = params(NoiseKind::NoNoise, false, false);
            p.asv.planner = planner;
            p.drone.planner = hetpatrol_drone::DronePlanner::Idleness;
            let mut fleet = if planner == AsvPlanner::Ddqn {
                // An untrained network: whatever its values, the masks must keep the fleet
                // safe.
                use hetpatrol_asv::ddqn::network::{NetworkValues, QNet};
                hetpatrol_estimator::vae::tch::manual_seed(seed as i64);
                let values = std::sync::Arc::new(NetworkValues::new(QNet::new(
                    hetpatrol_estimator::vae::tch::Device::Cpu,
                )));
                let (estimator, _) = hetpatrol_estimator::select::build(&p.estimator, p.model_fleet()).expect("estimator");
                HeadlessBus::with_values(lake(), &p, seed, estimator, Some(values)).expect("fleet").0
            } else {
                HeadlessBus::new(lake(), &p, seed).expect("fleet").0
            };
            let map = fleet.map().clone();
            for _ in 0..80 {
                fleet.step().expect("step");
                prop_assert!(fleet.rejects().is_empty(), "{:?}", fleet.rejects());
                let goals: Vec<_> = fleet.planners().iter().filter_map(|a| a.goal()).map(|g| g.cell).collect();
                for g in &goals {
                    prop_assert!(map.is_water(*g), "{planner:?}: goal {g} on land");
                }
                if planner.guided() {
                    let mut uniq = goals.clone();
                    uniq.sort();
                    uniq.dedup();
                    prop_assert_eq!(uniq.len(), goals.len(), "{:?}: two ASVs target one cell: {:?}", planner, goals);
                }
                let mut cells = fleet.world().asvs().to_vec();
                cells.sort();
                cells.dedup();
                prop_assert_eq!(cells.len(), fleet.world().asvs().len(), "two ASVs in one cell");
            }
        }
    }
}

#[test]
fn a_learned_fleet_without_its_weights_is_a_clear_error() {
    let mut p = params(NoiseKind::NoNoise, false, false);
    p.asv.planner = hetpatrol_asv::AsvPlanner::Ddqn;
    p.asv.ddqn_weights = "/nonexistent/planner.safetensors".to_owned();
    let err = HeadlessBus::new(lake(), &p, 10_000)
        .map(|_| ())
        .expect_err("no weights");
    let text = err.to_string();
    assert!(
        text.contains("/nonexistent/planner.safetensors") && text.contains("train-planner"),
        "{text}"
    );
}
