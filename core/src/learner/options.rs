//! The learning loop's options, their reference defaults and the actions per iteration.

use super::LearnerError;
use crate::cem::CemOptions;
use crate::fault::MAX_RETRIES;
use crate::kmeans::KMeansOptions;
use core::convert::Infallible;

/// Options of the learning loop.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LearnerOptions {
    /// CEM iterations to run (at most the capacity `I`).
    pub iterations: usize,
    /// Actions per iteration (at most `M`).
    pub actions: usize,
    /// Environments per action (at most `N`, at least 2).
    pub environments: usize,
    /// Weight `alpha` of the silhouette in the reward.
    pub alpha: f32,
    /// Stop early once an iteration's best reward reaches this.
    pub target_reward: Option<f32>,
    /// Clustering options.
    pub kmeans: KMeansOptions,
    /// CEM options.
    pub cem: CemOptions,
    /// Actions in the first (uniform) iteration: the larger of this and `actions`. At most `M`.
    pub first_actions: usize,
    /// Carry the best action found so far into every later iteration (it replaces the last
    /// sampled action and is scored again on that iteration's fresh environments). Off in the
    /// paper's method.
    pub keep_best: bool,
    /// Score the best `rescore` actions of each iteration again, on a second fresh draw of
    /// environments, and rank them by the mean of both scores: against the selection bias of
    /// taking the best of many noisy scores. The iteration's best is chosen among them. 0 (the
    /// paper's method) is off; at most `M` and at most the larger of `actions` and `first_actions`.
    pub rescore: usize,
    /// Failed trials in a row (by fault, see [`crate::hal::ErrorKind::is_fault`]) after which the learner
    /// stops with [`super::LearnerError::Faults`], counted only once they reach past the action
    /// they began in (one action's failures fail that action). In `1..=`[`MAX_CONSECUTIVE_FAILURES`].
    pub max_consecutive_failures: u32,
    /// Times a failed [`crate::batch::Environments::draw`] is tried again before the learner stops with
    /// [`super::LearnerError::Faults`]. At most [`crate::fault::MAX_RETRIES`].
    pub draw_retries: u8,
    /// Read the classes a batch reports as groups, not labels: each object's cluster under an
    /// earlier learned action. The reward is then the silhouette weighted by the balance of the
    /// clusters within each group ([`crate::score::balance_within`]), label-free, for learning a
    /// second factor apart from the first. Off in the paper's method.
    pub reward_within_groups: bool,
}

/// Cap on [`LearnerOptions::max_consecutive_failures`].
pub const MAX_CONSECUTIVE_FAILURES: u32 = 1024;

impl LearnerOptions {
    /// The paper's method (docs/scenario.md): 20 iterations, 20 actions, 16 environments,
    /// alpha 0.3, no target, none of the options beyond the paper.
    pub const PAPER: Self = Self {
        iterations: 20,
        actions: 20,
        environments: 16,
        alpha: 0.3,
        target_reward: None,
        kmeans: KMeansOptions::DEFAULT,
        cem: CemOptions::DEFAULT,
        first_actions: 0,
        keep_best: false,
        rescore: 0,
        max_consecutive_failures: 8,
        draw_retries: 2,
        reward_within_groups: false,
    };
}

impl Default for LearnerOptions {
    fn default() -> Self {
        Self::PAPER
    }
}

impl LearnerOptions {
    /// Checks every option against its range and the capacities: `T` samples per series, `N`
    /// environments, `M` actions per iteration, `I` iterations (what [`super::Learner::new`]
    /// checks; a configuration loader calls it to report the same errors before building one).
    ///
    /// # Errors
    /// [`LearnerError::Option`] when a count exceeds its capacity or is too small (`rescore`:
    /// more than the actions of an iteration), [`LearnerError::RealOption`] for a bad alpha or
    /// target, [`LearnerError::Cem`], [`LearnerError::KMeans`].
    pub fn validate<const T: usize, const N: usize, const M: usize, const I: usize>(&self) -> Result<(), LearnerError<Infallible>> {
        let o = self;
        for (field, value, lo, hi) in [
            ("iterations", o.iterations, 1, I),
            ("actions", o.actions, 1, M),
            ("first_actions", o.first_actions, 0, M),
            ("rescore", o.rescore, 0, M),
            ("environments", o.environments, 2, N),
            (
                "max_consecutive_failures",
                crate::num::u32_count(o.max_consecutive_failures),
                1,
                crate::num::u32_count(MAX_CONSECUTIVE_FAILURES),
            ),
            ("draw_retries", usize::from(o.draw_retries), 0, usize::from(MAX_RETRIES)),
        ] {
            if value > hi {
                return Err(LearnerError::Option { field, value, limit: hi });
            }
            if value < lo {
                return Err(LearnerError::Option { field, value, limit: lo });
            }
        }
        if !(0.0..=1.0).contains(&o.alpha) {
            return Err(LearnerError::RealOption {
                field: "alpha",
                value: o.alpha,
            });
        }
        if let Some(t) = o.target_reward {
            if !t.is_finite() {
                return Err(LearnerError::RealOption {
                    field: "target_reward",
                    value: t,
                });
            }
        }
        // The CEM's own options first: `min_elites = 0` is the CEM's error, not the actions'.
        o.cem.validate().map_err(LearnerError::Cem)?;
        if o.cem.elites(o.actions) < 1 {
            return Err(LearnerError::Option {
                field: "actions",
                value: o.actions,
                limit: 1,
            });
        }
        o.kmeans.validate().map_err(LearnerError::KMeans)?;
        let k = o.kmeans.clusters;
        if !(2..=crate::score::MAX_SCORED_CLUSTERS).contains(&k) {
            let limit = if k < 2 { 2 } else { crate::score::MAX_SCORED_CLUSTERS };
            return Err(LearnerError::Option {
                field: "kmeans.clusters",
                value: k,
                limit,
            });
        }
        o.kmeans.check_work(N, T).map_err(LearnerError::KMeans)?;
        if o.rescore > o.actions.max(o.first_actions) {
            return Err(LearnerError::Option {
                field: "rescore",
                value: o.rescore,
                limit: o.actions.max(o.first_actions),
            });
        }
        Ok(())
    }

    /// Checks the clusters against the capacity `capacity` of a learner's clusterings.
    ///
    /// # Errors
    /// [`LearnerError::Option`] for `kmeans.clusters` above it.
    pub fn check_clusters(&self, capacity: usize) -> Result<(), LearnerError<Infallible>> {
        if self.kmeans.clusters > capacity {
            return Err(LearnerError::Option {
                field: "kmeans.clusters",
                value: self.kmeans.clusters,
                limit: capacity,
            });
        }
        Ok(())
    }

    /// Actions in iteration `iteration` (from 1): in the first, the larger of `first_actions`
    /// and `actions`.
    pub fn actions_in(&self, iteration: usize) -> usize {
        if iteration == 1 {
            self.first_actions.max(self.actions)
        } else {
            self.actions
        }
    }

    /// Action evaluations (one action in every environment) in iteration `iteration`,
    /// re-scoring included.
    pub fn evaluations_in(&self, iteration: usize) -> usize {
        let m = self.actions_in(iteration);
        m.saturating_add(self.rescore.min(m))
    }
}
