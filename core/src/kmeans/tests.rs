//! Unit tests of time-series k-means.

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

#[test]
fn two_clusters_at_a_larger_capacity_fit_the_same_bits() {
    let mut data = Xoshiro256PlusPlus::seed_from_u64(11);
    for _ in 0..50 {
        let (s, _) = random_set::<50>(&mut data, 16, 0.3, 0.2, 50);
        let (mut r2, mut r4) = (Xoshiro256PlusPlus::seed_from_u64(3), Xoshiro256PlusPlus::seed_from_u64(3));
        let (mut c2, mut c4) = (Clustering::<16, 2, 50>::default(), Clustering::<16, 4, 50>::default());
        fit(&s, &KMeansOptions::DEFAULT, &mut r2, &mut c2).unwrap();
        fit(&s, &KMeansOptions::DEFAULT, &mut r4, &mut c4).unwrap();
        assert_eq!(
            (c2.labels, c2.inertia.to_bits(), c2.sizes, c2.clusters),
            (c4.labels, c4.inertia.to_bits(), [c4.sizes[0], c4.sizes[1]], 2)
        );
        assert_eq!(c2.centroids, [c4.centroids[0], c4.centroids[1]]);
        assert_eq!(c4.sizes[2..], [0, 0]);
        assert_eq!(r2.next_u64(), r4.next_u64(), "the same draws");
    }
}

#[test]
fn three_separated_groups_give_the_true_partition() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
    let mut s = [Series::<4>::new(); 12];
    for (i, x) in s.iter_mut().enumerate() {
        for _ in 0..4 {
            x.push([(i % 3) as f32 + rng::normal(&mut rng, 0.0, 0.05), 0.0, 0.0]).unwrap();
        }
    }
    let o = KMeansOptions {
        clusters: 3,
        ..KMeansOptions::DEFAULT
    };
    let mut c = Clustering::<12, 4, 4>::default();
    fit(&s, &o, &mut rng, &mut c).unwrap();
    assert_eq!(c.clusters, 3);
    for i in 0..12 {
        assert_eq!(c.labels[i], c.labels[i % 3], "series {i}");
    }
    assert_eq!(c.sizes, [4, 4, 4, 0]);
    let (near, d) = c.nearest(&s[1]);
    assert_eq!((near, d[3]), (usize::from(c.labels[1]), f32::INFINITY));
    let too_many = KMeansOptions {
        clusters: 5,
        ..KMeansOptions::DEFAULT
    };
    assert_eq!(fit(&s, &too_many, &mut rng, &mut c), Err(KMeansError::Option { field: "clusters" }));
}
