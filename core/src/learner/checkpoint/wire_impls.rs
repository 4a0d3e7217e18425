//! The fixed-layout forms ([`Wire`]) of the learner's own types, and of its history, for the
//! checkpoint.

use super::super::requests::{Pass, Stage};
use super::super::{IterationRecord, Learned, LearnerOptions, StopReason};
use crate::learner::evaluator::Evaluator;
use crate::score::Score;
use crate::wire::{Reader, Wire, WireError, Writer, wire_size_of_field, wire_struct};
use heapless::Vec;

wire_struct!(LearnerOptions {
    iterations,
    actions,
    environments,
    alpha,
    target_reward,
    kmeans,
    cem,
    first_actions,
    keep_best,
    rescore,
    max_consecutive_failures,
    draw_retries,
    reward_within_groups
});
wire_struct!(IterationRecord {
    iteration,
    best,
    mean_reward,
    mean_f1,
    mean_silhouette,
    mean_sigma,
    failed,
    faults
});

impl<const W: usize, const T: usize, const K: usize> Wire for Learned<W, T, K> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize =
        crate::trajectory::Action::<W>::SIZE + Score::SIZE + usize::SIZE + <[crate::series::Series<T>; K]>::SIZE + u32::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.action.put(w);
        self.score.put(w);
        self.clusters.put(w);
        self.centroids.put(w);
        self.iteration.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let learned = Self {
            action: Wire::take(r)?,
            score: Wire::take(r)?,
            clusters: Wire::take(r)?,
            centroids: Wire::take(r)?,
            iteration: Wire::take(r)?,
        };
        valid_clusters::<K>(learned.clusters)?;
        Ok(learned)
    }
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        self.action.take_into(r)?;
        self.score.take_into(r)?;
        self.clusters.take_into(r)?;
        valid_clusters::<K>(self.clusters)?;
        self.centroids.take_into(r)?;
        self.iteration.take_into(r)
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        crate::trajectory::Action::<W>::check(r)?;
        Score::check(r)?;
        valid_clusters::<K>(usize::take(r)?)?;
        <[crate::series::Series<T>; K]>::check(r)?;
        u32::check(r)
    }
}

/// A learned action's clusters: 2 to the capacity `K`.
fn valid_clusters<const K: usize>(clusters: usize) -> Result<(), WireError> {
    if (2..=K).contains(&clusters) {
        Ok(())
    } else {
        Err(WireError::Invalid { what: "learned clusters" })
    }
}

impl Wire for Option<StopReason> {
    const SIZE: usize = 1;
    fn put(&self, w: &mut Writer<'_>) {
        let tag: u8 = match self {
            None => 0,
            Some(StopReason::Iterations) => 1,
            Some(StopReason::TargetReached) => 2,
        };
        tag.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        match u8::take(r)? {
            0 => Ok(None),
            1 => Ok(Some(StopReason::Iterations)),
            2 => Ok(Some(StopReason::TargetReached)),
            _ => Err(WireError::Invalid { what: "stop reason" }),
        }
    }
}

/// Tag, failed draws, action, trials received, first score (unused fields zero).
impl Wire for Stage {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = 2 + 2 * usize::SIZE + Score::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        let (tag, failed, action, received, first) = match *self {
            Self::Draw { failed } => (0u8, failed, 0, 0, Score::default()),
            Self::Act { action, received } => (1, 0, action, received, Score::default()),
            Self::RescoreDraw { failed } => (2, failed, 0, 0, Score::default()),
            Self::Rescore { action, first, received } => (3, 0, action, received, first),
        };
        tag.put(w);
        failed.put(w);
        action.put(w);
        received.put(w);
        first.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let (tag, failed, action, received, first) = (u8::take(r)?, u8::take(r)?, usize::take(r)?, usize::take(r)?, Score::take(r)?);
        match tag {
            0 => Ok(Self::Draw { failed }),
            1 => Ok(Self::Act { action, received }),
            2 => Ok(Self::RescoreDraw { failed }),
            3 => Ok(Self::Rescore { action, first, received }),
            _ => Err(WireError::Invalid { what: "learner stage" }),
        }
    }
}

impl<const W: usize, const T: usize, const M: usize, const K: usize> Wire for Pass<W, T, M, K> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = 2 * Option::<Learned<W, T, K>>::SIZE
        + 3 * f32::SIZE
        + 2 * u32::SIZE
        + bool::SIZE
        + crate::fault::FaultCounts::SIZE
        + <[bool; M]>::SIZE
        + usize::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.best.put(w);
        self.rescored_best.put(w);
        [self.sum_r, self.sum_f, self.sum_s].put(w);
        [self.scored, self.failed].put(w);
        self.f1_known.put(w);
        self.faults.put(w);
        self.rescored.put(w);
        self.rescores.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let (best, rescored_best) = (Wire::take(r)?, Wire::take(r)?);
        let [sum_r, sum_f, sum_s] = <[f32; 3]>::take(r)?;
        let [scored, failed] = <[u32; 2]>::take(r)?;
        Ok(Self {
            best,
            rescored_best,
            sum_r,
            sum_f,
            sum_s,
            scored,
            failed,
            f1_known: Wire::take(r)?,
            faults: Wire::take(r)?,
            rescored: Wire::take(r)?,
            rescores: Wire::take(r)?,
        })
    }
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        self.best.take_into(r)?;
        self.rescored_best.take_into(r)?;
        [self.sum_r, self.sum_f, self.sum_s] = <[f32; 3]>::take(r)?;
        [self.scored, self.failed] = <[u32; 2]>::take(r)?;
        self.f1_known.take_into(r)?;
        self.faults.take_into(r)?;
        self.rescored.take_into(r)?;
        self.rescores.take_into(r)
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        Self::check_counting_rescores(r).map(drop)
    }
}

impl<const W: usize, const T: usize, const M: usize, const K: usize> Pass<W, T, M, K> {
    /// [`Wire::check`], returning the stored count of re-scored actions (an invariant of the
    /// learner's stage).
    pub(super) fn check_counting_rescores(r: &mut Reader<'_>) -> Result<usize, WireError> {
        <[Option<Learned<W, T, K>>; 2]>::check(r)?;
        <[f32; 3]>::check(r)?;
        <[u32; 2]>::check(r)?;
        bool::check(r)?;
        crate::fault::FaultCounts::check(r)?;
        <[bool; M]>::check(r)?;
        usize::take(r)
    }
}

impl<const T: usize, const N: usize, const K: usize> Wire for Evaluator<T, N, K> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = <[crate::series::Series<T>; N]>::SIZE
        + <[Option<u8>; N]>::SIZE
        + crate::kmeans::Clustering::<N, K, T>::SIZE
        + <[crate::batch::TrialOutcome; N]>::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.series.put(w);
        self.classes.put(w);
        self.clustering.put(w);
        self.outcomes.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let mut e = Self::NEW;
        e.take_into(r)?;
        Ok(e)
    }
    /// No scoring is in progress in a checkpoint ([`Learner::checkpoint`] refuses one).
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        self.stop_slices();
        self.series.take_into(r)?;
        self.classes.take_into(r)?;
        self.clustering.take_into(r)?;
        self.outcomes.take_into(r)
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        <[crate::series::Series<T>; N]>::check(r)?;
        <[Option<u8>; N]>::check(r)?;
        crate::kmeans::Clustering::<N, K, T>::check(r)?;
        <[crate::batch::TrialOutcome; N]>::check(r)
    }
}

/// The history: every slot of the capacity, then the length.
pub(super) fn put_history<const I: usize>(h: &Vec<IterationRecord, I>, w: &mut Writer<'_>) {
    for record in h.iter() {
        record.put(w);
    }
    for _ in h.len()..I {
        IterationRecord::default().put(w);
    }
    h.len().put(w);
}

/// The history, decoded in place: every slot of the capacity, then cut to the stored length.
pub(super) fn take_history_into<const I: usize>(h: &mut Vec<IterationRecord, I>, r: &mut Reader<'_>) -> Result<(), WireError> {
    h.clear();
    for _ in 0..I {
        h.push(IterationRecord::take(r)?)
            .map_err(|_| WireError::Invalid { what: "history length" })?;
    }
    let len = usize::take(r)?;
    if len > I {
        return Err(WireError::Invalid { what: "history length" });
    }
    h.truncate(len);
    Ok(())
}
