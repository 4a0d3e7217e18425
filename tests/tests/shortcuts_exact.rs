//! Checks that the speed shortcuts (answering the environments of an action that never touches
//! the cube from a cube-only world; branching the environments of one that does at the first
//! touch) give exactly the series of the full simulation, over many random
//! actions, stiff and compliant (a contact lead), with the 1 mm sensor and with exact
//! positions, in the mass and friction cases.
use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::atomic::Ordering;

#[test]
fn shortcuts_give_the_full_simulations_series() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    for factor in [Factor::Mass, Factor::Friction] {
        for resolution in [0.001, 0.0] {
            let mut fast = scenario(factor);
            fast.sensor.resolution = resolution;
            let mut full = fast.clone();
            full.world.share_untouched = false;
            let mut a = SimBench::new(&causal_probe_tests::config(&fast), 5).unwrap();
            let mut b = SimBench::new(&causal_probe_tests::config(&full), 5).unwrap();
            a.draw(16).unwrap();
            b.draw(16).unwrap();
            assert_eq!(a.environments(), b.environments());
            let (mut touched, mut compliant_shared) = (0, 0);
            let branched = a.branched_counter();
            for k in 0..14 {
                let mut action = Action::<3>::uniform(&mut rng, -0.5, 0.5);
                if k % 4 == 0 {
                    action.steps[0] = [0.1, 0.0, -0.18]; // make sure some actions hit the cube
                }
                if k % 2 == 1 {
                    action.lead = 0.002 * k as f32; // compliant near the cube
                }
                let (mut sa, mut sb) = ([Series::<50>::new(); 16], [Series::<50>::new(); 16]);
                let (mut ca, mut cb) = ([None; 16], [None; 16]);
                let shared_before = a.shared_counter().load(Ordering::Relaxed);
                a.run(&action, &mut sa, &mut ca, &mut [TrialOutcome::default(); 16]).unwrap();
                b.run(&action, &mut sb, &mut cb, &mut [TrialOutcome::default(); 16]).unwrap();
                if a.shared_counter().load(Ordering::Relaxed) == shared_before {
                    touched += 1;
                } else if action.is_compliant() {
                    compliant_shared += 1;
                }
                assert_eq!(ca, cb);
                for i in 0..16 {
                    assert_eq!(
                        sa[i],
                        sb[i],
                        "{} resolution {resolution}: action {action:?} environment {i}",
                        factor.name()
                    );
                }
            }
            // Both paths were exercised.
            assert!(touched > 0 && touched < 14, "{} of 14 actions touched the cube", touched);
            assert!(compliant_shared > 0, "no compliant action took the shortcut");
            assert!(
                branched.load(Ordering::Relaxed) > 0,
                "{}: no environment was branched",
                factor.name()
            );
        }
    }
}
