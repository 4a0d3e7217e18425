//! Scoring a clustering (docs/scenario.md, "Learning"): binary F1 of class 1 under the better of
//! the two cluster-to-class mappings (k = 2) or the macro F1 under the best of the k! mappings
//! (k > 2), the silhouette, and the reward `R = (1 - alpha) F + alpha S`.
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
    /// F1 of class 1 under the better mapping (k = 2), the macro F1 under the best mapping
    /// (k > 2); `None` when the true classes are unknown.
    pub f1: Option<f32>,
    /// Mean silhouette, in `[-1, 1]`.
    pub silhouette: f32,
    /// True when cluster 0 maps to class 1 (the swapped mapping scored higher); k = 2 only
    /// (false for k > 2, whose clusters are kinds, not classes).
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

/// The balance of a k-clustering: the entropy of its clusters' sizes over `log2 k`, 1 for equal
/// clusters, 0 for one; [`balance`] for k = 2.
pub fn balance_of(labels: &[u8], clusters: usize) -> f32 {
    if clusters <= 2 {
        return balance(labels);
    }
    let mut sizes = [0usize; MAX_SCORED_CLUSTERS];
    for &l in labels {
        if let Some(s) = sizes.get_mut(usize::from(l)) {
            *s = s.saturating_add(1);
        }
    }
    let n = crate::num::count_f32(labels.len().max(1));
    let h: f32 = sizes
        .iter()
        .filter(|&&s| s > 0)
        .map(|&s| {
            let p = crate::num::count_f32(s) / n;
            -p * libm::log2f(p)
        })
        .sum();
    (h / libm::log2f(crate::num::count_f32(clusters))).min(1.0)
}

/// The balance of a clustering within groups of its series: the conditional entropy of the
/// clusters given the group, `H(B | G)` over `log2 k`, the groups weighted by their sizes. 1 for
/// clusters split evenly within every group, 0 for clusters that repeat the groups. Without
/// labels, a second action learned with an earlier action's clusters as the groups is rewarded
/// for a split that says something the earlier one does not (docs/scenario.md, "Two factors at
/// once"). Groups at or past [`MAX_SCORED_CLUSTERS`], and unknown ones, count as one group.
pub fn balance_within(labels: &[u8], groups: &[Option<u8>], clusters: usize) -> f32 {
    let mut counts = [[0usize; MAX_SCORED_CLUSTERS]; MAX_SCORED_CLUSTERS];
    for (&l, g) in labels.iter().zip(groups) {
        let g = g.map_or(OTHER_GROUP, |g| usize::from(g).min(OTHER_GROUP));
        if let Some(c) = counts.get_mut(g).and_then(|row| row.get_mut(usize::from(l))) {
            *c = c.saturating_add(1);
        }
    }
    let n: usize = counts.iter().flatten().sum();
    let scale = libm::log2f(crate::num::count_f32(clusters.max(2)));
    let mut h = 0.0f32;
    for row in &counts {
        let size: usize = row.iter().sum();
        for &c in row.iter().filter(|&&c| c > 0) {
            let p = crate::num::count_f32(c) / crate::num::count_f32(size);
            h -= crate::num::count_f32(size) / crate::num::count_f32(n.max(1)) * p * libm::log2f(p);
        }
    }
    (h / scale).min(1.0)
}

/// The group [`balance_within`] counts unknown groups and those past its capacity in.
const OTHER_GROUP: usize = MAX_SCORED_CLUSTERS - 1;

/// Most clusters [`score_k`] maps to classes (all `k!` mappings are tried: 720 at most).
pub const MAX_SCORED_CLUSTERS: usize = 6;

/// Macro F1 (the mean over classes `0..k` of each class's F1) when cluster `j` predicts class
/// `mapping[j]`, from the confusion counts `m[cluster][class]`.
fn macro_f1(m: &[[u32; MAX_SCORED_CLUSTERS]; MAX_SCORED_CLUSTERS], mapping: &[usize], k: usize) -> f32 {
    let mut total = 0.0f32;
    for (j, &c) in mapping.iter().enumerate().take(k) {
        let row = m.get(j).map_or(0, |r| r.iter().take(k).sum::<u32>());
        let col = m.iter().take(k).map(|r| r.get(c).copied().unwrap_or(0)).sum::<u32>();
        let tp = m.get(j).and_then(|r| r.get(c)).copied().unwrap_or(0);
        let denom = row.saturating_add(col);
        if denom > 0 {
            total += crate::num::u32_f32(tp.saturating_mul(2)) / crate::num::u32_f32(denom);
        }
    }
    total / crate::num::count_f32(k.max(1))
}

/// A cluster-to-class mapping: cluster `j` stands for class `mapping[j]` (the first `k` used).
pub type Mapping = [u8; MAX_SCORED_CLUSTERS];

/// The macro F1 of `labels` (clusters `0..k`) against `classes` (`0..k`) under the best of the
/// `k!` cluster-to-class mappings (the first in lexicographic order among equals), and that
/// mapping, for `2 <= k <=` [`MAX_SCORED_CLUSTERS`]; `None` beyond, or for a class or label out
/// of range.
pub fn macro_f1_best_mapping(labels: &[u8], classes: &[u8], k: usize) -> Option<(f32, Mapping)> {
    if !(2..=MAX_SCORED_CLUSTERS).contains(&k) {
        return None;
    }
    let mut m = [[0u32; MAX_SCORED_CLUSTERS]; MAX_SCORED_CLUSTERS];
    for (&l, &c) in labels.iter().zip(classes) {
        let (l, c) = (usize::from(l), usize::from(c));
        if l >= k || c >= k {
            return None;
        }
        if let Some(x) = m.get_mut(l).and_then(|r| r.get_mut(c)) {
            *x = x.saturating_add(1);
        }
    }
    // Every permutation of 0..k in lexicographic order (next-permutation), k! <= 720 of them.
    let mut p = [0usize; MAX_SCORED_CLUSTERS];
    for (i, x) in p.iter_mut().enumerate() {
        *x = i;
    }
    let p = p.get_mut(..k)?;
    let mut best = (macro_f1(&m, p, k), [0u8; MAX_SCORED_CLUSTERS]);
    let keep = |mapping: &mut Mapping, p: &[usize]| {
        for (d, &c) in mapping.iter_mut().zip(p) {
            *d = crate::num::label_u8(c);
        }
    };
    keep(&mut best.1, p);
    for _ in 1..720 {
        if !next_permutation(p) {
            break;
        }
        let f = macro_f1(&m, p, k);
        if f > best.0 {
            best.0 = f;
            keep(&mut best.1, p);
        }
    }
    Some(best)
}

/// Rearranges `p` into the next permutation in lexicographic order; false after the last.
fn next_permutation(p: &mut [usize]) -> bool {
    let n = p.len();
    let Some(i) = (1..n).rev().find(|&i| p.get(i.saturating_sub(1)) < p.get(i)) else {
        return false;
    };
    let pivot = i.saturating_sub(1);
    let Some(j) = (i..n).rev().find(|&j| p.get(j) > p.get(pivot)) else {
        return false;
    };
    let (Some(&a), Some(&b)) = (p.get(pivot), p.get(j)) else {
        return false;
    };
    for (at, v) in [(pivot, b), (j, a)] {
        if let Some(x) = p.get_mut(at) {
            *x = v;
        }
    }
    if let Some(tail) = p.get_mut(i..) {
        tail.reverse();
    }
    true
}

/// Reward `(1 - alpha) F + alpha S`.
pub fn reward(f1: f32, silhouette: f32, alpha: f32) -> f32 {
    (1.0 - alpha) * f1 + alpha * silhouette
}

/// Scores a 2-clustering of at most `N` series: [`score_k`] with k = 2.
pub fn score<const N: usize, const T: usize>(series: &[Series<T>], labels: &[u8], classes: &[Option<u8>], alpha: f32) -> Score {
    score_k::<N, 2, T>(series, labels, 2, classes, alpha)
}

/// Scores a clustering of at most `N` series into `k` of at most `K` clusters: F1 against
/// `classes` when every class is known (k = 2: of class 1 under the better mapping; k > 2: the
/// macro F1 under the best), silhouette, reward (without classes, the silhouette weighted by
/// [`balance_of`]).
pub fn score_k<const N: usize, const K: usize, const T: usize>(
    series: &[Series<T>],
    labels: &[u8],
    k: usize,
    classes: &[Option<u8>],
    alpha: f32,
) -> Score {
    let s = silhouette::<N, K, T>(series, labels);
    let known = !labels.is_empty() && classes.len() == labels.len() && classes.iter().all(Option::is_some);
    let f1 = match known {
        false => None,
        true if k <= 2 => Some(best_of_mappings(labels, || classes.iter().map(|c| c.unwrap_or(0)))),
        true => {
            let mut flat = [0u8; N];
            for (x, c) in flat.iter_mut().zip(classes) {
                *x = c.unwrap_or(0);
            }
            let n = classes.len().min(N);
            macro_f1_best_mapping(labels, flat.get(..n).unwrap_or(&[]), k).map(|(f, _)| (f, false))
        }
    };
    match f1 {
        Some((f, swapped)) => Score {
            reward: reward(f, s, alpha),
            f1: Some(f),
            silhouette: s,
            swapped,
        },
        None => Score {
            reward: s * balance_of(labels, k),
            f1: None,
            silhouette: s,
            swapped: false,
        },
    }
}

/// Scores a clustering of at most `N` series into `k` of at most `K` clusters without labels,
/// `groups` holding each series' group under an earlier action: the reward is the silhouette
/// weighted by [`balance_within`], and no F1 (groups are not classes).
pub fn score_within<const N: usize, const K: usize, const T: usize>(
    series: &[Series<T>],
    labels: &[u8],
    k: usize,
    groups: &[Option<u8>],
) -> Score {
    let s = silhouette::<N, K, T>(series, labels);
    Score {
        reward: s * balance_within(labels, groups, k),
        f1: None,
        silhouette: s,
        swapped: false,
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
    fn macro_f1_takes_the_best_of_the_k_factorial_mappings() {
        let labels = [0, 0, 0, 1, 1, 2, 2, 2];
        let classes = [2, 2, 1, 0, 0, 1, 1, 1];
        // cluster 0 -> class 2 (F1 4/5), 1 -> 0 (1), 2 -> 1 (6/7).
        let (f, mapping) = macro_f1_best_mapping(&labels, &classes, 3).unwrap();
        assert!((f - (0.8 + 1.0 + 6.0 / 7.0) / 3.0).abs() < 1e-6, "{f}");
        assert_eq!(mapping[..3], [2, 0, 1]);
        let same: [u8; 8] = labels.map(|l| (l + 1) % 3);
        assert_eq!(macro_f1_best_mapping(&labels, &same, 3).unwrap().0, 1.0);
        assert_eq!(macro_f1_best_mapping(&labels, &classes, 2), None, "label 2 with k = 2");
        assert_eq!(macro_f1_best_mapping(&labels, &classes, 7), None);
        let four = [0, 1, 2, 3, 3, 2, 1, 0];
        assert_eq!(macro_f1_best_mapping(&four, &four.map(|l| 3 - l), 4).unwrap().1[..4], [3, 2, 1, 0]);
    }

    #[test]
    fn two_clusters_at_a_larger_capacity_score_the_same_bits() {
        let s = data();
        let known = CLASSES.map(Some);
        for classes in [&known[..], &[None; 8][..]] {
            assert_eq!(
                score_k::<8, 4, 2>(&s, &LABELS, 2, classes, 0.3),
                score::<8, 2>(&s, &LABELS, classes, 0.3)
            );
        }
        let three = [0, 0, 0, 1, 1, 1, 2, 2];
        let sc = score_k::<8, 4, 2>(&s, &three, 3, &[0, 0, 0, 1, 1, 1, 2, 2].map(Some), 0.3);
        assert_eq!(sc.f1, Some(1.0));
        assert!(!sc.swapped);
        let free = score_k::<8, 4, 2>(&s, &three, 3, &[None; 8], 0.3);
        assert!((free.reward - free.silhouette * balance_of(&three, 3)).abs() < 1e-7);
        assert_eq!(balance_of(&[0, 1, 2, 0, 1, 2], 3), 1.0);
        assert_eq!(balance_of(&[1; 6], 3), 0.0);
        assert_eq!(balance_of(&LABELS, 2), balance(&LABELS));
    }

    #[test]
    fn balance_within_groups_is_the_conditional_entropy() {
        let g = |v: &[u8; 4]| v.map(Some);
        // Clusters that repeat the groups say nothing new.
        assert_eq!(balance_within(&[0, 0, 1, 1], &g(&[0, 0, 1, 1]), 2), 0.0);
        assert_eq!(balance_within(&[1, 1, 0, 0], &g(&[0, 0, 1, 1]), 2), 0.0);
        // An even split within every group is the most.
        assert_eq!(balance_within(&[0, 1, 0, 1], &g(&[0, 0, 1, 1]), 2), 1.0);
        // One group: the plain balance.
        assert!((balance_within(&[0, 0, 0, 1], &[None; 4], 2) - balance(&[0, 0, 0, 1])).abs() < 1e-6);
        // Half the series in a pure group, half split evenly: 0.5.
        assert!((balance_within(&[0, 0, 0, 1], &g(&[0, 0, 1, 1]), 2) - 0.5).abs() < 1e-6);
        assert_eq!(balance_within(&[], &[], 2), 0.0);
        let groups = CLASSES.map(Some);
        let within = score_within::<8, 2, 2>(&data(), &LABELS, 2, &groups);
        let expected = silhouette::<8, 2, 2>(&data(), &LABELS) * balance_within(&LABELS, &groups, 2);
        assert_eq!((within.f1, within.reward), (None, expected));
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
