//! Property tests of k-means and scoring against requirement F-7 (docs/requirements.md): on
//! arbitrary data and options, bounded time, no panic, a well-formed result or a typed error.

mod common;

use causal_probe_core::kmeans::{self, Clustering, KMeansError, KMeansOptions, MAX_LLOYD, MAX_LLOYD_WORK, MAX_RESTARTS};
use causal_probe_core::score;
use causal_probe_core::series::Series;
use common::bounded;
use common::strategies::{kmeans_options, wild};
use proptest::prelude::*;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

// ---------------------------------------------------------------------------------------------
// 3. k-means and scoring on arbitrary data
// ---------------------------------------------------------------------------------------------

/// Series data: 0..=17 series (mostly 2..=16), usually of one length, values usually finite.
fn series_set() -> impl Strategy<Value = Vec<Vec<[f32; 3]>>> {
    let n = prop_oneof![12 => 2usize..=16, 1 => 0usize..=17];
    let len = prop_oneof![12 => 1usize..=50, 1 => Just(0usize)];
    let mode = prop_oneof![6 => Just(0u8), 2 => Just(1u8), 1 => Just(2u8)];
    (n, len, mode).prop_flat_map(|(n, len, mode)| {
        let value = match mode {
            0 => (-10.0f32..10.0).boxed(),
            1 => prop_oneof![40 => -10.0f32..10.0, 1 => wild()].boxed(),
            _ => prop_oneof![4 => -1e18f32..1e18, 1 => wild()].boxed(),
        };
        let sample = [value.clone(), value.clone(), value];
        let one = prop_oneof![
            14 => prop::collection::vec(sample.clone(), len),
            1 => prop::collection::vec(sample, 0..=50),
        ];
        prop::collection::vec(one, n)
    })
}

fn to_series(data: &[Vec<[f32; 3]>]) -> Vec<Series<50>> {
    data.iter()
        .map(|rows| {
            let mut s = Series::<50>::new();
            for r in rows {
                assert!(s.push(*r).is_ok(), "test data longer than 50");
            }
            s
        })
        .collect()
}

fn kmeans_options_valid(o: &KMeansOptions) -> bool {
    (1..=MAX_RESTARTS).contains(&o.restarts) && (1..=MAX_LLOYD).contains(&o.max_iterations) && (0.0..=1.0).contains(&o.tolerance)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// `kmeans::fit` never panics and returns in bounded time; bad input or options give the
    /// matching typed error; on Ok every label is < 2, inertia finite, sizes add up. Scoring
    /// that clustering (or random labels) gives a finite reward, F1 in [0, 1] when classes
    /// are known, silhouette in [-1, 1].
    #[test]
    fn kmeans_and_score_on_arbitrary_data(
        data in series_set(),
        options in kmeans_options(),
        seed in any::<u64>(),
        classes in prop::collection::vec(prop_oneof![8 => (0u8..2).prop_map(Some), 1 => any::<Option<u8>>()], 17),
        random_labels in prop::collection::vec(0u8..2, 17),
        alpha in 0.0f32..=1.0,
    ) {
        let series = to_series(&data);
        let n = series.len();
        let first = series.first().map_or(0, Series::len);
        let lengths_bad = first == 0 || series.iter().any(|s| s.len() != first);
        let non_finite = series.iter().any(|s| !s.is_finite());
        let huge = series.iter().any(|s| s.flat().iter().any(|v| v.abs() > 1e15));
        let work = u128::from(options.restarts) * u128::from(options.max_iterations) * (n as u128) * (first as u128);
        let work_bad = work > u128::from(MAX_LLOYD_WORK);
        let opts_bad = !kmeans_options_valid(&options);
        let input = series.clone();
        let ((r, out), _) = bounded("kmeans::fit", move || {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut out = Clustering::<16, 2, 50>::default();
            (kmeans::fit(&input, &options, &mut rng, &mut out), out)
        })?;
        let invalid = !(2..=16).contains(&n) || opts_bad || lengths_bad || non_finite || work_bad;
        match r {
            Err(e) => {
                let explained = match e {
                    KMeansError::TooFewSeries { .. } => n < 2,
                    KMeansError::Capacity { .. } => n > 16,
                    KMeansError::Option { .. } => opts_bad || work_bad,
                    KMeansError::Length { .. } => lengths_bad,
                    // A finite set whose squared distances overflow f32 also ends here.
                    KMeansError::NonFinite { .. } => non_finite || (huge && !invalid),
                };
                prop_assert!(explained, "{e:?} for n {n}, len {first}, options {options:?}, lengths_bad {lengths_bad}, non_finite {non_finite}");
                prop_assert!(invalid || huge, "valid input gave {e:?}");
            }
            Ok(()) => {
                prop_assert!(!invalid, "invalid input accepted: n {n}, options {options:?}, lengths_bad {lengths_bad}, non_finite {non_finite}, work {work}");
                prop_assert_eq!(out.labels().len(), n);
                prop_assert!(out.labels().iter().all(|&l| l < 2), "{:?}", out.labels());
                prop_assert!(out.inertia.is_finite() && out.inertia >= 0.0, "inertia {}", out.inertia);
                prop_assert_eq!(out.sizes.iter().sum::<usize>(), n);
                prop_assert!(out.iterations >= 1 && out.iterations <= options.max_iterations);
                prop_assert!(out.centroids.iter().all(|c| c.len() == first && c.is_finite()), "non-finite centroid");

                let classes = &classes[..n];
                let input = series.clone();
                let labels: Vec<u8> = out.labels().to_vec();
                let random: Vec<u8> = random_labels[..n].to_vec();
                let (cls, scored) = (classes.to_vec(), [labels.clone(), random.clone()]);
                let ((fitted, rand), _) = bounded("score::score", move || {
                    (score::score::<16, 50>(&input, &labels, &cls, alpha), score::score::<16, 50>(&input, &random, &cls, alpha))
                })?;
                let known = classes.iter().all(Option::is_some);
                for (s, labels) in [fitted, rand].into_iter().zip(&scored) {
                    prop_assert!(s.reward.is_finite() && (-1.0..=1.0).contains(&s.reward), "{s:?}");
                    prop_assert!(s.silhouette.is_finite() && (-1.0..=1.0).contains(&s.silhouette), "{s:?}");
                    match s.f1 {
                        Some(f) => {
                            prop_assert!(known, "F1 with unknown classes");
                            prop_assert!((0.0..=1.0).contains(&f), "{s:?}");
                        }
                        None => {
                            prop_assert!(!known, "no F1 with every class known");
                            prop_assert_eq!(s.reward.to_bits(), (s.silhouette * score::balance(labels)).to_bits());
                        }
                    }
                }
            }
        }
    }
}

proptest! {
    /// B-6: the balance within groups is a conditional entropy over `log2 k`, in [0, 1], at most
    /// the clusters' own balance, 0 for clusters that repeat the groups, the own balance for one
    /// group.
    #[test]
    fn balance_within_groups_is_a_conditional_entropy(
        raw in prop::collection::vec(0u8..4, 0..=16),
        groups in prop::collection::vec(prop::option::of(0u8..8), 16),
        k in 2usize..=4,
    ) {
        let labels: Vec<u8> = raw.iter().map(|&l| l % k as u8).collect();
        let groups = &groups[..labels.len()];
        let h = score::balance_within(&labels, groups, k);
        prop_assert!((0.0..=1.0).contains(&h), "{h}");
        prop_assert!(h <= score::balance_of(&labels, k) + 1e-5, "{h} above {}", score::balance_of(&labels, k));
        let same: Vec<Option<u8>> = labels.iter().map(|&l| Some(l)).collect();
        prop_assert_eq!(score::balance_within(&labels, &same, k), 0.0);
        let one = vec![Some(0u8); labels.len()];
        prop_assert!((score::balance_within(&labels, &one, k) - score::balance_of(&labels, k)).abs() < 1e-5);
    }
}
