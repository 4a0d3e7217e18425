//! Using a learned action on a new object: run the action once, then say which of the learned
//! centroids the object's series is nearest to, how far it is from each, and how sure that is
//! (the series' silhouette against its two nearest centroids).

use crate::learner::Learned;
use crate::score;
use crate::series::Series;

/// The verdict on one new series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Classification<const K: usize = 2> {
    /// Nearest cluster (`0..clusters`).
    pub cluster: usize,
    /// The class that cluster stands for, when the classes were known while learning (k = 2).
    pub class: Option<u8>,
    /// Euclidean distance to each centroid in use (infinite beyond the learned clusters).
    pub distances: [f32; K],
    /// How clearly the series sits in its cluster, in `[0, 1]`: `(far - near) / far` with `far`
    /// the distance to the second-nearest centroid, the silhouette of one series against its
    /// two nearest centroids (1 on its centroid, 0 halfway between them). It uses no labels,
    /// so it is there for a label-free action too.
    pub confidence: f32,
}

/// Why a series cannot be classified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClassifyError {
    /// The series has a different number of samples than the centroids.
    Length {
        /// Its samples.
        len: usize,
        /// The centroids' samples.
        expected: usize,
    },
    /// The series holds NaN or infinity.
    NonFinite,
}

impl core::fmt::Display for ClassifyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Length { len, expected } => write!(f, "series has {len} samples, the learned centroids {expected}"),
            Self::NonFinite => write!(f, "series holds a non-finite value"),
        }
    }
}

/// Classifies `series` with a learned action's centroids.
///
/// # Errors
/// [`ClassifyError`] for a length mismatch or non-finite values.
pub fn classify<const W: usize, const T: usize, const K: usize>(
    learned: &Learned<W, T, K>,
    series: &Series<T>,
) -> Result<Classification<K>, ClassifyError> {
    let expected = learned.centroids().first().map_or(0, Series::len);
    if series.len() != expected {
        return Err(ClassifyError::Length {
            len: series.len(),
            expected,
        });
    }
    if !series.is_finite() {
        return Err(ClassifyError::NonFinite);
    }
    let mut distances = [f32::INFINITY; K];
    for (d, c) in distances.iter_mut().zip(learned.centroids()) {
        *d = score::distance(series, c);
    }
    // The nearest (the first among equals) and the second-nearest.
    let (mut cluster, mut near, mut far) = (0, f32::INFINITY, f32::INFINITY);
    for (k, &d) in distances.iter().enumerate() {
        if d < near {
            (cluster, near, far) = (k, d, near);
        } else if d < far {
            far = d;
        }
    }
    Ok(Classification {
        cluster,
        class: learned.class_of_cluster(cluster),
        distances,
        confidence: confidence([near, far]),
    })
}

/// `(far - near) / far` of the nearest and second-nearest distances; 0 when both are 0 (the
/// centroids coincide).
fn confidence([a, b]: [f32; 2]) -> f32 {
    let far = a.max(b);
    if far > 0.0 && far.is_finite() {
        (far - a.min(b)) / far
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::Environments;
    use crate::learner::{Learner, LearnerOptions};
    use crate::synthetic::SyntheticBatch;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn learned_centroids_classify_new_objects() {
        let mut batch = SyntheticBatch::<16>::new(3);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut l = Learner::<3, 50, 16, 20, 20>::new(LearnerOptions::default()).unwrap();
        l.run(&mut batch, &mut rng).unwrap();
        let learned = *l.last_best().unwrap();
        batch.draw(16).unwrap();
        let mut series = [Series::<50>::new(); 16];
        let mut classes = [None; 16];
        let mut outcomes = [crate::batch::TrialOutcome::default(); 16];
        batch.run(&learned.action, &mut series, &mut classes, &mut outcomes).unwrap();
        let correct = series
            .iter()
            .zip(classes.iter())
            .filter(|(s, c)| classify(&learned, s).unwrap().class == **c)
            .count();
        assert!(correct >= 15, "{correct} of 16");
        let on_centroid = classify(&learned, &learned.centroids[1]).unwrap();
        assert_eq!((on_centroid.cluster, on_centroid.confidence), (1, 1.0));
        let short = Series::<50>::new();
        assert_eq!(classify(&learned, &short), Err(ClassifyError::Length { len: 0, expected: 50 }));
    }

    #[test]
    fn confidence_is_the_silhouette_against_the_two_centroids() {
        assert_eq!(confidence([1.0, 3.0]), 2.0 / 3.0);
        assert_eq!(confidence([3.0, 1.0]), 2.0 / 3.0);
        assert_eq!(confidence([2.0, 2.0]), 0.0, "halfway");
        assert_eq!(confidence([0.0, 0.0]), 0.0, "coinciding centroids");
        assert_eq!(confidence([0.0, 5.0]), 1.0, "on a centroid");
    }
}
