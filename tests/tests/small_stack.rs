//! R-4 (stack): a whole learner run fits in a thread with a 16 KiB stack (the flight target),
//! the learner state held outside the stack as flight software holds it in static memory (a
//! stack overflow would abort this test). Debug build: the release build needs less
//! (`causal-probe budget`).
use causal_probe_core::learner::{Learner, LearnerOptions, StopReason};
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type RefLearner = Learner<3, 50, 16, 60, 20>;

#[test]
fn learner_runs_in_a_16_kib_thread() {
    // Every option beyond the paper on (the deepest path), 60 actions. The scenario file is
    // read and the learner built here, outside the small thread: that is set-up, not flight.
    let mut s = causal_probe_tests::scenario(causal_probe_sim::scenario::Factor::Mass);
    s.learning.actions = 60;
    s.learning.rescore = 2; // measured, off by default: on here (its path is deeper)
    let opts: LearnerOptions = causal_probe_tests::config(&s).learner();
    assert!(opts.keep_best && opts.rescore > 0 && opts.first_actions > 0);
    let mut learner: Box<RefLearner> = Box::new(RefLearner::new(opts).unwrap());
    let mut batch: Box<SyntheticBatch<16>> = Box::new(SyntheticBatch::new(2));
    let run = move || {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let reason = learner.run(&mut *batch, &mut rng).unwrap();
        (reason, learner.last_best().map(|b| b.score.reward))
    };
    let handle = std::thread::Builder::new().stack_size(16 * 1024).spawn(run).unwrap();
    let (reason, best) = handle.join().unwrap();
    assert_eq!(reason, StopReason::Iterations);
    assert!(best.unwrap() > 0.9);
}
