//! Unit tests of the learning loop on the synthetic batch, with scripted faults; and of
//! trial-at-a-time learning against `step`.

use super::*;
use crate::batch::TrialOutcome;
use crate::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type L = Learner<3, 50, 16, 20, 20>;

#[test]
fn reward_rises_to_095_on_the_synthetic_batch() {
    for seed in 0..6 {
        let mut batch = SyntheticBatch::<16>::new(seed + 100);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut l = L::new(LearnerOptions::default()).unwrap();
        assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::Iterations);
        let h = l.history();
        assert_eq!(h.len(), 20);
        let first = h[0].mean_reward;
        let last = h[19];
        assert!(first < 0.8, "seed {seed}: random-action mean reward {first}");
        assert!(last.best.reward >= 0.95, "seed {seed}: final best {:?}", last.best);
        assert!(last.mean_reward > first + 0.1, "seed {seed}: mean {first} -> {}", last.mean_reward);
        let best = l.last_best().unwrap();
        assert!(best.class_of_cluster(0).is_some());
    }
}

#[test]
fn target_reward_stops_early_and_step_after_end_is_an_error() {
    let mut batch = SyntheticBatch::<16>::new(1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let opts = LearnerOptions {
        target_reward: Some(0.9),
        ..Default::default()
    };
    let mut l = L::new(opts).unwrap();
    assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::TargetReached);
    assert!(l.history().len() < 20);
    assert!(matches!(l.step(&mut batch, &mut rng), Err(LearnerError::Finished)));
}

#[test]
fn keep_best_and_first_actions() {
    let mut batch = SyntheticBatch::<16>::new(4);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let opts = LearnerOptions {
        iterations: 3,
        keep_best: true,
        first_actions: 20,
        actions: 10,
        ..Default::default()
    };
    let mut l = L::new(opts).unwrap();
    l.step(&mut batch, &mut rng).unwrap();
    assert_eq!(batch.rollouts, 20 * 16);
    let best = l.best_ever().unwrap().action;
    l.step(&mut batch, &mut rng).unwrap();
    assert_eq!(batch.rollouts, 30 * 16);
    assert_eq!(l.last_iteration().0.last(), Some(&best), "the best action so far is carried over");
    let bad = LearnerOptions {
        first_actions: 21,
        ..Default::default()
    };
    assert!(matches!(
        L::new(bad),
        Err(LearnerError::Option {
            field: "first_actions",
            ..
        })
    ));
}

#[test]
fn rescore_scores_the_top_actions_again_on_fresh_environments() {
    let opts = LearnerOptions {
        iterations: 2,
        actions: 10,
        rescore: 2,
        ..Default::default()
    };
    let mut batch = SyntheticBatch::<16>::new(6);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
    let mut l = L::new(opts).unwrap();
    l.step(&mut batch, &mut rng).unwrap();
    assert_eq!(batch.rollouts, 12 * 16, "10 actions and 2 again");
    assert_eq!(opts.evaluations_in(1), 12);
    // The two re-scored actions hold the mean of two scores; the best is one of them, and
    // its reward is one of the rewards the CEM saw.
    let (actions, rewards) = l.last_iteration();
    let best = *l.last_best().unwrap();
    let i = actions.iter().position(|a| *a == best.action).unwrap();
    assert_eq!(rewards[i], best.score.reward);
    // The first pass is the one a learner without re-scoring makes: exactly the two
    // highest of its rewards were replaced.
    let mut plain = L::new(LearnerOptions { rescore: 0, ..opts }).unwrap();
    let (mut b2, mut r2) = (SyntheticBatch::<16>::new(6), Xoshiro256PlusPlus::seed_from_u64(6));
    plain.step(&mut b2, &mut r2).unwrap();
    assert_eq!(b2.rollouts, 10 * 16);
    let first = plain.last_iteration().1;
    let mut order: [usize; 10] = core::array::from_fn(|k| k);
    order.sort_by(|a, b| first[*b].total_cmp(&first[*a]));
    let changed: [bool; 10] = core::array::from_fn(|k| first[k] != rewards[k]);
    assert!(changed[order[0]] && changed[order[1]], "{first:?} -> {rewards:?}");
    assert_eq!(changed.iter().filter(|c| **c).count(), 2, "{first:?} -> {rewards:?}");
    let bad = LearnerOptions {
        rescore: 21,
        ..Default::default()
    };
    assert!(matches!(
        L::new(bad),
        Err(LearnerError::Option {
            field: "rescore",
            value: 21,
            limit: 20
        })
    ));
}

#[test]
fn capacities_are_checked() {
    let too_many = LearnerOptions {
        actions: 21,
        ..Default::default()
    };
    assert!(matches!(
        L::new(too_many),
        Err(LearnerError::Option {
            field: "actions",
            value: 21,
            limit: 20
        })
    ));
    let one_env = LearnerOptions {
        environments: 1,
        ..Default::default()
    };
    assert!(matches!(L::new(one_env), Err(LearnerError::Option { field: "environments", .. })));
    let alpha = LearnerOptions {
        alpha: f32::NAN,
        ..Default::default()
    };
    assert!(matches!(L::new(alpha), Err(LearnerError::RealOption { field: "alpha", .. })));
}

/// The synthetic batch with scripted faults: trial `i` of run `r` fails when `fail(r, i)`.
struct Faulty<F: FnMut(u32, usize) -> Option<ErrorKind>> {
    inner: SyntheticBatch<16>,
    runs: u32,
    fail: F,
    draw_failures: u32,
}

impl<F: FnMut(u32, usize) -> Option<ErrorKind>> hal::ErrorType for Faulty<F> {
    type Error = ErrorKind;
}

impl<F: FnMut(u32, usize) -> Option<ErrorKind>> Environments for Faulty<F> {
    fn draw(&mut self, n: usize) -> Result<(), ErrorKind> {
        if self.draw_failures > 0 {
            self.draw_failures -= 1;
            return Err(ErrorKind::Timeout);
        }
        self.inner.draw(n)
    }
    fn run<const W: usize, const T: usize>(
        &mut self,
        a: &Action<W>,
        s: &mut [Series<T>],
        c: &mut [Option<u8>],
        o: &mut [TrialOutcome],
    ) -> Result<(), ErrorKind> {
        self.inner.run(a, s, c, o)?;
        self.runs += 1;
        for (i, out) in o.iter_mut().enumerate() {
            if let Some(k) = (self.fail)(self.runs, i) {
                out.status = TrialStatus::Failed(k);
                out.faults.record(k);
                out.faults.failed_trials = 1;
            }
        }
        Ok(())
    }
}

#[test]
fn one_failed_trial_of_any_kind_fails_an_action_not_the_run() {
    for kind in [
        ErrorKind::SensorLost,
        ErrorKind::Timeout,
        ErrorKind::ActuatorFault,
        ErrorKind::Other,
    ] {
        let mut batch = Faulty {
            inner: SyntheticBatch::new(2),
            runs: 0,
            fail: |r, i| (r == 250 / 16 && i == 3).then_some(kind),
            draw_failures: 1,
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut l = L::new(LearnerOptions::default()).unwrap();
        assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::Iterations, "{kind:?}");
        assert_eq!(l.history().iter().map(|h| h.failed).sum::<u32>(), 1);
        let f = l.faults();
        assert_eq!((f.failed_trials, f.events(), f.retries), (1, 2, 1), "{kind:?}: {f:?}");
        assert_eq!(l.history().iter().map(|h| h.faults.failed_trials).sum::<u32>(), 1);
    }
}

#[test]
fn consecutive_failures_stop_with_a_typed_error_and_nothing_is_lost() {
    let repaired = core::cell::Cell::new(false);
    let mut batch = Faulty {
        inner: SyntheticBatch::new(3),
        runs: 0,
        // The arm dies in the third iteration (runs 41.. are iteration 3).
        fail: |r, _| (r >= 45 && !repaired.get()).then_some(ErrorKind::ActuatorFault),
        draw_failures: 0,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut l = L::new(LearnerOptions::default()).unwrap();
    l.step(&mut batch, &mut rng).unwrap();
    l.step(&mut batch, &mut rng).unwrap();
    let before = (*l.best_ever().unwrap(), l.history().len(), *l.cem());
    let e = l.step(&mut batch, &mut rng).unwrap_err();
    let LearnerError::Faults(stop) = e else { panic!("{e:?}") };
    // Every trial of action 45 failed (16, in an action that began well); the first of action
    // 46 takes the failures past the action they began in: the stop.
    assert_eq!((stop.kind, stop.consecutive), (ErrorKind::ActuatorFault, 17));
    assert_eq!(stop.counts.failed_trials, 17, "stopped at the next action's first failed trial");
    assert_eq!(
        (*l.best_ever().unwrap(), l.history().len(), *l.cem()),
        before,
        "nothing learned is lost"
    );
    // The cause removed, learning goes on from where it was.
    repaired.set(true);
    assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::Iterations);
    assert_eq!(l.history().len(), 20);
    assert_eq!(l.faults().failed_trials, 17);
}

/// Regression: one action of seed 9's first iteration (the default mass case at 10 actions,
/// with the contact lead searched) drove the arm's azimuth past the monitor's rate limit in all
/// 16 environments, and the first eight of those failed trials in a row stopped the learner
/// for good (`--resume` met the same action again). An action's own failures, in some or all of
/// its environments, fail that action; the learner goes on.
#[test]
fn regression_one_action_faulting_in_its_environments_fails_the_action_not_the_learner() {
    let mut batch = Faulty {
        inner: SyntheticBatch::new(9),
        runs: 0,
        fail: |r, env| (r == 20 || (r == 30 && env >= 8)).then_some(ErrorKind::ActuatorFault),
        draw_failures: 0,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let mut l = L::new(LearnerOptions::default()).unwrap();
    assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::Iterations);
    assert_eq!(l.history().len(), 20);
    assert_eq!(l.faults().failed_trials, 24);
    assert_eq!(l.history().iter().map(|h| h.failed).sum::<u32>(), 2, "the two actions failed");
}

/// A broken arm (every trial from some point on fails) still stops the learner, within F
/// failed trials once the failures reach a second action.
#[test]
fn a_broken_arm_stops_the_learner_at_the_next_actions_failure() {
    let opts = LearnerOptions {
        max_consecutive_failures: 3,
        ..LearnerOptions::default()
    };
    let mut batch = Faulty {
        inner: SyntheticBatch::new(10),
        runs: 0,
        // Breaks in the middle of action 5.
        fail: |r, env| (r > 5 || (r == 5 && env >= 14)).then_some(ErrorKind::ActuatorFault),
        draw_failures: 0,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(10);
    let mut l = L::new(opts).unwrap();
    let e = l.run(&mut batch, &mut rng).unwrap_err();
    let LearnerError::Faults(stop) = e else { panic!("{e:?}") };
    // Two failures in action 5 (not past it), then action 6's first: the third in a row.
    assert_eq!(
        (stop.kind, stop.consecutive, stop.counts.failed_trials),
        (ErrorKind::ActuatorFault, 3, 3)
    );
}

#[test]
fn out_of_range_trials_fail_actions_but_never_stop_learning() {
    let mut batch = Faulty {
        inner: SyntheticBatch::new(4),
        runs: 0,
        fail: |r, _| (r % 2 == 0).then_some(ErrorKind::OutOfRange),
        draw_failures: 0,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut l = L::new(LearnerOptions::default()).unwrap();
    assert_eq!(l.run(&mut batch, &mut rng).unwrap(), StopReason::Iterations);
    assert!(l.history().iter().all(|h| h.failed == 10), "every other action escaped");
}

#[test]
fn failed_draws_are_retried_then_stop() {
    let mut batch = Faulty {
        inner: SyntheticBatch::new(5),
        runs: 0,
        fail: |_, _| None,
        draw_failures: 3,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut l = L::new(LearnerOptions::default()).unwrap();
    let e = l.step(&mut batch, &mut rng).unwrap_err();
    assert!(
        matches!(
            e,
            LearnerError::Faults(FaultStop {
                kind: ErrorKind::Timeout,
                consecutive: 3,
                ..
            })
        ),
        "{e:?}"
    );
    assert_eq!(l.faults().timeout, 3);
    l.step(&mut batch, &mut rng).unwrap();
    assert_eq!(l.history().len(), 1);
}

/// Regression: `first_actions` smaller than `actions` used to shrink the first iteration
/// (with `--actions 60` and the default 40, iteration 1 ran 40 actions), against its
/// documentation ("the larger of this and `actions`").
#[test]
fn regression_first_actions_smaller_than_actions_runs_the_larger() {
    let opts = LearnerOptions {
        actions: 20,
        first_actions: 10,
        iterations: 2,
        ..Default::default()
    };
    assert_eq!((opts.actions_in(1), opts.actions_in(2)), (20, 20));
    let mut batch = SyntheticBatch::<16>::new(9);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let mut l = L::new(opts).unwrap();
    l.step(&mut batch, &mut rng).unwrap();
    assert_eq!(batch.rollouts, 20 * 16, "the first iteration runs the larger count");
    let larger = LearnerOptions { first_actions: 30, ..opts };
    assert_eq!(larger.actions_in(1), 30);
}

#[test]
fn same_seed_same_bits() {
    let run = || {
        let mut batch = SyntheticBatch::<16>::new(5);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut l = Learner::<3, 50, 16, 10, 5>::new(LearnerOptions {
            iterations: 5,
            actions: 10,
            ..Default::default()
        })
        .unwrap();
        l.run(&mut batch, &mut rng).unwrap();
        (
            l.history().iter().copied().collect::<heapless::Vec<_, 5>>(),
            *l.last_best().unwrap(),
        )
    };
    let (a, b) = (run(), run());
    assert_eq!(a.0.len(), b.0.len());
    for (x, y) in a.0.iter().zip(b.0.iter()) {
        assert_eq!(x.best.reward.to_bits(), y.best.reward.to_bits());
        assert_eq!(x.mean_reward.to_bits(), y.mean_reward.to_bits());
    }
    assert_eq!(a.1, b.1);
}

#[test]
fn regression_a_failed_heldout_trial_is_left_out_not_scored_as_zero() {
    let action = Action::stiff([[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]]);
    let opts = LearnerOptions::default();
    // Every trial good: the held-out evaluation is a draw and `score`, bit for bit.
    let (mut clean, mut held) = (Evaluator::<50, 16>::NEW, Evaluator::<50, 16>::NEW);
    let (mut b1, mut b2) = (SyntheticBatch::<16>::new(5), SyntheticBatch::<16>::new(5));
    let (mut r1, mut r2) = (Xoshiro256PlusPlus::seed_from_u64(9), Xoshiro256PlusPlus::seed_from_u64(9));
    b1.draw(16).unwrap();
    let s = clean.score(&mut b1, &action, 16, &opts, &mut r1).unwrap();
    let h = held.evaluate_heldout(&mut b2, &action, 16, &opts, &mut r2).unwrap();
    assert_eq!((h.scored, h.trials), (s, 16));
    assert!(matches!(s, Scored::Ok(_)), "{s:?}");
    // Trials 3 and 9 fail after their retries: the other 14 are scored, in environment order.
    let mut faulty = Faulty {
        inner: SyntheticBatch::new(5),
        runs: 0,
        fail: |_, i| (i == 3 || i == 9).then_some(ErrorKind::Timeout),
        draw_failures: 0,
    };
    let mut e = Evaluator::<50, 16>::NEW;
    let h = e
        .evaluate_heldout(&mut faulty, &action, 16, &opts, &mut Xoshiro256PlusPlus::seed_from_u64(9))
        .unwrap();
    assert_eq!(h.trials, 14);
    assert!(matches!(h.scored, Scored::Ok(sc) if sc.reward > 0.0), "{:?}", h.scored);
    let kept: [usize; 14] = [0, 1, 2, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15];
    for (at, env) in kept.into_iter().enumerate() {
        assert_eq!(e.series[at], clean.series[env], "position {at} holds environment {env}");
        assert_eq!(e.classes[at], clean.classes[env]);
    }
    assert_eq!(e.clustering.labels().len(), 14);
    assert_eq!(
        e.outcomes
            .iter()
            .filter(|o| o.status == TrialStatus::Failed(ErrorKind::Timeout))
            .count(),
        2
    );
    // Fewer than two good trials: no score, the kind of the failure, nothing scored.
    let mut dead = Faulty {
        inner: SyntheticBatch::new(5),
        runs: 0,
        fail: |_, i| (i != 7).then_some(ErrorKind::SensorLost),
        draw_failures: 0,
    };
    let h = e
        .evaluate_heldout(&mut dead, &action, 16, &opts, &mut Xoshiro256PlusPlus::seed_from_u64(9))
        .unwrap();
    assert_eq!((h.scored, h.trials), (Scored::Failed(ErrorKind::SensorLost), 0));
}

/// Regression: `min_elites = 0` with too few actions for one elite was reported as `actions`.
#[test]
fn regression_min_elites_zero_is_the_cems_error_not_the_actions() {
    let o = LearnerOptions {
        actions: 2,
        cem: crate::cem::CemOptions {
            min_elites: 0,
            ..crate::cem::CemOptions::DEFAULT
        },
        ..Default::default()
    };
    assert!(matches!(
        o.validate::<50, 16, 20, 20>(),
        Err(LearnerError::Cem(CemError::Option { field: "min_elites", .. }))
    ));
}

#[test]
fn a_learner_refuses_more_clusters_than_its_capacity() {
    let three = LearnerOptions {
        kmeans: crate::kmeans::KMeansOptions {
            clusters: 3,
            ..crate::kmeans::KMeansOptions::DEFAULT
        },
        iterations: 2,
        ..LearnerOptions::default()
    };
    let refused = LearnerError::Option {
        field: "kmeans.clusters",
        value: 3,
        limit: 2,
    };
    assert_eq!(L::new(three).err(), Some(refused));
    let mut wide = Learner::<3, 50, 16, 20, 20, 4>::new(three).unwrap();
    let mut batch = SyntheticBatch::<16>::new(4);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    wide.run(&mut batch, &mut rng).unwrap();
    let best = wide.last_best().unwrap();
    assert_eq!((best.clusters, best.centroids().len(), best.class_of_cluster(0)), (3, 3, None));
    let mut buf = [0u8; Learner::<3, 50, 16, 20, 20, 4>::CHECKPOINT_SIZE];
    wide.checkpoint(&mut buf).unwrap();
    let restored = Learner::<3, 50, 16, 20, 20, 4>::restore(&buf).unwrap();
    assert_eq!(restored.last_best(), wide.last_best());
    // Two clusters at capacity 4 learn the same bits as at capacity 2.
    let two = LearnerOptions {
        iterations: 3,
        ..LearnerOptions::default()
    };
    let (mut a, mut b) = (L::new(two).unwrap(), Learner::<3, 50, 16, 20, 20, 4>::new(two).unwrap());
    let (mut ba, mut bb) = (SyntheticBatch::<16>::new(8), SyntheticBatch::<16>::new(8));
    let (mut ra, mut rb) = (Xoshiro256PlusPlus::seed_from_u64(8), Xoshiro256PlusPlus::seed_from_u64(8));
    a.run(&mut ba, &mut ra).unwrap();
    b.run(&mut bb, &mut rb).unwrap();
    assert_eq!(a.history(), b.history());
    assert_eq!(a.last_best().unwrap().with_capacity::<4>().as_ref(), b.last_best());
}
