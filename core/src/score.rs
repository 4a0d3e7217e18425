//! Scoring a clustering (docs/scenario.md, "Learning"): binary F1 of class 1 under the better of
//! the two cluster-to-class mappings, the silhouette, and the reward
//! `R = (1 - alpha) F + alpha S`.
//!
//! Distances are exact Euclidean (`sqrt(sum (x - y)^2)`), not scikit-learn's
//! `|x|^2 + |y|^2 - 2 x.y` shortcut, which is rounding noise below ~1e-7 separation.

use crate::series::Series;
use libm::sqrtf;

/// How well one action separated its environments.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Score {
    /// Reward `(1 - alpha) F + alpha S`, or, when the true classes are unknown, `S x H`, the
    /// silhouette weighted by the balance of the clusters' sizes ([`balance`]).
    pub reward: f32,
    /// F1 of class 1 under the better mapping; `None` when the true classes are unknown.
    pub f1: Option<f32>,
    /// Mean silhouette, in `[-1, 1]`.
    pub silhouette: f32,
    /// True when cluster 0 maps to class 1 (the swapped mapping scored higher).
    pub swapped: bool,
}

/// Binary F1 of class 1 when cluster `c` predicts class `c` (`swapped = false`) or `1 - c`.
fn f1_mapped(labels: &[u8], classes: impl Iterator<Item = u8>, swapped: bool) -> f32 {
    let (mut tp, mut fp, mut fneg) = (0u32, 0u32, 0u32);
    for (&l, c) in labels.iter().zip(classes) {
        let predicted = if swapped { l == 0 } else { l == 1 };
        match (predicted, c == 1) {
            (true, true) => tp = tp.saturating_add(1),
            (true, false) => fp = fp.saturating_add(1),
            (false, true) => fneg = fneg.saturating_add(1),
            (false, false) => {}
        }
    }
    let denom = tp.saturating_mul(2).saturating_add(fp).saturating_add(fneg);
    if denom == 0 {
        0.0
    } else {
        crate::num::u32_f32(tp.saturating_mul(2)) / crate::num::u32_f32(denom)
    }
}

/// F1 of class 1 under the better of the two cluster-to-class mappings, and whether that
/// mapping is the swapped one. Labels and classes are 0 or 1.
pub fn f1_best_mapping(labels: &[u8], classes: &[u8]) -> (f32, bool) {
    best_of_mappings(labels, || classes.iter().copied())
}

fn best_of_mappings<I: Iterator<Item = u8>>(labels: &[u8], classes: impl Fn() -> I) -> (f32, bool) {
    let direct = f1_mapped(labels, classes(), false);
    let swapped = f1_mapped(labels, classes(), true);
    if swapped > direct { (swapped, true) } else { (direct, false) }
}

/// Exact Euclidean distance between two series.
pub fn distance<const T: usize>(a: &Series<T>, b: &Series<T>) -> f32 {
    sqrtf(a.distance_sq(b))
}

/// Mean silhouette of `labels` (clusters `0..K`) over at most `N` series.
///
/// A sample alone in its cluster scores 0; a single cluster (or fewer than two series)
/// scores 0; a sample with `max(a, b) = 0` scores 0. Series beyond `N` are ignored.
pub fn silhouette<const N: usize, const K: usize, const T: usize>(series: &[Series<T>], labels: &[u8]) -> f32 {
    let n = series.len().min(labels.len()).min(N);
    let mut sizes = [0usize; K];
    for &l in labels.iter().take(n) {
        if let Some(s) = sizes.get_mut(usize::from(l)) {
            *s = s.saturating_add(1);
        }
    }
    if sizes.iter().filter(|&&s| s > 0).count() < 2 {
        return 0.0;
    }
    // Sum of distances from each sample to each cluster (each pair computed once).
    let mut sums = [[0.0f32; K]; N];
    for (i, (si, &li)) in series.iter().zip(labels).enumerate().take(n) {
        for (j, (sj, &lj)) in series.iter().zip(labels).enumerate().take(n).skip(i.saturating_add(1)) {
            let d = distance(si, sj);
            if let Some(s) = sums.get_mut(i).and_then(|r| r.get_mut(usize::from(lj))) {
                *s += d;
            }
            if let Some(s) = sums.get_mut(j).and_then(|r| r.get_mut(usize::from(li))) {
                *s += d;
            }
        }
    }
    let mut total = 0.0f32;
    for (row, &li) in sums.iter().zip(labels).take(n) {
        let own = sizes.get(usize::from(li)).copied().unwrap_or(0);
        if own <= 1 {
            continue; // a singleton scores 0
        }
        let mut a = 0.0;
        let mut b = f32::INFINITY;
        for (k, (&sum, &size)) in row.iter().zip(sizes.iter()).enumerate() {
            if k == usize::from(li) {
                a = sum / crate::num::count_f32(size.saturating_sub(1));
            } else if size > 0 {
                b = b.min(sum / crate::num::count_f32(size));
            }
        }
        let m = a.max(b);
        if m > 0.0 && m.is_finite() {
            total += (b - a) / m;
        }
    }
    total / crate::num::count_f32(n)
}

/// The balance of a 2-clustering: the binary entropy (bits) of the fraction of series in
/// cluster 1, 1 for equal clusters, 0.81 for 1 : 3, 0 for one cluster. Without labels it
/// weights the silhouette, which alone rewards a split that sets a few objects apart or steps
/// anywhere in a factor's range (docs/results.md, "Two factors at once").
pub fn balance(labels: &[u8]) -> f32 {
    let ones = labels.iter().filter(|&&l| l == 1).count();
    let p = crate::num::count_f32(ones) / crate::num::count_f32(labels.len().max(1));
    if p <= 0.0 || p >= 1.0 {
        return 0.0;
    }
    -(p * libm::log2f(p) + (1.0 - p) * libm::log2f(1.0 - p))
}

/// Reward `(1 - alpha) F + alpha S`.
pub fn reward(f1: f32, silhouette: f32, alpha: f32) -> f32 {
    (1.0 - alpha) * f1 + alpha * silhouette
}

/// Scores a 2-clustering of at most `N` series: F1 against `classes` when every class is
/// known, silhouette, reward (without classes, the silhouette weighted by [`balance`]).
pub fn score<const N: usize, const T: usize>(series: &[Series<T>], labels: &[u8], classes: &[Option<u8>], alpha: f32) -> Score {
    let s = silhouette::<N, 2, T>(series, labels);
    if !labels.is_empty() && classes.len() == labels.len() && classes.iter().all(Option::is_some) {
        let (f, swapped) = best_of_mappings(labels, || classes.iter().map(|c| c.unwrap_or(0)));
        Score {
            reward: reward(f, s, alpha),
            f1: Some(f),
            silhouette: s,
            swapped,
        }
    } else {
        Score {
            reward: s * balance(labels),
            f1: None,
            silhouette: s,
            swapped: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 8 series (2 samples each) of the reference data set; expected values were computed
    /// with scikit-learn 1.9.1 (`silhouette_score(X, labels, metric="euclidean")` and
    /// `f1_score(classes, labels)` / `f1_score(classes, 1 - labels)`) on the same numbers.
    fn data() -> [Series<2>; 8] {
        let rows: [[f32; 6]; 8] = [
            [0.0, 0.1, 0.2, 0.3, 0.1, 0.0],
            [0.1, 0.0, 0.2, 0.4, 0.2, 0.1],
            [0.05, 0.1, 0.1, 0.35, 0.15, 0.05],
            [1.0, 0.9, 1.1, 1.2, 1.0, 0.9],
            [1.1, 1.0, 1.0, 1.3, 0.9, 1.0],
            [0.9, 1.1, 0.9, 1.1, 1.1, 1.1],
            [0.5, 0.5, 0.5, 0.6, 0.6, 0.6],
            [0.2, 0.3, 0.1, 0.5, 0.2, 0.2],
        ];
        rows.map(|r| {
            let mut s = Series::new();
            s.push([r[0], r[1], r[2]]).unwrap();
            s.push([r[3], r[4], r[5]]).unwrap();
            s
        })
    }
    const LABELS: [u8; 8] = [0, 0, 0, 1, 1, 1, 1, 0];
    const CLASSES: [u8; 8] = [1, 1, 0, 0, 0, 0, 1, 1];

    #[test]
    fn matches_scikit_learn() {
        let s = data();
        assert!((silhouette::<8, 2, 2>(&s, &LABELS) - 0.664_043_2).abs() < 1e-5);
        assert_eq!(f1_best_mapping(&LABELS, &CLASSES), (0.75, true));
        let single = [0, 0, 0, 0, 0, 0, 0, 1];
        assert!((silhouette::<8, 2, 2>(&s, &single) - -0.207_689_5).abs() < 1e-5);
        let (f, swapped) = f1_best_mapping(&single, &CLASSES);
        assert!((f - 0.545_454_5).abs() < 1e-6 && swapped);
    }

    #[test]
    fn edge_cases() {
        let s = data();
        // One cluster: silhouette 0, F1 2/3 with 4 + 4.
        assert_eq!(silhouette::<8, 2, 2>(&s, &[0; 8]), 0.0);
        let classes = [0, 0, 0, 0, 1, 1, 1, 1];
        let (f, _) = f1_best_mapping(&[0; 8], &classes);
        assert!((f - 2.0 / 3.0).abs() < 1e-6);
        // Identical series in two clusters: every distance is 0, silhouette 0, no NaN.
        let same = [s[0]; 8];
        assert_eq!(silhouette::<8, 2, 2>(&same, &[0, 1, 0, 1, 0, 1, 0, 1]), 0.0);
        // Perfect separation.
        let (f, _) = f1_best_mapping(&[1, 1, 1, 1, 0, 0, 0, 0], &classes);
        assert_eq!(f, 1.0);
        let sc = score::<8, 2>(&s, &LABELS, &CLASSES.map(Some), 0.3);
        assert!((sc.reward - (0.7 * 0.75 + 0.3 * 0.664_043_2)).abs() < 1e-5);
        let unknown = score::<8, 2>(&s, &LABELS, &[None; 8], 0.3);
        assert_eq!(unknown.f1, None);
        assert_eq!(unknown.reward, unknown.silhouette, "4 : 4 is balanced");
        let uneven = [0, 0, 0, 0, 0, 0, 1, 1];
        let lopsided = score::<8, 2>(&s, &uneven, &[None; 8], 0.3);
        assert!((lopsided.reward - lopsided.silhouette * 0.811_278_1).abs() < 1e-5);
    }

    #[test]
    fn balance_is_the_entropy_of_the_cluster_sizes() {
        assert_eq!(balance(&[0, 1, 0, 1]), 1.0);
        assert!((balance(&[0, 0, 0, 1]) - 0.811_278_1).abs() < 1e-6);
        assert_eq!(balance(&[1; 4]), 0.0);
        assert_eq!(balance(&[0; 4]), 0.0);
        assert_eq!(balance(&[]), 0.0);
    }
}
