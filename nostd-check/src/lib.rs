//! Proof that `causal-probe-core` needs neither std nor alloc, and cannot panic: a `#![no_std]`
//! static library with its own panic handler that links the core and runs the whole learner on
//! the synthetic batch and a monitored trial on the kinematic rig. If the core (or a
//! dependency) pulled in std, the two panic handlers would collide and this crate would not
//! build; if it needed a heap, linking would need an allocator.
//!
//! Panic-free: the panic handler calls `causal_probe_panic_path_is_linked`, a symbol defined
//! nowhere. The C program links with `--gc-sections`, so the link succeeds only if the
//! optimiser removed every path to a panic from the code the C program calls (the technique of
//! the `no-panic` crate, applied to the whole linked flight code).
//!
//! Build it on its own (so workspace feature unification cannot switch std on):
//! `cargo build -p causal-probe-nostd-check --profile nostd`.
#![no_std]

use causal_probe_core::arm::ArmModel;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::JointState;
use causal_probe_core::learner::{Learner, LearnerOptions};
use causal_probe_core::series::Series;
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{ExecOptions, Executor, Step, TickInput};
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

/// Runs `trials` monitored trials (with retries) on the kinematic rig, the action scaled by
/// `scale`; returns the samples recorded in the last one (or -1 on error).
#[allow(unsafe_code)] // `no_mangle` only: an exported C symbol, no unsafe operation.
#[unsafe(no_mangle)]
pub extern "C" fn causal_probe_selftest_trial(trials: u32, scale: f32) -> i32 {
    let Ok(exec) = Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), ExecOptions::default()) else {
        return -1;
    };
    let action = Action {
        steps: [[0.3 * scale, 0.1, -0.4], [0.2, -0.4 * scale, 0.1], [-0.5, 0.2, 0.4 * scale]],
    };
    let mut rig = KinematicRig {
        object: [1.4, 0.0, 0.125],
        ..KinematicRig::default()
    };
    let noise = Xoshiro256PlusPlus::seed_from_u64(u64::from(trials));
    let mut series = Series::<50>::new();
    let mut faults = FaultCounts::ZERO;
    let mut len = -1;
    for _ in 0..trials.min(1000) {
        len = match exec.run_trial(&mut rig, &action, &noise, &mut series, &mut faults) {
            Ok(_) => i32::try_from(series.len()).unwrap_or(-1),
            Err(_) => -1,
        };
    }
    len
}

/// Runs the learning loop of [`causal_probe_selftest`] with a checkpoint after `at` steps,
/// restored into a fresh learner that finishes the run; returns the final best reward times
/// 1000 (the same as without the checkpoint), or -1 on error.
#[allow(unsafe_code)] // `no_mangle` only: an exported C symbol, no unsafe operation.
#[unsafe(no_mangle)]
pub extern "C" fn causal_probe_selftest_checkpoint(seed: u64, at: u32) -> i32 {
    let Ok(mut learner) = ReferenceLearner::new(LearnerOptions::default()) else {
        return -1;
    };
    let mut batch = SyntheticBatch::<16>::new(seed);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..at.min(20) {
        if learner.step(&mut batch, &mut rng).is_err() {
            return -1;
        }
    }
    let mut buf = [0u8; ReferenceLearner::CHECKPOINT_SIZE];
    if learner.checkpoint(&mut buf).is_err() {
        return -1;
    }
    let Ok(mut restored) = ReferenceLearner::restore(&buf) else {
        return -1;
    };
    if restored.run(&mut batch, &mut rng).is_err() {
        return -1;
    }
    restored.last_best().map_or(-1, |b| (b.score.reward * 1000.0) as i32)
}

/// One host-driven trial on a kinematic arm (the host loop of a flight component's rate
/// group); returns the samples recorded, or -1 on error.
#[allow(unsafe_code)] // `no_mangle` only: an exported C symbol, no unsafe operation.
#[unsafe(no_mangle)]
pub extern "C" fn causal_probe_selftest_machine(scale: f32) -> i32 {
    let Ok(exec) = Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), ExecOptions::default()) else {
        return -1;
    };
    let action = Action {
        steps: [[0.3 * scale, 0.1, -0.4], [0.2, -0.4 * scale, 0.1], [-0.5, 0.2, 0.4 * scale]],
    };
    let Ok(mut trial) = exec.trial::<3, 50>(&action) else {
        return -1;
    };
    let (mut noise, mut faults) = (Xoshiro256PlusPlus::seed_from_u64(7), FaultCounts::ZERO);
    let Ok(mut cmd) = trial.begin(Ok([1.4, 0.0, 0.125])) else {
        return -1;
    };
    for _ in 0..trial.planned_ticks() {
        let input = TickInput {
            period: None,
            joints: JointState {
                angles: cmd,
                rates: [0.0; 3],
            },
            object: Ok([1.4, 0.0, 0.125]),
        };
        match trial.tick(&input, &mut noise, &mut faults) {
            Ok(Step::Command(next)) => cmd = next,
            Ok(Step::Done(_)) => return i32::try_from(trial.series().len()).unwrap_or(-1),
            Err(_) => return -1,
        }
    }
    -1
}

#[allow(unsafe_code)] // declaring the undefined symbol; calling it is safe (it never runs).
unsafe extern "C" {
    /// Defined nowhere: referenced only if a panic path survives optimisation.
    safe fn causal_probe_panic_path_is_linked() -> !;
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    causal_probe_panic_path_is_linked()
}
