//! Fault protection: the monitor's limits, the bounded responses, and the fault counters.
//!
//! Detection happens every control tick in [`crate::trajectory`] against [`MonitorLimits`];
//! the responses are bounded by [`FaultPolicy`] (bridge a few bad object samples, retry a
//! failed trial a few times after a safe hold) and by the learner's
//! [`crate::learner::LearnerOptions::max_consecutive_failures`]. Every detected fault is
//! counted in a [`FaultCounts`], per trial, per iteration and in total.

use crate::hal::ErrorKind;

/// Most object samples in a row that may be bridged (a hard cap on [`FaultPolicy::bridge`]).
pub const MAX_BRIDGE: u8 = 16;
/// Most retries of one trial (a hard cap on [`FaultPolicy::retries`]): a trial costs at most
/// `1 + MAX_RETRIES` executions.
pub const MAX_RETRIES: u8 = 8;
/// Most ticks a tracking error may stay above its limit before the joint counts as stalled
/// (and most ticks a joint may stay frozen).
pub const MAX_STALL_TICKS: u32 = 1000;

/// Counters of detected faults and of the responses to them.
///
/// The per-kind counters count fault *events*: a failed trial attempt counts once under the
/// kind of its error, a bridged object sample once under the kind of its problem. `bridged`,
/// `retries` and `failed_trials` count the responses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default))]
pub struct FaultCounts {
    /// The object sensor lost the object, or answered with an error.
    pub sensor_lost: u32,
    /// A joint did not follow its command, or read outside its range or rate.
    pub actuator_fault: u32,
    /// A control period overran, or the clock reported a timeout.
    pub timeout: u32,
    /// A reading outside the plausible workspace or speed, or an object that left it.
    pub out_of_range: u32,
    /// A NaN or infinite reading.
    pub non_finite: u32,
    /// Any other device error.
    pub other: u32,
    /// Object samples replaced by the last good one.
    pub bridged: u32,
    /// Trial executions (and draws of environments) repeated after a failed attempt.
    pub retries: u32,
    /// Trials given up after every retry.
    pub failed_trials: u32,
}

impl FaultCounts {
    /// No faults.
    pub const ZERO: Self = Self {
        sensor_lost: 0,
        actuator_fault: 0,
        timeout: 0,
        out_of_range: 0,
        non_finite: 0,
        other: 0,
        bridged: 0,
        retries: 0,
        failed_trials: 0,
    };

    /// Counts a trial that failed with `kind`: the fault, and one failed trial (the one place
    /// of this pair for the evaluator, `Sequential` and the link's batch).
    pub fn record_failed(&mut self, kind: ErrorKind) {
        self.record(kind);
        self.failed_trials = self.failed_trials.saturating_add(1);
    }

    /// Counts one fault of `kind` (a configuration error is not a fault: not counted).
    pub fn record(&mut self, kind: ErrorKind) {
        let slot = match kind {
            ErrorKind::SensorLost => &mut self.sensor_lost,
            ErrorKind::ActuatorFault => &mut self.actuator_fault,
            ErrorKind::Timeout => &mut self.timeout,
            ErrorKind::OutOfRange => &mut self.out_of_range,
            ErrorKind::NonFinite => &mut self.non_finite,
            ErrorKind::InvalidConfig => return,
            _ => &mut self.other,
        };
        *slot = slot.saturating_add(1);
    }

    /// Adds `other`, counter by counter (saturating).
    pub fn add(&mut self, other: &Self) {
        for (a, b) in self.fields_mut().into_iter().zip(other.fields()) {
            *a = a.saturating_add(b);
        }
    }

    /// Counters of fault kinds: the first of [`FaultCounts::NAMES`]; the rest count responses.
    pub const KINDS: usize = 6;

    /// Fault events of every kind together (responses not included).
    pub fn events(&self) -> u32 {
        self.fields().into_iter().take(Self::KINDS).fold(0u32, u32::saturating_add)
    }

    /// The counters with their names, in a fixed order (for reports).
    pub fn named(&self) -> [(&'static str, u32); 9] {
        let v = self.fields();
        let mut out = [("", 0u32); 9];
        for ((slot, name), value) in out.iter_mut().zip(Self::NAMES).zip(v) {
            *slot = (name, value);
        }
        out
    }

    /// Names of the counters, in the order of [`FaultCounts::named`].
    pub const NAMES: [&'static str; 9] = [
        "sensor_lost",
        "actuator_fault",
        "timeout",
        "out_of_range",
        "non_finite",
        "other",
        "bridged",
        "retries",
        "failed_trials",
    ];

    fn fields(&self) -> [u32; 9] {
        [
            self.sensor_lost,
            self.actuator_fault,
            self.timeout,
            self.out_of_range,
            self.non_finite,
            self.other,
            self.bridged,
            self.retries,
            self.failed_trials,
        ]
    }

    fn fields_mut(&mut self) -> [&mut u32; 9] {
        [
            &mut self.sensor_lost,
            &mut self.actuator_fault,
            &mut self.timeout,
            &mut self.out_of_range,
            &mut self.non_finite,
            &mut self.other,
            &mut self.bridged,
            &mut self.retries,
            &mut self.failed_trials,
        ]
    }
}

/// What the monitor checks every control tick. Every limit is validated by
/// [`MonitorLimits::validate`]; [`Default`] holds the documented defaults (docs/faults.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct MonitorLimits {
    /// Largest |commanded - measured| joint angle (rad) before the tick counts as off-track.
    pub max_tracking_error: f32,
    /// Ticks in a row off-track before the joint counts as failed ([`ErrorKind::ActuatorFault`]:
    /// slipping, an encoder offset).
    pub stall_ticks: u32,
    /// A joint is *frozen* in a tick when it moved less than `frozen_motion` (rad) since the
    /// last tick while more than `frozen_error` (rad) off its command.
    pub frozen_error: f32,
    /// See `frozen_error` (rad per tick).
    pub frozen_motion: f32,
    /// Ticks in a row frozen before the joint counts as stuck ([`ErrorKind::ActuatorFault`]);
    /// 0 turns the check off.
    pub frozen_ticks: u32,
    /// Tracking (off-track and frozen) is judged only while every arm link and the end
    /// effector are farther than this (m) from the last object reading: nearer, a joint that
    /// does not follow may be pushing the object.
    pub contact_clearance: f32,
    /// How far (rad) a measured angle may lie outside its joint range.
    pub joint_margin: f32,
    /// Largest measured joint rate (rad/s).
    pub max_joint_rate: f32,
    /// Lower corner of the box an object reading must lie in (m).
    pub workspace_min: [f32; 3],
    /// Upper corner of that box (m).
    pub workspace_max: [f32; 3],
    /// Largest object speed (m/s) between a reading and the last good one: faster is an outlier.
    pub max_object_speed: f32,
    /// Largest measured control period, as a multiple of the plan's period (when the clock
    /// measures it; see [`crate::hal::ControlClock::last_period`]).
    pub max_period_ratio: f32,
}

impl Default for MonitorLimits {
    /// Limits that a fault-free trial of the reference scenario never reaches (measured in
    /// docs/faults.md) and that the injected faults do.
    fn default() -> Self {
        Self {
            max_tracking_error: 0.25,
            stall_ticks: 120,
            frozen_error: 0.02,
            frozen_motion: 2e-4,
            frozen_ticks: 24,
            contact_clearance: 0.3,
            joint_margin: 0.1,
            max_joint_rate: 20.0,
            workspace_min: [-20.0, -20.0, -1.0],
            workspace_max: [20.0, 20.0, 20.0],
            max_object_speed: 10.0,
            max_period_ratio: 1.5,
        }
    }
}

/// A monitor limit or a policy count that is out of range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitError {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f32,
    /// The allowed range, as text.
    pub range: &'static str,
}

impl core::fmt::Display for LimitError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "fault option `{}` = {} must be in {}", self.field, self.value, self.range)
    }
}

/// A tick count as `f32`, saturating above [`MAX_STALL_TICKS`] (enough to compare with it).
fn ticks(n: u32) -> f32 {
    crate::num::ticks_f32(n.min(MAX_STALL_TICKS.saturating_add(1)))
}

/// `Ok` when `value` is finite and in `[lo, hi]`.
pub(crate) fn check_range(field: &'static str, value: f32, lo: f32, hi: f32, range: &'static str) -> Result<(), LimitError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(LimitError { field, value, range })
    }
}

impl MonitorLimits {
    /// Checks every limit.
    ///
    /// # Errors
    /// [`LimitError`] naming the first bad limit.
    pub fn validate(&self) -> Result<(), LimitError> {
        check_range("max_tracking_error", self.max_tracking_error, 1e-4, 10.0, "[1e-4, 10] rad")?;
        check_range(
            "stall_ticks",
            ticks(self.stall_ticks),
            1.0,
            ticks(MAX_STALL_TICKS),
            "1..=1000 ticks",
        )?;
        check_range("frozen_error", self.frozen_error, 1e-4, 10.0, "[1e-4, 10] rad")?;
        check_range("frozen_motion", self.frozen_motion, 0.0, 0.1, "[0, 0.1] rad per tick")?;
        check_range(
            "frozen_ticks",
            ticks(self.frozen_ticks),
            0.0,
            ticks(MAX_STALL_TICKS),
            "0 (off) ..=1000 ticks",
        )?;
        check_range("contact_clearance", self.contact_clearance, 0.0, 10.0, "[0, 10] m")?;
        check_range("joint_margin", self.joint_margin, 0.0, 1.0, "[0, 1] rad")?;
        check_range("max_joint_rate", self.max_joint_rate, 1e-3, 1e3, "[1e-3, 1000] rad/s")?;
        for (&lo, &hi) in self.workspace_min.iter().zip(self.workspace_max.iter()) {
            check_range("workspace_min", lo, -1e4, 1e4, "[-1e4, 1e4] m")?;
            check_range("workspace_max", hi, -1e4, 1e4, "[-1e4, 1e4] m")?;
            if lo >= hi {
                return Err(LimitError {
                    field: "workspace_max",
                    value: hi,
                    range: "above workspace_min in every coordinate",
                });
            }
        }
        check_range("max_object_speed", self.max_object_speed, 1e-3, 1e4, "[1e-3, 1e4] m/s")?;
        check_range("max_period_ratio", self.max_period_ratio, 1.0, 100.0, "[1, 100]")?;
        Ok(())
    }

    /// True when `p` lies in the workspace box.
    pub fn in_workspace(&self, p: &[f32; 3]) -> bool {
        p.iter()
            .zip(self.workspace_min.iter().zip(self.workspace_max.iter()))
            .all(|(v, (lo, hi))| v >= lo && v <= hi)
    }
}

/// The bounded responses of one trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultPolicy {
    /// Object samples in a row (missing or implausible) bridged with the last good one; one
    /// more fails the trial. At most [`MAX_BRIDGE`].
    pub bridge: u8,
    /// Times a failed trial is run again (after a safe hold); then the action is scored as
    /// failed. At most [`MAX_RETRIES`].
    pub retries: u8,
}

impl FaultPolicy {
    /// Bridge 2 samples, retry twice.
    pub const DEFAULT: Self = Self { bridge: 2, retries: 2 };
}

impl Default for FaultPolicy {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl FaultPolicy {
    /// Checks both counts against their caps.
    ///
    /// # Errors
    /// [`LimitError`] naming the count.
    pub fn validate(&self) -> Result<(), LimitError> {
        check_range("bridge", f32::from(self.bridge), 0.0, f32::from(MAX_BRIDGE), "0..=16 samples")?;
        check_range("retries", f32::from(self.retries), 0.0, f32::from(MAX_RETRIES), "0..=8 retries")
    }
}

/// Why the learner stopped on faults: the last fault's kind and what was counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaultStop {
    /// Kind of the last failed trial (or failed draw).
    pub kind: ErrorKind,
    /// Failed trials in a row when it stopped (or failed draws in a row).
    pub consecutive: u32,
    /// Every fault counted by the learner so far.
    pub counts: FaultCounts,
}

impl core::fmt::Display for FaultStop {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "stopped after {} failed trials (or draws) in a row, the last by {} (faults so far:",
            self.consecutive, self.kind
        )?;
        for (name, value) in self.counts.named() {
            if value > 0 {
                write!(f, " {name} {value}")?;
            }
        }
        write!(f, ")")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_add_and_name_every_field() {
        let mut a = FaultCounts::ZERO;
        a.record(ErrorKind::SensorLost);
        a.record(ErrorKind::InvalidConfig);
        a.record(ErrorKind::Other);
        a.bridged = 3;
        let mut b = a;
        b.add(&a);
        assert_eq!(b.sensor_lost, 2);
        assert_eq!(b.other, 2);
        assert_eq!(b.bridged, 6);
        assert_eq!(b.events(), 4);
        assert_eq!(b.named()[6], ("bridged", 6));
        let mut max = FaultCounts {
            timeout: u32::MAX,
            ..FaultCounts::ZERO
        };
        max.record(ErrorKind::Timeout);
        assert_eq!(max.timeout, u32::MAX, "saturates");
    }

    #[test]
    fn defaults_are_valid_and_bad_limits_are_named() {
        MonitorLimits::default().validate().unwrap();
        FaultPolicy::default().validate().unwrap();
        let bad = MonitorLimits {
            max_object_speed: f32::INFINITY,
            ..MonitorLimits::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "max_object_speed");
        let bad = MonitorLimits {
            workspace_min: [0.0, 5.0, 0.0],
            workspace_max: [1.0, 1.0, 1.0],
            ..MonitorLimits::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "workspace_max");
        let bad = FaultPolicy { bridge: 17, retries: 0 };
        assert_eq!(bad.validate().unwrap_err().field, "bridge");
    }
}
