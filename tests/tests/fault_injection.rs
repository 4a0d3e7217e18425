//! F-4, F-5, F-6 (docs/requirements.md): faults injected into the simulated rover are detected,
//! bridged or retried, counted, and survived; too many in a row stop the learner with a typed
//! error and nothing learned lost; the same seeds give the same faults on any thread count.
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::LearnerError;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::TrialError;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::inject::FaultyRig;
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::World;
use causal_probe_sim::{SimLearner, WAYPOINTS};
use causal_probe_tests::scenario;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// A small learning setup: 4 actions x 3 iterations x 8 environments.
fn small(faults: &[&str]) -> Scenario {
    let mut s = scenario(Factor::Mass);
    s.learning.actions = 4;
    s.learning.first_actions = 4;
    s.learning.iterations = 3;
    s.learning.environments = 8;
    for f in faults {
        s.faults.set(f).unwrap();
    }
    s.validate().unwrap();
    s
}

/// The outcomes of one batch of a fixed push on a bench in a pool of `threads`.
fn outcomes(s: &Scenario, threads: usize) -> (Vec<TrialOutcome>, Vec<Series<50>>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut bench = SimBench::new(&causal_probe_tests::config(s), 4).unwrap();
        bench.draw(8).unwrap();
        let push = Action::<WAYPOINTS>::stiff([[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]]);
        let (mut series, mut classes, mut out) = ([Series::<50>::new(); 8], [None; 8], [TrialOutcome::default(); 8]);
        bench.run(&push, &mut series, &mut classes, &mut out).unwrap();
        (out.to_vec(), series.to_vec())
    })
}

#[test]
fn mixed_transient_faults_are_survived_and_counted() {
    let s = small(&[
        "sensor_dropout=0.02",
        "timeout=0.05",
        "actuator_fault=0.05",
        "nan_telemetry=0.05",
        "seed=3",
    ]);
    let mut bench = SimBench::new(&causal_probe_tests::config(&s), 1).unwrap();
    let mut learner = Box::new(SimLearner::new(causal_probe_tests::config(&s).learner()).unwrap());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    learner.run(&mut bench, &mut rng).unwrap();
    let f = learner.faults();
    assert!(f.sensor_lost > 0 && f.bridged > 0, "{f:?}");
    assert!(f.retries > 0 && f.timeout > 0 && f.actuator_fault > 0 && f.non_finite > 0, "{f:?}");
    assert!(learner.last_best().is_some());
    let per_iteration: u32 = learner.history().iter().map(|h| h.faults.bridged).sum();
    assert_eq!(per_iteration, f.bridged, "iteration counters add up to the total");
}

#[test]
fn a_stuck_joint_or_an_encoder_offset_never_reaches_the_clustering() {
    // Every trial has a stuck shoulder or elbow: the push moves both by far more than the limit.
    for (fault, check) in [("stuck_joint=1", "joint stuck"), ("encoder_offset=1", "outside range")] {
        let mut s = small(&[fault, "encoder_offset_rad=1e30"]);
        s.response.trial_retries = 0;
        let (out, _) = outcomes(&s, 2);
        assert!(
            out.iter().all(|o| o.status == TrialStatus::Failed(ErrorKind::ActuatorFault)),
            "{fault}: {out:?}"
        );
        let mut bench = SimBench::new(&causal_probe_tests::config(&s), 4).unwrap();
        bench.draw(8).unwrap();
        let push = Action::<WAYPOINTS>::stiff([[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]]);
        let mut o = [TrialOutcome::default(); 8];
        bench.run(&push, &mut [Series::<50>::new(); 8], &mut [None; 8], &mut o).unwrap();
        let reason = bench.last_failure().unwrap().to_string();
        assert!(reason.contains(check), "{fault}: {reason}");
    }
}

#[test]
fn each_fault_kind_alone_ends_in_the_typed_error_with_nothing_lost() {
    for (fault, kind) in [
        ("sensor_dropout=1", ErrorKind::SensorLost),
        ("actuator_fault=1", ErrorKind::ActuatorFault),
        ("timeout=1", ErrorKind::Timeout),
        ("stuck_joint=1", ErrorKind::ActuatorFault),
    ] {
        let clean = small(&[]);
        let mut bench = SimBench::new(&causal_probe_tests::config(&clean), 2).unwrap();
        let mut learner = Box::new(SimLearner::new(causal_probe_tests::config(&clean).learner()).unwrap());
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        learner.step(&mut bench, &mut rng).unwrap();
        let best = *learner.best_ever().unwrap();
        // The rig goes bad: every trial of the next action fails (8 environments, each of at
        // most 3 attempts), and the next action's first failure, the ninth in a row and past
        // the action they began in (F = 8), stops the learner.
        let mut bad = SimBench::new(&causal_probe_tests::config(&small(&[fault])), 2).unwrap();
        let e = learner.step(&mut bad, &mut rng).unwrap_err();
        let LearnerError::Faults(stop) = e else { panic!("{fault}: {e:?}") };
        assert_eq!((stop.kind, stop.consecutive), (kind, 9), "{fault}");
        assert_eq!(stop.counts.failed_trials, 9, "{fault}: {stop:?}");
        assert_eq!(learner.history().len(), 1, "{fault}: the finished iteration is kept");
        assert_eq!(*learner.best_ever().unwrap(), best, "{fault}: nothing learned is lost");
        // The cause removed, learning goes on.
        learner.step(&mut bench, &mut rng).unwrap();
        assert_eq!(learner.history().len(), 2);
    }
}

#[test]
fn the_same_seeds_give_the_same_faults_on_any_thread_count() {
    let s = small(&[
        "sensor_dropout=0.1",
        "outlier=0.05",
        "nan_telemetry=0.3",
        "actuator_fault=0.3",
        "seed=9",
    ]);
    let (a, sa) = outcomes(&s, 1);
    let (b, sb) = outcomes(&s, 3);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert!(
        a.iter().any(|o| o.faults.bridged > 0) && a.iter().any(|o| o.faults.retries > 0),
        "{a:?}"
    );
}

#[test]
fn stuck_joints_in_five_percent_of_trials_are_all_detected_and_only_they() {
    let s = small(&["stuck_joint=0.05", "seed=5"]);
    let mut bench = SimBench::new(&causal_probe_tests::config(&s), 6).unwrap();
    bench.draw(16).unwrap();
    let exec = *bench.executor();
    let mut r = Xoshiro256PlusPlus::seed_from_u64(31);
    let actions: Vec<Action<WAYPOINTS>> = (0..40).map(|_| Action::<WAYPOINTS>::uniform(&mut r, -0.5, 0.5)).collect();
    let trials: Vec<(bool, Option<String>)> = actions
        .par_iter()
        .enumerate()
        .flat_map_iter(|(k, a)| bench.environments().iter().map(move |e| (k, a, e)))
        .map(|(k, a, e)| {
            let world = World::new(bench.spec().clone(), e.params);
            let mut rig = FaultyRig::new(world, &s.faults, e.seed ^ k as u64, exec.ticks(), bench.plan().dt);
            let mut noise = Xoshiro256PlusPlus::seed_from_u64(e.seed);
            let mut out = Series::<50>::new();
            let result = exec.execute(&mut rig, a, &mut noise, &mut out, &mut FaultCounts::default());
            let flagged = match result {
                Ok(_) => None,
                Err(TrialError::Monitor(m)) => Some(format!("{m}")),
                Err(e) => Some(format!("{e}")),
            };
            (rig.injected.stuck == 1, flagged)
        })
        .collect();
    let stuck = trials.iter().filter(|(s, _)| *s).count();
    assert!(stuck >= 15, "{stuck} of {} trials had a stuck joint", trials.len());
    for (i, (was_stuck, flagged)) in trials.iter().enumerate() {
        assert_eq!(*was_stuck, flagged.is_some(), "trial {i}: stuck {was_stuck}, monitor {flagged:?}");
    }
}
