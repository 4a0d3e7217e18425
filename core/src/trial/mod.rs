//! One trial: an action executed on a rig, monitored every tick, with bounded responses.
//!
//! [`Executor::new`] checks the arm, the plan and every option once, at the entry point, so a
//! trial can only fail by the rig or by the action, never by its configuration.
//! [`Executor::trial`] starts a host-driven [`TrialMachine`]: the end-effector target moves
//! in a straight line over each segment, then is held; IK runs every tick (projecting
//! unreachable targets); the joint command is rate-limited to the arm's speed limit; the
//! monitor (`monitor::Monitor`, internal) checks every tick; the object is sampled through the sensor
//! model, bad samples bridged. [`Executor::execute`] is a loop over it against a
//! [`TrialRig`] that commands a safe hold on any error after the trial started;
//! [`Executor::run_trial`] retries a failed attempt.

use crate::Vec3;
use crate::arm::{ArmError, ArmModel, JOINT_NAMES, JointAngles};
use crate::fault::{FaultCounts, FaultPolicy, LimitError, MonitorLimits, check_range};
use crate::hal::{self, ErrorKind, TrialRig};
use crate::ik::{self, IkError, IkOptions, IkSolution};
use crate::monitor::MonitorFault;
use crate::series::{Sample, SensorError, SensorModel, Series};
use crate::trajectory::{Action, ActionError, PlanError, TrialPlan};
use core::convert::Infallible;
use rand_core::Rng;

mod machine;
pub use machine::{LEAD_RATE_SHARE, Step, TickInput, TrialMachine};

/// Bisection steps of the speed limiter.
const LIMITER_STEPS: u32 = 24;

/// Options of trial execution.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ExecOptions {
    /// IK options.
    pub ik: IkOptions,
    /// The sensor model applied to object readings.
    pub sensor: SensorModel,
    /// What the monitor checks every tick.
    pub monitor: MonitorLimits,
    /// Bridging and retries.
    pub policy: FaultPolicy,
}

/// A configuration the [`Executor`] refuses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// The arm model.
    Arm(ArmError),
    /// The trial plan.
    Plan(PlanError),
    /// The sensor model.
    Sensor(SensorError),
    /// A monitor limit or a policy count.
    Limit(LimitError),
    /// The start point cannot be reached without projection.
    StartUnreachable {
        /// How far the nearest reachable point is (m).
        distance: f32,
    },
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Arm(e) => write!(f, "{e}"),
            Self::Plan(e) => write!(f, "{e}"),
            Self::Sensor(e) => write!(f, "{e}"),
            Self::Limit(e) => write!(f, "{e}"),
            Self::StartUnreachable { distance } => write!(f, "trial start is {distance} m outside the reachable set"),
        }
    }
}

impl hal::Error for ConfigError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::InvalidConfig
    }
}

/// Which piece of telemetry was not finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Telemetry {
    /// A joint angle (index into `[azimuth, shoulder, elbow]`).
    JointAngle(usize),
    /// A joint rate.
    JointRate(usize),
}

/// Why a trial attempt failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrialError<E> {
    /// The rig reported an error.
    Hal(E),
    /// The action has a non-finite entry (a caller's mistake).
    Action(ActionError),
    /// IK refused a target (a non-finite sum of finite displacements).
    Ik(IkError),
    /// Joint telemetry came back NaN or infinite.
    NonFiniteTelemetry {
        /// What was read.
        what: Telemetry,
        /// The tick it was read at.
        tick: u32,
        /// Its value.
        value: f32,
    },
    /// The monitor detected a fault.
    Monitor(MonitorFault),
    /// A [`TrialMachine`] call came out of its order (or after the trial ended).
    OutOfOrder,
    /// The action or series sizes differ from those the executor's plan was checked for.
    Sizes {
        /// Displacement vectors of the action.
        waypoints: usize,
        /// Capacity of the series.
        capacity: usize,
    },
}

impl TrialError<Infallible> {
    /// The same error as a `TrialError<E>` for any rig error type `E` (it holds none).
    pub fn widen<E>(self) -> TrialError<E> {
        self.map_hal(|never| match never {})
    }
}

impl<E> TrialError<E> {
    /// The same error with the rig's error converted by `f` (for a rig wrapped in another).
    pub fn map_hal<F>(self, f: impl FnOnce(E) -> F) -> TrialError<F> {
        match self {
            Self::Hal(e) => TrialError::Hal(f(e)),
            Self::Action(a) => TrialError::Action(a),
            Self::Ik(e) => TrialError::Ik(e),
            Self::NonFiniteTelemetry { what, tick, value } => TrialError::NonFiniteTelemetry { what, tick, value },
            Self::Monitor(m) => TrialError::Monitor(m),
            Self::OutOfOrder => TrialError::OutOfOrder,
            Self::Sizes { waypoints, capacity } => TrialError::Sizes { waypoints, capacity },
        }
    }
}

impl<E: hal::Error> hal::Error for TrialError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Hal(e) => e.kind(),
            Self::Action(_) | Self::Ik(_) | Self::Sizes { .. } | Self::OutOfOrder => ErrorKind::InvalidConfig,
            Self::NonFiniteTelemetry { .. } => ErrorKind::NonFinite,
            Self::Monitor(m) => m.check.kind(),
        }
    }
}

impl<E: core::fmt::Debug> core::fmt::Display for TrialError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Hal(e) => write!(f, "rig error: {e:?}"),
            Self::Action(a) => write!(f, "{a}"),
            Self::Ik(e) => write!(f, "{e}"),
            Self::NonFiniteTelemetry { what, tick, value } => {
                let (Telemetry::JointAngle(j) | Telemetry::JointRate(j)) = what;
                let name = JOINT_NAMES.get(*j).copied().unwrap_or("?");
                write!(f, "non-finite telemetry {what:?} ({name}) = {value} at tick {tick}")
            }
            Self::Monitor(m) => write!(f, "{m}"),
            Self::OutOfOrder => write!(f, "trial step called out of order or after the trial ended"),
            Self::Sizes { waypoints, capacity } => {
                write!(
                    f,
                    "the plan does not fit {waypoints} displacement vectors and series of {capacity} samples"
                )
            }
        }
    }
}

/// What happened during a successful trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialReport {
    /// Ticks whose target was outside the reachable set.
    pub projected_ticks: u32,
    /// Largest projection distance (m).
    pub max_projection: f32,
    /// Ticks whose command the speed limiter shortened.
    pub limited_ticks: u32,
    /// Largest difference between a commanded and a read-back joint angle (rad), at each tick.
    pub max_tracking_error: f32,
    /// Largest measured joint rate (rad/s).
    pub max_joint_rate: f32,
    /// Ticks run.
    pub ticks: u32,
    /// Ticks whose command the action's contact lead held back.
    pub held_back_ticks: u32,
    /// Smallest distance (m) between the arm and the object's last good reading over the
    /// trial's ticks (infinite without a reading): how near the lead's zone it came.
    pub min_clearance: f32,
    /// Over the ticks where the lead would change the command, the smallest distance (m)
    /// between the arm's clearance and the zone's edge (0 without a reading; infinite when
    /// there were none): how far every such tick's decision was from going the other way.
    pub lead_margin: f32,
}

impl Default for TrialReport {
    /// Nothing happened yet: zero counts, no clearance measured (infinite).
    fn default() -> Self {
        Self {
            projected_ticks: 0,
            max_projection: 0.0,
            limited_ticks: 0,
            max_tracking_error: 0.0,
            max_joint_rate: 0.0,
            ticks: 0,
            held_back_ticks: 0,
            min_clearance: f32::INFINITY,
            lead_margin: f32::INFINITY,
        }
    }
}

/// A validated trial configuration: the only way to run a trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Executor {
    arm: ArmModel,
    plan: TrialPlan,
    options: ExecOptions,
    start: IkSolution,
    ticks: u32,
}

impl Executor {
    /// Checks the arm, the plan (for `W` segments and series of capacity `T`, the sizes this
    /// executor is first used with; [`Executor::execute`] checks the sizes of every call), the
    /// sensor, the IK tolerance, the monitor limits and the policy, and that the start is
    /// reachable.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first bad part.
    pub fn new<const W: usize, const T: usize>(arm: ArmModel, plan: TrialPlan, options: ExecOptions) -> Result<Self, ConfigError> {
        arm.validate().map_err(ConfigError::Arm)?;
        let ticks = plan.validate::<W, T>().map_err(ConfigError::Plan)?;
        options.sensor.validate().map_err(ConfigError::Sensor)?;
        check_range("ik.tolerance", options.ik.tolerance, 0.0, 1e-2, "[0, 0.01] m").map_err(ConfigError::Limit)?;
        options.monitor.validate().map_err(ConfigError::Limit)?;
        options.policy.validate().map_err(ConfigError::Limit)?;
        let start =
            ik::solve(&arm, &Vec3::from(plan.start), &options.ik).map_err(|_| ConfigError::StartUnreachable { distance: f32::INFINITY })?;
        if start.projected {
            return Err(ConfigError::StartUnreachable { distance: start.distance });
        }
        Ok(Self {
            arm,
            plan,
            options,
            start,
            ticks,
        })
    }

    /// The arm model.
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// The trial plan.
    pub fn plan(&self) -> &TrialPlan {
        &self.plan
    }

    /// The options.
    pub fn options(&self) -> &ExecOptions {
        &self.options
    }

    /// Control ticks of one trial.
    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    /// Joint angles of the trial's start.
    pub fn start_angles(&self) -> JointAngles {
        self.start.angles
    }

    /// Runs one attempt of `action` on `rig` and records the object's series into `out`;
    /// `noise` drives the sensor noise, `faults` counts what the monitor saw.
    ///
    /// # Errors
    /// [`TrialError`]: a non-finite action, non-finite telemetry, a monitor fault, or the
    /// rig's own error. The rig was commanded to hold its last good measured angles.
    pub fn execute<R, N, const W: usize, const T: usize>(
        &self,
        rig: &mut R,
        action: &Action<W>,
        noise: &mut N,
        out: &mut Series<T>,
        faults: &mut FaultCounts,
    ) -> Result<TrialReport, TrialError<R::Error>>
    where
        R: TrialRig + ?Sized,
        N: Rng + ?Sized,
    {
        let mut machine = self.trial::<W, T>(action).map_err(TrialError::widen)?;
        out.clear();
        let result = match rig.start_trial(&machine.start_angles()) {
            Ok(()) => drive(&mut machine, rig, noise, faults),
            Err(e) => Err(TrialError::Hal(e)),
        };
        *out = *machine.series();
        if result.is_err() {
            // Safe hold: the last measured angles that passed the monitor. A failing hold
            // command cannot be answered any better here; the original error is returned.
            let _ = rig.command_angles(&machine.hold_angles());
        }
        result
    }

    /// Runs `action` and, after a failed attempt of a fault kind, runs it again (each
    /// attempt starting with the same `noise`), at most [`FaultPolicy::retries`] times.
    ///
    /// # Errors
    /// The last attempt's [`TrialError`]; counted in `faults.failed_trials` unless it is a
    /// configuration error.
    pub fn run_trial<R, N, const W: usize, const T: usize>(
        &self,
        rig: &mut R,
        action: &Action<W>,
        noise: &N,
        out: &mut Series<T>,
        faults: &mut FaultCounts,
    ) -> Result<TrialReport, TrialError<R::Error>>
    where
        R: TrialRig + ?Sized,
        N: Rng + Clone,
    {
        let attempt = |rig: &mut R, out: &mut Series<T>, faults: &mut FaultCounts| {
            let r = self.execute(rig, action, &mut noise.clone(), out, faults);
            if let Err(e) = &r {
                faults.record(hal::Error::kind(e));
            }
            r
        };
        let mut result = attempt(rig, out, faults);
        for _ in 0..self.options.policy.retries {
            match &result {
                Err(e) if hal::Error::kind(e).is_fault() => {
                    faults.retries = faults.retries.saturating_add(1);
                    result = attempt(rig, out, faults);
                }
                _ => break,
            }
        }
        if let Err(e) = &result {
            if !hal::Error::kind(e).is_config() {
                faults.failed_trials = faults.failed_trials.saturating_add(1);
            }
        }
        result
    }
}

/// The host loop of [`Executor::execute`] over a [`TrialMachine`]: command, wait, then hand
/// in the period, the joint state and (on sample ticks) the object reading, in that order.
fn drive<R, N, const W: usize, const T: usize>(
    machine: &mut TrialMachine<W, T>,
    rig: &mut R,
    noise: &mut N,
    faults: &mut FaultCounts,
) -> Result<TrialReport, TrialError<R::Error>>
where
    R: TrialRig + ?Sized,
    N: Rng + ?Sized,
{
    let first = read_object(rig)?;
    let mut cmd = machine.begin(first, faults).map_err(TrialError::widen)?;
    for _ in 0..machine.planned_ticks() {
        rig.command_angles(&cmd).map_err(TrialError::Hal)?;
        rig.wait_tick().map_err(TrialError::Hal)?;
        machine.period(rig.last_period()).map_err(TrialError::widen)?;
        let state = rig.joint_state().map_err(TrialError::Hal)?;
        machine.joints(&state).map_err(TrialError::widen)?;
        if machine.wants_object() {
            let reading = read_object(rig)?;
            machine.object(reading, noise, faults).map_err(TrialError::widen)?;
        }
        match machine.advance().map_err(TrialError::widen)? {
            Step::Command(next) => cmd = next,
            Step::Done(report) => return Ok(report),
        }
    }
    Err(TrialError::OutOfOrder)
}

/// The object's position, or the kind of a fault to judge; a configuration error ends the trial.
fn read_object<R: TrialRig + ?Sized>(rig: &mut R) -> Result<Result<Sample, ErrorKind>, TrialError<R::Error>> {
    match rig.object_position() {
        Ok(p) => Ok(Ok(p)),
        Err(e) if hal::Error::kind(&e).is_config() => Err(TrialError::Hal(e)),
        Err(e) => Ok(Err(hal::Error::kind(&e))),
    }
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
        // nalgebra `f32` vector subtraction: float math, it cannot panic.
        #[allow(clippy::arithmetic_side_effects)]
        let step = (arm.forward(&lerp(mid)) - from_p).norm();
        if step <= max_step {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lerp(lo)
}

#[cfg(test)]
mod tests;
