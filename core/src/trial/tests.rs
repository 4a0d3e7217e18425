//! Unit tests of the monitored trial, against scripted kinematic rigs.

use super::*;
use crate::hal::{ControlClock, JointServos, ObjectSensor, TrialSetup};
use crate::monitor::Check;
use crate::series::SensorModel;
use crate::testing::KinematicRig;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type Exec = Executor;

/// The reference executor with the frozen-joint check on (the kinematic rig tracks exactly).
fn exec() -> Exec {
    let options = ExecOptions {
        monitor: MonitorLimits {
            frozen_ticks: 24,
            ..MonitorLimits::default()
        },
        sensor: SensorModel::MILLIMETRE,
        ..ExecOptions::default()
    };
    Exec::new::<3, 50>(ArmModel::default(), TrialPlan::default(), options).unwrap()
}

/// A kinematic rig that records the end-effector path and can be told to misbehave.
struct Scripted {
    rig: KinematicRig,
    arm: ArmModel,
    path: [Vec3; 601],
    n: usize,
    /// Joint that does not move, from tick 1.
    stuck: Option<usize>,
    /// Fail `command_angles` at this tick with an actuator fault (`u32::MAX`: never).
    fail_at: u32,
    /// Object readings that are lost, by sample index.
    lost: [bool; 50],
    samples: usize,
    /// Every command received.
    last_command: JointAngles,
    starts: u32,
}

impl hal::ErrorType for Scripted {
    type Error = ErrorKind;
}
impl JointServos for Scripted {
    fn joint_state(&mut self) -> Result<hal::JointState, ErrorKind> {
        Ok(self.rig.joint_state().unwrap_or_default())
    }
    fn command_angles(&mut self, a: &JointAngles) -> Result<(), ErrorKind> {
        self.last_command = *a;
        if self.rig.ticks + 1 == self.fail_at {
            return Err(ErrorKind::ActuatorFault);
        }
        let mut a = *a;
        if let Some(j) = self.stuck {
            a[j] = self.rig.angles[j];
        }
        let _ = self.rig.command_angles(&a);
        Ok(())
    }
}
impl ControlClock for Scripted {
    fn wait_tick(&mut self) -> Result<(), ErrorKind> {
        let _ = self.rig.wait_tick();
        if let Some(p) = self.path.get_mut(self.n) {
            *p = self.arm.forward(&self.rig.angles);
        }
        self.n += 1;
        Ok(())
    }
}
impl ObjectSensor for Scripted {
    fn object_position(&mut self) -> Result<[f32; 3], ErrorKind> {
        let i = self.samples;
        self.samples += 1;
        if self.lost.get(i).copied().unwrap_or(false) {
            return Err(ErrorKind::SensorLost);
        }
        Ok(self.rig.object)
    }
}
impl TrialSetup for Scripted {
    fn start_trial(&mut self, a: &JointAngles) -> Result<(), ErrorKind> {
        let _ = self.rig.start_trial(a);
        self.path[0] = self.arm.forward(a);
        self.n = 1;
        self.samples = 0;
        self.starts += 1;
        Ok(())
    }
}

fn scripted() -> Scripted {
    Scripted {
        rig: KinematicRig {
            object: [1.4, 0.0, 0.125],
            ..Default::default()
        },
        arm: ArmModel::default(),
        path: [Vec3::zeros(); 601],
        n: 0,
        stuck: None,
        fail_at: u32::MAX,
        lost: [false; 50],
        samples: 0,
        last_command: [0.0; 3],
        starts: 0,
    }
}

fn action() -> Action<3> {
    Action::stiff([[0.2, 0.1, 0.1], [-0.1, -0.2, 0.2], [0.3, 0.0, -0.1]])
}

fn run(rig: &mut Scripted, a: &Action<3>, f: &mut FaultCounts) -> Result<TrialReport, TrialError<ErrorKind>> {
    let rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut series = Series::<50>::new();
    exec().run_trial(rig, a, &rng, &mut series, f)
}

#[test]
fn follows_straight_lines_with_exact_sample_count() {
    let mut rec = scripted();
    let plan = TrialPlan::default();
    let mut series = Series::<50>::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut f = FaultCounts::ZERO;
    let rep = exec().execute(&mut rec, &action(), &mut rng, &mut series, &mut f).unwrap();
    assert_eq!(
        (series.len(), rep.ticks, rep.projected_ticks, rep.limited_ticks, rec.n),
        (50, 600, 0, 0, 601)
    );
    for (tick, p) in rec.path.iter().enumerate() {
        let want = plan.target(&action(), tick as u32);
        assert!((p - want).norm() < 2e-5, "tick {tick}: {p:?} vs {want:?}");
    }
    assert!(series.samples().iter().all(|s| *s == [1.4, 0.0, 0.125]));
    assert_eq!(f, FaultCounts::ZERO);
}

#[test]
fn never_exceeds_speed_limit_on_random_actions() {
    let arm = ArmModel::default();
    let plan = TrialPlan::default();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut limited = 0;
    for _ in 0..200 {
        let a = Action::<3>::uniform(&mut rng, -0.5, 0.5);
        let mut rec = scripted();
        let mut f = FaultCounts::ZERO;
        let rep = run(&mut rec, &a, &mut f).unwrap();
        limited += rep.limited_ticks;
        for w in rec.path[..rec.n].windows(2) {
            let speed = (w[1] - w[0]).norm() / plan.dt;
            assert!(speed <= arm.max_effector_speed * 1.0001, "speed {speed} in {a:?}");
        }
    }
    // Projection jumps do happen on random actions, and the limiter handles them.
    assert!(limited > 0);
}

#[test]
fn configuration_errors_are_refused_at_the_entry_point() {
    let e = Executor::new::<3, 10>(ArmModel::default(), TrialPlan::default(), ExecOptions::default());
    assert!(matches!(
        e,
        Err(ConfigError::Plan(PlanError::Capacity { samples: 50, capacity: 10 }))
    ));
    let far = TrialPlan {
        start: [5.0, 0.0, 0.3],
        ..TrialPlan::default()
    };
    let e = Exec::new::<3, 50>(ArmModel::default(), far, ExecOptions::default());
    assert!(matches!(e, Err(ConfigError::StartUnreachable { .. })));
    let fast = ArmModel {
        max_effector_speed: f32::INFINITY,
        ..ArmModel::default()
    };
    assert!(matches!(
        Exec::new::<3, 50>(fast, TrialPlan::default(), ExecOptions::default()),
        Err(ConfigError::Arm(_))
    ));
    let mut inverted = ArmModel::default();
    inverted.joints[0].lower = 2.0;
    assert!(matches!(
        Exec::new::<3, 50>(inverted, TrialPlan::default(), ExecOptions::default()),
        Err(ConfigError::Arm(_))
    ));
    let sensor = ExecOptions {
        sensor: SensorModel {
            resolution: 1001.0,
            noise_sigma: 0.0,
        },
        ..ExecOptions::default()
    };
    assert!(matches!(
        Exec::new::<3, 50>(ArmModel::default(), TrialPlan::default(), sensor),
        Err(ConfigError::Sensor(_))
    ));
    let mut bad = action();
    bad.steps[1][2] = f32::INFINITY;
    let mut f = FaultCounts::ZERO;
    let e = run(&mut scripted(), &bad, &mut f).unwrap_err();
    assert!(matches!(e, TrialError::Action(ActionError::Entry { step: 1, axis: 2, .. })));
    assert_eq!(hal::Error::kind(&e), ErrorKind::InvalidConfig);
    assert_eq!((f.retries, f.failed_trials), (0, 0), "a configuration error is not a failed trial");
}

#[test]
fn a_stalled_joint_is_detected_and_the_arm_is_held_where_it_was_measured() {
    let mut rig = scripted();
    rig.stuck = Some(1);
    let mut f = FaultCounts::ZERO;
    let e = run(&mut rig, &action(), &mut f).unwrap_err();
    assert!(
        matches!(
            e,
            TrialError::Monitor(MonitorFault {
                check: Check::Stuck(1),
                ..
            })
        ),
        "{e:?}"
    );
    assert_eq!((rig.starts, f.retries, f.failed_trials, f.actuator_fault), (3, 2, 1, 3));
    // Safe hold: the last command is the last measured angles.
    assert_eq!(rig.last_command, rig.rig.angles);
}

#[test]
fn a_transient_actuator_fault_is_retried_and_held() {
    let mut rig = scripted();
    rig.fail_at = 100;
    let mut series = Series::<50>::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut f = FaultCounts::ZERO;
    let e = exec().execute(&mut rig, &action(), &mut rng, &mut series, &mut f).unwrap_err();
    assert_eq!(e, TrialError::Hal(ErrorKind::ActuatorFault));
    assert_eq!(rig.last_command, rig.rig.angles, "held at the last measured angles");
    assert_ne!(rig.rig.angles, exec().start_angles(), "the arm had moved");
    // Retried: the fault happens at tick 100 of every attempt here, so all three fail.
    let mut f = FaultCounts::ZERO;
    assert!(run(&mut rig, &action(), &mut f).is_err());
    assert_eq!((f.actuator_fault, f.retries, f.failed_trials), (3, 2, 1));
}

#[test]
fn lost_samples_are_bridged_up_to_the_policy() {
    let mut rig = scripted();
    rig.lost[3] = true;
    rig.lost[4] = true;
    rig.lost[10] = true;
    let mut f = FaultCounts::ZERO;
    run(&mut rig, &action(), &mut f).unwrap();
    assert_eq!((f.sensor_lost, f.bridged, f.retries), (3, 3, 0));
    rig.lost[5] = true;
    let mut f = FaultCounts::ZERO;
    let e = run(&mut rig, &action(), &mut f).unwrap_err();
    assert_eq!(hal::Error::kind(&e), ErrorKind::SensorLost);
    assert_eq!(f.failed_trials, 1);
}
