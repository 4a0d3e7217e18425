//! Checks that a whole learner run, with the learner itself on the stack, fits in a thread
//! with a 64 KiB stack (a stack overflow would abort this test).
use causal_probe_core::learner::{Learner, LearnerOptions, StopReason};
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn learner_runs_in_a_64_kib_thread() {
    let run = || {
        // Every option beyond the paper on (the deepest path), 60 actions.
        let mut s = causal_probe_tests::scenario(causal_probe_sim::scenario::Factor::Mass);
        s.learning.actions = 60;
        s.learning.rescore = 2; // measured, off by default: on here (its path is deeper)
        let opts: LearnerOptions = causal_probe_tests::config(&s).learner();
        assert!(opts.keep_best && opts.rescore > 0 && opts.first_actions > 0);
        let mut learner = Learner::<3, 50, 16, 60, 20>::new(opts).unwrap();
        let mut batch = SyntheticBatch::<16>::new(2);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let reason = learner.run(&mut batch, &mut rng).unwrap();
        (reason, learner.last_best().map(|b| b.score.reward))
    };
    let handle = std::thread::Builder::new().stack_size(64 * 1024).spawn(run).unwrap();
    let (reason, best) = handle.join().unwrap();
    assert_eq!(reason, StopReason::Iterations);
    assert!(best.unwrap() > 0.9);
}
