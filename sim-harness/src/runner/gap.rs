//! The gap statistic (Tibshirani, Walther and Hastie, 2001) for the number of kinds a batch's
//! series show without labels: the log of the k-means dispersion W_k of the series against its
//! mean over reference sets drawn uniformly in the box of the series' principal components
//! (the paper's reference (b), which follows the data's shape: the series of a factor lie near
//! one direction, where a box in the raw coordinates would favour ever more clusters). The
//! chosen k is the smallest of 2..=most with Gap(k) >= Gap(k + 1) - s(k + 1), as the silhouette
//! chooses among 2..=most (from k = 1, the rule takes three evenly spaced kinds along one
//! direction for one: their spread along it exceeds the uniform reference's). Measured beside
//! the silhouette's choice ([`causal_probe_core::kinds::choose`]); a harness statistic (it
//! needs an SVD), not in the core.

use crate::SimSeries;
use causal_probe_core::kmeans::{self, Clustering, KMeansError, KMeansOptions};
use causal_probe_core::rng;
use nalgebra::DMatrix;
use rand_core::Rng;

/// Reference sets per choice (the paper uses 10 to 20).
pub const REFERENCES: usize = 10;

/// A batch's number of kinds by the gap statistic.
#[derive(Clone, Debug, PartialEq)]
pub struct GapChoice {
    /// The chosen k, in `2..=most`.
    pub clusters: usize,
    /// Gap(k) for k = 1..=most (natural logarithms; k = 1 reported, not chosen).
    pub gap: Vec<f64>,
    /// s(k): the reference sets' standard deviation of log W_k times sqrt(1 + 1/B).
    pub spread: Vec<f64>,
}

/// log W_k of `series` for k = 1..=most: k-means under `options` at each k, W_k the sum of
/// squared distances to the nearest centroid.
fn log_dispersions<R: Rng + ?Sized, const N: usize, const K: usize>(
    series: &[SimSeries],
    options: &KMeansOptions,
    most: usize,
    rng: &mut R,
    scratch: &mut Clustering<N, K, { crate::SAMPLES }>,
) -> Result<Vec<f64>, KMeansError> {
    (1..=most)
        .map(|k| {
            kmeans::fit(series, &KMeansOptions { clusters: k, ..*options }, rng, scratch)?;
            Ok((f64::from(scratch.inertia) * series.len() as f64).max(f64::MIN_POSITIVE).ln())
        })
        .collect()
}

/// Chooses the number of kinds of `series` (k of 2..=most, `most` at most the capacity `K`; no
/// k beyond the number of series) by the gap statistic over [`REFERENCES`] reference sets
/// drawn from `rng`.
///
/// # Errors
/// [`KMeansError`] as [`kmeans::fit`]: fewer than two series, bad options, unequal lengths.
pub fn choose_gap<R: Rng + ?Sized, const N: usize, const K: usize>(
    series: &[SimSeries],
    options: &KMeansOptions,
    most: usize,
    rng: &mut R,
    scratch: &mut Clustering<N, K, { crate::SAMPLES }>,
) -> Result<GapChoice, KMeansError> {
    // As the silhouette's choice: a k beyond the series cannot be formed, so it is not tried.
    let most = most.min(series.len()).max(2);
    let data = log_dispersions(series, options, most, rng, scratch)?;
    let (n, d) = (series.len(), series.first().map_or(0, |s| s.flat().len()));
    let x = DMatrix::from_fn(n, d, |i, j| f64::from(series[i].flat()[j]));
    let mean = x.row_mean();
    let centred = DMatrix::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
    let v = centred
        .clone()
        .svd(false, true)
        .v_t
        .map(|vt| vt.transpose())
        .unwrap_or_else(|| DMatrix::identity(d, d.min(n)));
    let scores = &centred * &v;
    let (lo, hi): (Vec<f64>, Vec<f64>) = scores.column_iter().map(|c| (c.min(), c.max())).unzip();
    let mut refs = vec![SimSeries::new(); n];
    let mut logs = Vec::with_capacity(REFERENCES);
    for _ in 0..REFERENCES {
        let z = DMatrix::from_fn(n, lo.len(), |_, j| f64::from(rng::uniform(rng, lo[j] as f32, hi[j] as f32)));
        let back = z * v.transpose();
        for (i, r) in refs.iter_mut().enumerate() {
            r.fill_from_flat((0..d).map(|j| (back[(i, j)] + mean[j]) as f32), series[i].len());
        }
        logs.push(log_dispersions(&refs, options, most, rng, scratch)?);
    }
    let b = REFERENCES as f64;
    let (mut gap, mut spread) = (Vec::with_capacity(most), Vec::with_capacity(most));
    for (k, w) in data.iter().enumerate() {
        let m = logs.iter().map(|l| l[k]).sum::<f64>() / b;
        let var = logs.iter().map(|l| (l[k] - m).powi(2)).sum::<f64>() / b;
        gap.push(m - w);
        spread.push(var.sqrt() * (1.0 + 1.0 / b).sqrt());
    }
    // Index i holds k = i + 1.
    let clusters = (1..most.saturating_sub(1))
        .find(|&i| gap[i] >= gap[i + 1] - spread[i + 1])
        .map_or(most, |i| i + 1);
    Ok(GapChoice { clusters, gap, spread })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// `n` series of the harness's length whose (x, y) moves by `centre(i)` plus noise.
    fn batch(n: usize, centre: impl Fn(usize) -> (f32, f32), rng: &mut Xoshiro256PlusPlus) -> Vec<SimSeries> {
        (0..n)
            .map(|i| {
                let (cx, cy) = centre(i);
                let mut s = SimSeries::new();
                for t in 0..crate::SAMPLES {
                    let f = t as f32 / crate::SAMPLES as f32;
                    s.push([cx * f + rng::normal(rng, 0.0, 0.002), cy * f + rng::normal(rng, 0.0, 0.002), 0.0])
                        .unwrap();
                }
                s
            })
            .collect()
    }

    #[test]
    fn the_gap_finds_two_and_three_groups_along_one_direction_and_four_in_a_square() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut scratch: Box<Clustering<64, 4, { crate::SAMPLES }>> = Box::default();
        let o = KMeansOptions::DEFAULT;
        for groups in [2, 3] {
            let s = batch(48, |i| ((i % groups) as f32 * 0.3, 0.0), &mut rng);
            let c = choose_gap(&s, &o, 4, &mut rng, &mut scratch).unwrap();
            assert_eq!(c.clusters, groups, "{groups} groups: {c:?}");
            assert_eq!((c.gap.len(), c.spread.len()), (4, 4));
        }
        // Four kinds at a square's corners. (Four evenly spaced along one direction it takes
        // for two: Gap(2) is within s(3) of Gap(3), the rule's known weakness.)
        let s = batch(48, |i| ((i % 2) as f32 * 0.3, (i / 2 % 2) as f32 * 0.3), &mut rng);
        assert_eq!(choose_gap(&s, &o, 4, &mut rng, &mut scratch).unwrap().clusters, 4);
        // One kind: the 1-SE rule would stop at k = 1 (Gap(1) >= Gap(2) - s(2)), which is
        // reported in `gap` but not among the choices.
        let s = batch(48, |_| (0.3, 0.0), &mut rng);
        let c = choose_gap(&s, &o, 4, &mut rng, &mut scratch).unwrap();
        assert!(c.gap[0] >= c.gap[1] - c.spread[1], "{c:?}");
    }

    #[test]
    fn a_k_beyond_the_series_is_not_tried_and_one_series_is_the_k_means_error() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut scratch: Box<Clustering<64, 4, { crate::SAMPLES }>> = Box::default();
        for n in [2, 3] {
            let s = batch(n, |i| (i as f32, 0.0), &mut rng);
            let c = choose_gap(&s, &KMeansOptions::DEFAULT, 4, &mut rng, &mut scratch).unwrap();
            assert!((2..=n).contains(&c.clusters) && c.gap.len() == n, "{n} series: {c:?}");
        }
        let s = batch(1, |_| (0.0, 0.0), &mut rng);
        let e = choose_gap(&s, &KMeansOptions::DEFAULT, 4, &mut rng, &mut scratch).unwrap_err();
        assert!(matches!(e, KMeansError::TooFewSeries { .. }), "{e:?}");
    }
}
