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
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KMeansOptions {
    /// Clusters `k` (at most the capacity `K` of the [`Clustering`]; learning needs 2 or more).
    #[cfg_attr(feature = "serde", serde(default = "two"))]
    pub clusters: usize,
    /// Independent k-means++ starts; the lowest inertia is kept.
    pub restarts: u32,
    /// Most Lloyd iterations per start.
    pub max_iterations: u32,
    /// Stop when the inertia changes by less than this.
    pub tolerance: f32,
}

impl KMeansOptions {
    /// docs/scenario.md: 2 clusters, 4 restarts, at most 50 iterations, tolerance 1e-6.
    pub const DEFAULT: Self = Self {
        clusters: 2,
        restarts: 4,
        max_iterations: 50,
        tolerance: 1e-6,
    };
}

/// Serde's default of [`KMeansOptions::clusters`], for files written before it existed.
#[cfg(feature = "serde")]
fn two() -> usize {
    KMeansOptions::DEFAULT.clusters
}

impl Default for KMeansOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Most clusters of any fit (labels are `u8`); a [`Clustering`]'s capacity `K` bounds it
/// further.
pub const MAX_CLUSTERS: usize = u8::MAX as usize;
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
        if self.clusters == 0 || self.clusters > MAX_CLUSTERS {
            return Err(KMeansError::Option { field: "clusters" });
        }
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
                "k-means option `{field}` is out of range (clusters 1..=capacity, restarts 1..={MAX_RESTARTS}, max_iterations 1..={MAX_LLOYD}, restarts x max_iterations x series x samples <= {MAX_LLOYD_WORK}, tolerance in [0, 1])"
            ),
        }
    }
}

/// The result of clustering up to `N` series of capacity `T` into at most `K` clusters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clustering<const N: usize, const K: usize, const T: usize> {
    /// Cluster of each series (the first `len` are in use).
    pub labels: [u8; N],
    /// Number of series clustered.
    pub len: usize,
    /// Clusters in use (the first `clusters` centroids and sizes; 0 before a fit).
    pub clusters: usize,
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
        clusters: 0,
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

    /// Index of the centroid nearest to `s`, and the squared distance to each centroid in use
    /// (infinite beyond them).
    pub fn nearest(&self, s: &Series<T>) -> (usize, [f32; K]) {
        let mut d = [f32::INFINITY; K];
        let (mut best, mut best_d) = (0, f32::INFINITY);
        for (k, (dk, c)) in d.iter_mut().zip(self.centroids.iter()).enumerate().take(self.clusters) {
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
    o.validate()?;
    if o.clusters > K {
        return Err(KMeansError::Option { field: "clusters" });
    }
    if series.len() < o.clusters {
        return Err(KMeansError::TooFewSeries {
            series: series.len(),
            clusters: o.clusters,
        });
    }
    if series.len() > N {
        return Err(KMeansError::Capacity {
            series: series.len(),
            capacity: N,
        });
    }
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

/// k-means++ seeding of `c.clusters` centres into `c.centroids`.
fn seed<R: Rng + ?Sized, const N: usize, const K: usize, const T: usize>(series: &[Series<T>], rng: &mut R, c: &mut Clustering<N, K, T>) {
    let n = series.len();
    let mut d2 = [f32::INFINITY; N];
    let first = rng::index(rng, n);
    let mut chosen = series.get(first).copied().unwrap_or_default();
    for k in 0..c.clusters.min(K) {
        if let Some(slot) = c.centroids.get_mut(k) {
            *slot = chosen;
        }
        if k.saturating_add(1) == c.clusters {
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
        for (k, centre) in c.centroids.iter().enumerate().take(c.clusters) {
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
    for sum in sums.iter_mut().take(c.clusters) {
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

/// Where a [`Run`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Seeding the next restart (k-means++).
    Seed,
    /// One Lloyd iteration (assign, then update unless converged).
    Lloyd,
    /// The restart's final update, kept if its inertia is the lowest so far.
    Finish,
    /// Every restart ran.
    Done,
}

/// A fit in progress, advanced one bounded step at a time: a restart's seeding, one Lloyd
/// iteration (at most two passes over the series), or a restart's final update. [`fit`] is
/// the same steps in one call; a host with a short control period runs a few per period.
#[derive(Clone, Copy, Debug)]
pub struct Run<const N: usize, const K: usize, const T: usize> {
    work: Clustering<N, K, T>,
    len: usize,
    restart: u32,
    iterations: u32,
    previous: f32,
    phase: Phase,
}

/// Most steps of one fit: each restart's seeding, Lloyd iterations and final update.
#[allow(clippy::arithmetic_side_effects)]
pub const MAX_STEPS: u32 = MAX_RESTARTS * (MAX_LLOYD + 2);

impl<const N: usize, const K: usize, const T: usize> Run<N, K, T> {
    /// No fit in progress.
    pub const NEW: Self = Self {
        work: Clustering::NEW,
        len: 0,
        restart: 0,
        iterations: 0,
        previous: f32::INFINITY,
        phase: Phase::Done,
    };

    /// Checks the input (as [`fit`]) and starts a fit into `out`.
    ///
    /// # Errors
    /// As [`fit`].
    pub fn start(&mut self, series: &[Series<T>], options: &KMeansOptions, out: &mut Clustering<N, K, T>) -> Result<(), KMeansError> {
        self.phase = Phase::Done;
        self.len = check::<N, K, T>(series, options)?;
        self.work.clusters = options.clusters;
        self.restart = 0;
        self.phase = Phase::Seed;
        out.inertia = f32::INFINITY;
        Ok(())
    }

    /// Whether every step ran.
    pub fn is_done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// One step on the same `series` and `options` as [`Run::start`]; true once the fit is
    /// complete (the best restart is in `out`).
    ///
    /// # Errors
    /// [`KMeansError::NonFinite`] when every restart's inertia was non-finite.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        series: &[Series<T>],
        options: &KMeansOptions,
        rng: &mut R,
        out: &mut Clustering<N, K, T>,
    ) -> Result<bool, KMeansError> {
        match self.phase {
            Phase::Seed => {
                seed(series, rng, &mut self.work);
                self.previous = f32::INFINITY;
                self.iterations = 0;
                self.phase = Phase::Lloyd;
            }
            Phase::Lloyd => {
                self.iterations = self.iterations.saturating_add(1);
                let inertia = assign(series, &mut self.work);
                self.work.inertia = inertia;
                if (self.previous - inertia).abs() < options.tolerance {
                    self.phase = Phase::Finish;
                } else {
                    self.previous = inertia;
                    update(series, self.len, &mut self.work);
                    if self.iterations >= options.max_iterations {
                        self.phase = Phase::Finish;
                    }
                }
            }
            Phase::Finish => {
                // Centroids as the means of the final labels.
                update(series, self.len, &mut self.work);
                self.work.iterations = self.iterations;
                if self.work.inertia < out.inertia {
                    *out = self.work;
                }
                self.restart = self.restart.saturating_add(1);
                if self.restart < options.restarts {
                    self.phase = Phase::Seed;
                } else {
                    self.phase = Phase::Done;
                    if !out.inertia.is_finite() {
                        // Every restart produced a non-finite inertia: cannot happen for finite input.
                        return Err(KMeansError::NonFinite { index: 0 });
                    }
                }
            }
            Phase::Done => {}
        }
        Ok(self.phase == Phase::Done)
    }
}

/// Clusters `series` into `options.clusters` clusters (at most `K`), writing the best of the restarts into `out`.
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
    let mut run = Run::<N, K, T>::NEW;
    run.start(series, options, out)?;
    for _ in 0..MAX_STEPS {
        if run.step(series, options, rng, out)? {
            return Ok(());
        }
    }
    Err(KMeansError::Option { field: "steps" })
}

#[cfg(test)]
mod tests;
