//! Checks that a whole learner run on the synthetic batch makes zero heap allocations (a
//! counting global allocator), and that the counter does see allocations when there are some.
use causal_probe_core::learner::{Learner, LearnerOptions, StopReason};
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

type L = Learner<3, 50, 16, 20, 20>;

#[test]
fn learner_run_allocates_nothing() {
    // Everything is built before counting starts; the learner lives on this thread's stack.
    // The paper's method, then every option beyond it on.
    for options in [LearnerOptions::default(), default_profile(20)] {
        runs_without_allocating(options);
    }
}

/// The default profile's learner options (the shipped scenario's) and `rescore`, with `actions` actions.
fn default_profile(actions: usize) -> LearnerOptions {
    let mut s = causal_probe_tests::scenario(causal_probe_sim::scenario::Factor::Mass);
    s.learning.actions = actions;
    s.learning.first_actions = s.learning.first_actions.min(actions);
    s.learning.rescore = 2; // measured, off by default: on here, so that its path is covered
    let o = s.learner_options();
    assert!(o.keep_best && o.rescore > 0 && o.cem.hold_when_uninformative, "{o:?}");
    o
}

fn runs_without_allocating(options: LearnerOptions) {
    let mut learner = L::new(options).unwrap();
    let mut batch = SyntheticBatch::<16>::new(7);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let reason = learner.run(&mut batch, &mut rng);
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(reason, Ok(StopReason::Iterations));
    assert_eq!(after - before, 0, "the learner allocated {} times", after - before);
    let evaluations: usize = (1..=20).map(|i| options.evaluations_in(i)).sum();
    assert!(learner.history().len() == 20 && batch.rollouts == (evaluations * 16) as u64);
    // The counter works: a Vec allocates.
    let v: Vec<u8> = Vec::with_capacity(16);
    std::hint::black_box(&v);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after);
}
