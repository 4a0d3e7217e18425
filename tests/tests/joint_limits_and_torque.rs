//! Checks that over random actions the joint angles never leave their ranges by more than
//! 0.5 degrees and the servo torque never exceeds the joint's limit.
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::{EnvParams, World};
use causal_probe_tests::{Recorder, accurate_scenario, scenario, spec};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn random_actions_respect_ranges_and_torque_limits() {
    random_actions_respect_ranges_and_torque_limits_on(scenario(Factor::Mass));
}

/// The same check on the accurate physics (`--physics accurate`).
#[test]
fn random_actions_respect_ranges_and_torque_limits_accurate_physics() {
    random_actions_respect_ranges_and_torque_limits_on(accurate_scenario(Factor::Mass));
}

fn random_actions_respect_ranges_and_torque_limits_on(s: Scenario) {
    let spec = spec(&causal_probe_tests::config(&s));
    let config = causal_probe_tests::config(&s);
    let (arm, exec) = (config.arm(spec.asset.arm), config.exec());
    let plan = TrialPlan::default();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let tol = 0.5f32.to_radians();
    let mut saturated = 0;
    for trial in 0..24 {
        let action = Action::<3>::uniform(&mut rng, -0.5, 0.5);
        let mass = if trial % 2 == 0 { 25.0 } else { 50.0 };
        let mut rec = Recorder::new(World::new(
            spec.clone(),
            EnvParams {
                mass,
                friction: 0.5,
                gravity: 3.721,
            },
        ));
        let mut series = Series::<50>::new();
        causal_probe_tests::execute(&mut rec, &arm, &plan, &exec, &action, &mut rng, &mut series).unwrap();
        for (tick, t) in rec.frames().iter().enumerate() {
            for j in 0..3 {
                let lim = arm.joints[j];
                assert!(
                    lim.contains(t.joints.angles[j], tol),
                    "trial {trial} tick {tick}: joint {j} at {:.2} deg outside [{:.1}, {:.1}]",
                    t.joints.angles[j].to_degrees(),
                    lim.lower.to_degrees(),
                    lim.upper.to_degrees()
                );
                assert!(
                    t.torque[j].abs() <= lim.max_torque,
                    "trial {trial} tick {tick}: joint {j} torque {} > {}",
                    t.torque[j],
                    lim.max_torque
                );
                if t.torque[j].abs() == lim.max_torque {
                    saturated += 1;
                }
            }
        }
    }
    // The limit is reached (so the check is not vacuous) on some ticks of random actions.
    assert!(saturated > 0);
}
