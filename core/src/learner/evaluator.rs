//! Scoring one action: roll it out in the batch's environments, cluster the series (k = 2 unless
//! the options say more, up to the capacity `K`),
//! score the clustering; a failed trial fails the action. Also the held-out evaluation, and
//! drawing environments with retries.

use super::{Learned, LearnerError, LearnerOptions};
use crate::batch::{Environments, TrialOutcome, TrialStatus};
use crate::fault::{FaultCounts, FaultStop};
use crate::hal::{self, ErrorKind};
use crate::kmeans::{self, Clustering};
use crate::score::{self, Score};
use crate::series::Series;
use crate::trajectory::Action;
use rand_core::Rng;

/// Buffers to roll out and score one action in up to `N` environments (also used for the
/// held-out evaluation, with its own `N`).
#[derive(Clone, Copy, Debug)]
pub struct Evaluator<const T: usize, const N: usize, const K: usize = 2> {
    /// The last action's series.
    pub series: [Series<T>; N],
    /// The last action's true classes, where known.
    pub classes: [Option<u8>; N],
    /// The last action's clustering.
    pub clustering: Clustering<N, K, T>,
    /// The last action's trial outcomes.
    pub outcomes: [TrialOutcome; N],
    /// The scoring in progress, slice by slice.
    slicing: Slicing<T, N, K>,
}

/// The scoring of the trials in the buffers, one bounded slice at a time.
#[derive(Clone, Copy, Debug)]
struct Slicing<const T: usize, const N: usize, const K: usize> {
    stage: Slice,
    n: usize,
    /// The buffers hold only good trials (the held-out evaluation): no failure check.
    good_only: bool,
    run: kmeans::Run<N, K, T>,
}

/// The next slice of a scoring.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slice {
    /// Nothing to score.
    Idle,
    /// Look for a failed trial, check the series and start the clustering.
    Check,
    /// One step of the clustering ([`kmeans::Run::step`]).
    Cluster,
    /// F1, silhouette and reward of the clustering.
    Score,
}

/// Most slices of one scoring: the check, every clustering step, the score.
#[allow(clippy::arithmetic_side_effects)]
pub const MAX_SLICES: u32 = kmeans::MAX_STEPS + 2;

impl<const T: usize, const N: usize, const K: usize> Evaluator<T, N, K> {
    /// Empty buffers.
    pub const NEW: Self = Self {
        series: [Series::new(); N],
        classes: [None; N],
        clustering: Clustering::NEW,
        outcomes: [TrialOutcome::NONE; N],
        slicing: Slicing {
            stage: Slice::Idle,
            n: 0,
            good_only: false,
            run: kmeans::Run::NEW,
        },
    };
}

impl<const T: usize, const N: usize, const K: usize> Default for Evaluator<T, N, K> {
    fn default() -> Self {
        Self::NEW
    }
}

/// The held-out evaluation's result: the score of the trials that did not fail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldOutScore {
    /// The score of the good trials; `Failed` with the first failure's kind when fewer than
    /// two trials were good (nothing to cluster).
    pub scored: Scored,
    /// Trials scored: the first `trials` series and classes of the buffers, in environment
    /// order (the outcomes stay in environment order: the good ones are those `Ok`).
    pub trials: usize,
}

/// Outcome of scoring one action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scored {
    /// The action was scored.
    Ok(Score),
    /// A trial failed with this kind; the action gets [`crate::learner::FAILED_REWARD`].
    Failed(ErrorKind),
}

impl<const T: usize, const N: usize, const K: usize> Evaluator<T, N, K> {
    /// Runs `action` in the batch's current `n` environments, clusters and scores it. The
    /// trials' outcomes are left in [`Evaluator::outcomes`]; a failed trial fails the action.
    ///
    /// # Errors
    /// [`LearnerError::Batch`] for a configuration error of the batch,
    /// [`LearnerError::KMeans`] for series that cannot be clustered, `Option` for `n > N`.
    pub fn score<B, R, const W: usize>(
        &mut self,
        batch: &mut B,
        action: &Action<W>,
        n: usize,
        options: &LearnerOptions,
        rng: &mut R,
    ) -> Result<Scored, LearnerError<B::Error>>
    where
        B: Environments + ?Sized,
        R: Rng + ?Sized,
    {
        if let Some(kind) = self.roll_out(batch, action, n)? {
            return Ok(Scored::Failed(kind));
        }
        self.finish(n, options, rng)
    }

    /// Runs `action` in the batch's current `n` environments into the buffers; a batch that
    /// reports a fault as an error gives one failed trial of that kind (returned).
    fn roll_out<B, const W: usize>(
        &mut self,
        batch: &mut B,
        action: &Action<W>,
        n: usize,
    ) -> Result<Option<ErrorKind>, LearnerError<B::Error>>
    where
        B: Environments + ?Sized,
    {
        let (Some(series), Some(classes), Some(outcomes)) =
            (self.series.get_mut(..n), self.classes.get_mut(..n), self.outcomes.get_mut(..n))
        else {
            return Err(beyond_capacity(n, N));
        };
        outcomes.fill(TrialOutcome::default());
        if let Err(e) = batch.run(action, series, classes, outcomes) {
            let kind = hal::Error::kind(&e);
            if kind.is_config() {
                return Err(LearnerError::Batch(e));
            }
            outcomes.fill(TrialOutcome::default());
            if let Some(first) = outcomes.first_mut() {
                first.status = TrialStatus::Failed(kind);
                first.faults.record_failed(kind);
            }
            return Ok(Some(kind));
        }
        Ok(None)
    }

    /// Scores the trials already in the first `n` buffers (series, classes, outcomes): a failed
    /// trial fails the action, else the series are clustered and scored.
    ///
    /// # Errors
    /// [`LearnerError::KMeans`] for series that cannot be clustered, `Option` for `n > N`.
    pub fn finish<E, R: Rng + ?Sized>(&mut self, n: usize, options: &LearnerOptions, rng: &mut R) -> Result<Scored, LearnerError<E>> {
        self.begin_slices(n);
        self.run_slices(n, options, rng)
    }

    /// Every slice of a begun scoring, within [`MAX_SLICES`].
    fn run_slices<E, R: Rng + ?Sized>(&mut self, n: usize, options: &LearnerOptions, rng: &mut R) -> Result<Scored, LearnerError<E>> {
        for _ in 0..MAX_SLICES {
            if let Some(scored) = self.slice(options, rng)? {
                return Ok(scored);
            }
        }
        self.slicing.stage = Slice::Idle;
        Err(beyond_capacity(n, N))
    }

    /// Starts scoring the trials in the first `n` buffers slice by slice ([`Evaluator::slice`]).
    pub(crate) fn begin_slices(&mut self, n: usize) {
        self.slicing.stage = Slice::Check;
        self.slicing.n = n;
        self.slicing.good_only = false;
    }

    /// Whether a scoring is in progress.
    pub(crate) fn slicing(&self) -> bool {
        self.slicing.stage != Slice::Idle
    }

    /// Abandons a scoring in progress.
    pub(crate) fn stop_slices(&mut self) {
        self.slicing.stage = Slice::Idle;
    }

    /// One bounded slice of the scoring begun by [`Evaluator::begin_slices`]: the action's
    /// result once the last slice ran (a failed trial fails the action), `None` before.
    ///
    /// # Errors
    /// As [`Evaluator::finish`]; the scoring is over then.
    pub(crate) fn slice<E, R: Rng + ?Sized>(&mut self, options: &LearnerOptions, rng: &mut R) -> Result<Option<Scored>, LearnerError<E>> {
        let n = self.slicing.n;
        let (Some(series), Some(classes), Some(outcomes)) = (self.series.get(..n), self.classes.get(..n), self.outcomes.get(..n)) else {
            self.slicing.stage = Slice::Idle;
            return Err(beyond_capacity(n, N));
        };
        let stage = self.slicing.stage;
        self.slicing.stage = Slice::Idle;
        match stage {
            Slice::Idle => Ok(None),
            Slice::Check => {
                if let Some(kind) = first_failure(outcomes)
                    && !self.slicing.good_only
                {
                    return Ok(Some(Scored::Failed(kind)));
                }
                let run = &mut self.slicing.run;
                run.start(series, &options.kmeans, &mut self.clustering)
                    .map_err(LearnerError::KMeans)?;
                self.slicing.stage = Slice::Cluster;
                Ok(None)
            }
            Slice::Cluster => {
                let run = &mut self.slicing.run;
                let done = run
                    .step(series, &options.kmeans, rng, &mut self.clustering)
                    .map_err(LearnerError::KMeans)?;
                self.slicing.stage = if done { Slice::Score } else { Slice::Cluster };
                Ok(None)
            }
            Slice::Score => {
                let (labels, k) = (self.clustering.labels(), self.clustering.clusters);
                Ok(Some(Scored::Ok(if options.reward_within_groups {
                    score::score_within::<N, K, T>(series, labels, k, classes)
                } else {
                    score::score_k::<N, K, T>(series, labels, k, classes, options.alpha)
                })))
            }
        }
    }

    /// Draws `n` fresh held-out environments, runs `action` in them (every trial with its own
    /// retries, as always) and scores the trials that did not fail: a failed trial is left
    /// out, never counted as a bad score. With every trial good this is a draw, then
    /// [`Evaluator::score`].
    ///
    /// # Errors
    /// As [`Evaluator::score`], and the batch's error from drawing.
    pub fn evaluate_heldout<B, R, const W: usize>(
        &mut self,
        batch: &mut B,
        action: &Action<W>,
        n: usize,
        options: &LearnerOptions,
        rng: &mut R,
    ) -> Result<HeldOutScore, LearnerError<B::Error>>
    where
        B: Environments + ?Sized,
        R: Rng + ?Sized,
    {
        if !(2..=N).contains(&n) {
            return Err(beyond_capacity(n, N));
        }
        let (mut drawn, mut total) = (FaultCounts::ZERO, FaultCounts::ZERO);
        draw(batch, n, options, &mut drawn, &mut total)?;
        let failed = self.roll_out(batch, action, n)?;
        if let Some(first) = self.outcomes.first_mut() {
            first.faults.add(&drawn);
        }
        let failed = failed.or_else(|| self.outcomes.get(..n).and_then(first_failure));
        let good = if failed.is_some() { self.keep_good(n) } else { n };
        match failed {
            Some(kind) if good < 2 => Ok(HeldOutScore {
                scored: Scored::Failed(kind),
                trials: 0,
            }),
            _ => {
                self.begin_slices(good);
                self.slicing.good_only = true;
                let scored = self.run_slices(good, options, rng)?;
                Ok(HeldOutScore { scored, trials: good })
            }
        }
    }

    /// Moves the series and classes of the good trials among the first `n` to the front, in
    /// environment order; returns how many there are.
    fn keep_good(&mut self, n: usize) -> usize {
        let mut good = 0;
        for i in 0..n.min(N) {
            let ok = self.outcomes.get(i).is_some_and(|o| o.status == TrialStatus::Ok);
            if !ok {
                continue;
            }
            if let (Some(&s), Some(&c)) = (self.series.get(i), self.classes.get(i))
                && let (Some(ds), Some(dc)) = (self.series.get_mut(good), self.classes.get_mut(good))
            {
                (*ds, *dc) = (s, c);
            }
            good = good.saturating_add(1);
        }
        good
    }

    /// The last scored action's result as a [`Learned`].
    pub fn learned<const W: usize>(&self, action: &Action<W>, score: Score, iteration: u32) -> Learned<W, T, K> {
        Learned {
            action: *action,
            score,
            clusters: self.clustering.clusters,
            centroids: self.clustering.centroids,
            iteration,
        }
    }
}

/// Draws `n` environments, trying again after a fault up to `options.draw_retries` times;
/// counts into `faults` (this iteration's) and `total` (the learner's).
pub(crate) fn draw<B: Environments + ?Sized>(
    batch: &mut B,
    n: usize,
    options: &LearnerOptions,
    faults: &mut FaultCounts,
    total: &mut FaultCounts,
) -> Result<(), LearnerError<B::Error>> {
    for failed in 0..=options.draw_retries {
        match batch.draw(n) {
            Ok(()) => return Ok(()),
            Err(e) if hal::Error::kind(&e).is_config() => return Err(LearnerError::Batch(e)),
            Err(e) => {
                if let Some(stop) = failed_draw(hal::Error::kind(&e), failed, options.draw_retries, faults, total) {
                    return Err(LearnerError::Faults(stop));
                }
            }
        }
    }
    // Not reached: the last failure above returns the stop.
    Err(LearnerError::Faults(FaultStop {
        kind: ErrorKind::Other,
        consecutive: u32::from(options.draw_retries).saturating_add(1),
        counts: *total,
    }))
}

/// A draw that failed with `kind` after `failed` failed draws in a row: counted in `faults`
/// (the iteration's) and `total` (the learner's); the stop once `retries` are spent, else one
/// more retry counted. The one rule of a failed draw, for the loop above and for the
/// host-driven `submit_draw`.
pub(crate) fn failed_draw(
    kind: ErrorKind,
    failed: u8,
    retries: u8,
    faults: &mut FaultCounts,
    total: &mut FaultCounts,
) -> Option<FaultStop> {
    faults.record(kind);
    total.record(kind);
    if failed >= retries {
        return Some(FaultStop {
            kind,
            consecutive: u32::from(failed).saturating_add(1),
            counts: *total,
        });
    }
    faults.retries = faults.retries.saturating_add(1);
    total.retries = total.retries.saturating_add(1);
    None
}

/// The kind of the first failed trial among `outcomes`.
fn first_failure(outcomes: &[TrialOutcome]) -> Option<ErrorKind> {
    outcomes.iter().find_map(|o| match o.status {
        TrialStatus::Failed(k) => Some(k),
        _ => None,
    })
}

/// `n` environments asked of buffers that hold `limit`.
fn beyond_capacity<E>(n: usize, limit: usize) -> LearnerError<E> {
    LearnerError::Option {
        field: "environments",
        value: n,
        limit,
    }
}
