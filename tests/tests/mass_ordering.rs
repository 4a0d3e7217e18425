//! Checks that with one fixed striking action a 25 kg cube ends farther than a 50 kg one.
use causal_probe_core::trajectory::Action;
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::EnvParams;
use causal_probe_tests::{accurate_scenario, scenario, spec};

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
    let config = causal_probe_tests::config(&s);
    let spec = spec(&config);
    // Drop to the cube's mid-height, strike forward, pull back.
    let action = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]);
    let mut end = Vec::new();
    for mass in [25.0f32, 50.0] {
        let env = EnvParams {
            mass,
            friction: 0.5,
            gravity: 3.721,
        };
        end.push(causal_probe_tests::last_sample(&config, &spec, env, &action)[0]);
    }
    assert!(end[0] > 1.40 && end[1] > 1.40, "the strike must move both cubes: {end:?}");
    assert!(end[0] > end[1] + 0.01, "25 kg ends at x = {}, 50 kg at x = {}", end[0], end[1]);
}
