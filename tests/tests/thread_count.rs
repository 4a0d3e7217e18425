//! Checks that a batch's series do not depend on the number of threads the bench runs on (the
//! first environments run one per thread before the untouched-cube shortcut or the branching at
//! the first touch decides).
use causal_probe_core::batch::Environments;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The series of `actions`, run one after another on a bench in a pool of `threads`.
fn batches(factor: Factor, actions: &[Action<3>], threads: usize) -> Vec<[Series<50>; 16]> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut bench = SimBench::new(&causal_probe_tests::config(&scenario(factor)), 8).unwrap();
        bench.draw(16).unwrap();
        actions
            .iter()
            .map(|a| {
                let mut series = [Series::<50>::new(); 16];
                let mut classes = [None; 16];
                let mut outcomes = vec![causal_probe_core::batch::TrialOutcome::default(); classes.len()];
                bench.run(a, &mut series, &mut classes, &mut outcomes).unwrap();
                series
            })
            .collect()
    })
}

#[test]
fn series_do_not_depend_on_the_thread_count() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(77);
    let actions: Vec<Action<3>> = (0..6)
        .map(|k| {
            let mut a = Action::<3>::uniform(&mut rng, -0.5, 0.5);
            if k % 2 == 0 {
                a.steps[0] = [0.0, 0.0, -0.18]; // some actions strike the cube
                a.steps[1][0] = 0.5;
            }
            a
        })
        .collect();
    for factor in [Factor::Mass, Factor::Friction, Factor::Gravity] {
        let one = batches(factor, &actions, 1);
        assert_eq!(one, batches(factor, &actions, 3), "{factor:?}: 1 vs 3 threads");
        let moved = one.iter().filter(|b| b.iter().any(|s| s.samples()[49][0] > 1.41)).count();
        assert!(moved >= 2 && moved < actions.len(), "{factor:?}: {moved} batches moved the cube");
    }
}
