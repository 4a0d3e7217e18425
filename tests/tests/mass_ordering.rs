//! Checks that with one fixed striking action a 25 kg cube ends farther than a 50 kg one.
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::{EnvParams, World};
use causal_probe_tests::{accurate_scenario, scenario, spec};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn lighter_cube_travels_farther() {
    lighter_cube_travels_farther_on(scenario(Factor::Mass));
}

/// The same check on the accurate physics (`--physics accurate`).
#[test]
fn lighter_cube_travels_farther_accurate_physics() {
    lighter_cube_travels_farther_on(accurate_scenario(Factor::Mass));
}

fn lighter_cube_travels_farther_on(s: Scenario) {
    let spec = spec(&causal_probe_tests::config(&s));
    let config = causal_probe_tests::config(&s);
    let (arm, exec) = (config.arm(spec.asset.arm), config.exec());
    // Drop to the cube's mid-height, strike forward, pull back.
    let action = Action {
        steps: [[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]],
    };
    let mut end = Vec::new();
    for mass in [25.0f32, 50.0] {
        let mut w = World::new(
            spec.clone(),
            EnvParams {
                mass,
                friction: 0.5,
                gravity: 3.721,
            },
        );
        let mut series = Series::<50>::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        causal_probe_tests::execute(&mut w, &arm, &TrialPlan::default(), &exec, &action, &mut rng, &mut series).unwrap();
        end.push(series.samples().last().unwrap()[0]);
    }
    assert!(end[0] > 1.40 && end[1] > 1.40, "the strike must move both cubes: {end:?}");
    assert!(end[0] > end[1] + 0.01, "25 kg ends at x = {}, 50 kg at x = {}", end[0], end[1]);
}
