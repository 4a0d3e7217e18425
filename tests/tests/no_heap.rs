//! C-2: a whole learner run on the synthetic batch makes zero heap allocations (a counting
//! global allocator), and the counter does see allocations when there are some.
//!
//! Only the learner's own thread is counted: the test harness's other threads allocate now and
//! then, which made the count flaky when it was process-wide (regression:
//! `counting_ignores_other_threads`).
use causal_probe_core::learner::{Learner, LearnerOptions, StopReason};
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// True on the thread whose allocations are counted (const-initialised: no allocation).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

/// The two tests read the one counter: one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Counts one allocation if this thread is counted.
fn count() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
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
    let o = causal_probe_tests::config(&s).learner();
    assert!(o.keep_best && o.rescore > 0 && o.cem.hold_when_uninformative, "{o:?}");
    o
}

fn runs_without_allocating(options: LearnerOptions) {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut learner = L::new(options).unwrap();
    let mut batch = SyntheticBatch::<16>::new(7);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(true));
    let reason = learner.run(&mut batch, &mut rng);
    COUNTED.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(reason, Ok(StopReason::Iterations));
    assert_eq!(after - before, 0, "the learner allocated {} times", after - before);
    let evaluations: usize = (1..=20).map(|i| options.evaluations_in(i)).sum();
    assert!(learner.history().len() == 20 && batch.rollouts == (evaluations * 16) as u64);
    // The counter works: a Vec allocates.
    COUNTED.with(|c| c.set(true));
    let v: Vec<u8> = Vec::with_capacity(16);
    std::hint::black_box(&v);
    COUNTED.with(|c| c.set(false));
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after);
}

#[test]
fn counting_ignores_other_threads() {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let other = std::thread::spawn(|| std::hint::black_box(vec![0u8; 64]).len());
    assert_eq!(other.join().unwrap(), 64);
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        before,
        "another thread's allocations were counted"
    );
}
