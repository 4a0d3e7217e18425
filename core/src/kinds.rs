//! How many kinds of object there are, without labels: the series are clustered with each k
//! from 2 to a bound, and the k whose clustering has the highest mean silhouette is kept
//! (Rousseeuw's criterion; the smaller k among equals).

use crate::kmeans::{self, Clustering, KMeansError, KMeansOptions};
use crate::score;
use crate::series::Series;
use rand_core::Rng;

/// The choice of k and what it rests on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KindsChoice<const K: usize> {
    /// The chosen number of kinds.
    pub clusters: usize,
    /// Mean silhouette of the clustering at each k, at index `k - 1` (0 where k was not tried:
    /// k = 1 and k beyond the bound).
    pub silhouettes: [f32; K],
}

/// Clusters `series` with each k in `2..=most` (at most the capacity `K`) under `options`
/// (whose `clusters` is ignored) and keeps the k of the highest mean silhouette. `scratch`
/// holds the last clustering tried.
///
/// # Errors
/// [`KMeansError`] as [`kmeans::fit`] (too few series for k = 2, bad options);
/// [`KMeansError::Option`] naming `clusters` when `most < 2` or `most > K`.
pub fn choose<R: Rng + ?Sized, const N: usize, const K: usize, const T: usize>(
    series: &[Series<T>],
    options: &KMeansOptions,
    most: usize,
    rng: &mut R,
    scratch: &mut Clustering<N, K, T>,
) -> Result<KindsChoice<K>, KMeansError> {
    if !(2..=K).contains(&most) {
        return Err(KMeansError::Option { field: "clusters" });
    }
    let mut choice = KindsChoice {
        clusters: 2,
        silhouettes: [0.0; K],
    };
    let mut best = f32::NEG_INFINITY;
    for k in 2..=most {
        // Too few series for this k: the larger ones cannot be formed either.
        if series.len() < k && k > 2 {
            break;
        }
        let o = KMeansOptions { clusters: k, ..*options };
        kmeans::fit(series, &o, rng, scratch)?;
        let s = score::silhouette::<N, K, T>(series, scratch.labels());
        if let Some(slot) = choice.silhouettes.get_mut(k.saturating_sub(1)) {
            *slot = s;
        }
        if s > best {
            (best, choice.clusters) = (s, k);
        }
    }
    Ok(choice)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// `n` series of 4 samples around `groups` centres 1 m apart in x, noise `noise`.
    fn groups(n: usize, groups: usize, noise: f32, rng: &mut Xoshiro256PlusPlus) -> [Series<4>; 24] {
        let mut s = [Series::<4>::new(); 24];
        for (i, x) in s.iter_mut().enumerate().take(n) {
            let centre = (i % groups) as f32;
            for _ in 0..4 {
                x.push([rng::normal(rng, centre, noise), rng::normal(rng, 0.0, noise), 0.0])
                    .unwrap();
            }
        }
        s
    }

    #[test]
    fn separated_groups_give_their_number() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for g in 2..=4 {
            let s = groups(24, g, 0.05, &mut rng);
            let mut scratch = Clustering::<24, 4, 4>::default();
            let c = choose(&s, &KMeansOptions::DEFAULT, 4, &mut rng, &mut scratch).unwrap();
            assert_eq!(c.clusters, g, "{:?}", c.silhouettes);
            assert_eq!(c.silhouettes[0], 0.0, "k = 1 is not tried");
        }
    }

    #[test]
    fn the_bound_is_checked_and_limits_the_choice() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let s = groups(24, 4, 0.05, &mut rng);
        let mut scratch = Clustering::<24, 4, 4>::default();
        let c = choose(&s, &KMeansOptions::DEFAULT, 3, &mut rng, &mut scratch).unwrap();
        assert!(c.clusters <= 3 && c.silhouettes[3] == 0.0, "{c:?}");
        for most in [0, 1, 5] {
            assert_eq!(
                choose(&s, &KMeansOptions::DEFAULT, most, &mut rng, &mut scratch),
                Err(KMeansError::Option { field: "clusters" })
            );
        }
        let few = choose(&s[..3], &KMeansOptions::DEFAULT, 4, &mut rng, &mut scratch).unwrap();
        assert!(few.clusters <= 3 && few.silhouettes[3] == 0.0, "{few:?}");
    }
}
