//! Proptest strategies shared by the core's property tests (F-7, docs/requirements.md): the
//! nasty floats, counts, actions, arms, plans and the options of every part of the core.

use super::KINDS;
use causal_probe_core::arm::{ArmModel, JointAngles, JointLimit};
use causal_probe_core::cem::CemOptions;
use causal_probe_core::fault::{FaultPolicy, MAX_STALL_TICKS, MonitorLimits};
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::ik::IkOptions;
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::LearnerOptions;
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::ExecOptions;
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------------

/// The nasty values: non-finite, huge, tiny, signed zeros, extremes.
pub fn special() -> impl Strategy<Value = f32> {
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
pub fn wild() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => special(),
        2 => any::<f32>(),
        2 => -1e6f32..1e6,
        2 => -2.0f32..2.0,
    ]
}

/// `s` usually, a wild float sometimes (so a struct of many fields is often fully valid).
pub fn or_wild<S: Strategy<Value = f32> + 'static>(s: S) -> BoxedStrategy<f32> {
    prop_oneof![30 => s, 1 => wild()].boxed()
}

/// A count: usually in `usual`, sometimes anything.
pub fn count(usual: std::ops::RangeInclusive<usize>) -> BoxedStrategy<usize> {
    prop_oneof![20 => usual, 1 => 0usize..=64, 1 => any::<usize>()].boxed()
}

pub fn kind() -> impl Strategy<Value = ErrorKind> {
    prop::sample::select(KINDS.to_vec())
}

pub fn wild3() -> impl Strategy<Value = [f32; 3]> {
    [wild(), wild(), wild()]
}

/// An action: usually inside the CEM box, sometimes with huge or non-finite entries.
pub fn action() -> impl Strategy<Value = Action<3>> {
    let entry = prop_oneof![40 => -0.5f32..0.5, 1 => wild()];
    [
        [entry.clone(), entry.clone(), entry.clone()],
        [entry.clone(), entry.clone(), entry.clone()],
        [entry.clone(), entry.clone(), entry],
    ]
    .prop_map(Action::stiff)
}

/// A moderate, finite action (|entry| <= 0.5).
pub fn tame_action() -> impl Strategy<Value = Action<3>> {
    let e = -0.5f32..0.5;
    [
        [e.clone(), e.clone(), e.clone()],
        [e.clone(), e.clone(), e.clone()],
        [e.clone(), e.clone(), e],
    ]
    .prop_map(Action::stiff)
}

/// Joint angles uniformly inside the reference arm's ranges.
pub fn reference_joints() -> impl Strategy<Value = JointAngles> {
    let arm = ArmModel::default();
    let j = arm.joints;
    [j[0].lower..=j[0].upper, j[1].lower..=j[1].upper, j[2].lower..=j[2].upper]
}

/// An IK target coordinate.
pub fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => -3.0f32..3.0,
        3 => -99.9f32..99.9,
        1 => special(),
        1 => any::<f32>(),
    ]
}

pub fn joint_limit(lower: std::ops::Range<f32>, upper: std::ops::Range<f32>, torque: f32) -> impl Strategy<Value = JointLimit> {
    (or_wild(lower), or_wild(upper), or_wild(1.0f32..torque)).prop_map(|(lower, upper, max_torque)| JointLimit { lower, upper, max_torque })
}

/// An arm model: the reference arm perturbed, each field sometimes wild.
pub fn arm_model() -> impl Strategy<Value = ArmModel> {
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
pub fn trial_plan() -> impl Strategy<Value = TrialPlan> {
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
pub fn executor_plan() -> impl Strategy<Value = TrialPlan> {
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

pub fn sensor_model() -> impl Strategy<Value = SensorModel> {
    let resolution = prop_oneof![3 => Just(0.0f32), 6 => 1e-6f32..=1.0, 1 => wild()];
    let noise = prop_oneof![3 => Just(0.0f32), 6 => 0.0f32..=1.0, 1 => wild()];
    (resolution, noise).prop_map(|(resolution, noise_sigma)| SensorModel { resolution, noise_sigma })
}

#[allow(clippy::needless_update)] // robust to fields added later
pub fn monitor_limits() -> impl Strategy<Value = MonitorLimits> {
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

pub fn fault_policy() -> impl Strategy<Value = FaultPolicy> {
    (
        prop_oneof![8 => 0u8..=16, 1 => any::<u8>()],
        prop_oneof![8 => 0u8..=8, 1 => any::<u8>()],
    )
        .prop_map(|(bridge, retries)| FaultPolicy { bridge, retries })
}

pub fn exec_options() -> impl Strategy<Value = ExecOptions> {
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
pub fn kmeans_options() -> impl Strategy<Value = KMeansOptions> {
    (
        prop_oneof![12 => 1u32..=6, 2 => 0u32..=70, 1 => any::<u32>()],
        prop_oneof![12 => 1u32..=40, 2 => 0u32..=210, 1 => any::<u32>()],
        prop_oneof![10 => 0.0f32..=1e-3, 2 => 0.0f32..=1.0, 1 => wild()],
    )
        .prop_map(|(restarts, max_iterations, tolerance)| KMeansOptions {
            clusters: 2,
            restarts,
            max_iterations,
            tolerance,
        })
}

pub fn cem_options() -> impl Strategy<Value = CemOptions> {
    (
        prop_oneof![12 => -1.0f32..0.0, 1 => wild()],
        prop_oneof![12 => 0.01f32..1.0, 1 => wild()],
        prop_oneof![12 => 0.0f32..=1.0, 1 => wild()],
        prop_oneof![12 => 0usize..=4, 1 => any::<usize>()],
        prop_oneof![12 => 0.0f32..=1.0, 1 => wild()],
        prop_oneof![12 => 0.0f32..0.1, 1 => wild()],
        any::<bool>(),
        (
            any::<bool>(),
            prop_oneof![12 => 1e-4f32..0.01, 1 => wild()],
            prop_oneof![12 => 0.01f32..=1.0, 1 => wild()],
        ),
    )
        .prop_map(
            |(
                low,
                high,
                elite_fraction,
                min_elites,
                smoothing,
                sigma_floor,
                hold_when_uninformative,
                (search_lead, lead_low, lead_high),
            )| {
                CemOptions {
                    low,
                    high,
                    elite_fraction,
                    min_elites,
                    smoothing,
                    sigma_floor,
                    hold_when_uninformative,
                    search_lead,
                    lead_low,
                    lead_high,
                }
            },
        )
}

/// Learner options: usually a small valid configuration (one step costs milliseconds),
/// sometimes any value of any field.
#[allow(clippy::needless_update)] // robust to fields added later
pub fn learner_options() -> impl Strategy<Value = LearnerOptions> {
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
        any::<bool>(),
    );
    (counts, reals, rest).prop_map(
        |(
            (iterations, actions, environments, first_actions, rescore),
            (alpha, target_reward),
            (kmeans, cem, keep_best, max_consecutive_failures, draw_retries, reward_within_groups),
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
            reward_within_groups,
        },
    )
}
