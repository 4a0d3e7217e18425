//! Checks that the same seed gives bit-identical series and learner results, and that a trial
//! run first and the same trial run after others give identical series (no state carried).
use causal_probe_core::batch::Environments;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::runner;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn random_action(rng: &mut Xoshiro256PlusPlus) -> Action<3> {
    Action::<3>::uniform(rng, -0.5, 0.5)
}

#[test]
fn a_trial_does_not_depend_on_the_trials_before_it() {
    let s = scenario(Factor::Mass);
    let mut bench = SimBench::new(&causal_probe_tests::config(&s), 11).unwrap();
    bench.draw(2).unwrap();
    let env = bench.environments()[1];
    // A striking action that moves the cube, so contact state matters.
    let probe = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.05, 0.0], [-0.5, 0.0, 0.0]]);
    let mut first = Series::<50>::new();
    bench.rollout(&env, &probe, 1, &mut first).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    for k in 0..6 {
        let mut other = Series::<50>::new();
        let _ = bench.rollout(&env, &random_action(&mut rng), 100 + k, &mut other);
    }
    let mut again = Series::<50>::new();
    bench.rollout(&env, &probe, 1, &mut again).unwrap();
    assert!(first.samples()[49][0] > 1.45, "the probe must move the cube");
    assert_eq!(first, again);
}

#[test]
fn same_seed_same_bits() {
    let mut s = scenario(Factor::Friction);
    s.learning.iterations = 2;
    s.learning.actions = 4;
    s.learning.environments = 8;
    s.learning.heldout_environments = 8;
    let asset = runner::load_asset(&s).unwrap();
    let a = runner::run_seed(&causal_probe_tests::config(&s), &asset, 3, |_| {}).unwrap();
    let b = runner::run_seed(&causal_probe_tests::config(&s), &asset, 3, |_| {}).unwrap();
    assert_eq!(a.history.len(), 2);
    for (x, y) in a.history.iter().zip(b.history.iter()) {
        assert_eq!(x.best.reward.to_bits(), y.best.reward.to_bits());
        assert_eq!(x.mean_reward.to_bits(), y.mean_reward.to_bits());
        assert_eq!(x.mean_sigma.to_bits(), y.mean_sigma.to_bits());
    }
    assert_eq!(a.final_best, b.final_best);
    assert_eq!(a.heldout.series, b.heldout.series);
    assert_eq!(a.heldout.labels, b.heldout.labels);
    // And the parallel batch equals one-by-one rollouts.
    let mut bench = SimBench::new(&causal_probe_tests::config(&s), 9).unwrap();
    bench.draw(8).unwrap();
    let act = random_action(&mut Xoshiro256PlusPlus::seed_from_u64(1));
    let mut par = [Series::<50>::new(); 8];
    let mut classes = [None; 8];
    let mut outcomes = vec![causal_probe_core::batch::TrialOutcome::default(); classes.len()];
    bench.run(&act, &mut par, &mut classes, &mut outcomes).unwrap();
    for (i, env) in bench.environments().iter().enumerate() {
        let mut one = Series::<50>::new();
        bench.rollout(env, &act, 1, &mut one).unwrap();
        assert_eq!(one, par[i], "environment {i}");
    }
}
