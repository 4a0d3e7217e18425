//! Statistics over seeds: reward, F1 and silhouette as one value ([`Rfs`]), their means, the
//! 95% confidence interval of a mean, and the mean reward curve.

use crate::runner::SeedResult;
use causal_probe_core::score::Score;
use serde::{Deserialize, Serialize};

/// Mean of an iterator of numbers (NaN when empty).
pub fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Reward, F1 and silhouette: one score, or a mean of scores over seeds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rfs {
    /// Reward R = 0.7 F + 0.3 S.
    #[serde(deserialize_with = "null_as_nan")]
    pub reward: f64,
    /// F1 score (0 when the classes were unknown).
    #[serde(deserialize_with = "null_as_nan")]
    pub f1: f64,
    /// Silhouette.
    #[serde(deserialize_with = "null_as_nan")]
    pub silhouette: f64,
}

/// A number, or `null` for NaN (JSON has no NaN: the mean over no seeds is written `null`).
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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

/// The held-out score of each seed that has one (a seed without is left out, not counted 0).
pub fn heldout_scores(results: &[SeedResult]) -> Vec<Rfs> {
    results.iter().filter_map(|r| r.heldout.score.map(Rfs::of)).collect()
}

/// The mean final (best of last iteration) R, F, S over seeds.
pub fn mean_final(results: &[SeedResult]) -> Rfs {
    Rfs::mean(&final_scores(results))
}

/// The mean held-out R, F, S over the seeds that have a held-out score.
pub fn mean_heldout(results: &[SeedResult]) -> Rfs {
    Rfs::mean(&heldout_scores(results))
}

/// Mean held-out class accuracy over the seeds that have one (none when no seed has).
pub fn mean_heldout_accuracy(results: &[SeedResult]) -> Option<f64> {
    let acc: Vec<f64> = results.iter().filter_map(|r| r.heldout.accuracy).collect();
    (!acc.is_empty()).then(|| mean(acc.iter().copied()))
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

/// A mean over seeds and the half-width of its 95% interval (null for one seed).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanCi {
    /// Mean.
    pub mean: f64,
    /// Half-width of the 95% confidence interval (Student's t over seeds).
    pub ci95: Option<f64>,
}

impl MeanCi {
    /// Of `values`.
    pub fn of(values: &[f64]) -> Self {
        let h = ci95_half_width(values);
        Self {
            mean: mean(values.iter().copied()),
            ci95: h.is_finite().then_some(h),
        }
    }
}

/// Each seed's best reward in iteration `i` (a seed that stopped early holds its last value).
fn best_rewards(results: &[SeedResult], i: usize) -> impl Iterator<Item = f64> + '_ {
    results
        .iter()
        .filter_map(move |r| r.history.get(i).or(r.history.last()))
        .map(|h| f64::from(h.best.reward))
}

/// Mean best reward per iteration over seeds (a seed that stopped early holds its last value).
pub fn mean_curve(results: &[SeedResult], iterations: usize) -> Vec<f64> {
    (0..iterations).map(|i| mean(best_rewards(results, i))).collect()
}

/// The lowest and highest best reward per iteration over seeds: the spread around
/// [`mean_curve`].
pub fn curve_range(results: &[SeedResult], iterations: usize) -> Vec<(f64, f64)> {
    (0..iterations)
        .map(|i| best_rewards(results, i).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::{HeldOut, SeedStop};
    use causal_probe_core::learner::{IterationRecord, StopReason};

    fn seed(rewards: &[f32]) -> SeedResult {
        let history = rewards
            .iter()
            .map(|&r| IterationRecord {
                best: Score {
                    reward: r,
                    ..Score::default()
                },
                ..IterationRecord::default()
            })
            .collect();
        SeedResult {
            seed: 0,
            history,
            final_best: None,
            best_ever: None,
            stop: SeedStop::Finished(StopReason::Iterations),
            heldout: HeldOut::none(),
            rollouts: 0,
            seconds: 0.0,
            faults: causal_probe_core::fault::FaultCounts::ZERO,
            injected: crate::inject::Injected::default(),
        }
    }

    #[test]
    fn the_curve_is_the_mean_and_its_band_the_lowest_and_highest_seed() {
        // The second seed stopped after one iteration: it holds its last value.
        let r = [seed(&[0.5, 0.75]), seed(&[0.25])];
        assert_eq!(mean_curve(&r, 2), vec![0.375, 0.5]);
        assert_eq!(curve_range(&r, 2), vec![(0.25, 0.5), (0.25, 0.75)]);
    }
}
