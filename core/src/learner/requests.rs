//! Trial-at-a-time learning: the learner hands out its next request (draw environments, or
//! run this action in that environment) and takes back the result, so that a host can run
//! one trial per activation over hours. [`Learner::step`] is a loop over the same stages that
//! answers a whole action at once through the batch interface.

use super::evaluator::{Scored, failed_draw};
use super::{Expected, FAILED_REWARD, IterationRecord, Learned, Learner, LearnerError, Progress, StopReason};
use crate::batch::TrialOutcome;
use crate::fault::FaultCounts;
use crate::hal::ErrorKind;
use crate::score::Score;
use crate::series::Series;
use crate::trajectory::Action;
use rand_core::Rng;

/// What the learner needs next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request<const W: usize> {
    /// Draw `count` fresh environments (objects with new causal factors), then
    /// [`Learner::submit_draw`].
    Draw {
        /// Environments to draw.
        count: usize,
    },
    /// Run `action` in environment `environment` (`0..count`) of the current draw, then
    /// [`Learner::submit_trial`] (or [`Learner::receive_trial`]).
    Trial {
        /// Which environment (present that object).
        environment: usize,
        /// The action to run.
        action: Action<W>,
    },
    /// Score the action whose trials are all in, in bounded slices: [`Learner::work`] (only
    /// after [`Learner::receive_trial`]; [`Learner::submit_trial`] does it at once).
    Work,
}

/// What [`Learner::work`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Worked {
    /// Slices remain: call [`Learner::work`] again.
    More,
    /// The action is scored; what its submission completed.
    Done(Submitted),
}

/// What a submission completed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Submitted {
    /// The iteration goes on: ask for the next request.
    Pending,
    /// An iteration ended.
    Iteration(Progress),
}

/// Where the learner is within an iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Stage {
    /// Drawing the iteration's environments after `failed` failed attempts.
    Draw { failed: u8 },
    /// Action `action` of the first pass, `received` of its trials in.
    Act { action: usize, received: usize },
    /// Drawing the re-scoring environments after `failed` failed attempts.
    RescoreDraw { failed: u8 },
    /// Re-scoring action `action` (first pass score `first`), `received` trials in.
    Rescore { action: usize, first: Score, received: usize },
}

/// The running sums of the iteration in progress.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pass<const W: usize, const T: usize, const M: usize, const K: usize> {
    pub(super) best: Option<Learned<W, T, K>>,
    pub(super) rescored_best: Option<Learned<W, T, K>>,
    pub(super) sum_r: f32,
    pub(super) sum_f: f32,
    pub(super) sum_s: f32,
    pub(super) scored: u32,
    pub(super) failed: u32,
    pub(super) f1_known: bool,
    pub(super) faults: FaultCounts,
    pub(super) rescored: [bool; M],
    pub(super) rescores: usize,
}

impl<const W: usize, const T: usize, const M: usize, const K: usize> Pass<W, T, M, K> {
    /// An empty pass.
    pub(super) const NEW: Self = Self {
        best: None,
        rescored_best: None,
        sum_r: 0.0,
        sum_f: 0.0,
        sum_s: 0.0,
        scored: 0,
        failed: 0,
        f1_known: true,
        faults: FaultCounts::ZERO,
        rescored: [false; M],
        rescores: 0,
    };

    /// Back to an empty pass, in place (no copy of the pass on the stack).
    fn reset(&mut self) {
        self.best = None;
        self.rescored_best = None;
        (self.sum_r, self.sum_f, self.sum_s) = (0.0, 0.0, 0.0);
        (self.scored, self.failed, self.f1_known) = (0, 0, true);
        self.faults = FaultCounts::ZERO;
        self.rescored.fill(false);
        self.rescores = 0;
    }
}

impl<const W: usize, const T: usize, const M: usize, const K: usize> Default for Pass<W, T, M, K> {
    fn default() -> Self {
        Self::NEW
    }
}

impl<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize> Learner<W, T, N, M, I, K> {
    /// The number of the iteration in progress (from 1).
    pub fn iteration(&self) -> u32 {
        crate::num::count_u32(self.history.len()).saturating_add(1)
    }

    fn actions_now(&self) -> usize {
        self.options.actions_in(crate::num::u32_count(self.iteration()))
    }

    /// What the learner needs next.
    ///
    /// # Errors
    /// [`LearnerError::Finished`] once learning has stopped.
    pub fn next_request<E>(&self) -> Result<Request<W>, LearnerError<E>> {
        if self.stopped.is_some() {
            return Err(LearnerError::Finished);
        }
        if self.eval.slicing() {
            return Ok(Request::Work);
        }
        let count = self.options.environments;
        Ok(match self.stage {
            Stage::Draw { .. } | Stage::RescoreDraw { .. } => Request::Draw { count },
            Stage::Act { action, received } | Stage::Rescore { action, received, .. } => Request::Trial {
                environment: received,
                action: self.actions.get(action).copied().unwrap_or_default(),
            },
        })
    }

    /// The result of the requested draw: `Ok`, or the kind of fault that prevented it (drawn
    /// again up to `draw_retries` times). `rng` plans the iteration's actions.
    ///
    /// # Errors
    /// [`LearnerError::Batch`] for a configuration kind, [`LearnerError::Faults`] after the
    /// last retry (the iteration starts again at the next request),
    /// [`LearnerError::Finished`] after learning stopped, [`LearnerError::OutOfOrder`] while a
    /// trial is requested.
    pub fn submit_draw<R: Rng + ?Sized>(
        &mut self,
        result: Result<(), ErrorKind>,
        rng: &mut R,
    ) -> Result<Submitted, LearnerError<ErrorKind>> {
        match result {
            Err(kind) if kind.is_config() => Err(LearnerError::Batch(kind)),
            other => self.drawn(other, rng),
        }
    }

    /// One requested trial's result: its series, its true class where known, and its outcome
    /// (status and faults, as [`crate::trial::Executor::run_trial`] counts them). After an
    /// action's last trial the action is scored here, at once (`rng` drives the clustering):
    /// [`Learner::receive_trial`] and [`Learner::work`] do the same in bounded slices.
    ///
    /// # Errors
    /// [`LearnerError::OutOfOrder`] for a trial that was not the one requested; as
    /// [`Learner::step`] otherwise (after an error the iteration starts again at the next
    /// request).
    pub fn submit_trial<R: Rng + ?Sized>(
        &mut self,
        environment: usize,
        series: &Series<T>,
        class: Option<u8>,
        outcome: TrialOutcome,
        rng: &mut R,
    ) -> Result<Submitted, LearnerError<ErrorKind>> {
        let received = self.receive_trial(environment, series, class, outcome)?;
        if !self.eval.slicing() {
            return Ok(received);
        }
        match self.work(super::evaluator::MAX_SLICES, rng)? {
            Worked::Done(submitted) => Ok(submitted),
            Worked::More => Err(LearnerError::Option {
                field: "slices per action",
                value: crate::num::u32_count(super::evaluator::MAX_SLICES),
                limit: crate::num::u32_count(super::evaluator::MAX_SLICES),
            }),
        }
    }

    /// One requested trial's result, without the scoring: after an action's last trial the
    /// next request is [`Request::Work`], done by [`Learner::work`] in bounded slices (for a
    /// host whose every call must fit a control period).
    ///
    /// # Errors
    /// [`LearnerError::OutOfOrder`] for a trial that was not the one requested,
    /// [`LearnerError::Finished`] after learning stopped; nothing changes then.
    pub fn receive_trial(
        &mut self,
        environment: usize,
        series: &Series<T>,
        class: Option<u8>,
        outcome: TrialOutcome,
    ) -> Result<Submitted, LearnerError<ErrorKind>> {
        let expected = match self.next_request()? {
            Request::Trial { environment, .. } => Expected::Trial { environment },
            Request::Draw { .. } => Expected::Draw,
            Request::Work => Expected::Work,
        };
        let slots = (
            self.eval.series.get_mut(environment),
            self.eval.classes.get_mut(environment),
            self.eval.outcomes.get_mut(environment),
        );
        let (true, (Some(s), Some(c), Some(o))) = (expected == Expected::Trial { environment }, slots) else {
            return Err(LearnerError::OutOfOrder { expected });
        };
        (*s, *c, *o) = (*series, class, outcome);
        match &mut self.stage {
            Stage::Act { received, .. } | Stage::Rescore { received, .. } => *received = received.saturating_add(1),
            Stage::Draw { .. } | Stage::RescoreDraw { .. } => {}
        }
        if environment.saturating_add(1) >= self.options.environments {
            self.eval.begin_slices(self.options.environments);
        }
        Ok(Submitted::Pending)
    }

    /// Scores the action whose trials are all in, at most `slices` bounded slices per call (a
    /// slice is one step of the clustering or the score: docs/budget.md gives its worst case);
    /// `rng` drives the clustering. The same bits as [`Learner::submit_trial`], whatever the
    /// slicing.
    ///
    /// # Errors
    /// [`LearnerError::OutOfOrder`] when no action awaits scoring; as [`Learner::step`]
    /// otherwise (after an error the iteration starts again at the next request).
    pub fn work<E, R: Rng + ?Sized>(&mut self, slices: u32, rng: &mut R) -> Result<Worked, LearnerError<E>> {
        match self.next_request()? {
            Request::Work => {}
            Request::Draw { .. } => return Err(LearnerError::OutOfOrder { expected: Expected::Draw }),
            Request::Trial { environment, .. } => {
                return Err(LearnerError::OutOfOrder {
                    expected: Expected::Trial { environment },
                });
            }
        }
        for _ in 0..slices.min(super::evaluator::MAX_SLICES) {
            match self.eval.slice(&self.options, rng) {
                Ok(None) => {}
                Ok(Some(scored)) => return self.scored(Ok(scored)).map(Worked::Done),
                Err(e) => return self.scored(Err(e)).map(Worked::Done),
            }
        }
        Ok(Worked::More)
    }

    /// A draw's result, for the host and for [`Learner::step`] (which passes no
    /// configuration kinds).
    pub(super) fn drawn<E, R: Rng + ?Sized>(&mut self, result: Result<(), ErrorKind>, rng: &mut R) -> Result<Submitted, LearnerError<E>> {
        if self.stopped.is_some() {
            return Err(LearnerError::Finished);
        }
        if self.eval.slicing() {
            return Err(LearnerError::OutOfOrder { expected: Expected::Work });
        }
        let (failed, rescore) = match self.stage {
            Stage::Draw { failed } => (failed, false),
            Stage::RescoreDraw { failed } => (failed, true),
            Stage::Act { received, .. } | Stage::Rescore { received, .. } => {
                return Err(LearnerError::OutOfOrder {
                    expected: Expected::Trial { environment: received },
                });
            }
        };
        if let Err(kind) = result {
            let stop = failed_draw(kind, failed, self.options.draw_retries, &mut self.pass.faults, &mut self.faults);
            if let Some(stop) = stop {
                self.restart_iteration();
                return Err(LearnerError::Faults(stop));
            }
            let failed = failed.saturating_add(1);
            self.stage = if rescore {
                Stage::RescoreDraw { failed }
            } else {
                Stage::Draw { failed }
            };
            return Ok(Submitted::Pending);
        }
        if rescore {
            return self.next_rescore();
        }
        let m = self.actions_now();
        let p = if self.history.is_empty() { self.proposed.min(m) } else { 0 };
        let actions = self.actions.get_mut(..m).unwrap_or(&mut []);
        self.cem.sample(rng, actions.get_mut(p..).unwrap_or(&mut []));
        if let (true, Some(best), Some(last)) = (self.options.keep_best, self.best_ever.as_ref(), actions.last_mut()) {
            *last = best.action;
        }
        self.stage = Stage::Act { action: 0, received: 0 };
        Ok(Submitted::Pending)
    }

    /// The requested action's score (all its trials are in the evaluator): counted, kept,
    /// then on to the next action, the re-scoring, or the end of the iteration.
    pub(super) fn scored<E>(&mut self, scored: Result<Scored, LearnerError<E>>) -> Result<Submitted, LearnerError<E>> {
        let n = self.options.environments;
        let mut faults = self.pass.faults;
        let counted = scored.and_then(|s| self.account(n, &mut faults).map(|()| s));
        self.pass.faults = faults;
        let outcome = match counted {
            Ok(s) => s,
            Err(e) => {
                self.restart_iteration();
                return Err(e);
            }
        };
        match self.stage {
            Stage::Act { action, .. } => self.first_pass(action, outcome),
            Stage::Rescore { action, first, .. } => {
                self.second_pass(action, first, outcome);
                self.next_rescore()
            }
            Stage::Draw { .. } | Stage::RescoreDraw { .. } => Ok(Submitted::Pending),
        }
    }

    fn first_pass<E>(&mut self, i: usize, outcome: Scored) -> Result<Submitted, LearnerError<E>> {
        let action = self.actions.get(i).copied().unwrap_or_default();
        let iteration = self.iteration();
        let p = &mut self.pass;
        if let (Some(reward), Some(kept)) = (self.rewards.get_mut(i), self.scores.get_mut(i)) {
            *kept = None;
            match outcome {
                Scored::Ok(s) => {
                    *reward = s.reward;
                    *kept = Some(s);
                    p.sum_s += s.silhouette;
                    match s.f1 {
                        Some(f) => p.sum_f += f,
                        None => p.f1_known = false,
                    }
                    p.scored = p.scored.saturating_add(1);
                    if p.best.as_ref().is_none_or(|b| s.reward > b.score.reward) {
                        p.best = Some(self.eval.learned(&action, s, iteration));
                    }
                }
                Scored::Failed(_) => {
                    *reward = FAILED_REWARD;
                    p.failed = p.failed.saturating_add(1);
                }
            }
            p.sum_r += *reward;
        }
        let next = i.saturating_add(1);
        if next < self.actions_now() {
            self.stage = Stage::Act { action: next, received: 0 };
            Ok(Submitted::Pending)
        } else if self.options.rescore > 0 && self.pass.scored > 0 {
            self.stage = Stage::RescoreDraw { failed: 0 };
            Ok(Submitted::Pending)
        } else {
            self.finish_iteration()
        }
    }

    /// A re-scored action's reward becomes the mean of both scores; the best by that mean is kept.
    fn second_pass(&mut self, i: usize, first: Score, outcome: Scored) {
        let combined = match outcome {
            Scored::Ok(second) => Some(Score {
                reward: 0.5 * (first.reward + second.reward),
                f1: first.f1.zip(second.f1).map(|(a, b)| 0.5 * (a + b)),
                silhouette: 0.5 * (first.silhouette + second.silhouette),
                swapped: second.swapped,
            }),
            Scored::Failed(_) => None,
        };
        if let Some(r) = self.rewards.get_mut(i) {
            *r = combined.map_or(FAILED_REWARD, |c| c.reward);
        }
        if let Some(c) = combined {
            if self.pass.rescored_best.as_ref().is_none_or(|b| c.reward > b.score.reward) {
                let action = self.actions.get(i).copied().unwrap_or_default();
                self.pass.rescored_best = Some(self.eval.learned(&action, c, self.iteration()));
            }
        }
        self.pass.rescores = self.pass.rescores.saturating_add(1);
    }

    /// The next action to re-score: the highest first score not yet re-scored (a bounded
    /// scan, no sorting buffer); the end of the iteration when none is left.
    fn next_rescore<E>(&mut self) -> Result<Submitted, LearnerError<E>> {
        let m = self.actions_now();
        let mut pick: Option<(usize, Score)> = None;
        if self.pass.rescores < self.options.rescore.min(m) {
            for (i, (s, d)) in self.scores.iter().zip(self.pass.rescored.iter()).take(m).enumerate() {
                if let (Some(s), false) = (s, d) {
                    if pick.is_none_or(|(_, p)| s.reward > p.reward) {
                        pick = Some((i, *s));
                    }
                }
            }
        }
        let Some((action, first)) = pick else {
            // (If every re-scored action failed on the second draw, the first pass's best stays.)
            if let Some(b) = self.pass.rescored_best {
                self.pass.best = Some(b);
            }
            return self.finish_iteration();
        };
        if let Some(d) = self.pass.rescored.get_mut(action) {
            *d = true;
        }
        self.stage = Stage::Rescore {
            action,
            first,
            received: 0,
        };
        Ok(Submitted::Pending)
    }

    /// The CEM update and the iteration's record; learning may stop here.
    fn finish_iteration<E>(&mut self) -> Result<Submitted, LearnerError<E>> {
        let m = self.actions_now();
        let iteration = self.iteration();
        if let Err(e) = self
            .cem
            .update(self.actions.get(..m).unwrap_or(&[]), self.rewards.get(..m).unwrap_or(&[]))
        {
            self.restart_iteration();
            return Err(LearnerError::Cem(e));
        }
        let p = &self.pass;
        let per = 1.0 / crate::num::u32_f32(p.scored.max(1));
        let record = IterationRecord {
            iteration,
            best: p.best.map(|b| b.score).unwrap_or(Score {
                reward: FAILED_REWARD,
                ..Score::default()
            }),
            mean_reward: p.sum_r / crate::num::count_f32(m),
            mean_f1: (p.f1_known && p.scored > 0).then_some(p.sum_f * per),
            mean_silhouette: p.sum_s * per,
            mean_sigma: self.cem.mean_sigma(),
            failed: p.failed,
            faults: p.faults,
        };
        if self.history.push(record).is_err() {
            self.restart_iteration();
            return Err(LearnerError::Option {
                field: "iterations",
                value: iteration as usize,
                limit: I,
            });
        }
        self.last_best = self.pass.best;
        if let Some(b) = &self.pass.best {
            if self.best_ever.as_ref().is_none_or(|e| b.score.reward > e.score.reward) {
                self.best_ever = self.pass.best;
            }
        }
        let reached = self.options.target_reward.is_some_and(|t| record.best.reward >= t);
        self.stopped = if reached {
            Some(StopReason::TargetReached)
        } else if self.history.len() >= self.options.iterations {
            Some(StopReason::Iterations)
        } else {
            None
        };
        self.restart_iteration();
        Ok(Submitted::Iteration(self.stopped.map_or(Progress::Continue, Progress::Done)))
    }

    /// Back to the start of an iteration (after its end, or after an error cut it short).
    pub(super) fn restart_iteration(&mut self) {
        self.stage = Stage::Draw { failed: 0 };
        self.eval.stop_slices();
        self.pass.reset();
    }
}
