//! Requirement B-1 (docs/requirements.md): a two-factor case draws its four kinds of object
//! stratified, reports no classes to the learner (its reward is then label-free), and the
//! hierarchy (action A on every kind, action B on the objects A sorts into one cluster) is
//! deterministic and scores both actions against both factors; the labelled oracle (each action
//! learned with one factor's labels) likewise.

use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::hierarchy::{Method, learn_labelled, learn_two_factors};
use causal_probe_sim::runner::{RunError, load_asset};
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::SimError;
use causal_probe_sim::{SimLearned, SimSeries};

fn two_factors() -> Scenario {
    causal_probe_tests::shipped("mass-friction.toml")
}

#[test]
fn draws_are_four_kinds_a_quarter_each_with_both_factors_set_and_no_classes_reported() {
    let config = causal_probe_tests::config(&two_factors());
    let mut bench = SimBench::new(&config, 7).unwrap();
    bench.draw(16).unwrap();
    let mut kinds = [0usize; 4];
    for e in bench.environments() {
        let second = e.second.expect("a two-factor draw");
        kinds[usize::from(e.class * 2 + second.class)] += 1;
        assert_eq!(f64::from(e.params.mass), f64::from(e.factor as f32));
        assert_eq!(f64::from(e.params.friction), f64::from(second.value as f32));
    }
    assert_eq!(kinds, [4; 4]);
    let action = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]);
    let (mut series, mut classes, mut outcomes) = ([SimSeries::new(); 16], [Some(9); 16], [TrialOutcome::default(); 16]);
    bench.run(&action, &mut series, &mut classes, &mut outcomes).unwrap();
    assert_eq!(classes, [None; 16], "a two-factor case is learned without labels");
    // The labelled oracle's bench reports the chosen factor's classes, the draw unchanged.
    for factor in 0..2 {
        let mut labelled = SimBench::new(&config, 7).unwrap();
        labelled.label_by(factor);
        labelled.draw(16).unwrap();
        assert_eq!(labelled.environments(), bench.environments());
        labelled.run(&action, &mut series, &mut classes, &mut outcomes).unwrap();
        let want: Vec<Option<u8>> = labelled
            .environments()
            .iter()
            .map(|e| Some(if factor == 0 { e.class } else { e.second.unwrap().class }))
            .collect();
        assert_eq!(classes.to_vec(), want, "factor {factor}");
    }
    // A one-factor case still reports its classes.
    let mut one = SimBench::new(&causal_probe_tests::config(&causal_probe_tests::scenario(Factor::Mass)), 7).unwrap();
    one.draw(16).unwrap();
    one.run(&action, &mut series, &mut classes, &mut outcomes).unwrap();
    assert!(classes.iter().all(Option::is_some));
}

#[test]
fn the_hierarchy_is_deterministic_and_scores_both_actions_on_both_factors() {
    let mut s = two_factors();
    causal_probe_tests::small(&mut s, 2, 4, 8, 32);
    let config = causal_probe_tests::config(&s);
    let asset = load_asset(&s).unwrap();
    let a = learn_two_factors(&config, &asset, 3).unwrap();
    let b = learn_two_factors(&config, &asset, 3).unwrap();
    let bits = |r: &causal_probe_sim::hierarchy::TwoFactorSeed| format!("{:?} {:?} {:?}", r.on_factors, r.cluster, r.rollouts);
    assert_eq!(bits(&a), bits(&b));
    let learned: Vec<Option<SimLearned>> = [Some(&a.first), a.second.as_ref()]
        .iter()
        .map(|r| r.and_then(|r| r.final_best))
        .collect();
    assert!(learned.iter().all(Option::is_some), "both actions learned");
    for o in a.on_factors.iter().flatten() {
        assert!(o.scored > 0 && o.scored <= 32);
        for f in 0..2 {
            assert!((0.0..=1.0).contains(&o.f1[f]) && (0.0..=1.0).contains(&o.accuracy[f]));
            assert!((0.0..=1.0).contains(&o.mutual_information[f]));
        }
    }
    assert!(a.reading().is_some());
    // The labelled oracle: deterministic too, A read as the first factor by construction.
    let o = learn_labelled(&config, &asset, 3).unwrap();
    assert_eq!(bits(&o), bits(&learn_labelled(&config, &asset, 3).unwrap()));
    assert_eq!(o.method, Method::Labelled);
    assert_eq!(o.cluster, None);
    assert_eq!(o.reading().map(|r| r.first_factor), Some(0));
    // A one-factor case is refused by name.
    let one = causal_probe_tests::config(&causal_probe_tests::scenario(Factor::Mass));
    let e = learn_two_factors(&one, &asset, 3).unwrap_err();
    assert!(matches!(e, RunError::Sim(SimError::Request(_))), "{e}");
}
