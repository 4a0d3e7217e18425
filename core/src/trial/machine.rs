//! A trial the host drives, one control period at a time: no loop, no clock, no HAL object.
//!
//! [`Executor::trial`] starts one for an action; the host moves the arm to
//! [`TrialMachine::start_angles`], reads the object once and calls [`TrialMachine::begin`],
//! which returns the first command. Then, every control period, after sending the command and
//! waiting one period, the host hands in what it measured and gets the next command back,
//! either in one call ([`TrialMachine::tick`]) or phase by phase ([`TrialMachine::period`],
//! [`TrialMachine::joints`], [`TrialMachine::object`] when [`TrialMachine::wants_object`],
//! [`TrialMachine::advance`]), until [`Step::Done`]; the series is then in
//! [`TrialMachine::series`]. The fault monitor runs inside; after any error the host commands
//! [`TrialMachine::hold_angles`] (the safe hold) and the machine accepts nothing more.

use super::{Executor, Telemetry, TrialError, TrialReport, limit_step};
use crate::Vec3;
use crate::arm::JointAngles;
use crate::fault::FaultCounts;
use crate::hal::{self, ErrorKind, JointState};
use crate::ik;
use crate::monitor::{Monitor, Reading};
use crate::series::{Sample, Series};
use crate::trajectory::Action;
use core::convert::Infallible;
use rand_core::Rng;

/// What the host does next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// Command these joint angles, then wait one control period.
    Command(JointAngles),
    /// The trial is over: the series is complete.
    Done(TrialReport),
}

/// Everything the host measured in one control period, for [`TrialMachine::tick`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickInput {
    /// The measured length of the period (s), when the host measures it.
    pub period: Option<f32>,
    /// Joint angles and rates read after the period.
    pub joints: JointState,
    /// The object's position (or why it could not be read); read only when
    /// [`TrialMachine::wants_object`] said so, else ignored.
    pub object: Result<Sample, ErrorKind>,
}

/// Where a trial is in its control period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Waiting for [`TrialMachine::begin`].
    Start,
    /// A command was returned: waiting for the period's measurement.
    Period,
    /// Waiting for the joint state.
    Joints,
    /// Waiting for the object reading of a sample tick.
    Object,
    /// Waiting for [`TrialMachine::advance`].
    Advance,
    /// Finished, or failed: nothing more is accepted.
    Over,
}

/// Share of the monitor's joint-rate limit above which a compliant action's lead stops pushing
/// a joint further in its direction of motion (`TrialMachine::hold_back`).
pub const LEAD_RATE_SHARE: f32 = 0.25;

/// One trial of `W` displacement vectors recording `T` samples, driven by the host.
#[derive(Clone, Debug)]
pub struct TrialMachine<const W: usize, const T: usize> {
    exec: Executor,
    action: Action<W>,
    monitor: Monitor,
    report: TrialReport,
    series: Series<T>,
    cmd: JointAngles,
    cmd_p: Vec3,
    held: JointAngles,
    tick: u32,
    phase: Phase,
    measured: JointAngles,
    rates: JointAngles,
}

impl Executor {
    /// A host-driven trial of `action` (checked here: finite, within 10 m, sizes matching the
    /// plan).
    ///
    /// # Errors
    /// [`TrialError::Action`] or [`TrialError::Sizes`].
    pub fn trial<const W: usize, const T: usize>(&self, action: &Action<W>) -> Result<TrialMachine<W, T>, TrialError<Infallible>> {
        action.validate().map_err(TrialError::Action)?;
        if self.plan.validate::<W, T>() != Ok(self.ticks) {
            return Err(TrialError::Sizes { waypoints: W, capacity: T });
        }
        Ok(TrialMachine {
            exec: *self,
            action: *action,
            monitor: Monitor::new(self.options.monitor, self.options.policy, self.plan.dt),
            report: TrialReport::default(),
            series: Series::new(),
            cmd: self.start.angles,
            cmd_p: self.start.reached,
            held: self.start.angles,
            tick: 0,
            phase: Phase::Start,
            measured: self.start.angles,
            rates: [0.0; 3],
        })
    }
}

impl<const W: usize, const T: usize> TrialMachine<W, T> {
    /// Joint angles the arm must be at, at rest, when the trial begins.
    pub fn start_angles(&self) -> JointAngles {
        self.exec.start.angles
    }

    /// The safe hold: the last measured angles that passed the monitor (the start before any).
    pub fn hold_angles(&self) -> JointAngles {
        self.held
    }

    /// The samples recorded so far (all of them after [`Step::Done`]).
    pub fn series(&self) -> &Series<T> {
        &self.series
    }

    /// What happened so far.
    pub fn report(&self) -> &TrialReport {
        &self.report
    }

    /// The control tick the host is in (from 1 after [`TrialMachine::begin`]).
    pub fn tick_number(&self) -> u32 {
        self.tick
    }

    /// Control ticks of the whole trial.
    pub fn planned_ticks(&self) -> u32 {
        self.exec.ticks
    }

    /// Whether this period needs an object reading ([`TrialMachine::object`]).
    pub fn wants_object(&self) -> bool {
        self.phase == Phase::Object
    }

    /// Whether the period in progress is a sample tick, known as soon as its command is out
    /// (from [`TrialMachine::begin`] or [`TrialMachine::advance`] until its object reading is
    /// in): what a host that calls [`TrialMachine::tick`] asks before reading the sensor.
    pub fn object_due(&self) -> bool {
        match self.phase {
            Phase::Period | Phase::Joints => self.sample_tick(),
            Phase::Object => true,
            Phase::Start | Phase::Advance | Phase::Over => false,
        }
    }

    /// Whether the current tick records a sample.
    fn sample_tick(&self) -> bool {
        let plan = &self.exec.plan;
        self.tick.checked_rem(plan.sample_every) == Some(0) && self.series.len() < plan.samples
    }

    /// Whether the trial is over (done or failed).
    pub fn is_over(&self) -> bool {
        self.phase == Phase::Over
    }

    /// Takes the object reading at the start and returns the first command. The reading is
    /// the monitor's reference, not a sample: a missing, non-finite or out-of-workspace one is
    /// counted in `faults` (as the kind it is) and the trial goes on without a reference.
    ///
    /// # Errors
    /// [`TrialError::OutOfOrder`] when not first; [`TrialError::Ik`].
    pub fn begin(&mut self, object: Result<Sample, ErrorKind>, faults: &mut FaultCounts) -> Result<JointAngles, TrialError<Infallible>> {
        self.expect(Phase::Start)?;
        if let Err(kind) = self.monitor.starting_object(object) {
            faults.record(kind);
        }
        self.next_command()
    }

    /// The measured length of the period that just ended (`None` if the host does not measure it).
    ///
    /// # Errors
    /// [`TrialError::Monitor`] for an overrun; [`TrialError::OutOfOrder`].
    pub fn period(&mut self, measured: Option<f32>) -> Result<(), TrialError<Infallible>> {
        self.expect(Phase::Period)?;
        let r = self.monitor.period(measured, self.tick).map_err(TrialError::Monitor);
        self.then(r, Phase::Joints)
    }

    /// The joint state read after the period.
    ///
    /// # Errors
    /// [`TrialError::NonFiniteTelemetry`], [`TrialError::Monitor`] (range, rate, off-track,
    /// stuck), [`TrialError::OutOfOrder`].
    pub fn joints(&mut self, state: &JointState) -> Result<(), TrialError<Infallible>> {
        self.expect(Phase::Joints)?;
        let r = self.judge_joints(state);
        let next = if self.sample_tick() { Phase::Object } else { Phase::Advance };
        self.then(r, next)
    }

    /// The object reading of a sample tick (only when [`TrialMachine::wants_object`]): judged,
    /// measured through the sensor model with `noise`, or bridged; counted in `faults`.
    ///
    /// # Errors
    /// [`TrialError::Monitor`] (a loss longer than the bridge, an implausible object);
    /// [`TrialError::OutOfOrder`].
    pub fn object<N: Rng + ?Sized>(
        &mut self,
        reading: Result<Sample, ErrorKind>,
        noise: &mut N,
        faults: &mut FaultCounts,
    ) -> Result<(), TrialError<Infallible>> {
        self.expect(Phase::Object)?;
        let r = match self.monitor.object(reading, self.tick, faults) {
            Ok(Reading::Good(p)) => Ok(self.exec.options.sensor.measure(p, noise)),
            // The monitor bridges only after a good sample, so the series is not empty.
            Ok(Reading::Bridged) => Ok(self.series.samples().last().copied().unwrap_or_default()),
            Err(m) => Err(TrialError::Monitor(m)),
        };
        let r = r.map(|sample| {
            // Capacity was checked by the plan's validation: a full series cannot happen here.
            let _ = self.series.push(sample);
        });
        self.then(r, Phase::Advance)
    }

    /// Ends the period: the next command, or [`Step::Done`] after the last tick.
    ///
    /// # Errors
    /// [`TrialError::Ik`]; [`TrialError::OutOfOrder`].
    pub fn advance(&mut self) -> Result<Step, TrialError<Infallible>> {
        self.expect(Phase::Advance)?;
        self.report.ticks = self.tick;
        if self.tick >= self.exec.ticks {
            self.phase = Phase::Over;
            return Ok(Step::Done(self.report));
        }
        self.next_command().map(Step::Command)
    }

    /// One whole period in one call: [`TrialMachine::period`], [`TrialMachine::joints`],
    /// [`TrialMachine::object`] (if wanted) and [`TrialMachine::advance`].
    ///
    /// # Errors
    /// The first of theirs.
    pub fn tick<N: Rng + ?Sized>(
        &mut self,
        input: &TickInput,
        noise: &mut N,
        faults: &mut FaultCounts,
    ) -> Result<Step, TrialError<Infallible>> {
        self.period(input.period)?;
        self.joints(&input.joints)?;
        if self.wants_object() {
            self.object(input.object, noise, faults)?;
        }
        self.advance()
    }

    fn expect(&mut self, phase: Phase) -> Result<(), TrialError<Infallible>> {
        if self.phase == phase {
            Ok(())
        } else {
            self.phase = Phase::Over;
            Err(TrialError::OutOfOrder)
        }
    }

    /// Moves to `next` on success; ends the trial on an error.
    fn then(&mut self, r: Result<(), TrialError<Infallible>>, next: Phase) -> Result<(), TrialError<Infallible>> {
        self.phase = if r.is_ok() { next } else { Phase::Over };
        r
    }

    /// The command of the next tick: IK of the target, then the speed limiter.
    fn next_command(&mut self) -> Result<JointAngles, TrialError<Infallible>> {
        self.tick = self.tick.saturating_add(1);
        let (arm, plan) = (&self.exec.arm, &self.exec.plan);
        let target = plan.target(&self.action, self.tick);
        let sol = match ik::solve(arm, &target, &self.exec.options.ik) {
            Ok(s) => s,
            Err(e) => {
                self.phase = Phase::Over;
                return Err(TrialError::Ik(e));
            }
        };
        if sol.projected {
            self.report.projected_ticks = self.report.projected_ticks.saturating_add(1);
            self.report.max_projection = self.report.max_projection.max(sol.distance);
        }
        let max_step = arm.max_effector_speed * plan.dt;
        // nalgebra `f32` vector subtraction: float math, it cannot panic.
        #[allow(clippy::arithmetic_side_effects)]
        let step = (sol.reached - self.cmd_p).norm();
        if step > max_step {
            self.cmd = limit_step(arm, &self.cmd, &self.cmd_p, &sol.angles, max_step);
            self.cmd_p = arm.forward(&self.cmd);
            self.report.limited_ticks = self.report.limited_ticks.saturating_add(1);
        } else {
            self.cmd = sol.angles;
            self.cmd_p = sol.reached;
        }
        self.hold_back();
        self.phase = Phase::Period;
        Ok(self.cmd)
    }

    /// Within the contact clearance of the object (or without a reading of it), holds each
    /// joint's command to at most the action's lead from its measured angle: the arm then pushes
    /// with a bounded force, and a held-back command is where the next tick's motion starts. A
    /// joint already turning faster than [`LEAD_RATE_SHARE`] of the monitor's rate limit gets no
    /// lead in that direction, so a bounded push in free space cannot accelerate it without end.
    fn hold_back(&mut self) {
        let zone = self.exec.options.monitor.contact_clearance;
        let clearance = self.monitor.clearance(&self.exec.arm, &self.measured);
        if let Some(d) = clearance {
            self.report.min_clearance = self.report.min_clearance.min(d);
        }
        if !self.action.is_compliant() {
            return;
        }
        let (lead, cap) = (self.action.lead, LEAD_RATE_SHARE * self.exec.options.monitor.max_joint_rate);
        let mut limited = self.cmd;
        for ((c, &m), &r) in limited.iter_mut().zip(self.measured.iter()).zip(self.rates.iter()) {
            let (up, down) = (if r > cap { 0.0 } else { lead }, if r < -cap { 0.0 } else { lead });
            *c = c.min(m + up).max(m - down);
        }
        if limited == self.cmd {
            return; // the zone does not matter this tick
        }
        let margin = clearance.map_or(0.0, |d| (d - zone).abs());
        self.report.lead_margin = self.report.lead_margin.min(margin);
        if clearance.is_none_or(|d| d <= zone) {
            self.cmd = limited;
            self.cmd_p = self.exec.arm.forward(&self.cmd);
            self.report.held_back_ticks = self.report.held_back_ticks.saturating_add(1);
        }
    }

    fn judge_joints(&mut self, state: &JointState) -> Result<(), TrialError<Infallible>> {
        check_finite(state, self.tick)?;
        self.measured = state.angles;
        self.rates = state.rates;
        let arm = &self.exec.arm;
        if arm.within_limits(&state.angles, self.exec.options.monitor.joint_margin) {
            self.held = state.angles;
        }
        let tracking = self.monitor.joints(arm, state, &self.cmd, self.tick).map_err(TrialError::Monitor)?;
        self.report.max_tracking_error = self.report.max_tracking_error.max(tracking);
        self.report.max_joint_rate = state.rates.iter().fold(self.report.max_joint_rate, |m, r| m.max(r.abs()));
        Ok(())
    }
}

/// `Err` for the first NaN or infinite joint angle or rate.
fn check_finite(state: &hal::JointState, tick: u32) -> Result<(), TrialError<Infallible>> {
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
    Ok(())
}

#[cfg(test)]
#[path = "machine_tests.rs"]
mod tests;
