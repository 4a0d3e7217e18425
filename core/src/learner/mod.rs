//! The learning loop (the paper's Figure 4): each iteration draws fresh environments, plans
//! actions with the CEM, rolls each out in every environment through the batch interface,
//! clusters the series (k = 2 unless the options say more), scores the clustering and refits
//! the CEM.
//!
//! Everything lives in the [`Learner`] value, sized by const generics: `W` vectors per action,
//! `T` samples per series, `N` environments, `M` actions per iteration, `I` iterations of
//! history, `K` clusters at most (2 unless given). Flight software can drive it one trial at a time ([`Learner::next_request`],
//! [`Learner::submit_draw`], [`Learner::submit_trial`]: one trial per activation, over hours),
//! or one iteration at a time through the batch interface ([`Learner::step`]), or all at
//! once ([`Learner::run`]); the three give the same bits.

mod checkpoint;
mod options;
mod propose;
mod requests;

pub use checkpoint::{CHECKPOINT_MAGIC, CHECKPOINT_VERSION, CheckpointError};
pub use options::{LearnerOptions, MAX_CONSECUTIVE_FAILURES};
pub use propose::{ProposeError, first_face_pushes};
use requests::{Pass, Stage};
pub use requests::{Request, Submitted, Worked};

use crate::cem::{Cem, CemError};
pub(crate) mod evaluator;
use crate::batch::{Environments, TrialStatus};
use crate::fault::{FaultCounts, FaultStop, MAX_RETRIES};
use crate::hal::{self, ErrorKind};
use crate::kmeans::KMeansError;
use crate::score::Score;
use crate::series::Series;
use crate::trajectory::Action;
use core::convert::Infallible;
pub use evaluator::{Evaluator, HeldOutScore, MAX_SLICES, Scored};
use heapless::Vec;
use rand_core::Rng;

/// Reward given to an action whose trials failed (below any real reward, which is >= -alpha).
pub const FAILED_REWARD: f32 = -1.0;

/// One iteration's summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationRecord {
    /// Iteration number, from 1.
    pub iteration: u32,
    /// Score of the iteration's best action.
    pub best: Score,
    /// Mean reward over the iteration's actions (failed ones count as [`FAILED_REWARD`]).
    pub mean_reward: f32,
    /// Mean F1 over the scored actions, when the classes are known.
    pub mean_f1: Option<f32>,
    /// Mean silhouette over the scored actions.
    pub mean_silhouette: f32,
    /// Mean CEM standard deviation after the update.
    pub mean_sigma: f32,
    /// Actions whose trials failed.
    pub failed: u32,
    /// Faults counted in this iteration (every action, re-scoring included).
    pub faults: FaultCounts,
}

/// A learned action with what is needed to classify new objects with it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Learned<const W: usize, const T: usize, const K: usize = 2> {
    /// The action.
    pub action: Action<W>,
    /// Its score in the iteration that found it.
    pub score: Score,
    /// Clusters in use: the first `clusters` centroids (2 to `K`).
    pub clusters: usize,
    /// The cluster centroids of its series.
    pub centroids: [Series<T>; K],
    /// Iteration that found it, from 1.
    pub iteration: u32,
}

impl<const W: usize, const T: usize, const K: usize> Default for Learned<W, T, K> {
    fn default() -> Self {
        Self {
            action: Action::default(),
            score: Score::default(),
            clusters: K.min(2),
            centroids: [Series::new(); K],
            iteration: 0,
        }
    }
}

impl<const W: usize, const T: usize, const K: usize> Learned<W, T, K> {
    /// The centroids in use.
    pub fn centroids(&self) -> &[Series<T>] {
        self.centroids.get(..self.clusters).unwrap_or(&self.centroids)
    }

    /// The same action at another cluster capacity `K2` (a flight learner's result read by a
    /// host built for more kinds); `None` when its clusters exceed `K2`.
    pub fn with_capacity<const K2: usize>(&self) -> Option<Learned<W, T, K2>> {
        if self.clusters > K2 {
            return None;
        }
        let mut centroids = [Series::new(); K2];
        for (d, s) in centroids.iter_mut().zip(self.centroids()) {
            *d = *s;
        }
        Some(Learned {
            action: self.action,
            score: self.score,
            clusters: self.clusters,
            centroids,
            iteration: self.iteration,
        })
    }

    /// The class cluster `k` stands for, when the classes were known while learning (k = 2
    /// only: a k > 2 action's clusters are kinds).
    pub fn class_of_cluster(&self, k: usize) -> Option<u8> {
        self.score.f1?;
        if self.clusters != 2 {
            return None;
        }
        let k = u8::from(k != 0);
        Some(if self.score.swapped { u8::from(k == 0) } else { k })
    }
}

/// Why the learner stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// All iterations ran.
    Iterations,
    /// An iteration's best reward reached the target.
    TargetReached,
}

/// What [`Learner::step`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// More iterations follow.
    Continue,
    /// Learning is over.
    Done(StopReason),
}

/// Why learning failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LearnerError<E> {
    /// An option is out of range or exceeds a capacity.
    Option {
        /// The option's name.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The largest value allowed (the capacity), or the smallest for a lower bound.
        limit: usize,
    },
    /// A non-finite or out-of-range real option.
    RealOption {
        /// The option's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The CEM rejected its options or an update.
    Cem(CemError),
    /// The batch returned series that cannot be clustered.
    KMeans(KMeansError),
    /// The batch failed in a way that is not local to one trial.
    Batch(E),
    /// [`Learner::step`] (or a submission) came after learning finished.
    Finished,
    /// A submission that does not answer the pending request: a trial while a draw is
    /// requested (or another environment than the requested one), a draw while a trial is.
    OutOfOrder {
        /// What the learner asked for.
        expected: Expected,
    },
    /// Too many trials failed in a row, or drawing environments failed after every retry.
    /// Nothing learned is lost: remove the cause and call [`Learner::step`] again.
    Faults(FaultStop),
}

impl LearnerError<Infallible> {
    /// The same error as a `LearnerError<E>` for any batch error type `E` (it holds none).
    pub fn widen<E>(self) -> LearnerError<E> {
        match self {
            Self::Option { field, value, limit } => LearnerError::Option { field, value, limit },
            Self::RealOption { field, value } => LearnerError::RealOption { field, value },
            Self::Cem(e) => LearnerError::Cem(e),
            Self::KMeans(e) => LearnerError::KMeans(e),
            Self::Batch(never) => match never {},
            Self::Finished => LearnerError::Finished,
            Self::OutOfOrder { expected } => LearnerError::OutOfOrder { expected },
            Self::Faults(f) => LearnerError::Faults(f),
        }
    }
}

/// The request a submission out of order should have answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expected {
    /// A draw's result.
    Draw,
    /// The trial in this environment.
    Trial {
        /// The environment requested.
        environment: usize,
    },
    /// [`Learner::work`]: an action awaits scoring.
    Work,
}

impl<E: hal::Error> hal::Error for LearnerError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Batch(e) => e.kind(),
            Self::Faults(f) => f.kind,
            Self::KMeans(KMeansError::NonFinite { .. }) => ErrorKind::NonFinite,
            _ => ErrorKind::InvalidConfig,
        }
    }
}

impl<E: core::fmt::Debug> core::fmt::Display for LearnerError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Option { field, value, limit } => write!(f, "learner option `{field}` = {value} is out of range (limit {limit})"),
            Self::RealOption { field, value } => write!(f, "learner option `{field}` = {value} is out of range"),
            Self::Cem(e) => write!(f, "{e}"),
            Self::KMeans(e) => write!(f, "{e}"),
            Self::Batch(e) => write!(f, "batch failed: {e:?}"),
            Self::Finished => write!(f, "learning already finished"),
            Self::OutOfOrder { expected: Expected::Draw } => write!(f, "submission out of order: a draw's result was requested"),
            Self::OutOfOrder { expected: Expected::Work } => write!(f, "submission out of order: an action awaits scoring (work)"),
            Self::OutOfOrder {
                expected: Expected::Trial { environment },
            } => write!(f, "submission out of order: the trial in environment {environment} was requested"),
            Self::Faults(s) => write!(f, "{s}"),
        }
    }
}

/// The learner: CEM state, buffers and history, all of fixed size.
#[derive(Clone, Debug)]
pub struct Learner<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize = 2> {
    options: LearnerOptions,
    cem: Cem<W>,
    actions: [Action<W>; M],
    rewards: [f32; M],
    scores: [Option<Score>; M],
    eval: Evaluator<T, N, K>,
    history: Vec<IterationRecord, I>,
    last_best: Option<Learned<W, T, K>>,
    best_ever: Option<Learned<W, T, K>>,
    stopped: Option<StopReason>,
    faults: FaultCounts,
    consecutive: u32,
    stage: Stage,
    pass: Pass<W, T, M, K>,
    proposed: usize,
}

impl<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize> Learner<W, T, N, M, I, K> {
    /// A learner with validated options.
    ///
    /// # Errors
    /// [`LearnerError::Option`] when a count exceeds its capacity or is too small,
    /// [`LearnerError::RealOption`] for a bad alpha or target, [`LearnerError::Cem`]. The error
    /// holds no batch error; [`LearnerError::widen`] converts it for any batch.
    pub fn new(options: LearnerOptions) -> Result<Self, LearnerError<Infallible>> {
        // Built in the return slot (no local copy of the learner on the stack); the state
        // equals `BLANK` after `reset` (tested, byte for byte through the checkpoint form).
        options.validate::<T, N, M, I>()?;
        options.check_clusters(K)?;
        let cem = Cem::new(options.cem).map_err(LearnerError::Cem)?;
        Ok(Self {
            options,
            cem,
            actions: [Action::default(); M],
            rewards: [0.0; M],
            scores: [None; M],
            eval: Evaluator::NEW,
            history: Vec::new(),
            last_best: None,
            best_ever: None,
            stopped: None,
            faults: FaultCounts::ZERO,
            consecutive: 0,
            stage: Stage::Draw { failed: 0 },
            pass: Pass::NEW,
            proposed: 0,
        })
    }

    /// A learner that is set up only by [`Learner::reset`] (until then it reports itself
    /// finished): a constant, so that a host can copy it into static memory and set it up
    /// there, without a copy of the learner on its stack.
    pub const BLANK: Self = Self {
        options: LearnerOptions::PAPER,
        cem: Cem::placeholder(LearnerOptions::PAPER.cem),
        actions: [Action::stiff([[0.0; 3]; W]); M],
        rewards: [0.0; M],
        scores: [None; M],
        eval: Evaluator::NEW,
        history: Vec::new(),
        last_best: None,
        best_ever: None,
        stopped: Some(StopReason::Iterations),
        faults: FaultCounts::ZERO,
        consecutive: 0,
        stage: Stage::Draw { failed: 0 },
        pass: Pass::NEW,
        proposed: 0,
    };

    /// Sets the learner up afresh with `options`, in place: the state of [`Learner::new`].
    ///
    /// # Errors
    /// As [`Learner::new`]; the learner is then left finished.
    pub fn reset(&mut self, options: LearnerOptions) -> Result<(), LearnerError<Infallible>> {
        self.stopped = Some(StopReason::Iterations);
        options.validate::<T, N, M, I>()?;
        options.check_clusters(K)?;
        self.cem = Cem::new(options.cem).map_err(LearnerError::Cem)?;
        self.options = options;
        self.actions.fill(Action::default());
        self.rewards.fill(0.0);
        self.scores.fill(None);
        self.eval = Evaluator::NEW;
        self.history.clear();
        self.last_best = None;
        self.best_ever = None;
        self.faults = FaultCounts::ZERO;
        self.consecutive = 0;
        self.proposed = 0;
        self.restart_iteration();
        self.stopped = None;
        Ok(())
    }

    /// Every fault counted so far, in total (iterations cut short by an error included).
    pub fn faults(&self) -> &FaultCounts {
        &self.faults
    }

    /// Adds the last scored action's trial outcomes to the counters, in environment order;
    /// stops when too many trials failed in a row (and starts counting afresh), but only once
    /// the failures reach past the action they began in: an action that faults the arm in some
    /// environments (a hard push on a heavy object) fails that action, not the learner, while
    /// a broken arm fails the next action's first trial too.
    fn account<E>(&mut self, n: usize, iteration: &mut FaultCounts) -> Result<(), LearnerError<E>> {
        // Whether the failures in a row began in an earlier action.
        let mut carried = self.consecutive > 0;
        for o in self.eval.outcomes.iter().take(n) {
            iteration.add(&o.faults);
            self.faults.add(&o.faults);
            match o.status {
                TrialStatus::Ok => (self.consecutive, carried) = (0, false),
                TrialStatus::Failed(kind) if kind.is_fault() => {
                    self.consecutive = self.consecutive.saturating_add(1);
                    if carried && self.consecutive >= self.options.max_consecutive_failures {
                        let stop = FaultStop {
                            kind,
                            consecutive: self.consecutive,
                            counts: self.faults,
                        };
                        self.consecutive = 0;
                        return Err(LearnerError::Faults(stop));
                    }
                }
                TrialStatus::Failed(_) | TrialStatus::NotRun => {}
            }
        }
        Ok(())
    }

    /// The options.
    pub fn options(&self) -> &LearnerOptions {
        &self.options
    }

    /// Per-iteration history so far.
    pub fn history(&self) -> &[IterationRecord] {
        &self.history
    }

    /// Best action of the latest iteration (the paper's reported result).
    pub fn last_best(&self) -> Option<&Learned<W, T, K>> {
        self.last_best.as_ref()
    }

    /// Best action of any iteration.
    pub fn best_ever(&self) -> Option<&Learned<W, T, K>> {
        self.best_ever.as_ref()
    }

    /// The CEM distribution.
    pub fn cem(&self) -> &Cem<W> {
        &self.cem
    }

    /// The latest iteration's actions and rewards.
    pub fn last_iteration(&self) -> (&[Action<W>], &[f32]) {
        let m = self.options.actions_in(self.history.len().max(1));
        (self.actions.get(..m).unwrap_or(&[]), self.rewards.get(..m).unwrap_or(&[]))
    }

    /// Why learning stopped, once it has.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    /// Runs one iteration, answering each request through the batch interface (a whole
    /// action at once): the same bits as a host answering trial by trial.
    ///
    /// # Errors
    /// [`LearnerError::Finished`] after the last iteration; [`LearnerError::Faults`] after too
    /// many failed trials (or draws) in a row (state kept: `step` may be called again, and
    /// starts the iteration again); a configuration error of the batch; unclusterable series;
    /// a CEM error.
    pub fn step<B, R>(&mut self, batch: &mut B, rng: &mut R) -> Result<Progress, LearnerError<B::Error>>
    where
        B: Environments + ?Sized,
        R: Rng + ?Sized,
    {
        // Requests of one iteration: two draws with their retries, M actions, M re-scores.
        let most = M
            .saturating_mul(2)
            .saturating_add(2usize.saturating_mul(usize::from(MAX_RETRIES).saturating_add(1)));
        for _ in 0..most {
            let submitted = match self.next_request()? {
                Request::Draw { count } => match batch.draw(count) {
                    Err(e) if hal::Error::kind(&e).is_config() => {
                        self.restart_iteration();
                        return Err(LearnerError::Batch(e));
                    }
                    result => self.drawn(result.map_err(|e| hal::Error::kind(&e)), rng)?,
                },
                Request::Trial { action, .. } => {
                    let scored = self.eval.score(batch, &action, self.options.environments, &self.options, rng);
                    self.scored(scored)?
                }
                Request::Work => match self.work(evaluator::MAX_SLICES, rng)? {
                    Worked::Done(submitted) => submitted,
                    Worked::More => Submitted::Pending,
                },
            };
            if let Submitted::Iteration(progress) = submitted {
                return Ok(progress);
            }
        }
        Err(LearnerError::Option {
            field: "requests per iteration",
            value: most,
            limit: most,
        })
    }

    /// Runs iterations until learning stops; returns why.
    ///
    /// # Errors
    /// As [`Learner::step`].
    pub fn run<B, R>(&mut self, batch: &mut B, rng: &mut R) -> Result<StopReason, LearnerError<B::Error>>
    where
        B: Environments + ?Sized,
        R: Rng + ?Sized,
    {
        for _ in 0..I {
            if let Progress::Done(reason) = self.step(batch, rng)? {
                return Ok(reason);
            }
        }
        Ok(self.stopped.unwrap_or(StopReason::Iterations))
    }
}

#[cfg(test)]
mod requests_tests;
#[cfg(test)]
mod tests;
