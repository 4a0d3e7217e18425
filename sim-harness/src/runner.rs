//! Runs of the learner on the simulated bench: one run = one seed = the whole CEM loop, then
//! the final best action scored on fresh held-out environments it never saw.

use crate::bench::{BenchError, Environment, SimBench};
use crate::inject::Injected;
use crate::scenario::{RunConfig, Scenario};
use crate::world::{ArmAsset, SimError};
use crate::{HELDOUT, SAMPLES, SimLearned, SimLearner, SimSeries};
use causal_probe_core::fault::{FaultCounts, FaultStop};
use causal_probe_core::hal::Environments;
use causal_probe_core::learner::{Evaluator, IterationRecord, LearnerError, Progress, Scored, StopReason};
use causal_probe_core::score::Score;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;
use std::time::Instant;

/// Why a run failed.
#[derive(Debug)]
pub enum RunError {
    /// The arm asset could not be loaded.
    Sim(SimError),
    /// The learner failed (bad options, a fatal bench error, or too many faults).
    Learner(LearnerError<BenchError>),
    /// The learner stopped on faults (too many failed trials in a row).
    Faults {
        /// What the learner counted.
        stop: FaultStop,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
    /// Learning ended without a single scored action.
    NothingLearned {
        /// Failed actions.
        failed: u32,
        /// The faults counted.
        faults: FaultCounts,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim(e) => write!(f, "{e}"),
            Self::Learner(LearnerError::Batch(e)) => write!(f, "bench failed: {e}"),
            Self::Learner(e) => write!(f, "{e}"),
            Self::Faults { stop, last } => write!(f, "{stop}; last failure: {}", last.as_deref().unwrap_or("none")),
            Self::NothingLearned { failed, faults, last } => write!(
                f,
                "no action could be scored: {failed} actions failed (faults: {}; last failure: {})",
                crate::report::faults_line(faults),
                last.as_deref().unwrap_or("none")
            ),
        }
    }
}

impl std::error::Error for RunError {}

impl From<LearnerError<BenchError>> for RunError {
    fn from(e: LearnerError<BenchError>) -> Self {
        Self::Learner(e)
    }
}

/// The held-out evaluation of an action.
#[derive(Clone, Debug)]
pub struct HeldOut {
    /// Its score, or `None` when a trial failed.
    pub score: Option<Score>,
    /// The environments it ran in.
    pub environments: Vec<Environment>,
    /// Their series.
    pub series: Vec<SimSeries>,
    /// Their cluster labels.
    pub labels: Vec<u8>,
    /// Held-out environments run (the length of `environments`, unless the result was read
    /// back from a file, which keeps the scores but not the series).
    pub count: usize,
}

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
    /// Why learning stopped.
    pub stop: StopReason,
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
    ArmAsset::load(&scenario.urdf_path(), scenario.world.arm_friction as f32)
        .map(Arc::new)
        .map_err(RunError::Sim)
}

/// What a learning run needs of a bench beyond the batch interface: the simulated bench in
/// this process, or a plant over a HIL link.
pub trait Bench: Environments<Error = BenchError> {
    /// The current environments (after a draw and a batch).
    fn environments(&self) -> &[Environment];
    /// The latest failed trial and its reason.
    fn last_failure(&self) -> Option<&BenchError>;
    /// Faults the harness injected (zero when none).
    fn injected(&self) -> Injected;
    /// Rollouts run so far.
    fn rollouts(&self) -> u64;
}

impl Bench for SimBench {
    fn environments(&self) -> &[Environment] {
        SimBench::environments(self)
    }
    fn last_failure(&self) -> Option<&BenchError> {
        SimBench::last_failure(self)
    }
    fn injected(&self) -> Injected {
        SimBench::injected(self)
    }
    fn rollouts(&self) -> u64 {
        self.rollout_counter().load(std::sync::atomic::Ordering::Relaxed)
    }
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
    let options = scenario.learner();
    let mut learner: Box<SimLearner> = Box::new(SimLearner::new(options).map_err(LearnerError::widen)?);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let stop = loop {
        let progress = match learner.step(&mut *bench, &mut rng) {
            Ok(p) => p,
            Err(LearnerError::Faults(stop)) => {
                return Err(RunError::Faults {
                    stop,
                    last: bench.last_failure().map(ToString::to_string),
                });
            }
            Err(e) => return Err(e.into()),
        };
        if let Some(r) = learner.history().last() {
            on_iteration(r);
        }
        if let Progress::Done(reason) = progress {
            break reason;
        }
    };
    let final_best = learner.last_best().copied();
    let mut faults = *learner.faults();
    let heldout = match &final_best {
        Some(b) => evaluate_heldout(bench, b, scenario, &mut rng, &mut faults)?,
        None if learner.best_ever().is_none() => {
            return Err(RunError::NothingLearned {
                failed: learner.history().iter().map(|h| h.failed).sum(),
                faults,
                last: bench.last_failure().map(ToString::to_string),
            });
        }
        None => HeldOut {
            score: None,
            environments: Vec::new(),
            series: Vec::new(),
            labels: Vec::new(),
            count: 0,
        },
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

/// Scores `learned.action` on the scenario's number of fresh held-out environments, adding
/// the faults of its trials to `faults`.
///
/// # Errors
/// [`RunError::Learner`] for a fatal bench error.
pub fn evaluate_heldout<B: Bench>(
    bench: &mut B,
    learned: &SimLearned,
    scenario: &RunConfig,
    rng: &mut Xoshiro256PlusPlus,
    faults: &mut FaultCounts,
) -> Result<HeldOut, RunError> {
    let n = scenario.learning.heldout_environments;
    let mut eval: Box<Evaluator<SAMPLES, HELDOUT>> = Box::default();
    let scored = eval.evaluate(&mut *bench, &learned.action, n, &scenario.learner(), rng)?;
    for o in &eval.outcomes[..n] {
        faults.add(&o.faults);
    }
    Ok(HeldOut {
        score: match scored {
            Scored::Ok(s) => Some(s),
            Scored::Failed(_) => None,
        },
        environments: bench.environments().to_vec(),
        series: eval.series[..n].to_vec(),
        labels: eval.clustering.labels().to_vec(),
        count: n,
    })
}

/// Mean of an iterator of numbers (NaN when empty).
pub fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Reward, F1 and silhouette: one score, or a mean of scores over seeds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rfs {
    /// Reward R = 0.7 F + 0.3 S.
    pub reward: f64,
    /// F1 score (0 when the classes were unknown).
    pub f1: f64,
    /// Silhouette.
    pub silhouette: f64,
}

impl Rfs {
    /// A score as R, F, S (a missing F1 counts 0).
    pub fn of(s: Score) -> Self {
        Self {
            reward: f64::from(s.reward),
            f1: f64::from(s.f1.unwrap_or(0.0)),
            silhouette: f64::from(s.silhouette),
        }
    }

    /// The mean of each field.
    pub fn mean(scores: &[Rfs]) -> Self {
        Self {
            reward: mean(scores.iter().map(|s| s.reward)),
            f1: mean(scores.iter().map(|s| s.f1)),
            silhouette: mean(scores.iter().map(|s| s.silhouette)),
        }
    }

    /// The bits of the three numbers, for exact comparison.
    pub fn bits(&self) -> [u64; 3] {
        [self.reward.to_bits(), self.f1.to_bits(), self.silhouette.to_bits()]
    }
}

/// Each seed's final score: the last iteration's best action (zero for a seed with no history).
pub fn final_scores(results: &[SeedResult]) -> Vec<Rfs> {
    results
        .iter()
        .map(|r| Rfs::of(r.last().map(|l| l.best).unwrap_or_default()))
        .collect()
}

/// Each seed's held-out score (a failed held-out run counts as R = F = S = 0).
pub fn heldout_scores(results: &[SeedResult]) -> Vec<Rfs> {
    results.iter().map(|r| r.heldout.score.map(Rfs::of).unwrap_or_default()).collect()
}

/// The mean final (best of last iteration) R, F, S over seeds.
pub fn mean_final(results: &[SeedResult]) -> Rfs {
    Rfs::mean(&final_scores(results))
}

/// The mean held-out R, F, S over seeds (a failed held-out run counts as R = F = S = 0).
pub fn mean_heldout(results: &[SeedResult]) -> Rfs {
    Rfs::mean(&heldout_scores(results))
}

/// The mean over seeds of the last iteration's mean R, F, S.
pub fn mean_last_iteration(results: &[SeedResult]) -> Rfs {
    let last: Vec<Rfs> = results
        .iter()
        .filter_map(|r| r.last())
        .map(|l| Rfs {
            reward: f64::from(l.mean_reward),
            f1: f64::from(l.mean_f1.unwrap_or(0.0)),
            silhouette: f64::from(l.mean_silhouette),
        })
        .collect();
    Rfs::mean(&last)
}

/// Half-width of the 95% confidence interval of the mean of `values` (Student's t; NaN for
/// fewer than two values).
pub fn ci95_half_width(values: &[f64]) -> f64 {
    // Two-sided 97.5% quantiles of Student's t for 1..=30 degrees of freedom, then the normal.
    const T975: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101,
        2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    let n = values.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = mean(values.iter().copied());
    let var = values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64;
    let t = T975.get(n - 2).copied().unwrap_or(1.960);
    t * (var / n as f64).sqrt()
}

/// Mean best reward per iteration over seeds (a seed that stopped early holds its last value).
pub fn mean_curve(results: &[SeedResult], iterations: usize) -> Vec<f64> {
    (0..iterations)
        .map(|i| {
            mean(
                results
                    .iter()
                    .filter_map(|r| r.history.get(i).or(r.history.last()))
                    .map(|h| f64::from(h.best.reward)),
            )
        })
        .collect()
}
