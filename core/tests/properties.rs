//! Property-based tests of the core against requirement
//! F-7 (docs/requirements.md): never a panic, never an unbounded loop, every error typed.
//!
//! Every entry point of the core is fed arbitrary values (NaN, ±inf, 1e30, `f32::MAX`,
//! negatives, huge counts) and must return, in bounded time, either a well-formed `Ok` or a
//! typed error. "Bounded time" is checked by running each call on its own thread with a
//! deadline ([`DEADLINE`]): a hang or a pathological slow path fails the case instead of
//! hanging the suite, and a panic fails it with its message.
//!
//! | test | cases | what is generated |
//! | --- | --- | --- |
//! | `ik_any_target` | 50 000 | IK targets on the reference arm, incl. NaN, ±inf, 1e30 |
//! | `arm_validate_then_ik` | 10 000 | arbitrary arm models; IK on the accepted ones |
//! | `trial_on_a_rig_that_answers_anything` | 5 000 | a scripted rig: arbitrary readings and errors of any kind at any call, `execute` or `run_trial` |
//! | `kmeans_and_score_on_arbitrary_data` | 5 000 | 0..=17 series, unequal lengths, non-finite values, any k-means options; scoring |
//! | `fault_policy_options`, `sensor_model_options`, `trial_plan_options`, `cem_options_then_sample_and_update` | 10 000 each | arbitrary option values, then use when accepted |
//! | `monitor_limits_options`, `executor_options_then_one_trial` | 1 500 each | arbitrary limits / arm + plan + options, then one trial on a kinematic rig |
//! | `learner_options_then_steps` | 1 000 | arbitrary learner options, then up to two steps on the synthetic batch |
//! | `longest_accepted_trial_is_bounded`, `costliest_accepted_learner_step_is_bounded` | 1 each | the most expensive configurations the validators accept, timed |
//!
//! The regression tests at the end keep the minimal failing inputs these properties found
//! (non-finite outputs or a broken contract, never a panic or a hang), now fixed.
//!
//! Failures are not persisted to a regressions file (`failure_persistence: None`); a failing
//! case found here is kept below as an explicit test.

use causal_probe_core::Vec3;
use causal_probe_core::arm::{ArmModel, JointAngles, JointLimit};
use causal_probe_core::cem::{Cem, CemError, CemOptions};
use causal_probe_core::fault::{FaultCounts, FaultPolicy, MAX_BRIDGE, MAX_RETRIES, MAX_STALL_TICKS, MonitorLimits};
use causal_probe_core::hal::{self, ControlClock, ErrorKind, ErrorType, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::ik::{self, IkError, IkOptions};
use causal_probe_core::kmeans::{self, Clustering, KMeansError, KMeansOptions, MAX_LLOYD, MAX_LLOYD_WORK, MAX_RESTARTS};
use causal_probe_core::learner::{Learner, LearnerError, LearnerOptions, MAX_CONSECUTIVE_FAILURES, Progress};
use causal_probe_core::score;
use causal_probe_core::series::{SensorModel, Series};
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, MAX_DISPLACEMENT, MAX_TICKS, TrialPlan};
use causal_probe_core::trial::{ConfigError, ExecOptions, Executor, TrialError, TrialReport};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Longest one call into the core may take before the case counts as a hang. Every loop of
/// the core is bounded; this is generous for a debug build on a loaded 2-core machine.
const DEADLINE: Duration = Duration::from_secs(20);

/// The executor (checked for the reference sizes of docs/scenario.md by [`new_exec`]).
type Exec = Executor;
/// The reference learner type.
type RefLearner = Learner<3, 50, 16, 20, 20>;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// An executor checked for 3 displacement vectors and series of 50 samples.
fn new_exec(arm: ArmModel, plan: TrialPlan, options: ExecOptions) -> Result<Exec, ConfigError> {
    Executor::new::<3, 50>(arm, plan, options)
}

/// Runs `f` on its own thread; fails the case if it panics or does not return by `DEADLINE`.
fn bounded<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> Result<(T, Duration), TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let start = Instant::now();
    let handle = std::thread::spawn(move || {
        let out = f();
        let _ = tx.send(out);
    });
    match rx.recv_timeout(DEADLINE) {
        Ok(v) => {
            let _ = handle.join();
            Ok((v, start.elapsed()))
        }
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "{what}: no return within {DEADLINE:?} (hang or unbounded loop)"
        ))),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let msg = match handle.join() {
                Err(payload) => payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".to_owned()),
                Ok(()) => "thread ended without a result".to_owned(),
            };
            Err(TestCaseError::fail(format!("{what} panicked: {msg}")))
        }
    }
}

/// Largest magnitude (of an action entry or a CEM bound) for which squares and sums of a few
/// values stay finite in `f32`. Beyond it the core returns non-finite numbers (documented by
/// the ignored tests at the end of this file), never panics.
const TAME: f32 = 1e18;

/// Every variant of [`ErrorKind`] this test knows (the enum is `#[non_exhaustive]`).
const KINDS: [ErrorKind; 7] = ErrorKind::ALL;

/// True for a kind this test knows: an error of an unknown kind would not be "typed" for a
/// caller that matches on the documented kinds.
fn kind_known(k: ErrorKind) -> bool {
    KINDS.contains(&k)
}

fn finite3(v: &[f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

// ---------------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------------

/// The nasty values: non-finite, huge, tiny, signed zeros, extremes.
fn special() -> impl Strategy<Value = f32> {
    prop::sample::select(vec![
        f32::NAN,
        -f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        f32::MAX,
        f32::MIN,
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        1e-30,
        0.0,
        -0.0,
        1e-6,
        -1.0,
        1e4,
        -1e4,
    ])
}

/// Any float, nasty ones often.
fn wild() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => special(),
        2 => any::<f32>(),
        2 => -1e6f32..1e6,
        2 => -2.0f32..2.0,
    ]
}

/// `s` usually, a wild float sometimes (so a struct of many fields is often fully valid).
fn or_wild<S: Strategy<Value = f32> + 'static>(s: S) -> BoxedStrategy<f32> {
    prop_oneof![30 => s, 1 => wild()].boxed()
}

/// A count: usually in `usual`, sometimes anything.
fn count(usual: std::ops::RangeInclusive<usize>) -> BoxedStrategy<usize> {
    prop_oneof![20 => usual, 1 => 0usize..=64, 1 => any::<usize>()].boxed()
}

fn kind() -> impl Strategy<Value = ErrorKind> {
    prop::sample::select(KINDS.to_vec())
}

fn wild3() -> impl Strategy<Value = [f32; 3]> {
    [wild(), wild(), wild()]
}

/// An action: usually inside the CEM box, sometimes with huge or non-finite entries.
fn action() -> impl Strategy<Value = Action<3>> {
    let entry = prop_oneof![40 => -0.5f32..0.5, 1 => wild()];
    [
        [entry.clone(), entry.clone(), entry.clone()],
        [entry.clone(), entry.clone(), entry.clone()],
        [entry.clone(), entry.clone(), entry],
    ]
    .prop_map(|steps| Action { steps })
}

/// A moderate, finite action (|entry| <= 0.5).
fn tame_action() -> impl Strategy<Value = Action<3>> {
    let e = -0.5f32..0.5;
    [
        [e.clone(), e.clone(), e.clone()],
        [e.clone(), e.clone(), e.clone()],
        [e.clone(), e.clone(), e],
    ]
    .prop_map(|steps| Action { steps })
}

/// Joint angles uniformly inside the reference arm's ranges.
fn reference_joints() -> impl Strategy<Value = JointAngles> {
    let arm = ArmModel::default();
    let j = arm.joints;
    [j[0].lower..=j[0].upper, j[1].lower..=j[1].upper, j[2].lower..=j[2].upper]
}

/// An IK target coordinate.
fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => -3.0f32..3.0,
        3 => -99.9f32..99.9,
        1 => special(),
        1 => any::<f32>(),
    ]
}

fn joint_limit(lower: std::ops::Range<f32>, upper: std::ops::Range<f32>, torque: f32) -> impl Strategy<Value = JointLimit> {
    (or_wild(lower), or_wild(upper), or_wild(1.0f32..torque)).prop_map(|(lower, upper, max_torque)| JointLimit { lower, upper, max_torque })
}

/// An arm model: the reference arm perturbed, each field sometimes wild.
fn arm_model() -> impl Strategy<Value = ArmModel> {
    use core::f32::consts::PI;
    let geometry = (
        or_wild(0.2f32..1.5),
        or_wild(-0.5f32..0.5),
        or_wild(0.3f32..1.5),
        or_wild(0.3f32..1.5),
        or_wild(0.0f32..0.2),
        or_wild(-0.5f32..0.5),
        or_wild(0.05f32..5.0),
    );
    let joints = (
        joint_limit(-PI..-0.1, 0.1..PI, 500.0),
        joint_limit(-PI..0.5, 0.6..PI, 500.0),
        joint_limit(-PI..-0.6, -0.5..0.0, 300.0),
    );
    prop_oneof![
        1 => Just(ArmModel::default()),
        4 => (geometry, joints).prop_map(|((base_height, shoulder_offset, upper_arm, forearm, effector_radius, ground_height, max_effector_speed), (a, s, e))| ArmModel {
            base_height,
            shoulder_offset,
            upper_arm,
            forearm,
            effector_radius,
            ground_height,
            joints: [a, s, e],
            max_effector_speed,
        }),
    ]
}

/// A trial plan: usually short and valid, sometimes anything.
fn trial_plan() -> impl Strategy<Value = TrialPlan> {
    let start = [or_wild(0.6f32..1.6), or_wild(-0.6f32..0.6), or_wild(0.1f32..0.9)];
    let dt = prop_oneof![8 => 1e-4f32..0.05, 1 => 1e-5f32..=1.0, 1 => wild()];
    let segment_ticks = prop_oneof![16 => 1u32..=150, 2 => 0u32..=4, 1 => any::<u32>()];
    let hold_ticks = prop_oneof![16 => 0u32..=300, 1 => any::<u32>()];
    let sample_every = prop_oneof![16 => 1u32..=20, 2 => 0u32..=3, 1 => any::<u32>()];
    let samples = prop_oneof![16 => 1usize..=50, 2 => 0usize..=60, 1 => any::<usize>()];
    prop_oneof![
        1 => Just(TrialPlan::default()),
        4 => (start, dt, segment_ticks, hold_ticks, sample_every, samples).prop_map(
            |(start, dt, segment_ticks, hold_ticks, sample_every, samples)| TrialPlan {
                start,
                dt,
                segment_ticks,
                hold_ticks,
                sample_every,
                samples,
            }
        ),
    ]
}

/// A plan that usually fits its samples (so `Executor::new` often accepts it), else any plan.
fn executor_plan() -> impl Strategy<Value = TrialPlan> {
    let fitting = (
        [0.8f32..1.2, -0.2f32..0.2, 0.2f32..0.5],
        1e-4f32..0.05,
        1u32..=150,
        0u32..=300,
        1u32..=20,
    )
        .prop_flat_map(|(start, dt, segment_ticks, hold_ticks, sample_every)| {
            let ticks = 3 * segment_ticks + hold_ticks;
            let most = (ticks / sample_every).clamp(1, 50) as usize;
            (1usize..=most).prop_map(move |samples| TrialPlan {
                start,
                dt,
                segment_ticks,
                hold_ticks,
                sample_every,
                samples,
            })
        });
    prop_oneof![1 => Just(TrialPlan::default()), 3 => fitting, 2 => trial_plan()]
}

fn sensor_model() -> impl Strategy<Value = SensorModel> {
    let resolution = prop_oneof![3 => Just(0.0f32), 6 => 1e-6f32..=1.0, 1 => wild()];
    let noise = prop_oneof![3 => Just(0.0f32), 6 => 0.0f32..=1.0, 1 => wild()];
    (resolution, noise).prop_map(|(resolution, noise_sigma)| SensorModel { resolution, noise_sigma })
}

#[allow(clippy::needless_update)] // robust to fields added later
fn monitor_limits() -> impl Strategy<Value = MonitorLimits> {
    let lo = [or_wild(-1e4f32..-0.5), or_wild(-1e4f32..-0.5), or_wild(-1e4f32..0.0)];
    let hi = [or_wild(2.5f32..1e4), or_wild(2.5f32..1e4), or_wild(2.5f32..1e4)];
    let ticks = || prop_oneof![20 => 1u32..=MAX_STALL_TICKS, 1 => any::<u32>()];
    let frozen = (or_wild(1e-4f32..=10.0), or_wild(0.0f32..=0.1), ticks());
    (
        or_wild(1e-4f32..=10.0),
        ticks(),
        frozen,
        or_wild(0.0f32..=1.0),
        or_wild(1e-3f32..=1e3),
        lo,
        hi,
        or_wild(1e-3f32..=1e4),
        or_wild(1.0f32..=100.0),
    )
        .prop_map(
            |(
                max_tracking_error,
                stall_ticks,
                (frozen_error, frozen_motion, frozen_ticks),
                joint_margin,
                max_joint_rate,
                workspace_min,
                workspace_max,
                max_object_speed,
                max_period_ratio,
            )| {
                MonitorLimits {
                    max_tracking_error,
                    stall_ticks,
                    frozen_error,
                    frozen_motion,
                    frozen_ticks,
                    joint_margin,
                    max_joint_rate,
                    workspace_min,
                    workspace_max,
                    max_object_speed,
                    max_period_ratio,
                    ..MonitorLimits::default()
                }
            },
        )
}

fn fault_policy() -> impl Strategy<Value = FaultPolicy> {
    (
        prop_oneof![8 => 0u8..=16, 1 => any::<u8>()],
        prop_oneof![8 => 0u8..=8, 1 => any::<u8>()],
    )
        .prop_map(|(bridge, retries)| FaultPolicy { bridge, retries })
}

fn exec_options() -> impl Strategy<Value = ExecOptions> {
    (
        prop_oneof![8 => 0.0f32..=1e-2, 1 => wild()],
        sensor_model(),
        monitor_limits(),
        fault_policy(),
    )
        .prop_map(|(tolerance, sensor, monitor, policy)| ExecOptions {
            ik: IkOptions { tolerance },
            sensor,
            monitor,
            policy,
        })
}

/// k-means options: usually cheap and valid, sometimes anything.
fn kmeans_options() -> impl Strategy<Value = KMeansOptions> {
    (
        prop_oneof![12 => 1u32..=6, 2 => 0u32..=70, 1 => any::<u32>()],
        prop_oneof![12 => 1u32..=40, 2 => 0u32..=210, 1 => any::<u32>()],
        prop_oneof![10 => 0.0f32..=1e-3, 2 => 0.0f32..=1.0, 1 => wild()],
    )
        .prop_map(|(restarts, max_iterations, tolerance)| KMeansOptions {
            restarts,
            max_iterations,
            tolerance,
        })
}

fn cem_options() -> impl Strategy<Value = CemOptions> {
    (
        prop_oneof![12 => -1.0f32..0.0, 1 => wild()],
        prop_oneof![12 => 0.01f32..1.0, 1 => wild()],
        prop_oneof![12 => 0.0f32..=1.0, 1 => wild()],
        prop_oneof![12 => 0usize..=4, 1 => any::<usize>()],
        prop_oneof![12 => 0.0f32..=1.0, 1 => wild()],
        prop_oneof![12 => 0.0f32..0.1, 1 => wild()],
        any::<bool>(),
    )
        .prop_map(
            |(low, high, elite_fraction, min_elites, smoothing, sigma_floor, hold_when_uninformative)| CemOptions {
                low,
                high,
                elite_fraction,
                min_elites,
                smoothing,
                sigma_floor,
                hold_when_uninformative,
            },
        )
}

/// Learner options: usually a small valid configuration (one step costs milliseconds),
/// sometimes any value of any field.
#[allow(clippy::needless_update)] // robust to fields added later
fn learner_options() -> impl Strategy<Value = LearnerOptions> {
    let counts = (
        count(1..=3),
        count(1..=4),
        count(2..=16),
        prop_oneof![4 => Just(0usize), 1 => count(1..=4)],
        prop_oneof![4 => Just(0usize), 1 => count(1..=3)],
    );
    let reals = (
        prop_oneof![12 => 0.0f32..=1.0, 1 => wild()],
        prop::option::of(prop_oneof![4 => 0.0f32..=1.0, 1 => wild()]),
    );
    let rest = (
        kmeans_options(),
        cem_options(),
        any::<bool>(),
        prop_oneof![12 => 1u32..=16, 1 => any::<u32>()],
        prop_oneof![12 => 0u8..=8, 1 => any::<u8>()],
    );
    (counts, reals, rest).prop_map(
        |(
            (iterations, actions, environments, first_actions, rescore),
            (alpha, target_reward),
            (kmeans, cem, keep_best, max_consecutive_failures, draw_retries),
        )| LearnerOptions {
            iterations,
            actions,
            environments,
            alpha,
            target_reward,
            kmeans,
            cem,
            first_actions,
            keep_best,
            rescore,
            max_consecutive_failures,
            draw_retries,
            ..LearnerOptions::default()
        },
    )
}

// ---------------------------------------------------------------------------------------------
// 1. Inverse kinematics
// ---------------------------------------------------------------------------------------------

/// Checks one IK answer of `arm` for a finite `target`: in limits, finite, consistent.
fn check_ik_solution(arm: &ArmModel, target: &Vec3, sol: &ik::IkSolution) -> Result<(), TestCaseError> {
    prop_assert!(
        arm.within_limits(&sol.angles, 1e-4),
        "angles {:?} outside limits for {target:?}",
        sol.angles
    );
    prop_assert!(
        sol.reached.iter().all(|v| v.is_finite()),
        "reached {:?} for {target:?}",
        sol.reached
    );
    prop_assert!(
        sol.distance.is_finite() && sol.distance >= 0.0,
        "distance {} for {target:?}",
        sol.distance
    );
    let fk = arm.forward(&sol.angles);
    prop_assert!(
        (fk - sol.reached).norm() <= 1e-4,
        "reached {:?} is not forward(angles) {fk:?}",
        sol.reached
    );
    prop_assert!(
        sol.reached.z >= arm.min_effector_height() - 1e-4,
        "reached {:?} below the ground for {target:?}",
        sol.reached
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 50_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// IK on the reference arm never panics; non-finite targets are typed errors naming the
    /// first bad axis; finite targets in |v| < 100 give in-limit angles, a finite reach, and a
    /// projection no farther than a known reachable point.
    #[test]
    fn ik_any_target(x in coordinate(), y in coordinate(), z in coordinate(), q in reference_joints()) {
        let arm = ArmModel::default();
        let target = Vec3::new(x, y, z);
        let ((r, target), _) = bounded("ik::solve", move || (ik::solve(&arm, &target, &IkOptions::default()), target))?;
        match target.iter().position(|v| !v.is_finite()) {
            Some(axis) => {
                let Err(IkError::NonFinite { axis: got, value }) = r else {
                    return Err(TestCaseError::fail(format!("non-finite target {target:?} gave {r:?}")));
                };
                prop_assert_eq!(got, axis);
                prop_assert_eq!(value.to_bits(), target[axis].to_bits());
            }
            None => {
                let sol = match r {
                    Ok(s) => s,
                    Err(e) => return Err(TestCaseError::fail(format!("finite target {target:?} gave {e:?}"))),
                };
                if target.iter().all(|v| v.abs() < 100.0) {
                    check_ik_solution(&arm, &target, &sol)?;
                    // The projection is the nearest reachable point: never farther than a
                    // reachable point of our own.
                    let p = arm.forward(&q);
                    if p.z >= arm.min_effector_height() {
                        let d = (target - p).norm();
                        prop_assert!(sol.distance <= d + 1e-3, "IK {sol:?} farther than {p:?} ({d}) from {target:?}");
                    }
                } else {
                    // Huge finite targets: still finite angles inside the limits.
                    prop_assert!(arm.within_limits(&sol.angles, 1e-4), "angles {:?} for huge {target:?}", sol.angles);
                }
            }
        }
    }
}

/// True when some pose of a 33 x 33 grid over the shoulder and elbow ranges puts the
/// end-effector at or above its lowest height (the reachable set is not empty).
fn reaches_above_ground(arm: &ArmModel) -> bool {
    let (s, e) = (arm.joints[1], arm.joints[2]);
    (0..=32).any(|i| {
        (0..=32).any(|j| {
            let a = s.lower + (s.upper - s.lower) * i as f32 / 32.0;
            let b = e.lower + (e.upper - e.lower) * j as f32 / 32.0;
            arm.planar(a, b).1 >= arm.min_effector_height()
        })
    })
}

/// True when every length of the arm is at most 1e9 m (squares stay finite in `f32`).
fn tame_arm(arm: &ArmModel) -> bool {
    [
        arm.base_height,
        arm.shoulder_offset,
        arm.upper_arm,
        arm.forearm,
        arm.effector_radius,
        arm.ground_height,
    ]
    .iter()
    .all(|v| v.abs() <= 1e9)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// `ArmModel::validate` never panics; an accepted arm has finite, positive links and
    /// ordered ranges, and IK on it never panics, gives finite angles, and (when the arm
    /// reaches anything above its ground) stays inside its joint limits and above the ground.
    #[test]
    fn arm_validate_then_ik(arm in arm_model(), targets in prop::collection::vec([-4.0f32..4.0, -4.0f32..4.0, -2.0f32..4.0], 1..8)) {
        let ((v, sols), _) = bounded("ArmModel::validate + ik::solve", move || {
            let v = arm.validate();
            let sols: Vec<_> = if v.is_ok() {
                targets.iter().map(|t| { let t = Vec3::from(*t); (t, ik::solve(&arm, &t, &IkOptions::default())) }).collect()
            } else {
                Vec::new()
            };
            (v, sols)
        })?;
        if v.is_ok() {
            // An accepted arm may reach nothing above its ground (see the ignored test
            // `ik_on_an_arm_that_reaches_nothing_leaves_the_joint_limits`): then only finite
            // angles are required.
            let reaches = reaches_above_ground(&arm);
            prop_assert!(arm.upper_arm > 0.0 && arm.forearm > 0.0 && arm.max_effector_speed > 0.0 && arm.effector_radius >= 0.0);
            prop_assert!(arm.joints.iter().all(|j| j.lower < j.upper && j.lower.is_finite() && j.upper.is_finite() && j.max_torque > 0.0));
            for (t, r) in sols {
                match r {
                    Ok(sol) => {
                        prop_assert!(finite3(&sol.angles) && sol.reached.iter().all(|v| v.is_finite()), "arm {arm:?}: target {t:?} gave {sol:?}");
                        if reaches {
                            prop_assert!(arm.within_limits(&sol.angles, 1e-4), "arm {arm:?}: target {t:?} gave {sol:?}");
                        }
                        // Lengths past ~1e19 m overflow the distance (as huge targets do).
                        if reaches && tame_arm(&arm) {
                            check_ik_solution(&arm, &t, &sol).map_err(|e| TestCaseError::fail(format!("arm {arm:?}: {e}")))?;
                        }
                    }
                    Err(e) => return Err(TestCaseError::fail(format!("arm {arm:?}: finite target {t:?} gave {e:?}"))),
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Trial execution on a rig that returns anything
// ---------------------------------------------------------------------------------------------

/// Which rig method an event is for (indexes `ScriptRig::calls`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    Start = 0,
    Command,
    Tick,
    State,
    Object,
}

/// What the rig does differently at one call of one method.
#[derive(Clone, Copy, Debug)]
enum Event {
    /// `start_trial` fails.
    StartErr(ErrorKind),
    /// `command_angles` fails (the command is not applied).
    CommandErr(ErrorKind),
    /// `wait_tick` fails.
    TickErr(ErrorKind),
    /// `last_period` after this tick returns this.
    Period(f32),
    /// `joint_state` fails.
    StateErr(ErrorKind),
    /// `joint_state` reads these angles.
    Angles([f32; 3]),
    /// `joint_state` reads the true angles plus this.
    Offset([f32; 3]),
    /// `joint_state` reads these rates.
    Rates([f32; 3]),
    /// `object_position` fails.
    ObjectErr(ErrorKind),
    /// `object_position` reads this.
    Object([f32; 3]),
}

impl Event {
    fn method(&self) -> Method {
        match self {
            Self::StartErr(_) => Method::Start,
            Self::CommandErr(_) => Method::Command,
            Self::TickErr(_) | Self::Period(_) => Method::Tick,
            Self::StateErr(_) | Self::Angles(_) | Self::Offset(_) | Self::Rates(_) => Method::State,
            Self::ObjectErr(_) | Self::Object(_) => Method::Object,
        }
    }
}

/// A rig whose servos follow commands perfectly and whose object moves at constant velocity,
/// except at the calls named by its script; it records everything the core did to it.
#[derive(Clone, Debug)]
struct ScriptRig {
    script: Vec<(u32, Event)>,
    calls: [u32; 5],
    dt: f32,
    angles: JointAngles,
    command: JointAngles,
    period: Option<f32>,
    object: [f32; 3],
    velocity: [f32; 3],
    ticks: u32,
    /// Every command received, in order.
    commands: Vec<JointAngles>,
    /// Every angle vector `joint_state` returned.
    measured: Vec<JointAngles>,
    /// Every error returned.
    errors: Vec<ErrorKind>,
    /// A non-finite angle or rate was returned.
    non_finite_telemetry: bool,
    starts: u32,
}

impl ScriptRig {
    fn new(script: Vec<(u32, Event)>, object: [f32; 3], velocity: [f32; 3], dt: f32) -> Self {
        Self {
            script,
            calls: [0; 5],
            dt,
            angles: [0.0; 3],
            command: [0.0; 3],
            period: None,
            object,
            velocity,
            ticks: 0,
            commands: Vec::new(),
            measured: Vec::new(),
            errors: Vec::new(),
            non_finite_telemetry: false,
            starts: 0,
        }
    }

    /// The events of this call of `m` (and counts the call).
    fn events(&mut self, m: Method) -> Vec<Event> {
        let slot = &mut self.calls[m as usize];
        let n = *slot;
        *slot += 1;
        self.script
            .iter()
            .filter(|(i, e)| *i == n && e.method() == m)
            .map(|(_, e)| *e)
            .collect()
    }

    fn fail(&mut self, k: ErrorKind) -> Result<(), ErrorKind> {
        self.errors.push(k);
        Err(k)
    }
}

impl ErrorType for ScriptRig {
    type Error = ErrorKind;
}

impl TrialSetup for ScriptRig {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), ErrorKind> {
        self.starts += 1;
        for e in self.events(Method::Start) {
            if let Event::StartErr(k) = e {
                return self.fail(k);
            }
        }
        self.angles = *arm_angles;
        self.command = *arm_angles;
        self.ticks = 0;
        Ok(())
    }
}

impl JointServos for ScriptRig {
    fn joint_state(&mut self) -> Result<JointState, ErrorKind> {
        let mut s = JointState {
            angles: self.angles,
            rates: [0.0; 3],
        };
        for e in self.events(Method::State) {
            match e {
                Event::StateErr(k) => {
                    self.fail(k)?;
                }
                Event::Angles(a) => s.angles = a,
                Event::Offset(d) => s.angles.iter_mut().zip(d).for_each(|(a, d)| *a += d),
                Event::Rates(r) => s.rates = r,
                _ => {}
            }
        }
        self.non_finite_telemetry |= !finite3(&s.angles) || !finite3(&s.rates);
        self.measured.push(s.angles);
        Ok(s)
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), ErrorKind> {
        self.commands.push(*angles);
        for e in self.events(Method::Command) {
            if let Event::CommandErr(k) = e {
                return self.fail(k);
            }
        }
        self.command = *angles;
        Ok(())
    }
}

impl ControlClock for ScriptRig {
    fn wait_tick(&mut self) -> Result<(), ErrorKind> {
        self.period = None;
        for e in self.events(Method::Tick) {
            match e {
                Event::TickErr(k) => self.fail(k)?,
                Event::Period(p) => self.period = Some(p),
                _ => {}
            }
        }
        self.angles = self.command;
        self.ticks += 1;
        Ok(())
    }

    fn last_period(&mut self) -> Option<f32> {
        self.period
    }
}

impl ObjectSensor for ScriptRig {
    fn object_position(&mut self) -> Result<[f32; 3], ErrorKind> {
        let t = self.ticks as f32 * self.dt;
        let mut p = [0.0; 3];
        for ((p, o), v) in p.iter_mut().zip(self.object).zip(self.velocity) {
            *p = o + v * t;
        }
        for e in self.events(Method::Object) {
            match e {
                Event::ObjectErr(k) => {
                    self.errors.push(k);
                    return Err(k);
                }
                Event::Object(q) => p = q,
                _ => {}
            }
        }
        Ok(p)
    }
}

/// Call index: mostly early in the first attempt, else anywhere in up to three attempts.
fn call_index() -> impl Strategy<Value = u32> {
    prop_oneof![2 => 0u32..64, 2 => 0u32..1_900]
}

fn rig_event() -> impl Strategy<Value = (u32, Event)> {
    let angle = prop_oneof![6 => -4.0f32..4.0, 1 => wild()];
    let small = prop_oneof![6 => -0.2f32..0.2, 1 => wild()];
    let rate = prop_oneof![6 => -30.0f32..30.0, 1 => wild()];
    let period = prop_oneof![6 => 0.0f32..0.01, 1 => wild()];
    let object = prop_oneof![
        4 => [1.0f32..2.0, -0.5f32..0.5, 0.0f32..0.5],
        1 => [-25.0f32..25.0, -25.0f32..25.0, -2.0f32..25.0],
        2 => wild3(),
    ];
    prop_oneof![
        1 => (0u32..4, kind()).prop_map(|(i, k)| (i, Event::StartErr(k))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::CommandErr(k))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::TickErr(k))),
        2 => (call_index(), period).prop_map(|(i, p)| (i, Event::Period(p))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::StateErr(k))),
        2 => (call_index(), [angle.clone(), angle.clone(), angle]).prop_map(|(i, a)| (i, Event::Angles(a))),
        3 => (call_index(), [small.clone(), small.clone(), small]).prop_map(|(i, d)| (i, Event::Offset(d))),
        2 => (call_index(), [rate.clone(), rate.clone(), rate]).prop_map(|(i, r)| (i, Event::Rates(r))),
        3 => (0u32..160, kind()).prop_map(|(i, k)| (i, Event::ObjectErr(k))),
        4 => (0u32..160, object).prop_map(|(i, p)| (i, Event::Object(p))),
    ]
}

/// A script: often empty or short (so many trials succeed), up to 40 events.
fn script() -> impl Strategy<Value = Vec<(u32, Event)>> {
    prop_oneof![
        1 => Just(Vec::new()),
        3 => prop::collection::vec(rig_event(), 1..6),
        2 => prop::collection::vec(rig_event(), 6..40),
    ]
}

/// Checks one trial's outcome against the rig's record (shared by `execute` and `run_trial`).
fn check_trial(
    exec: &Exec,
    action: &Action<3>,
    rig: &ScriptRig,
    result: &Result<TrialReport, TrialError<ErrorKind>>,
    series: &Series<50>,
) -> Result<(), TestCaseError> {
    let margin = exec.options().monitor.joint_margin;
    let arm = exec.arm();
    // Every command is finite and inside the joint ranges (a safe hold may sit within the
    // monitor's margin of them).
    for c in &rig.commands {
        prop_assert!(
            finite3(c) && arm.within_limits(c, margin + 1e-4),
            "command {c:?} outside the arm's ranges"
        );
    }
    match result {
        Ok(rep) => {
            prop_assert_eq!(series.len(), exec.plan().samples);
            prop_assert!(series.is_finite(), "non-finite value in the series {:?}", series.samples());
            prop_assert_eq!(rep.ticks, exec.ticks());
            prop_assert!(rep.max_tracking_error.is_finite() && rep.max_joint_rate.is_finite(), "{rep:?}");
            // (For targets beyond ~1.8e19 m the projection distance overflows to +inf: see
            // `ik_distance_overflows_for_huge_finite_targets`.)
            if action.flat().iter().all(|v| v.abs() <= TAME) {
                prop_assert!(rep.max_projection.is_finite(), "{rep:?}");
            }
        }
        Err(e) => {
            let k = hal::Error::kind(e);
            prop_assert!(kind_known(k), "unknown kind {k:?}");
            match e {
                TrialError::Hal(h) => prop_assert!(rig.errors.contains(h), "Hal({h:?}) was never returned by the rig"),
                TrialError::Action(a) => {
                    prop_assert!(
                        (!a.value.is_finite() || a.value.abs() > MAX_DISPLACEMENT) && action.validate().is_err(),
                        "{a:?}"
                    );
                    prop_assert_eq!(k, ErrorKind::InvalidConfig);
                }
                TrialError::Ik(_) => {
                    // Only a target that overflowed: a finite action with huge steps.
                    prop_assert!(action.flat().iter().any(|v| v.abs() > 1e30), "IK error on action {action:?}");
                    prop_assert_eq!(k, ErrorKind::InvalidConfig);
                }
                TrialError::NonFiniteTelemetry { value, .. } => {
                    prop_assert!(!value.is_finite() && rig.non_finite_telemetry, "{e:?}");
                    prop_assert_eq!(k, ErrorKind::NonFinite);
                }
                TrialError::Monitor(m) => prop_assert_eq!(k, m.check.kind()),
                TrialError::Sizes { .. } | TrialError::OutOfOrder => {
                    return Err(TestCaseError::fail(format!("execute's own loop refused: {e:?}")));
                }
            }
            if rig.starts > 0 {
                // Safe hold: the last command is the start or angles the rig measured, and
                // finite.
                let last = rig.commands.last().copied();
                prop_assert!(last.is_some(), "no command after a started trial failed with {e:?}");
                let last = last.unwrap_or_default();
                prop_assert!(finite3(&last), "last command {last:?} after {e:?}");
                prop_assert!(
                    last == exec.start_angles() || rig.measured.contains(&last),
                    "last command {last:?} after {e:?} is neither the start nor a measured angle"
                );
            } else {
                prop_assert!(rig.commands.is_empty(), "commands sent without a trial started");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// One attempt (`execute`) or a trial with retries (`run_trial`) on a rig that answers
    /// anything: returns in bounded time without panicking; on Ok the series has exactly
    /// `plan.samples` finite samples; on Err the error is typed, explained by what the rig
    /// did, and the rig was last commanded to hold at finite, measured angles.
    #[test]
    fn trial_on_a_rig_that_answers_anything(
        script in script(),
        action in action(),
        policy in (0u8..=MAX_BRIDGE, 0u8..=MAX_RETRIES).prop_map(|(bridge, retries)| FaultPolicy { bridge, retries }),
        velocity in prop_oneof![3 => Just([0.0f32; 3]), 2 => [-4.0f32..4.0, -4.0f32..4.0, -1.0f32..1.0]],
        retry in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let options = ExecOptions { policy, ..ExecOptions::default() };
        let exec = new_exec(ArmModel::default(), TrialPlan::default(), options);
        let exec = exec.map_err(|e| TestCaseError::fail(format!("reference configuration refused: {e:?}")))?;
        let rig = ScriptRig::new(script, [1.4, 0.0, 0.125], velocity, exec.plan().dt);
        let ((rig, result, series, faults), _) = bounded("trial", move || {
            let (mut rig, mut series, mut faults) = (rig, Series::<50>::new(), FaultCounts::ZERO);
            let noise = Xoshiro256PlusPlus::seed_from_u64(seed);
            let result = if retry {
                exec.run_trial(&mut rig, &action, &noise, &mut series, &mut faults)
            } else {
                exec.execute(&mut rig, &action, &mut noise.clone(), &mut series, &mut faults)
            };
            (rig, result, series, faults)
        })?;
        check_trial(&exec, &action, &rig, &result, &series)?;
        let attempts = 1 + u32::from(if retry { policy.retries } else { 0 });
        prop_assert!(rig.starts <= attempts, "{} starts for {attempts} attempts", rig.starts);
        prop_assert!(faults.retries < attempts);
        if retry {
            let expected_failed = match &result {
                Ok(_) => 0,
                Err(e) => u32::from(!hal::Error::kind(e).is_config()),
            };
            prop_assert_eq!(faults.failed_trials, expected_failed, "{:?}", result);
        } else {
            prop_assert_eq!(faults.failed_trials, 0);
        }
    }
}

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
                let cls = classes.to_vec();
                let ((fitted, rand), _) = bounded("score::score", move || {
                    (score::score::<16, 50>(&input, &labels, &cls, alpha), score::score::<16, 50>(&input, &random, &cls, alpha))
                })?;
                let known = classes.iter().all(Option::is_some);
                for s in [fitted, rand] {
                    prop_assert!(s.reward.is_finite() && (-1.0..=1.0).contains(&s.reward), "{s:?}");
                    prop_assert!(s.silhouette.is_finite() && (-1.0..=1.0).contains(&s.silhouette), "{s:?}");
                    match s.f1 {
                        Some(f) => {
                            prop_assert!(known, "F1 with unknown classes");
                            prop_assert!((0.0..=1.0).contains(&f), "{s:?}");
                        }
                        None => {
                            prop_assert!(!known, "no F1 with every class known");
                            prop_assert_eq!(s.reward.to_bits(), s.silhouette.to_bits());
                        }
                    }
                }
            }
        }
    }
}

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
                    prop_assert!((a - b).abs() <= 0.5 * r + 2e-5, "{m:?} read {truth:?} as {p:?}");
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
    let action = Action {
        steps: [[0.2, 0.1, 0.1], [-0.1, -0.2, 0.2], [0.3, 0.0, -0.1]],
    };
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
        hold_when_uninformative: false,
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

/// Regression: for a finite target beyond ~1.8e19 m, `IkSolution::distance` overflowed to
/// `+inf` (the f32 squared norm). It is measured in f64 then; actions are limited to 10 m.
#[test]
fn regression_ik_distance_overflows_for_huge_finite_targets() {
    let arm = ArmModel::default();
    let sol = ik::solve(&arm, &Vec3::new(1e30, 0.0, 0.0), &IkOptions::default()).expect("finite target");
    assert!(arm.within_limits(&sol.angles, 1e-4));
    assert!(sol.distance.is_finite() && sol.distance > 9e29, "{sol:?}");
    let huge = Action {
        steps: [[1e30, 0.0, 0.0], [0.0; 3], [0.0; 3]],
    };
    assert!(huge.validate().is_err());
}

/// Regression: `ArmModel::validate` accepted an arm that reaches nothing above its ground, and
/// `ik::solve`'s fallback pose then left the azimuth range. Both fixed.
#[test]
fn regression_ik_on_an_arm_that_reaches_nothing_left_the_joint_limits() {
    let mut arm = ArmModel {
        ground_height: 3.0,
        ..ArmModel::default()
    };
    arm.joints[0].lower = 0.5;
    arm.joints[0].upper = 1.5;
    assert!(arm.validate().is_err());
    let sol = ik::solve(&arm, &Vec3::new(1.0, 0.0, 0.3), &IkOptions::default()).expect("finite target");
    assert!(arm.within_limits(&sol.angles, 1e-4), "{sol:?}");
}
