//! Proof that `causal-probe-core` needs neither std nor alloc: a `#![no_std]` static library
//! with its own panic handler that links the core and runs the whole learner on the synthetic
//! batch. If the core (or a dependency) pulled in std, the two panic handlers would collide
//! and this crate would not build; if it needed a heap, linking would need an allocator.
//!
//! Build it on its own (so workspace feature unification cannot switch std on):
//! `cargo build -p causal-probe-nostd-check --profile nostd`.
#![no_std]

use causal_probe_core::learner::{Learner, LearnerOptions};
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The learner state at the reference capacities, in static memory rather than on the stack.
type ReferenceLearner = Learner<3, 50, 16, 60, 20>;

/// Runs a whole learning loop; returns the final best reward times 1000 (or -1 on error).
#[allow(unsafe_code)] // `no_mangle` only: an exported C symbol, no unsafe operation.
#[unsafe(no_mangle)]
pub extern "C" fn causal_probe_selftest(seed: u64) -> i32 {
    let Ok(mut learner) = ReferenceLearner::new(LearnerOptions::default()) else {
        return -1;
    };
    let mut batch = SyntheticBatch::<16>::new(seed);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    if learner.run(&mut batch, &mut rng).is_err() {
        return -1;
    }
    learner.last_best().map_or(-1, |b| (b.score.reward * 1000.0) as i32)
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}
