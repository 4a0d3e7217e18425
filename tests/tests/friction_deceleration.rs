//! Checks that a cube launched across the ground decelerates at mu * g within 3%, for
//! mu in {0.4, 0.6} and g in {1.625, 3.721}, and that the contact frictions are exactly mu
//! (cube-ground) and 0.5 (arm-cube).
use causal_probe_core::hal::{ControlClock, TrialSetup};
use causal_probe_core::ik;
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::{EnvParams, World};
use causal_probe_tests::{accurate_scenario, scenario, spec};

#[test]
fn sliding_cube_decelerates_at_mu_g() {
    sliding_cube_decelerates_at_mu_g_on(scenario(Factor::Friction));
}

/// The same check on the accurate physics (`--physics accurate`).
#[test]
fn sliding_cube_decelerates_at_mu_g_accurate_physics() {
    sliding_cube_decelerates_at_mu_g_on(accurate_scenario(Factor::Friction));
}

fn sliding_cube_decelerates_at_mu_g_on(s: Scenario) {
    let spec = spec(&causal_probe_tests::config(&s));
    let arm = spec.asset.arm;
    let start = ik::solve(&arm, &causal_probe_core::Vec3::new(1.0, 0.0, 0.3), &Default::default()).unwrap();
    for mu in [0.4f32, 0.6] {
        for g in [1.625f32, 3.721] {
            let mut w = World::new(
                spec.clone(),
                EnvParams {
                    mass: 50.0,
                    friction: mu,
                    gravity: g,
                },
            );
            w.start_trial(&start.angles).unwrap();
            for _ in 0..24 {
                w.wait_tick().unwrap(); // settle on the ground
            }
            w.set_cube_velocity([1.5, 0.0, 0.0]).unwrap();
            w.wait_tick().unwrap();
            let v0 = w.cube_velocity().unwrap()[0];
            let ticks = 48;
            for _ in 0..ticks {
                w.wait_tick().unwrap();
            }
            let v1 = w.cube_velocity().unwrap()[0];
            assert!(v1 > 0.05, "cube stopped too early (mu {mu}, g {g}): {v0} -> {v1}");
            let decel = (v0 - v1) / (ticks as f32 / 240.0);
            let want = mu * g;
            let rel = (decel - want).abs() / want;
            assert!(
                rel < 0.03,
                "mu {mu} g {g}: deceleration {decel:.4} vs mu g {want:.4} ({:.1}% off)",
                100.0 * rel
            );
            let frictions = w.contact_frictions().unwrap();
            let cube_ground: Vec<f32> = frictions.iter().filter(|(n, _)| n == "cube-ground").map(|f| f.1).collect();
            assert!(!cube_ground.is_empty(), "no cube-ground contact: {frictions:?}");
            assert!(cube_ground.iter().all(|&f| f == mu), "cube-ground friction {cube_ground:?} vs {mu}");
        }
    }
}

#[test]
fn arm_cube_friction_is_half_whatever_mu() {
    arm_cube_friction_is_half_whatever_mu_on(scenario(Factor::Friction));
}

/// The same check on the accurate physics (`--physics accurate`).
#[test]
fn arm_cube_friction_is_half_whatever_mu_accurate_physics() {
    arm_cube_friction_is_half_whatever_mu_on(accurate_scenario(Factor::Friction));
}

fn arm_cube_friction_is_half_whatever_mu_on(s: Scenario) {
    use causal_probe_core::trajectory::{Action, TrialPlan};
    let spec = spec(&causal_probe_tests::config(&s));
    let (arm, exec) = (spec.asset.arm, causal_probe_tests::config(&s).exec());
    // Press the end effector down onto the cube's top face and look at the contact.
    for mu in [0.4f32, 0.6] {
        let mut w = World::new(
            spec.clone(),
            EnvParams {
                mass: 50.0,
                friction: mu,
                gravity: 3.721,
            },
        );
        let plan = TrialPlan::default();
        let action = Action::stiff([[0.4, 0.0, 0.0], [0.0, 0.0, -0.2], [0.0, 0.0, 0.0]]);
        let mut series = causal_probe_core::series::Series::<50>::new();
        let mut rng = <rand_xoshiro::Xoshiro256PlusPlus as rand_core::SeedableRng>::seed_from_u64(0);
        causal_probe_tests::execute(&mut w, &arm, &plan, &exec, &action, &mut rng, &mut series).unwrap();
        let frictions = w.contact_frictions().unwrap();
        let arm_cube: Vec<f32> = frictions.iter().filter(|(n, _)| n == "arm-cube").map(|f| f.1).collect();
        assert!(!arm_cube.is_empty(), "no arm-cube contact at the end: {frictions:?}");
        assert!(arm_cube.iter().all(|&f| f == 0.5), "arm-cube friction {arm_cube:?}");
    }
}
