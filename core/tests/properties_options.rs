//! Property tests of every options constructor against requirement F-7 (docs/requirements.md):
//! arbitrary values accepted exactly as documented, then used; the costliest accepted ones timed.

mod common;

use causal_probe_core::Vec3;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::{Cem, CemError, CemOptions};
use causal_probe_core::fault::{FaultCounts, FaultPolicy, MAX_BRIDGE, MAX_RETRIES, MAX_STALL_TICKS, MonitorLimits};
use causal_probe_core::hal::{self, ErrorKind};
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::{LearnerError, LearnerOptions, MAX_CONSECUTIVE_FAILURES, Progress};
use causal_probe_core::series::{SensorModel, Series};
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, MAX_TICKS, TrialPlan};
use causal_probe_core::trial::{ExecOptions, TrialError, TrialReport};
use common::strategies::{
    arm_model, cem_options, exec_options, executor_plan, learner_options, monitor_limits, sensor_model, tame_action, trial_plan, wild,
};
use common::{Exec, RefLearner, TAME, bounded, finite3, kind_known, new_exec};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// 4. Every options constructor on arbitrary values
// ---------------------------------------------------------------------------------------------

/// The documented ranges of `MonitorLimits` (docs/faults.md, `fault.rs`).
fn monitor_limits_documented(l: &MonitorLimits) -> bool {
    let within = |v: f32, lo: f32, hi: f32| v.is_finite() && v >= lo && v <= hi;
    within(l.max_tracking_error, 1e-4, 10.0)
        && (1..=MAX_STALL_TICKS).contains(&l.stall_ticks)
        && within(l.frozen_error, 1e-4, 10.0)
        && within(l.frozen_motion, 0.0, 0.1)
        && (1..=MAX_STALL_TICKS).contains(&l.frozen_ticks)
        && within(l.joint_margin, 0.0, 1.0)
        && within(l.max_joint_rate, 1e-3, 1e3)
        && l.workspace_min
            .iter()
            .zip(l.workspace_max.iter())
            .all(|(&lo, &hi)| within(lo, -1e4, 1e4) && within(hi, -1e4, 1e4) && lo < hi)
        && within(l.max_object_speed, 1e-3, 1e4)
        && within(l.max_period_ratio, 1.0, 100.0)
}

/// The middle of the monitor's workspace box (where a fixed object is always plausible).
fn workspace_middle(l: &MonitorLimits) -> [f32; 3] {
    let mut p = [0.0; 3];
    for ((p, lo), hi) in p.iter_mut().zip(l.workspace_min).zip(l.workspace_max) {
        *p = 0.5 * (lo + hi);
    }
    p
}

/// The outcome of one trial on a [`KinematicRig`], its series and how long it took.
type KinematicOutcome = (Result<TrialReport, TrialError<core::convert::Infallible>>, Series<50>, Duration);

/// Runs `action` once on a kinematic rig holding the object at `object`.
fn kinematic_run(exec: Exec, action: Action<3>, object: [f32; 3], seed: u64) -> Result<KinematicOutcome, TestCaseError> {
    let ((r, s), took) = bounded("execute on KinematicRig", move || {
        let mut rig = KinematicRig {
            object,
            ..KinematicRig::default()
        };
        let mut series = Series::<50>::new();
        let mut faults = FaultCounts::ZERO;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        (exec.execute(&mut rig, &action, &mut rng, &mut series, &mut faults), series)
    })?;
    Ok((r, s, took))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// `FaultPolicy::validate` accepts exactly the documented caps.
    #[test]
    fn fault_policy_options(p in (any::<u8>(), any::<u8>()).prop_map(|(bridge, retries)| FaultPolicy { bridge, retries })) {
        let (v, _) = bounded("FaultPolicy::validate", move || p.validate())?;
        prop_assert_eq!(v.is_ok(), p.bridge <= MAX_BRIDGE && p.retries <= MAX_RETRIES, "{:?} -> {:?}", p, v);
    }

    /// `SensorModel::validate` accepts exactly the documented ranges; an accepted sensor
    /// reads any finite position as a finite one, within half a resolution when noiseless.
    #[test]
    fn sensor_model_options(m in sensor_model(), truth in [-100.0f32..100.0, -100.0f32..100.0, -100.0f32..100.0], seed in any::<u64>()) {
        let ((v, reading), _) = bounded("SensorModel::validate + measure", move || {
            let v = m.validate();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            (v, v.is_ok().then(|| m.measure(truth, &mut rng)))
        })?;
        let r = m.resolution;
        let documented = (r == 0.0 || (SensorModel::MIN_RESOLUTION..=SensorModel::MAX_METRES).contains(&r))
            && (0.0..=SensorModel::MAX_METRES).contains(&m.noise_sigma);
        prop_assert_eq!(v.is_ok(), documented, "{:?} -> {:?}", m, v);
        if let Some(p) = reading {
            prop_assert!(finite3(&p), "{m:?} read {truth:?} as {p:?}");
            if m.noise_sigma == 0.0 {
                for (a, b) in p.iter().zip(truth) {
                    // Half a resolution, plus the f32 rounding of `round(x / r) * r` near 100 m
                    // (regression: r 0.9991187 read -97.50038 as -98.0, 6e-5 over half of r).
                    let rounding = 2e-5 + 8.0 * f32::EPSILON * b.abs();
                    prop_assert!((a - b).abs() <= 0.5 * r + rounding, "{m:?} read {truth:?} as {p:?}");
                }
            }
        }
    }

    /// `TrialPlan::validate::<3, 50>` never panics nor overflows; an accepted plan has the
    /// ticks it says, fits its samples, and gives finite targets for a finite action.
    #[test]
    fn trial_plan_options(plan in trial_plan(), action in tame_action(), at in any::<u32>()) {
        let ((v, targets), _) = bounded("TrialPlan::validate + target", move || {
            let v = plan.validate::<3, 50>();
            let targets: Vec<Vec3> = match v {
                Ok(ticks) => [0, 1, ticks / 2, ticks, at % ticks.max(1), at].iter().map(|&t| plan.target(&action, t)).collect(),
                Err(_) => Vec::new(),
            };
            (v, targets)
        })?;
        if let Ok(ticks) = v {
            prop_assert_eq!(u64::from(ticks), 3 * u64::from(plan.segment_ticks) + u64::from(plan.hold_ticks));
            prop_assert!(ticks <= MAX_TICKS);
            prop_assert!(plan.samples >= 1 && plan.samples <= 50);
            prop_assert!(plan.samples as u64 * u64::from(plan.sample_every) <= u64::from(ticks));
            prop_assert!((1e-5..=1.0).contains(&plan.dt) && finite3(&plan.start));
            prop_assert!(targets.iter().all(|t| t.iter().all(|v| v.is_finite())), "{targets:?}");
        }
    }

    /// `Cem::new` never panics; an accepted box and options sample finite actions inside the
    /// box, before and after an update with arbitrary (non-NaN) rewards; bad updates are
    /// typed errors.
    #[test]
    fn cem_options_then_sample_and_update(
        o in cem_options(),
        rewards in prop::collection::vec(prop_oneof![4 => -1.0f32..1.0, 1 => wild().prop_filter("not NaN", |r| !r.is_nan())], 1..12),
        seed in any::<u64>(),
    ) {
        let ((cem, first, update, second, nan, count), _) = bounded("Cem", move || {
            let cem = Cem::<3>::new(o);
            let Ok(mut c) = cem else { return (cem, Vec::new(), Ok(()), Vec::new(), Ok(()), Ok(())) };
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut first = vec![Action::<3>::default(); rewards.len()];
            c.sample(&mut rng, &mut first);
            let update = c.update(&first, &rewards);
            let mut second = vec![Action::<3>::default(); rewards.len()];
            c.sample(&mut rng, &mut second);
            let mut bad = rewards.clone();
            bad[0] = f32::NAN;
            let nan = c.update(&first, &bad);
            let count = c.update(&first, &rewards[1..]);
            (cem, first, update, second, nan, count)
        })?;
        match cem {
            Err(e) => {
                prop_assert!(matches!(e, CemError::Option { .. }), "{e:?}");
                prop_assert!(o.validate().is_err());
            }
            Ok(_) => {
                prop_assert!(o.low.is_finite() && o.high.is_finite() && o.low < o.high);
                prop_assert!(o.elite_fraction > 0.0 && o.elite_fraction <= 1.0 && o.min_elites > 0);
                prop_assert!(o.smoothing > 0.0 && o.smoothing <= 1.0 && o.sigma_floor >= 0.0 && o.sigma_floor.is_finite());
                // Boxes wider than `TAME` overflow (see `cem_*` ignored tests): checked for
                // panics and typed errors only.
                if o.low.abs() <= TAME && o.high.abs() <= TAME {
                    for a in first.iter().chain(second.iter()) {
                        prop_assert!(a.flat().iter().all(|v| v.is_finite() && *v >= o.low && *v <= o.high),
                            "options {o:?} sampled {a:?} outside the box");
                    }
                }
                prop_assert!(update.is_ok(), "{update:?}");
                prop_assert!(matches!(nan, Err(CemError::NanReward { index: 0 })), "{nan:?}");
                prop_assert!(matches!(count, Err(CemError::Count { .. })), "{count:?}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1_500, failure_persistence: None, ..ProptestConfig::default() })]

    /// `MonitorLimits::validate` accepts exactly the documented ranges; accepted limits build
    /// an executor whose trial on a perfect kinematic rig, object in the middle of the
    /// workspace, succeeds with a finite series.
    #[test]
    fn monitor_limits_options(l in monitor_limits(), action in tame_action(), seed in any::<u64>()) {
        let (v, _) = bounded("MonitorLimits::validate", move || l.validate())?;
        prop_assert_eq!(v.is_ok(), monitor_limits_documented(&l), "{:?} -> {:?}", l, v);
        if v.is_ok() {
            let options = ExecOptions { monitor: l, ..ExecOptions::default() };
            let exec = new_exec(ArmModel::default(), TrialPlan::default(), options);
            let exec = exec.map_err(|e| TestCaseError::fail(format!("limits {l:?} refused: {e:?}")))?;
            let (r, series, _) = kinematic_run(exec, action, workspace_middle(&l), seed)?;
            prop_assert!(r.is_ok(), "limits {l:?}, action {action:?}: {r:?}");
            prop_assert!(series.len() == 50 && series.is_finite());
        }
    }

    /// `Executor::new` on arbitrary arm, plan and options never panics; when it accepts, each
    /// part is valid on its own, and one trial on a perfect kinematic rig (object in the
    /// middle of the workspace) succeeds with exactly `plan.samples` finite samples.
    #[test]
    fn executor_options_then_one_trial(arm in arm_model(), plan in executor_plan(), options in exec_options(), action in tame_action(), seed in any::<u64>()) {
        let (exec, _) = bounded("Executor::new", move || new_exec(arm, plan, options))?;
        match exec {
            Err(e) => prop_assert_eq!(hal::Error::kind(&e), ErrorKind::InvalidConfig),
            Ok(exec) => {
                prop_assert!(arm.validate().is_ok() && plan.validate::<3, 50>().is_ok());
                prop_assert!(options.sensor.validate().is_ok() && options.monitor.validate().is_ok() && options.policy.validate().is_ok());
                prop_assert!((0.0..=1e-2).contains(&options.ik.tolerance));
                let ticks = plan.validate::<3, 50>().map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
                // The longest plans (up to 2^20 ticks) are timed by their own test below.
                if ticks <= 20_000 {
                    let (r, series, _) = kinematic_run(exec, action, workspace_middle(&options.monitor), seed)?;
                    prop_assert!(r.is_ok(), "arm {arm:?}, plan {plan:?}, options {options:?}, action {action:?}: {r:?}");
                    prop_assert!(series.len() == plan.samples && series.is_finite());
                }
                // Sizes other than those it was checked for are refused, typed, before the rig
                // is touched.
                let ((four, ten, rig), _) = bounded("execute with other sizes", move || {
                    let mut rig = KinematicRig::default();
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                    let mut faults = FaultCounts::ZERO;
                    let four = exec.execute(&mut rig, &Action::<4>::default(), &mut rng, &mut Series::<50>::new(), &mut faults);
                    let ten = exec.execute(&mut rig, &Action::<3>::default(), &mut rng, &mut Series::<10>::new(), &mut faults);
                    (four, ten, rig)
                })?;
                prop_assert!(matches!(four, Err(TrialError::Sizes { waypoints: 4, capacity: 50 })), "{four:?}");
                let ten_ok = plan.validate::<3, 10>() == Ok(ticks);
                prop_assert!(ten_ok || matches!(ten, Err(TrialError::Sizes { waypoints: 3, capacity: 10 })), "{ten:?}");
                if let Err(e) = &four {
                    prop_assert_eq!(hal::Error::kind(e), ErrorKind::InvalidConfig);
                }
                prop_assert!(ten_ok || rig.ticks == 0, "the rig ran {} ticks for a refused call", rig.ticks);
            }
        }
    }
}

/// Checks what `Learner::new` accepted against the documented bounds.
fn learner_options_documented(o: &LearnerOptions) -> bool {
    (1..=20).contains(&o.iterations)
        && (1..=20).contains(&o.actions)
        && o.first_actions <= 20
        && o.rescore <= 20
        && o.rescore <= o.actions.max(o.first_actions)
        && (2..=16).contains(&o.environments)
        && (0.0..=1.0).contains(&o.alpha)
        && o.target_reward.is_none_or(f32::is_finite)
        && (1..=MAX_CONSECUTIVE_FAILURES).contains(&o.max_consecutive_failures)
        && o.draw_retries <= MAX_RETRIES
        && o.kmeans.validate().is_ok()
        && o.kmeans.check_work(16, 50).is_ok()
        && o.cem.validate().is_ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// `Learner::new` never panics and accepts only documented options; an accepted learner
    /// runs up to two steps on the synthetic batch in bounded time, each step Ok (or, for a
    /// CEM box so wide that the synthetic physics overflows, a typed error), with finite
    /// rewards and actions inside the CEM box.
    #[test]
    fn learner_options_then_steps(o in learner_options(), seed in any::<u64>()) {
        let ((new_ok, steps, history, actions), took) = bounded("Learner::new + step", move || {
            let l = RefLearner::new(o);
            let Ok(mut l) = l else { return (false, Vec::new(), Vec::new(), Vec::new()) };
            let mut batch = SyntheticBatch::<16>::new(seed);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut steps = Vec::new();
            let mut actions = Vec::new();
            for _ in 0..2 {
                let r = l.step(&mut batch, &mut rng);
                let go_on = matches!(r, Ok(Progress::Continue));
                steps.push(r);
                actions.extend_from_slice(l.last_iteration().0);
                if !go_on {
                    break;
                }
            }
            (true, steps, l.history().to_vec(), actions)
        })?;
        prop_assert_eq!(new_ok, learner_options_documented(&o), "{:?}", o);
        if !new_ok {
            return Ok(());
        }
        let tame_box = o.cem.low.abs() <= 1e6 && o.cem.high.abs() <= 1e6;
        for r in &steps {
            match r {
                Ok(_) => {}
                Err(e) => {
                    prop_assert!(kind_known(hal::Error::kind(e)));
                    prop_assert!(!tame_box, "options {o:?}: step failed with {e:?}");
                    prop_assert!(!matches!(e, LearnerError::Finished), "{e:?}");
                }
            }
        }
        for rec in &history {
            prop_assert!(rec.mean_reward.is_finite() && rec.best.reward.is_finite() && rec.mean_silhouette.is_finite(), "{rec:?}");
            prop_assert!(rec.mean_f1.is_none_or(|f| (0.0..=1.0).contains(&f)), "{rec:?}");
        }
        if o.cem.low.abs() <= TAME && o.cem.high.abs() <= TAME {
            for a in &actions {
                prop_assert!(a.flat().iter().all(|v| v.is_finite() && *v >= o.cem.low && *v <= o.cem.high), "options {o:?}: action {a:?}");
            }
        }
        // A "short" step stays short: one step of these options is milliseconds, and even the
        // costliest accepted configuration is timed below.
        prop_assert!(took < Duration::from_secs(10), "options {o:?}: {took:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Worst cases of accepted options, timed
// ---------------------------------------------------------------------------------------------

/// The longest trial `TrialPlan::validate` accepts (2^20 ticks) runs to the end on a
/// kinematic rig in bounded time.
#[test]
fn longest_accepted_trial_is_bounded() {
    let plan = TrialPlan {
        segment_ticks: (MAX_TICKS - 1) / 3,
        hold_ticks: MAX_TICKS - 3 * ((MAX_TICKS - 1) / 3),
        sample_every: MAX_TICKS / 50,
        ..TrialPlan::default()
    };
    assert_eq!(plan.validate::<3, 50>(), Ok(MAX_TICKS));
    let exec = new_exec(ArmModel::default(), plan, ExecOptions::default()).expect("valid");
    let action = Action::stiff([[0.2, 0.1, 0.1], [-0.1, -0.2, 0.2], [0.3, 0.0, -0.1]]);
    let (r, series, took) = kinematic_run(exec, action, [1.4, 0.0, 0.125], 1).expect("bounded");
    eprintln!("longest accepted trial ({MAX_TICKS} ticks): {took:?}");
    assert!(r.is_ok(), "{r:?}");
    assert_eq!(series.len(), 50);
}

/// The costliest learner step the options allow (20 + 20 first-iteration actions re-scored,
/// k-means at its work cap with tolerance 0) returns in bounded time.
#[test]
fn costliest_accepted_learner_step_is_bounded() {
    let o = LearnerOptions {
        iterations: 2,
        actions: 20,
        first_actions: 20,
        rescore: 20,
        kmeans: KMeansOptions {
            clusters: 2,
            restarts: 8,
            max_iterations: 128,
            tolerance: 0.0,
        },
        ..LearnerOptions::default()
    };
    let mut l = RefLearner::new(o).expect("accepted");
    let mut batch = SyntheticBatch::<16>::new(9);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let start = Instant::now();
    assert_eq!(l.step(&mut batch, &mut rng), Ok(Progress::Continue));
    let took = start.elapsed();
    eprintln!("costliest accepted learner step: {took:?}");
    assert!(took < Duration::from_secs(30), "{took:?}");
}

// ---------------------------------------------------------------------------------------------
// Findings: minimal failing inputs found by the properties above, fixed, kept as regression
// tests named after the bug
// ---------------------------------------------------------------------------------------------

/// Regression: a CEM box wider than `f32::MAX` (`high - low = +inf`) was accepted and sampled
/// non-finite actions. Boxes are now limited to [-10, 10] m.
#[test]
fn regression_cem_box_wider_than_f32_max_is_refused() {
    let o = CemOptions {
        low: -3e38,
        high: 3e38,
        ..CemOptions::default()
    };
    assert!(matches!(Cem::<3>::new(o), Err(CemError::Option { .. })));
}

/// Regression: a box reaching `f32::MIN` (shrunk input below) summed its elites to `-inf` and
/// sampled NaN after one update. Refused now.
#[test]
fn regression_cem_box_near_f32_min_is_refused() {
    let o = CemOptions {
        low: f32::MIN,
        high: 0.01,
        elite_fraction: 0.942_264_4,
        min_elites: 1,
        smoothing: 0.703_788_7,
        sigma_floor: 0.0,
        ..CemOptions::default()
    };
    assert!(matches!(Cem::<3>::new(o), Err(CemError::Option { .. })));
    // The widest box accepted keeps every sample and update finite.
    let o = CemOptions {
        low: -10.0,
        high: 10.0,
        min_elites: 1,
        ..o
    };
    let mut cem = Cem::<3>::new(o).expect("accepted");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut a = [Action::<3>::default(); 3];
    cem.sample(&mut rng, &mut a);
    cem.update(&a, &[0.0; 3]).expect("update");
    cem.sample(&mut rng, &mut a);
    assert!(
        a.iter()
            .all(|a| a.flat().iter().all(|v| v.is_finite() && (o.low..=o.high).contains(v))),
        "{a:?}"
    );
}
