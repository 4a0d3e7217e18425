//! Shared helpers and strategies of the core's property tests, against requirement
//! F-7 (docs/requirements.md): never a panic, never an unbounded loop, every error typed.
//! Each `core/tests/properties_*.rs` file includes this module as `mod common;`.
//!
//! Every entry point of the core is fed arbitrary values (NaN, ±inf, 1e30, `f32::MAX`,
//! negatives, huge counts) and must return, in bounded time, either a well-formed `Ok` or a
//! typed error. "Bounded time" is checked by running each call on its own thread with a
//! deadline ([`DEADLINE`]): a hang or a pathological slow path fails the case instead of
//! hanging the suite, and a panic fails it with its message.
//!
//! | file | test | cases | what is generated |
//! | --- | --- | --- | --- |
//! | `properties_ik.rs` | `ik_any_target` | 50 000 | IK targets on the reference arm, incl. NaN, ±inf, 1e30 |
//! | `properties_ik.rs` | `arm_validate_then_ik` | 10 000 | arbitrary arm models; IK on the accepted ones |
//! | `properties_trial.rs` | `trial_on_a_rig_that_answers_anything` | 5 000 | a scripted rig: arbitrary readings and errors of any kind at any call, `execute` or `run_trial` |
//! | `properties_kmeans.rs` | `kmeans_and_score_on_arbitrary_data` | 5 000 | 0..=17 series, unequal lengths, non-finite values, any k-means options; scoring |
//! | `properties_options.rs` | `fault_policy_options`, `sensor_model_options`, `trial_plan_options`, `cem_options_then_sample_and_update` | 10 000 each | arbitrary option values, then use when accepted |
//! | `properties_options.rs` | `monitor_limits_options`, `executor_options_then_one_trial` | 1 500 each | arbitrary limits / arm + plan + options, then one trial on a kinematic rig |
//! | `properties_options.rs` | `learner_options_then_steps` | 1 000 | arbitrary learner options, then up to two steps on the synthetic batch |
//! | `properties_options.rs` | `longest_accepted_trial_is_bounded`, `costliest_accepted_learner_step_is_bounded` | 1 each | the most expensive configurations the validators accept, timed |
//!
//! The regression tests at the end of `properties_ik.rs` and `properties_options.rs` keep the
//! minimal failing inputs these properties found (non-finite outputs or a broken contract,
//! never a panic or a hang), now fixed.
//!
//! Failures are not persisted to a regressions file (`failure_persistence: None`); a failing
//! case found here is kept as an explicit test in the file of its concern.
//!
//! Not every file uses every helper or strategy, hence `allow(dead_code)` here only.
#![allow(dead_code)]

use causal_probe_core::arm::ArmModel;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::Learner;
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::{ConfigError, ExecOptions, Executor};
use proptest::test_runner::TestCaseError;
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub mod strategies;

/// Longest one call into the core may take before the case counts as a hang. Every loop of
/// the core is bounded; this is generous for a debug build on a loaded 2-core machine.
pub const DEADLINE: Duration = Duration::from_secs(20);

/// The executor (checked for the reference sizes of docs/scenario.md by [`new_exec`]).
pub type Exec = Executor;
/// The reference learner type.
pub type RefLearner = Learner<3, 50, 16, 20, 20>;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// An executor checked for 3 displacement vectors and series of 50 samples.
pub fn new_exec(arm: ArmModel, plan: TrialPlan, options: ExecOptions) -> Result<Exec, ConfigError> {
    Executor::new::<3, 50>(arm, plan, options)
}

/// Runs `f` on its own thread; fails the case if it panics or does not return by `DEADLINE`.
pub fn bounded<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> Result<(T, Duration), TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let start = Instant::now();
    let handle = std::thread::spawn(move || {
        let out = f();
        let _ = tx.send(out);
    });
    match rx.recv_timeout(DEADLINE) {
        Ok(v) => {
            let _ = handle.join();
            Ok((v, start.elapsed()))
        }
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "{what}: no return within {DEADLINE:?} (hang or unbounded loop)"
        ))),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let msg = match handle.join() {
                Err(payload) => payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".to_owned()),
                Ok(()) => "thread ended without a result".to_owned(),
            };
            Err(TestCaseError::fail(format!("{what} panicked: {msg}")))
        }
    }
}

/// Largest magnitude (of an action entry or a CEM bound) for which squares and sums of a few
/// values stay finite in `f32`. Beyond it the core returns non-finite numbers (documented by
/// the regression tests at the end of `properties_ik.rs` and `properties_options.rs`), never
/// panics.
pub const TAME: f32 = 1e18;

/// Every variant of [`ErrorKind`] this test knows (the enum is `#[non_exhaustive]`).
pub const KINDS: [ErrorKind; 7] = ErrorKind::ALL;

/// True for a kind this test knows: an error of an unknown kind would not be "typed" for a
/// caller that matches on the documented kinds.
pub fn kind_known(k: ErrorKind) -> bool {
    KINDS.contains(&k)
}

pub fn finite3(v: &[f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}
