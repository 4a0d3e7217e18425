//! How one action's held-out clusters match each factor's true classes (used for evaluation
//! only): F1 of class 1 under the better mapping (the core's), the accuracy under that mapping,
//! and the mutual information between clusters and classes, in bits (0 for clusters that say
//! nothing of the factor, 1 for a perfect split of balanced classes).

use crate::bench::Environment;
use crate::runner::HeldOut;
use causal_probe_core::score::f1_best_mapping;
use serde::{Deserialize, Serialize};

/// One action's held-out clusters against both factors (index 0: `case.factor`, 1: the second).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OnFactors {
    /// Held-out silhouette (the label-free reward), trials-weighted mean over batches.
    pub silhouette: f64,
    /// F1 against each factor's classes, trials-weighted mean over batches.
    pub f1: [f64; 2],
    /// Fraction of objects whose cluster, read as a class under the F1's mapping, is their class.
    pub accuracy: [f64; 2],
    /// Mutual information of clusters and classes (bits), trials-weighted mean over batches.
    pub mutual_information: [f64; 2],
    /// Held-out objects scored.
    pub scored: usize,
}

/// One factor's class of each environment (`None` without a second factor's draw).
fn classes(envs: &[Environment], factor: usize) -> Option<Vec<u8>> {
    envs.iter()
        .map(|e| if factor == 0 { Some(e.class) } else { e.second.map(|d| d.class) })
        .collect()
}

/// Mutual information (bits) of two binary labellings of the same objects.
pub fn mutual_information(a: &[u8], b: &[u8]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let mut joint = [[0usize; 2]; 2];
    for (&x, &y) in a.iter().zip(b) {
        joint[usize::from(x != 0)][usize::from(y != 0)] += 1;
    }
    let p = |c: usize| c as f64 / n as f64;
    let pa = [p(joint[0][0] + joint[0][1]), p(joint[1][0] + joint[1][1])];
    let pb = [p(joint[0][0] + joint[1][0]), p(joint[0][1] + joint[1][1])];
    let mut mi = 0.0;
    for (i, row) in joint.iter().enumerate() {
        for (j, &c) in row.iter().enumerate() {
            if c > 0 {
                mi += p(c) * (p(c) / (pa[i] * pb[j])).log2();
            }
        }
    }
    mi.max(0.0)
}

/// One batch against one factor: F1, accuracy under the F1's mapping, mutual information.
fn batch_on(labels: &[u8], classes: &[u8]) -> (f64, f64, f64) {
    let (f1, swapped) = f1_best_mapping(labels, classes);
    let right = labels
        .iter()
        .zip(classes)
        .filter(|(l, c)| ((**l == 1) != swapped) == (**c == 1))
        .count();
    let accuracy = right as f64 / labels.len().max(1) as f64;
    (f64::from(f1), accuracy, mutual_information(labels, classes))
}

/// The held-out batches of one action against both factors; `None` when no batch scored or an
/// environment has no second factor.
pub fn on_factors(batches: &[HeldOut]) -> Option<OnFactors> {
    let mut out = OnFactors {
        silhouette: 0.0,
        f1: [0.0; 2],
        accuracy: [0.0; 2],
        mutual_information: [0.0; 2],
        scored: 0,
    };
    for b in batches {
        let Some(score) = b.score else { continue };
        let w = b.labels.len() as f64;
        out.silhouette += f64::from(score.silhouette) * w;
        for factor in 0..2 {
            let (f1, accuracy, mi) = batch_on(&b.labels, &classes(&b.environments, factor)?);
            out.f1[factor] += f1 * w;
            out.accuracy[factor] += accuracy * w;
            out.mutual_information[factor] += mi * w;
        }
        out.scored += b.labels.len();
    }
    if out.scored == 0 {
        return None;
    }
    let n = out.scored as f64;
    out.silhouette /= n;
    for factor in 0..2 {
        out.f1[factor] /= n;
        out.accuracy[factor] /= n;
        out.mutual_information[factor] /= n;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutual_information_of_a_perfect_split_is_one_bit_and_of_an_independent_one_zero() {
        let classes = [0, 0, 1, 1, 0, 0, 1, 1];
        assert!((mutual_information(&classes, &classes) - 1.0).abs() < 1e-12);
        assert!((mutual_information(&[1, 1, 0, 0, 1, 1, 0, 0], &classes) - 1.0).abs() < 1e-12);
        assert_eq!(mutual_information(&[0, 1, 0, 1, 0, 1, 0, 1], &classes), 0.0);
        assert_eq!(mutual_information(&[0; 8], &classes), 0.0);
    }

    #[test]
    fn accuracy_follows_the_f1_mapping() {
        let (f1, accuracy, mi) = batch_on(&[1, 1, 0, 0], &[0, 0, 1, 1]);
        assert_eq!((f1, accuracy), (1.0, 1.0));
        assert!((mi - 1.0).abs() < 1e-12);
        let (_, accuracy, _) = batch_on(&[0, 1, 0, 1], &[0, 0, 1, 1]);
        assert_eq!(accuracy, 0.5);
    }
}
