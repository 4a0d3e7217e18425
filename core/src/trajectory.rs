//! An action (W end-effector displacement vectors) and its execution as one trial.
//!
//! [`execute`] runs a trial against the per-trial HAL traits: the end-effector target moves in
//! a straight line over each segment, then is held; IK runs every control tick (projecting
//! unreachable targets); the joint command is rate-limited so the commanded end effector
//! never moves faster than the arm's speed limit; the object is sampled through the sensor
//! model at the plan's ticks.

use crate::Vec3;
use crate::arm::{ArmModel, JOINT_NAMES, JointAngles};
use crate::hal::{self, ErrorKind, TrialRig};
use crate::ik::{self, IkError, IkOptions};
use crate::series::{SensorModel, Series};
use rand_core::Rng;

/// Most control ticks one trial may have (a bound for every loop of a trial).
pub const MAX_TICKS: u32 = 1 << 20;
/// Bisection steps of the speed limiter.
const LIMITER_STEPS: u32 = 24;

/// An action: `W` end-effector displacement vectors (m), executed one after the other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Action<const W: usize> {
    /// Displacements `[dx, dy, dz]`, one per segment.
    pub steps: [[f32; 3]; W],
}

impl<const W: usize> Default for Action<W> {
    fn default() -> Self {
        Self { steps: [[0.0; 3]; W] }
    }
}

/// A non-finite entry of an action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionError {
    /// Which displacement vector.
    pub step: usize,
    /// Which coordinate (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The value.
    pub value: f32,
}

impl<const W: usize> Action<W> {
    /// The action's parameters as one flat slice (`3 W` values).
    pub fn flat(&self) -> &[f32] {
        self.steps.as_flattened()
    }

    /// The action's parameters, mutable.
    pub fn flat_mut(&mut self) -> &mut [f32] {
        self.steps.as_flattened_mut()
    }

    /// Checks every entry is finite.
    ///
    /// # Errors
    /// [`ActionError`] naming the first bad entry.
    pub fn validate(&self) -> Result<(), ActionError> {
        for (step, v) in self.steps.iter().enumerate() {
            for (axis, &value) in v.iter().enumerate() {
                if !value.is_finite() {
                    return Err(ActionError { step, axis, value });
                }
            }
        }
        Ok(())
    }
}

/// Timing and start of a trial (SCENARIO.md, "An action and a trial").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialPlan {
    /// End-effector start (m).
    pub start: [f32; 3],
    /// Control period (s).
    pub dt: f32,
    /// Ticks per displacement segment.
    pub segment_ticks: u32,
    /// Ticks the final target is held.
    pub hold_ticks: u32,
    /// The object is sampled after every `sample_every` ticks.
    pub sample_every: u32,
    /// Samples per series.
    pub samples: usize,
}

impl Default for TrialPlan {
    /// 240 Hz, 0.5 s per segment, 1.0 s hold, 20 Hz sampling: 50 samples.
    fn default() -> Self {
        Self {
            start: [1.0, 0.0, 0.3],
            dt: 1.0 / 240.0,
            segment_ticks: 120,
            hold_ticks: 240,
            sample_every: 12,
            samples: 50,
        }
    }
}

/// What is wrong with a trial plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlanError {
    /// A field is not finite or not positive.
    Field {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The samples do not fit in the trial: `samples * sample_every > ticks`.
    SamplesExceedTrial {
        /// Requested samples.
        samples: usize,
        /// Ticks between samples.
        sample_every: u32,
        /// Ticks in the trial.
        ticks: u32,
    },
    /// The trial is longer than [`MAX_TICKS`].
    TooLong {
        /// Ticks in the trial.
        ticks: u64,
    },
    /// More samples than the series capacity.
    Capacity {
        /// Requested samples.
        samples: usize,
        /// Capacity `T`.
        capacity: usize,
    },
}

impl core::fmt::Display for PlanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Field { field, value } => write!(f, "trial field `{field}` must be finite and > 0, got {value}"),
            Self::SamplesExceedTrial {
                samples,
                sample_every,
                ticks,
            } => {
                write!(
                    f,
                    "{samples} samples every {sample_every} ticks do not fit in a trial of {ticks} ticks"
                )
            }
            Self::TooLong { ticks } => write!(f, "trial of {ticks} ticks exceeds the limit of {MAX_TICKS}"),
            Self::Capacity { samples, capacity } => {
                write!(f, "{samples} samples per series exceed the compiled capacity of {capacity}")
            }
        }
    }
}

impl TrialPlan {
    /// Ticks in a trial of `segments` segments.
    pub fn total_ticks(&self, segments: usize) -> u64 {
        segments as u64 * u64::from(self.segment_ticks) + u64::from(self.hold_ticks)
    }

    /// Checks the plan for `W` segments and series of capacity `T`.
    ///
    /// # Errors
    /// [`PlanError`] naming the bad field or the misfit.
    pub fn validate<const W: usize, const T: usize>(&self) -> Result<(), PlanError> {
        for (field, value) in self.start.iter().map(|&v| ("start", v)).chain([("dt", self.dt)]) {
            if !value.is_finite() {
                return Err(PlanError::Field { field, value });
            }
        }
        for (field, value) in [
            ("dt", self.dt),
            ("segment_ticks", self.segment_ticks as f32),
            ("sample_every", self.sample_every as f32),
            ("samples", self.samples as f32),
        ] {
            if value <= 0.0 {
                return Err(PlanError::Field { field, value });
            }
        }
        let ticks = self.total_ticks(W);
        if ticks > u64::from(MAX_TICKS) {
            return Err(PlanError::TooLong { ticks });
        }
        if self.samples as u64 * u64::from(self.sample_every) > ticks {
            return Err(PlanError::SamplesExceedTrial {
                samples: self.samples,
                sample_every: self.sample_every,
                ticks: ticks as u32,
            });
        }
        if self.samples > T {
            return Err(PlanError::Capacity {
                samples: self.samples,
                capacity: T,
            });
        }
        Ok(())
    }

    /// The straight-line end-effector target after `tick` ticks (tick 0 = start).
    pub fn target<const W: usize>(&self, action: &Action<W>, tick: u32) -> Vec3 {
        let mut p = Vec3::from(self.start);
        let mut remaining = tick;
        for step in action.steps.iter() {
            let d = Vec3::from(*step);
            if remaining >= self.segment_ticks {
                p += d;
                remaining -= self.segment_ticks;
            } else {
                return p + d * (remaining as f32 / self.segment_ticks as f32);
            }
        }
        p
    }
}

/// Which piece of telemetry was bad.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Telemetry {
    /// A joint angle (index into `[azimuth, shoulder, elbow]`).
    JointAngle(usize),
    /// A joint rate.
    JointRate(usize),
    /// An object coordinate (0 = x, 1 = y, 2 = z).
    Object(usize),
}

/// Why a trial failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrialError<E> {
    /// The rig reported an error.
    Hal(E),
    /// The action has a non-finite entry.
    Action(ActionError),
    /// The plan does not fit.
    Plan(PlanError),
    /// The start point cannot be reached without projection.
    StartUnreachable {
        /// How far the nearest reachable point is (m).
        distance: f32,
    },
    /// IK failed.
    Ik(IkError),
    /// Telemetry came back NaN or infinite.
    NonFiniteTelemetry {
        /// What was read.
        what: Telemetry,
        /// The tick it was read at.
        tick: u32,
        /// Its value.
        value: f32,
    },
}

impl<E: hal::Error> hal::Error for TrialError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Hal(e) => e.kind(),
            Self::NonFiniteTelemetry { .. } | Self::Action(_) => ErrorKind::NonFinite,
            Self::Ik(_) => ErrorKind::NonFinite,
            Self::Plan(_) | Self::StartUnreachable { .. } => ErrorKind::OutOfRange,
        }
    }
}

impl<E: core::fmt::Debug> core::fmt::Display for TrialError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Hal(e) => write!(f, "rig error: {e:?}"),
            Self::Action(a) => write!(f, "action step {} axis {} is not finite ({})", a.step, a.axis, a.value),
            Self::Plan(p) => write!(f, "{p}"),
            Self::StartUnreachable { distance } => write!(f, "trial start is {distance} m outside the reachable set"),
            Self::Ik(e) => write!(f, "{e}"),
            Self::NonFiniteTelemetry { what, tick, value } => {
                let name = match what {
                    Telemetry::JointAngle(j) | Telemetry::JointRate(j) => JOINT_NAMES.get(*j).copied().unwrap_or("?"),
                    Telemetry::Object(a) => ["x", "y", "z"].get(*a).copied().unwrap_or("?"),
                };
                write!(f, "non-finite telemetry {what:?} ({name}) = {value} at tick {tick}")
            }
        }
    }
}

/// What happened during a successful trial.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialReport {
    /// Ticks whose target was outside the reachable set.
    pub projected_ticks: u32,
    /// Largest projection distance (m).
    pub max_projection: f32,
    /// Ticks whose command the speed limiter shortened.
    pub limited_ticks: u32,
    /// Largest difference between a commanded and a read-back joint angle (rad), at each tick.
    pub max_tracking_error: f32,
    /// Ticks run.
    pub ticks: u32,
}

/// Options of [`execute`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExecOptions {
    /// IK options.
    pub ik: IkOptions,
    /// The sensor model applied to object readings.
    pub sensor: SensorModel,
}

/// Joint command at most `max_step` (m) of end-effector travel from `from` towards `to`.
fn limit_step(arm: &ArmModel, from: &JointAngles, from_p: &Vec3, to: &JointAngles, max_step: f32) -> JointAngles {
    let lerp = |s: f32| -> JointAngles {
        let mut q = *from;
        for (qj, &tj) in q.iter_mut().zip(to.iter()) {
            *qj += s * (tj - *qj);
        }
        q
    };
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..LIMITER_STEPS {
        let mid = 0.5 * (lo + hi);
        if (arm.forward(&lerp(mid)) - from_p).norm() <= max_step {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lerp(lo)
}

/// Runs one trial of `action` on `rig` and records the object's series into `out`.
///
/// `noise` drives the sensor noise (unused when its sigma is 0).
///
/// # Errors
/// [`TrialError`]: a bad action or plan, an unreachable start, non-finite telemetry, or the
/// rig's own error (with its [`ErrorKind`]).
pub fn execute<R, N, const W: usize, const T: usize>(
    rig: &mut R,
    arm: &ArmModel,
    plan: &TrialPlan,
    options: &ExecOptions,
    action: &Action<W>,
    noise: &mut N,
    out: &mut Series<T>,
) -> Result<TrialReport, TrialError<R::Error>>
where
    R: TrialRig + ?Sized,
    N: Rng + ?Sized,
{
    action.validate().map_err(TrialError::Action)?;
    plan.validate::<W, T>().map_err(TrialError::Plan)?;
    out.clear();
    let start = ik::solve(arm, &Vec3::from(plan.start), &options.ik).map_err(TrialError::Ik)?;
    if start.projected {
        return Err(TrialError::StartUnreachable { distance: start.distance });
    }
    rig.start_trial(&start.angles).map_err(TrialError::Hal)?;
    let mut report = TrialReport::default();
    let mut cmd = start.angles;
    let mut cmd_p = start.reached;
    let max_step = arm.max_effector_speed * plan.dt;
    let ticks = plan.total_ticks(W) as u32; // <= MAX_TICKS, checked by validate
    for tick in 1..=ticks.min(MAX_TICKS) {
        let target = plan.target(action, tick);
        let sol = ik::solve(arm, &target, &options.ik).map_err(TrialError::Ik)?;
        if sol.projected {
            report.projected_ticks += 1;
            report.max_projection = report.max_projection.max(sol.distance);
        }
        if (sol.reached - cmd_p).norm() > max_step {
            cmd = limit_step(arm, &cmd, &cmd_p, &sol.angles, max_step);
            cmd_p = arm.forward(&cmd);
            report.limited_ticks += 1;
        } else {
            cmd = sol.angles;
            cmd_p = sol.reached;
        }
        rig.command_angles(&cmd).map_err(TrialError::Hal)?;
        rig.wait_tick().map_err(TrialError::Hal)?;
        let state = rig.joint_state().map_err(TrialError::Hal)?;
        for (j, (&a, &r)) in state.angles.iter().zip(state.rates.iter()).enumerate() {
            if !a.is_finite() {
                return Err(TrialError::NonFiniteTelemetry {
                    what: Telemetry::JointAngle(j),
                    tick,
                    value: a,
                });
            }
            if !r.is_finite() {
                return Err(TrialError::NonFiniteTelemetry {
                    what: Telemetry::JointRate(j),
                    tick,
                    value: r,
                });
            }
        }
        let tracking = state
            .angles
            .iter()
            .zip(cmd.iter())
            .map(|(a, c)| (a - c).abs())
            .fold(0.0f32, f32::max);
        report.max_tracking_error = report.max_tracking_error.max(tracking);
        if tick % plan.sample_every == 0 && out.len() < plan.samples {
            let p = rig.object_position().map_err(TrialError::Hal)?;
            for (axis, &value) in p.iter().enumerate() {
                if !value.is_finite() {
                    return Err(TrialError::NonFiniteTelemetry {
                        what: Telemetry::Object(axis),
                        tick,
                        value,
                    });
                }
            }
            // Capacity was checked by validate: a full series cannot happen here.
            let _ = out.push(options.sensor.measure(p, noise));
        }
        report.ticks = tick;
    }
    Ok(report)
}

/// A kinematic test double: perfect servos (the arm is where it was commanded), a fixed object.
///
/// Useful to check trajectories without physics, and as a template for a rig.
#[derive(Clone, Copy, Debug, Default)]
pub struct KinematicRig {
    /// Current joint angles.
    pub angles: JointAngles,
    /// Last commanded angles.
    pub command: JointAngles,
    /// The object's position.
    pub object: [f32; 3],
    /// Ticks run.
    pub ticks: u32,
}

impl hal::ErrorType for KinematicRig {
    type Error = core::convert::Infallible;
}

impl hal::JointServos for KinematicRig {
    fn joint_state(&mut self) -> Result<hal::JointState, Self::Error> {
        Ok(hal::JointState {
            angles: self.angles,
            rates: [0.0; 3],
        })
    }
    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), Self::Error> {
        self.command = *angles;
        Ok(())
    }
}

impl hal::ControlClock for KinematicRig {
    fn wait_tick(&mut self) -> Result<(), Self::Error> {
        self.angles = self.command;
        self.ticks += 1;
        Ok(())
    }
}

impl hal::ObjectSensor for KinematicRig {
    fn object_position(&mut self) -> Result<[f32; 3], Self::Error> {
        Ok(self.object)
    }
}

impl hal::TrialSetup for KinematicRig {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), Self::Error> {
        self.angles = *arm_angles;
        self.command = *arm_angles;
        self.ticks = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hal::{ControlClock, JointServos, ObjectSensor, TrialSetup};
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Kinematic rig that records the end-effector path.
    struct Recorder {
        rig: KinematicRig,
        arm: ArmModel,
        path: [Vec3; 601],
        n: usize,
    }

    impl hal::ErrorType for Recorder {
        type Error = core::convert::Infallible;
    }
    impl JointServos for Recorder {
        fn joint_state(&mut self) -> Result<hal::JointState, Self::Error> {
            self.rig.joint_state()
        }
        fn command_angles(&mut self, a: &JointAngles) -> Result<(), Self::Error> {
            self.rig.command_angles(a)
        }
    }
    impl ControlClock for Recorder {
        fn wait_tick(&mut self) -> Result<(), Self::Error> {
            self.rig.wait_tick()?;
            self.path[self.n] = self.arm.forward(&self.rig.angles);
            self.n += 1;
            Ok(())
        }
    }
    impl ObjectSensor for Recorder {
        fn object_position(&mut self) -> Result<[f32; 3], Self::Error> {
            self.rig.object_position()
        }
    }
    impl TrialSetup for Recorder {
        fn start_trial(&mut self, a: &JointAngles) -> Result<(), Self::Error> {
            self.rig.start_trial(a)?;
            self.path[0] = self.arm.forward(a);
            self.n = 1;
            Ok(())
        }
    }

    fn recorder() -> Recorder {
        let arm = ArmModel::default();
        Recorder {
            rig: KinematicRig {
                object: [1.4, 0.0, 0.125],
                ..Default::default()
            },
            arm,
            path: [Vec3::zeros(); 601],
            n: 0,
        }
    }

    #[test]
    fn follows_straight_lines_with_exact_sample_count() {
        let mut rec = recorder();
        let arm = rec.arm;
        let plan = TrialPlan::default();
        let action = Action {
            steps: [[0.2, 0.1, 0.1], [-0.1, -0.2, 0.2], [0.3, 0.0, -0.1]],
        };
        let mut series = Series::<50>::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let rep = execute(&mut rec, &arm, &plan, &ExecOptions::default(), &action, &mut rng, &mut series).unwrap();
        assert_eq!(series.len(), 50);
        assert_eq!(rep.ticks, 600);
        assert_eq!(rep.projected_ticks, 0);
        assert_eq!(rep.limited_ticks, 0);
        assert_eq!(rec.n, 601);
        for (tick, p) in rec.path.iter().enumerate() {
            let want = plan.target(&action, tick as u32);
            assert!((p - want).norm() < 2e-5, "tick {tick}: {p:?} vs {want:?}");
        }
        assert!(series.samples().iter().all(|s| *s == [1.4, 0.0, 0.125]));
    }

    #[test]
    fn never_exceeds_speed_limit_on_random_actions() {
        let arm = ArmModel::default();
        let plan = TrialPlan::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut limited = 0;
        for _ in 0..200 {
            let mut action = Action::<3>::default();
            for v in action.flat_mut() {
                *v = crate::rng::uniform(&mut rng, -0.5, 0.5);
            }
            let mut rec = recorder();
            let mut series = Series::<50>::new();
            let rep = execute(&mut rec, &arm, &plan, &ExecOptions::default(), &action, &mut rng, &mut series).unwrap();
            limited += rep.limited_ticks;
            for w in rec.path[..rec.n].windows(2) {
                let speed = (w[1] - w[0]).norm() / plan.dt;
                assert!(speed <= arm.max_effector_speed * 1.0001, "speed {speed} in {action:?}");
            }
        }
        // Projection jumps do happen on random actions, and the limiter handles them.
        assert!(limited > 0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let arm = ArmModel::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut rec = recorder();
        let mut series = Series::<50>::new();
        let mut action = Action::<3>::default();
        action.steps[1][2] = f32::INFINITY;
        let e = execute(
            &mut rec,
            &arm,
            &TrialPlan::default(),
            &ExecOptions::default(),
            &action,
            &mut rng,
            &mut series,
        );
        assert!(matches!(e, Err(TrialError::Action(ActionError { step: 1, axis: 2, .. }))));
        let mut small = Series::<10>::new();
        let e = execute(
            &mut rec,
            &arm,
            &TrialPlan::default(),
            &ExecOptions::default(),
            &Action::<3>::default(),
            &mut rng,
            &mut small,
        );
        assert!(matches!(
            e,
            Err(TrialError::Plan(PlanError::Capacity { samples: 50, capacity: 10 }))
        ));
        let plan = TrialPlan {
            start: [5.0, 0.0, 0.3],
            ..TrialPlan::default()
        };
        let e = execute(
            &mut rec,
            &arm,
            &plan,
            &ExecOptions::default(),
            &Action::<3>::default(),
            &mut rng,
            &mut series,
        );
        assert!(matches!(e, Err(TrialError::StartUnreachable { .. })));
        rec.rig.object = [f32::NAN, 0.0, 0.0];
        let e = execute(
            &mut rec,
            &arm,
            &TrialPlan::default(),
            &ExecOptions::default(),
            &Action::<3>::default(),
            &mut rng,
            &mut series,
        );
        assert!(matches!(
            e,
            Err(TrialError::NonFiniteTelemetry {
                what: Telemetry::Object(0),
                tick: 12,
                ..
            })
        ));
    }
}
