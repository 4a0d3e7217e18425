//! Time-series k-means with the Euclidean metric (as tslearn's `TimeSeriesKMeans` with
//! `metric="euclidean"`): k-means++ seeding, several restarts keeping the lowest inertia,
//! Lloyd iterations until the inertia changes by less than a tolerance.
//!
//! A series is one point in `R^(3L)` (its flattened samples). Inertia is the *mean* squared
//! distance of each series to its centroid, as tslearn reports it. An empty cluster keeps its
//! previous centroid, so identical series never produce NaN.

use crate::rng;
use crate::series::Series;
use rand_core::Rng;

/// Options of [`fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KMeansOptions {
    /// Independent k-means++ starts; the lowest inertia is kept.
    pub restarts: u32,
    /// Most Lloyd iterations per start.
    pub max_iterations: u32,
    /// Stop when the inertia changes by less than this.
    pub tolerance: f32,
}

impl KMeansOptions {
    /// docs/scenario.md: 4 restarts, at most 50 iterations, tolerance 1e-6.
    pub const DEFAULT: Self = Self {
        restarts: 4,
        max_iterations: 50,
        tolerance: 1e-6,
    };
}

impl Default for KMeansOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Most k-means++ restarts.
pub const MAX_RESTARTS: u32 = 64;
/// Most Lloyd iterations per restart.
pub const MAX_LLOYD: u32 = 200;
/// Most work of one fit, in series-samples visited per Lloyd iteration times iterations
/// (`restarts x max_iterations x series x samples`): 256 Lloyd iterations of
/// 64 series x 50 samples (the held-out evaluation; 1024 of the learner's 16 series), whose
/// worst-case time docs/budget.md measures.
pub const MAX_LLOYD_WORK: u64 = 256 * 64 * 50;

impl KMeansOptions {
    /// Checks every option against its cap.
    ///
    /// # Errors
    /// [`KMeansError::Option`] naming the option.
    pub fn validate(&self) -> Result<(), KMeansError> {
        if self.restarts == 0 || self.restarts > MAX_RESTARTS {
            return Err(KMeansError::Option { field: "restarts" });
        }
        if self.max_iterations == 0 || self.max_iterations > MAX_LLOYD {
            return Err(KMeansError::Option { field: "max_iterations" });
        }
        if !(self.tolerance >= 0.0 && self.tolerance <= 1.0) {
            return Err(KMeansError::Option { field: "tolerance" });
        }
        Ok(())
    }

    /// Checks the worst-case work of clustering `series` series of `samples` samples against
    /// [`MAX_LLOYD_WORK`].
    ///
    /// # Errors
    /// [`KMeansError::Option`] naming `restarts x max_iterations`.
    pub fn check_work(&self, series: usize, samples: usize) -> Result<(), KMeansError> {
        let size = u64::try_from(series.saturating_mul(samples)).unwrap_or(u64::MAX);
        let work = u64::from(self.restarts)
            .saturating_mul(u64::from(self.max_iterations))
            .saturating_mul(size);
        if work > MAX_LLOYD_WORK {
            return Err(KMeansError::Option {
                field: "restarts x max_iterations",
            });
        }
        Ok(())
    }
}

/// Why clustering could not run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KMeansError {
    /// Fewer series than clusters.
    TooFewSeries {
        /// Series given.
        series: usize,
        /// Clusters wanted.
        clusters: usize,
    },
    /// More series than the label capacity `N`.
    Capacity {
        /// Series given.
        series: usize,
        /// Capacity.
        capacity: usize,
    },
    /// Series of different lengths, or empty ones.
    Length {
        /// Index of the offending series.
        index: usize,
        /// Its length.
        len: usize,
        /// The length of the first series.
        expected: usize,
    },
    /// A series holds NaN or infinity.
    NonFinite {
        /// Index of the offending series.
        index: usize,
    },
    /// An option is out of range.
    Option {
        /// The option's name.
        field: &'static str,
    },
}

impl core::fmt::Display for KMeansError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooFewSeries { series, clusters } => write!(f, "{series} series cannot form {clusters} clusters"),
            Self::Capacity { series, capacity } => write!(f, "{series} series exceed the capacity of {capacity}"),
            Self::Length { index, len, expected } => {
                write!(f, "series {index} has {len} samples, expected {expected} (and > 0)")
            }
            Self::NonFinite { index } => write!(f, "series {index} holds a non-finite value"),
            Self::Option { field } => write!(
                f,
                "k-means option `{field}` is out of range (restarts 1..={MAX_RESTARTS}, max_iterations 1..={MAX_LLOYD}, restarts x max_iterations x series x samples <= {MAX_LLOYD_WORK}, tolerance in [0, 1])"
            ),
        }
    }
}

/// The result of clustering up to `N` series of capacity `T` into `K` clusters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clustering<const N: usize, const K: usize, const T: usize> {
    /// Cluster of each series (the first `len` are in use).
    pub labels: [u8; N],
    /// Number of series clustered.
    pub len: usize,
    /// Cluster centres (means of their members).
    pub centroids: [Series<T>; K],
    /// Members per cluster.
    pub sizes: [usize; K],
    /// Mean squared distance of each series to its centroid.
    pub inertia: f32,
    /// Lloyd iterations of the kept start.
    pub iterations: u32,
}

impl<const N: usize, const K: usize, const T: usize> Clustering<N, K, T> {
    /// An empty clustering (no series yet).
    pub const NEW: Self = Self {
        labels: [0; N],
        len: 0,
        centroids: [Series::new(); K],
        sizes: [0; K],
        inertia: f32::INFINITY,
        iterations: 0,
    };
}

impl<const N: usize, const K: usize, const T: usize> Default for Clustering<N, K, T> {
    fn default() -> Self {
        Self::NEW
    }
}

impl<const N: usize, const K: usize, const T: usize> Clustering<N, K, T> {
    /// Labels in use.
    pub fn labels(&self) -> &[u8] {
        self.labels.get(..self.len).unwrap_or(&[])
    }

    /// Index of the centroid nearest to `s`, and the squared distance to each centroid.
    pub fn nearest(&self, s: &Series<T>) -> (usize, [f32; K]) {
        let mut d = [0.0f32; K];
        let (mut best, mut best_d) = (0, f32::INFINITY);
        for (k, (dk, c)) in d.iter_mut().zip(self.centroids.iter()).enumerate() {
            *dk = s.distance_sq(c);
            if *dk < best_d {
                (best, best_d) = (k, *dk);
            }
        }
        (best, d)
    }
}

/// Checks the input and returns the common series length.
fn check<const N: usize, const K: usize, const T: usize>(series: &[Series<T>], o: &KMeansOptions) -> Result<usize, KMeansError> {
    if series.len() < K || K == 0 || K > u8::MAX as usize {
        return Err(KMeansError::TooFewSeries {
            series: series.len(),
            clusters: K,
        });
    }
    if series.len() > N {
        return Err(KMeansError::Capacity {
            series: series.len(),
            capacity: N,
        });
    }
    o.validate()?;
    let expected = series.first().map_or(0, Series::len);
    for (index, s) in series.iter().enumerate() {
        if s.len() != expected || expected == 0 {
            return Err(KMeansError::Length {
                index,
                len: s.len(),
                expected,
            });
        }
        if !s.is_finite() {
            return Err(KMeansError::NonFinite { index });
        }
    }
    o.check_work(series.len(), expected)?;
    Ok(expected)
}

/// k-means++ seeding into `c.centroids`.
fn seed<R: Rng + ?Sized, const N: usize, const K: usize, const T: usize>(series: &[Series<T>], rng: &mut R, c: &mut Clustering<N, K, T>) {
    let n = series.len();
    let mut d2 = [f32::INFINITY; N];
    let first = rng::index(rng, n);
    let mut chosen = series.get(first).copied().unwrap_or_default();
    for k in 0..K {
        if let Some(slot) = c.centroids.get_mut(k) {
            *slot = chosen;
        }
        if k.saturating_add(1) == K {
            break;
        }
        let mut total = 0.0f32;
        for (d, s) in d2.iter_mut().zip(series) {
            *d = d.min(s.distance_sq(&chosen));
            total += *d;
        }
        // Sample the next centre with probability proportional to D^2 (uniform if all 0).
        let pick = if total > 0.0 {
            let u = rng::unit(rng) * total;
            let mut acc = 0.0;
            let mut pick = n.saturating_sub(1);
            for (i, d) in d2.iter().take(n).enumerate() {
                acc += d;
                if u < acc {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng::index(rng, n)
        };
        chosen = series.get(pick).copied().unwrap_or_default();
    }
}

/// Assigns each series to its nearest centroid; returns the inertia.
fn assign<const N: usize, const K: usize, const T: usize>(series: &[Series<T>], c: &mut Clustering<N, K, T>) -> f32 {
    let mut total = 0.0f32;
    c.sizes = [0; K];
    for (label, s) in c.labels.iter_mut().zip(series) {
        let mut best = (0usize, f32::INFINITY);
        for (k, centre) in c.centroids.iter().enumerate() {
            let d = s.distance_sq(centre);
            if d < best.1 {
                best = (k, d);
            }
        }
        *label = crate::num::label_u8(best.0);
        if let Some(size) = c.sizes.get_mut(best.0) {
            *size = size.saturating_add(1);
        }
        total += best.1;
    }
    c.len = series.len();
    total / crate::num::count_f32(series.len().max(1))
}

/// Moves each non-empty cluster's centroid to the mean of its members.
fn update<const N: usize, const K: usize, const T: usize>(series: &[Series<T>], len: usize, c: &mut Clustering<N, K, T>) {
    let mut sums = [Series::<T>::new(); K];
    for sum in sums.iter_mut() {
        sum.fill_from_flat(core::iter::repeat(0.0), len);
    }
    for (s, &l) in series.iter().zip(c.labels.iter()) {
        if let Some(sum) = sums.get_mut(usize::from(l)) {
            sum.add_assign(s);
        }
    }
    for ((centre, sum), &size) in c.centroids.iter_mut().zip(sums.iter()).zip(c.sizes.iter()) {
        if size > 0 {
            *centre = *sum;
            centre.scale(1.0 / crate::num::count_f32(size));
        } // an empty cluster keeps its previous centroid
    }
}

/// Clusters `series` into `K` clusters, writing the best of the restarts into `out`.
///
/// # Errors
/// [`KMeansError`] for too few series, too many for `N`, unequal lengths, non-finite values,
/// or bad options.
pub fn fit<R: Rng + ?Sized, const N: usize, const K: usize, const T: usize>(
    series: &[Series<T>],
    options: &KMeansOptions,
    rng: &mut R,
    out: &mut Clustering<N, K, T>,
) -> Result<(), KMeansError> {
    let len = check::<N, K, T>(series, options)?;
    let mut work = Clustering::<N, K, T>::default();
    out.inertia = f32::INFINITY;
    for _ in 0..options.restarts {
        seed(series, rng, &mut work);
        let mut previous = f32::INFINITY;
        let mut iterations = 0u32;
        for _ in 0..options.max_iterations {
            iterations = iterations.saturating_add(1);
            let inertia = assign(series, &mut work);
            work.inertia = inertia;
            if (previous - inertia).abs() < options.tolerance {
                break;
            }
            previous = inertia;
            update(series, len, &mut work);
        }
        // Centroids as the means of the final labels.
        update(series, len, &mut work);
        work.iterations = iterations;
        if work.inertia < out.inertia {
            *out = work;
        }
    }
    if !out.inertia.is_finite() {
        // Every restart produced a non-finite inertia: cannot happen for finite input; report.
        return Err(KMeansError::NonFinite { index: 0 });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn random_set<const T: usize>(rng: &mut Xoshiro256PlusPlus, n: usize, sep: f32, noise: f32, len: usize) -> ([Series<T>; 16], [u8; 16]) {
        let mut s = [Series::<T>::new(); 16];
        let mut truth = [0u8; 16];
        for i in 0..n {
            truth[i] = (rng::index(rng, 2)) as u8;
            for t in 0..len {
                let base = if truth[i] == 1 { sep } else { 0.0 };
                let p = [
                    base * t as f32 / len as f32 + rng::normal(rng, 0.0, noise),
                    rng::normal(rng, 0.0, noise),
                    rng::normal(rng, 0.0, noise),
                ];
                s[i].push(p).unwrap();
            }
        }
        (s, truth)
    }

    #[test]
    fn separated_data_gives_the_true_partition() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for trial in 0..200 {
            let (s, truth) = random_set::<50>(&mut rng, 16, 1.0, 0.02, 50);
            if truth.iter().all(|&t| t == truth[0]) {
                continue;
            }
            let mut c = Clustering::<16, 2, 50>::default();
            fit(&s, &KMeansOptions::default(), &mut rng, &mut c).unwrap();
            let same = c.labels().iter().zip(truth.iter()).all(|(l, t)| l == t);
            let flipped = c.labels().iter().zip(truth.iter()).all(|(l, t)| *l != *t);
            assert!(same || flipped, "trial {trial}: {:?} vs {truth:?}", c.labels());
        }
    }

    #[test]
    fn identical_series_give_no_nan() {
        let mut s = [Series::<4>::new(); 8];
        for x in s.iter_mut() {
            for _ in 0..4 {
                x.push([1.0, 2.0, 3.0]).unwrap();
            }
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut c = Clustering::<8, 2, 4>::default();
        fit(&s, &KMeansOptions::default(), &mut rng, &mut c).unwrap();
        assert_eq!(c.inertia, 0.0);
        assert!(c.centroids.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut c = Clustering::<2, 2, 4>::default();
        let s = [Series::<4>::new(); 3];
        assert!(matches!(
            fit(&s[..1], &KMeansOptions::default(), &mut rng, &mut c),
            Err(KMeansError::TooFewSeries { .. })
        ));
        assert!(matches!(
            fit(&s, &KMeansOptions::default(), &mut rng, &mut c),
            Err(KMeansError::Capacity { .. })
        ));
        assert!(matches!(
            fit(&s[..2], &KMeansOptions::default(), &mut rng, &mut c),
            Err(KMeansError::Length { .. })
        ));
        let mut t = [Series::<4>::new(); 2];
        t[0].push([0.0; 3]).unwrap();
        t[1].push([f32::NAN, 0.0, 0.0]).unwrap();
        assert!(matches!(
            fit(&t, &KMeansOptions::default(), &mut rng, &mut c),
            Err(KMeansError::NonFinite { index: 1 })
        ));
    }

    /// Count of sets (of `trials`, 4..=12 series each) where `fit` ends above the exhaustive
    /// optimum over all 2-partitions. Centres 0 and `sep` apart in x, noise 0.2 per value.
    fn worse_than_exhaustive(seed: u64, sep: f32, restarts: u32, trials: usize) -> usize {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut worse = 0;
        for _ in 0..trials {
            let n = 4 + rng::index(&mut rng, 9);
            let mut s = [Series::<3>::new(); 12];
            for x in s.iter_mut().take(n) {
                let centre = if rng::index(&mut rng, 2) == 0 { 0.0 } else { sep };
                for _ in 0..3 {
                    let p = [
                        rng::normal(&mut rng, centre, 0.2),
                        rng::normal(&mut rng, 0.0, 0.2),
                        rng::normal(&mut rng, 0.0, 0.2),
                    ];
                    x.push(p).unwrap();
                }
            }
            let s = &s[..n];
            let mut c = Clustering::<12, 2, 3>::default();
            fit(
                s,
                &KMeansOptions {
                    restarts,
                    ..Default::default()
                },
                &mut rng,
                &mut c,
            )
            .unwrap();
            // Exhaustive: every labelling with series 0 in cluster 0.
            let mut best = f64::INFINITY;
            for mask in 0u32..(1 << (n - 1)) {
                let lab = |i: usize| if i == 0 { 0 } else { (mask >> (i - 1)) & 1 };
                let mut cost = 0.0f64;
                for k in 0..2 {
                    let members: heapless::Vec<usize, 12> = (0..n).filter(|&i| lab(i) == k).collect();
                    if members.is_empty() {
                        continue;
                    }
                    for d in 0..9 {
                        let mean = members.iter().map(|&i| f64::from(s[i].flat()[d])).sum::<f64>() / members.len() as f64;
                        cost += members.iter().map(|&i| (f64::from(s[i].flat()[d]) - mean).powi(2)).sum::<f64>();
                    }
                }
                best = best.min(cost / n as f64);
            }
            let got = f64::from(c.inertia);
            assert!(
                got >= best * (1.0 - 1e-4) - 1e-9,
                "k-means {got} below the exhaustive optimum {best}"
            );
            if got > best * (1.0 + 1e-4) + 1e-9 {
                worse += 1;
            }
        }
        worse
    }

    /// Inertia against the exhaustive optimum on small random sets. Measured rates (seed 9, 400
    /// sets each): clustered data (sep 1.0) 1 worse (0.25%) with 4 restarts; overlapping data
    /// (sep 0.3) 125 worse (31%) with 4 restarts and 5 (1.25%) with 64, i.e. Lloyd's local optima,
    /// which more restarts remove.
    #[test]
    fn inertia_against_exhaustive_optimum_on_small_sets() {
        let clustered = worse_than_exhaustive(9, 1.0, 4, 400);
        let few = worse_than_exhaustive(9, 0.3, 4, 400);
        let many = worse_than_exhaustive(9, 0.3, 64, 400);
        assert!(
            clustered <= 4 && few <= 160 && many <= 12 && many < few,
            "worse: clustered {clustered}; {few} with 4 restarts, {many} with 64"
        );
    }
}
