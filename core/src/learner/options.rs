//! The learning loop's options, their reference defaults and the actions per iteration.

use crate::cem::CemOptions;
use crate::kmeans::KMeansOptions;

/// Options of the learning loop.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// paper's method) is off; at most `M`.
    pub rescore: usize,
    /// Failed trials in a row (by fault, see [`crate::hal::ErrorKind::is_fault`]) after which the learner
    /// stops with [`super::LearnerError::Faults`]. In `1..=`[`MAX_CONSECUTIVE_FAILURES`].
    pub max_consecutive_failures: u32,
    /// Times a failed [`crate::hal::Environments::draw`] is tried again before the learner stops with
    /// [`super::LearnerError::Faults`]. At most [`crate::fault::MAX_RETRIES`].
    pub draw_retries: u8,
}

/// Cap on [`LearnerOptions::max_consecutive_failures`].
pub const MAX_CONSECUTIVE_FAILURES: u32 = 1024;

impl Default for LearnerOptions {
    /// docs/scenario.md: 20 iterations, 20 actions, 16 environments, alpha 0.3, no target.
    fn default() -> Self {
        Self {
            iterations: 20,
            actions: 20,
            environments: 16,
            alpha: 0.3,
            target_reward: None,
            kmeans: KMeansOptions::default(),
            cem: CemOptions::default(),
            first_actions: 0,
            keep_best: false,
            rescore: 0,
            max_consecutive_failures: 8,
            draw_retries: 2,
        }
    }
}

impl LearnerOptions {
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
