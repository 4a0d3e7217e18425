//! Requirement B-5 (docs/requirements.md): a case of three kinds (three peaks) draws its classes
//! stratified, is learned and scored with k = 3 (the macro F1 under the best of the 3!
//! mappings, the silhouette), keeps its three centroids through results.json, and the number
//! of kinds of each held-out batch is chosen without labels; a bimodal case is the same bits
//! as ever.

use causal_probe_core::batch::Environments;
use causal_probe_core::score::macro_f1_best_mapping;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::report::{LearnedJson, learned_from_json};
use causal_probe_sim::runner::{load_asset, run_seed};
use causal_probe_sim::scenario::Scenario;

fn three_kinds() -> Scenario {
    causal_probe_tests::shipped("mass-three.toml")
}

#[test]
fn three_kinds_are_drawn_in_near_thirds_from_their_peaks() {
    let s = three_kinds();
    assert_eq!(s.case.kinds(), 3);
    let config = causal_probe_tests::config(&s);
    assert_eq!(config.learner().kmeans.clusters, 3, "k is the case's number of peaks");
    let mut bench = SimBench::new(&config, 5).unwrap();
    bench.draw(16).unwrap();
    let mut sizes = [0usize; 3];
    for e in bench.environments() {
        sizes[usize::from(e.class)] += 1;
        let peak = s.case.peaks[usize::from(e.class)];
        assert!(
            (e.factor - peak).abs() < 5.0 * s.case.sigma,
            "{} kg from the {peak} kg peak",
            e.factor
        );
    }
    assert_eq!(sizes, [5, 5, 6]);
}

#[test]
fn a_three_kind_case_is_learned_and_scored_with_three_clusters() {
    let mut s = three_kinds();
    causal_probe_tests::small(&mut s, 2, 6, 16, 96);
    let config = causal_probe_tests::config(&s);
    let asset = load_asset(&s).unwrap();
    let r = run_seed(&config, &asset, 2, |_| {}).unwrap();
    let best = r.final_best.expect("a learned action");
    assert_eq!(best.clusters, 3);
    assert_eq!(best.centroids().len(), 3);
    assert_eq!(best.class_of_cluster(0), None, "a k = 3 cluster is a kind, not a class");
    // The held-out labels are read as classes: their accuracy is the macro mapping's.
    let h = &r.heldout;
    let classes: Vec<u8> = h.environments.iter().map(|e| e.class).collect();
    assert!(h.labels.iter().all(|&l| l < 3));
    let right = h.labels.iter().zip(&classes).filter(|(l, c)| l == c).count();
    assert_eq!(h.accuracy, Some(right as f64 / classes.len() as f64));
    let (f, mapping) = macro_f1_best_mapping(&h.labels[..64], &classes[..64], 3).unwrap();
    assert_eq!(mapping[..3], [0, 1, 2], "the first batch is already read as classes");
    assert!(f > 0.0);
    // One label-free choice of k per scored batch (64 + 32 objects), each in 2..=4.
    assert_eq!(h.kinds.len(), 2);
    assert!(h.kinds.iter().all(|k| (2..=4).contains(k)), "{:?}", h.kinds);
    // The stored form keeps the three centroids; a stored k beyond the capacity is refused.
    let json = LearnedJson::from(&best);
    assert_eq!(json.centroids.len(), 3);
    assert_eq!(learned_from_json(&json).unwrap(), best);
    let mut five = json.clone();
    five.centroids = vec![five.centroids[0].clone(); 5];
    assert!(learned_from_json(&five).is_err());
    // Deterministic.
    let again = run_seed(&config, &asset, 2, |_| {}).unwrap();
    assert_eq!((again.final_best, again.heldout.kinds.clone()), (Some(best), h.kinds.clone()));
}
