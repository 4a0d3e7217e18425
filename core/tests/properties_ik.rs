//! Property tests of inverse kinematics against requirement F-7 (docs/requirements.md): IK on
//! any target and on any accepted arm never panics, never hangs, every error typed.

mod common;

use causal_probe_core::Vec3;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::ik::{self, IkError, IkOptions};
use causal_probe_core::trajectory::Action;
use common::strategies::{arm_model, coordinate, reference_joints};
use common::{bounded, finite3};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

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
// Findings: minimal failing inputs found by the properties above, fixed, kept as regression
// tests named after the bug
// ---------------------------------------------------------------------------------------------

/// Regression: for a finite target beyond ~1.8e19 m, `IkSolution::distance` overflowed to
/// `+inf` (the f32 squared norm). It is measured in f64 then; actions are limited to 10 m.
#[test]
fn regression_ik_distance_overflows_for_huge_finite_targets() {
    let arm = ArmModel::default();
    let sol = ik::solve(&arm, &Vec3::new(1e30, 0.0, 0.0), &IkOptions::default()).expect("finite target");
    assert!(arm.within_limits(&sol.angles, 1e-4));
    assert!(sol.distance.is_finite() && sol.distance > 9e29, "{sol:?}");
    let huge = Action::stiff([[1e30, 0.0, 0.0], [0.0; 3], [0.0; 3]]);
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
