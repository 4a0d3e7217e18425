//! The held-out evaluation: the learned action scored on fresh environments it never saw, in
//! batches of at most [`HELDOUT_BATCH`] objects, with the number of kinds its series show when
//! no labels are used ([`KindsChoice`]).

use super::stop::{Bench, RunError};
use crate::bench::Environment;
use crate::scenario::RunConfig;
use crate::{CLUSTERS, HELDOUT_BATCH, SAMPLES, SimLearned, SimSeries};
use causal_probe_core::batch::TrialStatus;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::kinds;
use causal_probe_core::kmeans::Clustering;
use causal_probe_core::learner::{Evaluator, LearnerError, Scored};
use causal_probe_core::score::{Score, macro_f1_best_mapping};
use rand_xoshiro::Xoshiro256PlusPlus;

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
    /// Their cluster labels (with more than two kinds, read as classes under the mapping of the
    /// best macro F1: the clusters of a k > 2 score carry no mapping).
    pub labels: Vec<u8>,
    /// Held-out environments run (the length of `environments`, unless the result was read
    /// back from a file, which keeps the scores but not the series).
    pub count: usize,
    /// The fraction of the scored objects whose cluster, read as a class under the score's
    /// mapping, is their class ([`class_accuracy`]); to compare with the Bayes rate.
    pub accuracy: Option<f64>,
    /// The number of kinds each scored batch's series show without labels: the k of 2 to
    /// [`CLUSTERS`] whose clustering has the highest silhouette ([`kinds::choose`]).
    pub kinds: Vec<usize>,
    /// The same batches' number of kinds by the gap statistic (k of 2 to [`CLUSTERS`],
    /// [`super::gap`]).
    pub gap_kinds: Vec<usize>,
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
        .filter(|(l, e)| (if score.swapped { 1 - (**l).min(1) } else { **l }) == e.class)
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
            all.kinds.extend_from_slice(&b.kinds);
            all.gap_kinds.extend_from_slice(&b.gap_kinds);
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
            kinds: Vec::new(),
            gap_kinds: Vec::new(),
        }
    }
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
    let mut eval: Box<Evaluator<SAMPLES, HELDOUT_BATCH, CLUSTERS>> = Box::default();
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
    eval: &mut Evaluator<SAMPLES, HELDOUT_BATCH, CLUSTERS>,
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
    let mut labels = eval.clustering.labels().to_vec();
    let k = eval.clustering.clusters;
    if k > 2 && score.is_some_and(|s| s.f1.is_some()) {
        let classes: Vec<u8> = environments.iter().map(|e| e.class).collect();
        if let Some((_, mapping)) = macro_f1_best_mapping(&labels, &classes, k) {
            labels.iter_mut().for_each(|l| *l = mapping[usize::from(*l)]);
        }
    }
    let series = &eval.series[..h.trials];
    let (kinds, gap_kinds) = match score {
        // On copies of the stream: the choices move no other draw.
        Some(_) => {
            let mut scratch: Box<Clustering<HELDOUT_BATCH, CLUSTERS, SAMPLES>> = Box::default();
            let options = &scenario.learner().kmeans;
            let choice = kinds::choose(series, options, CLUSTERS, &mut rng.clone(), &mut scratch);
            let gap = super::gap::choose_gap(series, options, CLUSTERS, &mut rng.clone(), &mut scratch);
            (
                vec![choice.map_err(LearnerError::KMeans)?.clusters],
                vec![gap.map_err(LearnerError::KMeans)?.clusters],
            )
        }
        None => (Vec::new(), Vec::new()),
    };
    Ok(HeldOut {
        score,
        scored: h.trials,
        accuracy: class_accuracy(score, &labels, &environments),
        environments,
        series: series.to_vec(),
        labels,
        count: n,
        kinds,
        gap_kinds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Factor, Scenario};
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
            kinds: vec![2],
            gap_kinds: vec![2],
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
