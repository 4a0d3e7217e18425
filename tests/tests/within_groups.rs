//! Requirement B-6 (docs/requirements.md): without labels, action B can be learned within
//! action A's clusters: the grouped bench keeps every object of a draw (the four kinds a quarter
//! each) and reports each one's cluster under A, from one trial of A, in place of its class; a
//! learner with `reward_within_groups` scores those groups as `S x H(B | A)`, never as labels
//! (no F1); `factors` (its default method) learns and scores the pair deterministically.

use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::classify::classify;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::hierarchy::sorted::Sorted;
use causal_probe_sim::hierarchy::{Method, learn_within};
use causal_probe_sim::runner::{Bench, load_asset, run_seed};
use causal_probe_sim::scenario::Scenario;
use causal_probe_sim::{SimLearned, SimSeries};

fn small_two_factors() -> Scenario {
    let mut s = causal_probe_tests::shipped("mass-friction.toml");
    causal_probe_tests::small(&mut s, 2, 4, 8, 32);
    s
}

/// A learned action A of the small two-factor case.
fn first_action(s: &Scenario) -> SimLearned {
    let config = causal_probe_tests::config(s);
    let asset = load_asset(s).unwrap();
    let run = run_seed(&config, &asset, 3, |_| {}).unwrap();
    run.final_best.expect("A learned")
}

#[test]
fn the_grouped_bench_keeps_every_kind_and_reports_each_objects_cluster_under_a() {
    let s = small_two_factors();
    let config = causal_probe_tests::config(&s);
    let a = first_action(&s);
    let mut grouped = Sorted::grouped(SimBench::new(&config, 11).unwrap(), a);
    grouped.draw(16).unwrap();
    let mut kinds = [0usize; 4];
    for e in grouped.environments() {
        kinds[usize::from(e.class * 2 + e.second.unwrap().class)] += 1;
    }
    assert_eq!(kinds, [4; 4], "every kind kept, a quarter each");
    // The groups are A's clusters of the same objects, each from one trial of A.
    let mut plain = SimBench::new(&config, 11).unwrap();
    plain.draw(16).unwrap();
    assert_eq!(plain.environments(), grouped.environments());
    let (mut series, mut classes, mut outcomes) = ([SimSeries::new(); 16], [None; 16], [TrialOutcome::default(); 16]);
    plain.run(&a.action, &mut series, &mut classes, &mut outcomes).unwrap();
    let want: Vec<Option<u8>> = series
        .iter()
        .zip(&outcomes)
        .map(|(s, o)| (o.status == TrialStatus::Ok).then(|| classify(&a, s).unwrap().cluster as u8))
        .collect();
    assert!(want.iter().flatten().any(|&c| c == 0) && want.iter().flatten().any(|&c| c == 1));
    let b = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]);
    grouped.run(&b, &mut series, &mut classes, &mut outcomes).unwrap();
    assert_eq!(classes.to_vec(), want);
    assert_eq!(Bench::rollouts(&grouped), 32, "one sorting trial and one trial of B per object");
}

#[test]
fn b_within_a_is_deterministic_label_free_and_scored_on_both_factors() {
    let s = small_two_factors();
    let config = causal_probe_tests::config(&s);
    let asset = load_asset(&s).unwrap();
    let r = learn_within(&config, &asset, 3).unwrap();
    let again = learn_within(&config, &asset, 3).unwrap();
    let bits = |r: &causal_probe_sim::hierarchy::TwoFactorSeed| {
        format!("{:?} {:?} {:?}", r.on_factors, r.second.as_ref().map(|s| s.final_best), r.rollouts)
    };
    assert_eq!(bits(&r), bits(&again));
    assert_eq!((r.method, r.cluster), (Method::Within, None));
    let b = r.second.as_ref().and_then(|s| s.final_best).expect("B learned");
    assert_eq!(b.score.f1, None, "groups are not labels");
    assert!(b.score.reward <= b.score.silhouette.max(0.0) + 1e-6, "{:?}", b.score);
    assert!(r.reading().is_some());
    // A is the hierarchy's A, bit for bit: only B's learning differs.
    let h = causal_probe_sim::hierarchy::learn_two_factors(&config, &asset, 3).unwrap();
    assert_eq!(h.first.final_best, r.first.final_best);
    assert_eq!(h.on_factors[0], r.on_factors[0]);
}
