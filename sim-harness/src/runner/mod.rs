//! Runs of the learner on the simulated bench: one run = one seed = the whole CEM loop, then
//! the final best action scored on fresh held-out environments it never saw.

pub mod gap;
mod heldout;
mod stop;

pub use heldout::{HeldOut, class_accuracy, evaluate_heldout, heldout_batches};
pub use stop::{Bench, RunError, SeedStop};

use crate::bench::SimBench;
use crate::inject::Injected;
use crate::scenario::{RunConfig, Scenario};
use crate::world::ArmAsset;
use crate::{SimLearned, SimLearner};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::learner::{IterationRecord, LearnerError, Progress};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::Arc;
use std::time::Instant;

/// Everything one seed produced.
#[derive(Clone, Debug)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Per-iteration history.
    pub history: Vec<IterationRecord>,
    /// Best action of the last iteration (the paper's reported result).
    pub final_best: Option<SimLearned>,
    /// Best action of any iteration.
    pub best_ever: Option<SimLearned>,
    /// Why learning ended.
    pub stop: SeedStop,
    /// Held-out evaluation of `final_best`.
    pub heldout: HeldOut,
    /// Rollouts run (learning and held-out).
    pub rollouts: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Every fault counted, learning and held-out evaluation together.
    pub faults: FaultCounts,
    /// Faults the harness injected (the ground truth; zero when injection is off).
    pub injected: Injected,
}

impl SeedResult {
    /// The last iteration's record.
    pub fn last(&self) -> Option<&IterationRecord> {
        self.history.last()
    }
}

/// Loads the asset of a scenario once, to share between seeds.
///
/// # Errors
/// [`RunError::Sim`] for an unusable asset.
pub fn load_asset(scenario: &Scenario) -> Result<Arc<ArmAsset>, RunError> {
    scenario.arm_asset().map(Arc::new).map_err(|e| RunError::Sim(e.into()))
}

/// Runs the learner for one seed, calling `on_iteration` after each iteration.
///
/// # Errors
/// [`RunError`] when the learner cannot run or the bench fails fatally.
pub fn run_seed(
    scenario: &RunConfig,
    asset: &Arc<ArmAsset>,
    seed: u64,
    on_iteration: impl FnMut(&IterationRecord),
) -> Result<SeedResult, RunError> {
    let started = Instant::now();
    let mut bench = SimBench::with_asset(scenario, Arc::clone(asset), seed).map_err(RunError::Sim)?;
    learn_seed(&mut bench, scenario, seed, on_iteration, started)
}

/// Runs the learner for one seed on `bench` (fresh for this seed) and scores its final best
/// action on held-out environments; `started` is when the seed began.
///
/// # Errors
/// [`RunError`] when the learner cannot run or the bench fails fatally.
pub fn learn_seed<B: Bench>(
    bench: &mut B,
    scenario: &RunConfig,
    seed: u64,
    mut on_iteration: impl FnMut(&IterationRecord),
    started: Instant,
) -> Result<SeedResult, RunError> {
    let each = |learner: &SimLearner| {
        if let Some(r) = learner.history().last() {
            on_iteration(r);
        }
    };
    learn_seed_watched(bench, scenario, seed, each, started)
}

/// [`learn_seed`], calling `watch` with the learner after each iteration (its actions and
/// rewards, its best) instead of with the iteration's record alone.
///
/// # Errors
/// As [`learn_seed`].
pub fn learn_seed_watched<B: Bench>(
    bench: &mut B,
    scenario: &RunConfig,
    seed: u64,
    mut watch: impl FnMut(&SimLearner),
    started: Instant,
) -> Result<SeedResult, RunError> {
    let options = scenario.learner();
    let mut learner: Box<SimLearner> = Box::new(SimLearner::new(options).map_err(LearnerError::widen)?);
    learner.propose(scenario.proposals()).map_err(RunError::Propose)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let last_failure = |bench: &B| bench.last_failure().map(ToString::to_string);
    let mut stop = loop {
        let progress = match learner.step(&mut *bench, &mut rng) {
            Ok(p) => p,
            Err(LearnerError::Faults(f)) => {
                break SeedStop::Faults {
                    kind: f.kind,
                    consecutive: f.consecutive,
                    last: last_failure(bench),
                };
            }
            Err(e) => return Err(e.into()),
        };
        watch(&learner);
        if let Progress::Done(reason) = progress {
            break SeedStop::Finished(reason);
        }
    };
    let final_best = learner.last_best().copied();
    let mut faults = *learner.faults();
    if learner.best_ever().is_none() && stop.finished() {
        stop = SeedStop::NothingScored {
            failed: learner.history().iter().map(|h| h.failed).sum(),
            last: last_failure(bench),
        };
    }
    let heldout = match &final_best {
        Some(b) if stop.finished() => evaluate_heldout(bench, b, scenario, &mut rng, &mut faults)?,
        _ => HeldOut::none(),
    };
    Ok(SeedResult {
        seed,
        history: learner.history().to_vec(),
        final_best,
        best_ever: learner.best_ever().copied(),
        stop,
        heldout,
        rollouts: bench.rollouts(),
        seconds: started.elapsed().as_secs_f64(),
        faults,
        injected: bench.injected(),
    })
}
