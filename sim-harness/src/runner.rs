//! Runs of the learner on the simulated bench: one run = one seed = the whole CEM loop, then
//! the final best action scored on fresh held-out environments it never saw.

use crate::bench::{BenchError, Environment, SimBench};
use crate::inject::Injected;
use crate::scenario::{RunConfig, Scenario};
use crate::world::{ArmAsset, SimError};
use crate::{HELDOUT_BATCH, SAMPLES, SimLearned, SimLearner, SimSeries};
use causal_probe_core::batch::{Environments, TrialStatus};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{Evaluator, IterationRecord, LearnerError, Progress, Scored, StopReason};
use causal_probe_core::score::Score;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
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
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim(e) => write!(f, "{e}"),
            Self::Learner(LearnerError::Batch(e)) => write!(f, "bench failed: {e}"),
            Self::Learner(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<LearnerError<BenchError>> for RunError {
    fn from(e: LearnerError<BenchError>) -> Self {
        Self::Learner(e)
    }
}

/// Why a seed's learning ended: it finished, or it stopped early and keeps what it learned.
#[derive(Clone, Debug, PartialEq)]
pub enum SeedStop {
    /// Learning finished (every iteration ran, or the target was reached).
    Finished(StopReason),
    /// The learner stopped on faults (too many failed trials in a row): the iterations before
    /// are kept, the held-out evaluation is not run.
    Faults {
        /// The kind of the last failure.
        kind: ErrorKind,
        /// Failed trials in a row.
        consecutive: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
    /// Learning ended without a single scored action.
    NothingScored {
        /// Failed actions.
        failed: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
}

impl SeedStop {
    /// True when learning finished; a seed that stopped early is not a result (a `--resume`
    /// runs it again).
    pub fn finished(&self) -> bool {
        matches!(self, Self::Finished(_))
    }
}

impl fmt::Display for SeedStop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let last = |l: &Option<String>| l.clone().unwrap_or_else(|| "none".into());
        match self {
            Self::Finished(StopReason::Iterations) => f.write_str("every iteration ran"),
            Self::Finished(StopReason::TargetReached) => f.write_str("the target reward was reached"),
            Self::Faults {
                kind,
                consecutive,
                last: l,
            } => {
                write!(
                    f,
                    "stopped on faults: {consecutive} failed trials in a row ({kind}); last failure: {}",
                    last(l)
                )
            }
            Self::NothingScored { failed, last: l } => {
                write!(
                    f,
                    "stopped: no action could be scored ({failed} actions failed); last failure: {}",
                    last(l)
                )
            }
        }
    }
}

/// The held-out evaluation of an action.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOut {
    /// Its score over the trials that did not fail, or `None` when fewer than two did not.
    pub score: Option<Score>,
    /// Held-out trials scored (`count` less the failed ones).
    pub scored: usize,
    /// The environments it ran in.
    pub environments: Vec<Environment>,
    /// Their series.
    pub series: Vec<SimSeries>,
    /// Their cluster labels.
    pub labels: Vec<u8>,
    /// Held-out environments run (the length of `environments`, unless the result was read
    /// back from a file, which keeps the scores but not the series).
    pub count: usize,
    /// The fraction of the scored objects whose cluster, read as a class under the score's
    /// mapping, is their class ([`class_accuracy`]); to compare with the Bayes rate.
    pub accuracy: Option<f64>,
}

/// The fraction of `environments` whose label (cluster), read as a class under `score`'s
/// mapping (`swapped`: cluster 0 is class 1), is their true class; none without a score.
pub fn class_accuracy(score: Option<Score>, labels: &[u8], environments: &[Environment]) -> Option<f64> {
    let score = score?;
    let n = labels.len().min(environments.len());
    if n == 0 {
        return None;
    }
    let right = labels
        .iter()
        .zip(environments)
        .filter(|(l, e)| ((**l == 1) != score.swapped) == (e.class == 1))
        .count();
    Some(right as f64 / n as f64)
}

impl HeldOut {
    /// The held-out evaluation of `count` environments from its batches: one batch as it is;
    /// several with the trials-weighted mean of the scores of the batches that scored, the
    /// accuracy pooled over their objects, and each batch's labels read as classes (so that
    /// label 1 is class 1 throughout, `swapped` false).
    fn of_batches(mut batches: Vec<HeldOut>, count: usize) -> Self {
        if batches.len() == 1 {
            return batches.remove(0);
        }
        let scored: Vec<&HeldOut> = batches.iter().filter(|b| b.score.is_some()).collect();
        let weight: usize = scored.iter().map(|b| b.scored).sum();
        let mean = |f: &dyn Fn(&Score) -> f32| {
            let sum: f64 = scored
                .iter()
                .filter_map(|b| b.score.map(|s| f64::from(f(&s)) * b.scored as f64))
                .sum();
            (sum / weight as f64) as f32
        };
        let score = (weight > 0).then(|| Score {
            reward: mean(&|s| s.reward),
            f1: Some(mean(&|s| s.f1.unwrap_or(0.0))),
            silhouette: mean(&|s| s.silhouette),
            swapped: false,
        });
        let right: f64 = scored.iter().filter_map(|b| b.accuracy.map(|a| a * b.scored as f64)).sum();
        let mut all = Self::none();
        for b in &batches {
            let swapped = b.score.is_some_and(|s| s.swapped);
            all.labels.extend(b.labels.iter().map(|l| l ^ u8::from(swapped)));
            all.environments.extend_from_slice(&b.environments);
            all.series.extend_from_slice(&b.series);
        }
        Self {
            score,
            scored: weight,
            accuracy: (weight > 0).then(|| right / weight as f64),
            count,
            ..all
        }
    }

    /// No held-out evaluation (learning stopped early, or no final action).
    pub fn none() -> Self {
        Self {
            score: None,
            scored: 0,
            environments: Vec::new(),
            series: Vec::new(),
            labels: Vec::new(),
            count: 0,
            accuracy: None,
        }
    }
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

/// Scores `learned.action` on the scenario's number of fresh held-out environments, adding
/// the faults of its trials to `faults`. They are scored in batches of at most
/// [`HELDOUT_BATCH`] objects (the firmware's capacity, and the k-means work the core allows
/// one fit): the held-out score is the trials-weighted mean of the batches' scores, the
/// accuracy pooled over every object ([`HeldOut`]).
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
    let n = scenario.scenario().learning.heldout_environments;
    Ok(HeldOut::of_batches(heldout_batches(bench, learned, scenario, rng, faults)?, n))
}

/// The batches of [`evaluate_heldout`], each with its own clustering and score.
///
/// # Errors
/// [`RunError::Learner`] for a fatal bench error.
pub fn heldout_batches<B: Bench>(
    bench: &mut B,
    learned: &SimLearned,
    scenario: &RunConfig,
    rng: &mut Xoshiro256PlusPlus,
    faults: &mut FaultCounts,
) -> Result<Vec<HeldOut>, RunError> {
    let mut eval: Box<Evaluator<SAMPLES, HELDOUT_BATCH>> = Box::default();
    let mut batches = Vec::new();
    let mut left = scenario.scenario().learning.heldout_environments;
    while left > 0 {
        let size = left.min(HELDOUT_BATCH);
        batches.push(heldout_batch(&mut eval, bench, learned, size, scenario, rng, faults)?);
        left -= size;
    }
    Ok(batches)
}

/// One batch of the held-out evaluation: `n` fresh environments scored together.
fn heldout_batch<B: Bench>(
    eval: &mut Evaluator<SAMPLES, HELDOUT_BATCH>,
    bench: &mut B,
    learned: &SimLearned,
    n: usize,
    scenario: &RunConfig,
    rng: &mut Xoshiro256PlusPlus,
    faults: &mut FaultCounts,
) -> Result<HeldOut, RunError> {
    let h = eval.evaluate_heldout(&mut *bench, &learned.action, n, &scenario.learner(), rng)?;
    for o in &eval.outcomes[..n] {
        faults.add(&o.faults);
    }
    // The first `h.trials` series are the good trials, in environment order.
    let good: Vec<Environment> = bench
        .environments()
        .iter()
        .zip(&eval.outcomes[..n])
        .filter(|(_, o)| o.status == TrialStatus::Ok)
        .map(|(e, _)| *e)
        .collect();
    let score = match h.scored {
        Scored::Ok(s) => Some(s),
        Scored::Failed(_) => None,
    };
    let environments = if h.trials == n { bench.environments().to_vec() } else { good };
    let labels = eval.clustering.labels().to_vec();
    Ok(HeldOut {
        score,
        scored: h.trials,
        accuracy: class_accuracy(score, &labels, &environments),
        environments,
        series: eval.series[..h.trials].to_vec(),
        labels,
        count: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Factor;
    use crate::world::EnvParams;

    fn env(class: u8) -> Environment {
        let s = Scenario::reference(Factor::Mass);
        Environment {
            params: EnvParams::with_factor(&s, 30.0),
            class,
            factor: 30.0,
            seed: 0,
            second: None,
        }
    }

    fn score(reward: f32, swapped: bool) -> Score {
        Score {
            reward,
            f1: Some(reward),
            silhouette: reward,
            swapped,
        }
    }

    /// A batch of `classes` labelled `labels`, scored `s`.
    fn batch(classes: &[u8], labels: &[u8], s: Option<Score>) -> HeldOut {
        let environments: Vec<Environment> = classes.iter().map(|&c| env(c)).collect();
        HeldOut {
            score: s,
            scored: if s.is_some() { classes.len() } else { 0 },
            accuracy: class_accuracy(s, labels, &environments),
            series: vec![SimSeries::new(); classes.len()],
            labels: labels.to_vec(),
            count: classes.len(),
            environments,
        }
    }

    #[test]
    fn accuracy_reads_clusters_as_classes_under_the_scores_mapping() {
        let envs: Vec<Environment> = [0, 0, 1, 1].iter().map(|&c| env(c)).collect();
        assert_eq!(class_accuracy(Some(score(0.9, false)), &[0, 0, 1, 0], &envs), Some(0.75));
        assert_eq!(class_accuracy(Some(score(0.9, true)), &[1, 1, 0, 1], &envs), Some(0.75));
        assert_eq!(class_accuracy(None, &[0, 0, 1, 1], &envs), None);
    }

    #[test]
    fn one_heldout_batch_is_kept_as_it_is() {
        let b = batch(&[0, 1], &[1, 0], Some(score(0.7, true)));
        assert_eq!(HeldOut::of_batches(vec![b.clone()], 2), b);
    }

    #[test]
    fn heldout_batches_give_the_trials_weighted_mean_and_labels_as_classes() {
        let a = batch(&[0, 0, 1, 1], &[1, 1, 0, 0], Some(score(0.9, true))); // all right, swapped
        let b = batch(&[0, 1], &[0, 0], Some(score(0.6, false))); // one right of two
        let failed = batch(&[0, 1], &[0, 1], None);
        let all = HeldOut::of_batches(vec![a, b, failed], 8);
        let s = all.score.unwrap();
        assert!((s.reward - 0.8).abs() < 1e-6, "(0.9 x 4 + 0.6 x 2) / 6: {s:?}");
        assert!(!s.swapped);
        assert_eq!((all.scored, all.count), (6, 8));
        assert_eq!(all.accuracy, Some(5.0 / 6.0));
        assert_eq!(&all.labels[..4], &[0, 0, 1, 1], "the swapped batch's labels read as classes");
        assert_eq!(all.environments.len(), 8);
        let none = HeldOut::of_batches(vec![batch(&[0, 1], &[0, 1], None), batch(&[0, 1], &[0, 1], None)], 4);
        assert_eq!((none.score, none.accuracy, none.scored), (None, None, 0));
    }
}
