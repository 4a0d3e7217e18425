//! The host-driven trial: bit-identity with `execute`, calls out of order, faults, sample ticks.
use super::*;
use crate::arm::ArmModel;
use crate::hal::JointServos;
use crate::testing::KinematicRig;
use crate::trajectory::TrialPlan;
use crate::trial::ExecOptions;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn exec() -> Executor {
    let options = ExecOptions {
        sensor: crate::series::SensorModel {
            resolution: 1e-3,
            noise_sigma: 2e-3,
        },
        ..ExecOptions::default()
    };
    Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), options).unwrap()
}

const PUSH: Action<3> = Action::stiff([[0.3, 0.1, -0.2], [0.2, -0.3, 0.1], [-0.1, 0.0, 0.2]]);

/// The host's own loop: a kinematic arm (it is where it was commanded), one call a period.
fn host_loop(m: &mut TrialMachine<3, 50>, noise: &mut Xoshiro256PlusPlus, faults: &mut FaultCounts) -> TrialReport {
    let mut cmd = m.begin(Ok([1.4, 0.0, 0.125]), &mut FaultCounts::default()).unwrap();
    loop {
        let input = TickInput {
            period: Some(1.0 / 240.0),
            joints: JointState {
                angles: cmd,
                rates: [0.0; 3],
            },
            object: Ok([1.4, 0.0, 0.125]),
        };
        match m.tick(&input, noise, faults).unwrap() {
            Step::Command(next) => cmd = next,
            Step::Done(report) => return report,
        }
    }
}

#[test]
fn host_driven_trial_equals_execute_bit_for_bit() {
    let e = exec();
    let (mut faults_a, mut faults_b) = (FaultCounts::ZERO, FaultCounts::ZERO);
    let mut rig = KinematicRig {
        object: [1.4, 0.0, 0.125],
        ..KinematicRig::default()
    };
    let mut out = Series::<50>::new();
    let a = e
        .execute(&mut rig, &PUSH, &mut Xoshiro256PlusPlus::seed_from_u64(5), &mut out, &mut faults_a)
        .unwrap();
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    let b = host_loop(&mut m, &mut Xoshiro256PlusPlus::seed_from_u64(5), &mut faults_b);
    assert_eq!(a, b);
    assert_eq!(b.ticks, 600);
    assert_eq!(m.series(), &out);
    assert_eq!(out.len(), 50);
    assert_eq!(faults_a, faults_b);
    assert!(m.is_over());
    assert_eq!(m.advance(), Err(TrialError::OutOfOrder), "nothing is accepted after the end");
}

#[test]
fn regression_object_due_is_known_before_the_tick_and_only_sample_ticks_read_the_sensor() {
    let e = exec();
    let mut reference = e.trial::<3, 50>(&PUSH).unwrap();
    let expected = host_loop(
        &mut reference,
        &mut Xoshiro256PlusPlus::seed_from_u64(5),
        &mut FaultCounts::default(),
    );
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    let (mut noise, mut faults) = (Xoshiro256PlusPlus::seed_from_u64(5), FaultCounts::ZERO);
    let mut cmd = m.begin(Ok([1.4, 0.0, 0.125]), &mut faults).unwrap();
    let mut reads = 0;
    let report = loop {
        let due = m.object_due();
        reads += usize::from(due);
        let input = TickInput {
            period: Some(1.0 / 240.0),
            joints: JointState {
                angles: cmd,
                rates: [0.0; 3],
            },
            // Off a sample tick the reading must not matter: a lost one is passed.
            object: if due { Ok([1.4, 0.0, 0.125]) } else { Err(ErrorKind::SensorLost) },
        };
        match m.tick(&input, &mut noise, &mut faults).unwrap() {
            Step::Command(next) => cmd = next,
            Step::Done(report) => break report,
        }
    };
    assert_eq!(report, expected);
    assert_eq!((reads, m.series()), (50, reference.series()));
    assert_eq!(faults, FaultCounts::ZERO);
    assert!(!m.object_due());
}

#[test]
fn a_bad_start_reading_is_counted_and_a_period_of_zero_is_a_fault() {
    let e = exec();
    for (reading, counted) in [
        (
            Ok([f32::NAN, 0.0, 0.125]),
            FaultCounts {
                non_finite: 1,
                ..FaultCounts::ZERO
            },
        ),
        (
            Ok([1e30, 0.0, 0.125]),
            FaultCounts {
                out_of_range: 1,
                ..FaultCounts::ZERO
            },
        ),
        (
            Err(ErrorKind::SensorLost),
            FaultCounts {
                sensor_lost: 1,
                ..FaultCounts::ZERO
            },
        ),
    ] {
        let mut faults = FaultCounts::ZERO;
        e.trial::<3, 50>(&PUSH).unwrap().begin(reading, &mut faults).unwrap();
        assert_eq!(faults, counted, "{reading:?}");
    }
    for period in [0.0, -1.0 / 240.0, f32::NAN, f32::INFINITY, 1.0] {
        let mut m = e.trial::<3, 50>(&PUSH).unwrap();
        m.begin(Ok([1.4, 0.0, 0.125]), &mut FaultCounts::default()).unwrap();
        assert!(
            matches!(m.period(Some(period)), Err(TrialError::Monitor(f)) if f.check == crate::monitor::Check::Period),
            "period {period}"
        );
    }
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    m.begin(Ok([1.4, 0.0, 0.125]), &mut FaultCounts::default()).unwrap();
    assert_eq!(m.period(Some(1.0 / 240.0)), Ok(()));
}

#[test]
fn calls_out_of_order_end_the_trial() {
    let e = exec();
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    assert_eq!(m.period(None), Err(TrialError::OutOfOrder), "period before begin");
    assert!(m.is_over());
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    m.begin(Ok([1.4, 0.0, 0.125]), &mut FaultCounts::default()).unwrap();
    let state = KinematicRig::default().joint_state().unwrap();
    assert_eq!(m.joints(&state), Err(TrialError::OutOfOrder), "joints before period");
    assert!(e.trial::<3, 50>(&Action::stiff([[f32::NAN; 3]; 3])).is_err());
    assert!(matches!(
        e.trial::<2, 50>(&Action::stiff([[0.0; 3]; 2])),
        Err(TrialError::Sizes { .. })
    ));
}

#[test]
fn a_fault_ends_the_trial_with_the_last_good_angles_as_the_hold() {
    let e = exec();
    let mut m = e.trial::<3, 50>(&PUSH).unwrap();
    let mut cmd = m.begin(Ok([1.4, 0.0, 0.125]), &mut FaultCounts::default()).unwrap();
    let (mut noise, mut faults) = (Xoshiro256PlusPlus::seed_from_u64(1), FaultCounts::ZERO);
    for _ in 0..10 {
        let input = TickInput {
            period: None,
            joints: JointState {
                angles: cmd,
                rates: [0.0; 3],
            },
            object: Ok([1.4, 0.0, 0.125]),
        };
        let Step::Command(next) = m.tick(&input, &mut noise, &mut faults).unwrap() else {
            panic!("done early")
        };
        cmd = next;
    }
    let good = m.hold_angles();
    let bad = TickInput {
        period: None,
        joints: JointState {
            angles: [f32::NAN, 0.0, 0.0],
            rates: [0.0; 3],
        },
        object: Ok([1.4, 0.0, 0.125]),
    };
    let err = m.tick(&bad, &mut noise, &mut faults).unwrap_err();
    assert!(matches!(err, TrialError::NonFiniteTelemetry { tick: 11, .. }), "{err:?}");
    assert_eq!(m.hold_angles(), good);
    assert!(good.iter().all(|a| a.is_finite()));
    assert!(m.is_over());
}

/// A slow servo: each tick the joints move at most `step` rad towards the last command, so a
/// stiff arm's command runs far ahead of where it is; the object rests at the shipped start.
/// Returns the report and, per tick, the measured angles, the command and the clearance.
fn slow_servo_trial(action: &Action<3>, step: f32) -> (TrialReport, [[f32; 7]; 600]) {
    let e = exec();
    let mut m = e.trial::<3, 50>(action).unwrap();
    let (mut noise, mut faults) = (Xoshiro256PlusPlus::seed_from_u64(3), FaultCounts::ZERO);
    let mut at = m.start_angles();
    let mut cmd = m.begin(Ok([1.4, 0.0, 0.125]), &mut faults).unwrap();
    let mut log = [[0.0f32; 7]; 600];
    for row in &mut log {
        for (a, c) in at.iter_mut().zip(&cmd) {
            *a += (c - *a).clamp(-step, step);
        }
        let input = TickInput {
            period: Some(1.0 / 240.0),
            joints: JointState {
                angles: at,
                rates: [0.0; 3],
            },
            object: Ok([1.4, 0.0, 0.125]),
        };
        let step = m.tick(&input, &mut noise, &mut faults).unwrap();
        let clearance = m.monitor.clearance(&e.arm, &at).unwrap_or(0.0);
        match step {
            Step::Command(next) => cmd = next,
            Step::Done(report) => return (report, log),
        }
        *row = [at[0], at[1], at[2], cmd[0], cmd[1], cmd[2], clearance];
    }
    panic!("the trial did not end in 600 ticks");
}

/// The largest |command - measured| over the ticks within `zone` of the object.
fn lead_used(log: &[[f32; 7]], zone: f32) -> f32 {
    let near = log.iter().filter(|r| r[6] <= zone);
    near.flat_map(|r| (0..3).map(move |j| (r[j + 3] - r[j]).abs())).fold(0.0, f32::max)
}

#[test]
fn compliant_commands_stay_within_the_lead_of_the_measured_angles_near_the_object() {
    let zone = ExecOptions::default().monitor.contact_clearance;
    let push = [[0.3, 0.0, -0.17], [0.3, 0.0, 0.0], [0.0; 3]];
    let (stiff, stiff_log) = slow_servo_trial(&Action::stiff(push), 0.002);
    let lead = 0.004;
    let (soft, soft_log) = slow_servo_trial(&Action { steps: push, lead }, 0.002);
    assert!(
        stiff_log.iter().filter(|r| r[6] <= zone).count() > 50,
        "the push comes near the cube"
    );
    assert!(lead_used(&stiff_log, zone) > 10.0 * lead, "a stiff command runs ahead of the arm");
    assert_eq!(stiff.held_back_ticks, 0);
    assert!(lead_used(&soft_log, zone) <= lead * (1.0 + 1e-5), "{}", lead_used(&soft_log, zone));
    assert!(soft.held_back_ticks > 50 && soft.min_clearance <= zone, "{soft:?}");
}

#[test]
fn a_compliant_action_that_stays_clear_of_the_object_is_the_stiff_one_bit_for_bit() {
    let lift = [[-0.2, 0.0, 0.3], [0.0, 0.2, 0.1], [0.0; 3]];
    let (stiff, stiff_log) = slow_servo_trial(&Action::stiff(lift), 0.002);
    let (soft, soft_log) = slow_servo_trial(&Action { steps: lift, lead: 1e-4 }, 0.002);
    let zone = ExecOptions::default().monitor.contact_clearance;
    assert!(soft.min_clearance > zone, "the lift stays clear: {soft:?}");
    assert_eq!(soft.held_back_ticks, 0);
    assert!(
        soft.lead_margin > 0.0 && soft.lead_margin.is_finite(),
        "the lead had work, far away"
    );
    assert_eq!(
        stiff,
        TrialReport {
            lead_margin: stiff.lead_margin,
            ..soft
        }
    );
    assert!(
        stiff_log
            .iter()
            .zip(&soft_log)
            .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits))
    );
}

#[test]
fn a_compliant_joint_turning_fast_gets_no_lead_in_its_direction_of_motion() {
    let push = Action {
        steps: [[0.3, 0.0, -0.17], [0.3, 0.0, 0.0], [0.0; 3]],
        lead: 0.004,
    };
    let fast = 1.1 * LEAD_RATE_SHARE * ExecOptions::default().monitor.max_joint_rate;
    for sign in [1.0f32, -1.0] {
        let e = exec();
        let mut m = e.trial::<3, 50>(&push).unwrap();
        let (mut noise, mut faults) = (Xoshiro256PlusPlus::seed_from_u64(3), FaultCounts::ZERO);
        let mut cmd = m.begin(Ok([1.4, 0.0, 0.125]), &mut faults).unwrap();
        let mut held = 0;
        for _ in 0..400 {
            // The arm is where it was told to be, its shoulder reported turning fast.
            let at = cmd;
            let input = TickInput {
                period: Some(1.0 / 240.0),
                joints: JointState {
                    angles: at,
                    rates: [0.0, sign * fast, 0.0],
                },
                object: Ok([1.4, 0.0, 0.125]),
            };
            let step = m.tick(&input, &mut noise, &mut faults);
            let Ok(Step::Command(next)) = step else {
                panic!("{step:?} at {at:?}")
            };
            if m.monitor.clearance(&e.arm, &at).is_some_and(|d| d <= 0.3) {
                assert!(sign * (next[1] - at[1]) <= 0.0, "shoulder pushed on at {} rad/s", sign * fast);
                held += 1;
            }
            cmd = next;
        }
        assert!(held > 10, "only {held} ticks near the cube");
    }
}
