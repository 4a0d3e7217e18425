//! The per-tick fault monitor of one trial: joint tracking (stall), joint range and rate,
//! the control period, and the plausibility of object readings (workspace box, speed),
//! with bridging of a bounded number of bad object samples.
//!
//! It holds only the state of the trial in progress; the limits are checked once, when the
//! [`crate::trial::Executor`] is built.

use crate::Vec3;
use crate::arm::ArmModel;
use crate::fault::{FaultCounts, FaultPolicy, MonitorLimits};
use crate::hal::{ErrorKind, JointState};
use crate::series::Sample;

/// Which check failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// A joint stayed off its command for too many ticks (index of the worst joint).
    Stall(usize),
    /// A joint did not move while off its command for too many ticks (joint index).
    Stuck(usize),
    /// A measured angle lies outside its range plus margin (joint index).
    JointRange(usize),
    /// A measured joint rate is above the limit (joint index).
    JointRate(usize),
    /// The measured control period overran.
    Period,
    /// Too many object samples in a row were missing or implausible.
    ObjectLost,
}

impl Check {
    /// The portable kind of a failed check.
    pub const fn kind(self) -> ErrorKind {
        match self {
            Self::Stall(_) | Self::Stuck(_) | Self::JointRange(_) | Self::JointRate(_) => ErrorKind::ActuatorFault,
            Self::Period => ErrorKind::Timeout,
            Self::ObjectLost => ErrorKind::SensorLost,
        }
    }
}

/// A failed check: what, when, the value seen and the limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitorFault {
    /// The check.
    pub check: Check,
    /// Control tick (from 1).
    pub tick: u32,
    /// The value that failed (rad, rad/s, s, or bad samples in a row).
    pub value: f32,
    /// The limit it broke.
    pub limit: f32,
}

impl core::fmt::Display for MonitorFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (what, joint) = match self.check {
            Check::Stall(j) => ("joint off its command: tracking error", Some(j)),
            Check::Stuck(j) => ("joint stuck: frozen ticks", Some(j)),
            Check::JointRange(j) => ("joint angle outside range by", Some(j)),
            Check::JointRate(j) => ("joint rate", Some(j)),
            Check::Period => ("control period not positive or overran", None),
            Check::ObjectLost => {
                return write!(
                    f,
                    "object samples missing or implausible: {} in a row at tick {} (at most {} are bridged, and none before the first good sample)",
                    self.value, self.tick, self.limit
                );
            }
        };
        let name = joint.and_then(|j| crate::arm::JOINT_NAMES.get(j)).copied().unwrap_or("");
        write!(f, "{what} {name} {} (limit {}) at tick {}", self.value, self.limit, self.tick)
    }
}

/// What became of one object reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reading {
    /// Good: record it.
    Good(Sample),
    /// Bad, bridged: record the last good sample again.
    Bridged,
}

/// The monitor's state during one trial.
#[derive(Clone, Copy, Debug)]
pub struct Monitor {
    limits: MonitorLimits,
    policy: FaultPolicy,
    dt: f32,
    off_track: u32,
    frozen: [u32; 3],
    previous: Option<[f32; 3]>,
    bad_in_row: u8,
    last_good: Option<(Sample, u32)>,
    recorded: bool,
}

impl Monitor {
    /// A monitor for a new trial (limits and policy already validated).
    pub fn new(limits: MonitorLimits, policy: FaultPolicy, dt: f32) -> Self {
        Self {
            limits,
            policy,
            dt,
            off_track: 0,
            frozen: [0; 3],
            previous: None,
            bad_in_row: 0,
            last_good: None,
            recorded: false,
        }
    }

    /// Takes the object's position at the start of the trial (tick 0) as the first good
    /// reading, when it is plausible; it is not a sample.
    ///
    /// # Errors
    /// The reading's own fault kind, `NonFinite` or `OutOfRange` (outside the workspace): no
    /// reference is kept, and the caller counts the kind.
    pub fn starting_object(&mut self, reading: Result<Sample, ErrorKind>) -> Result<(), ErrorKind> {
        let p = reading?;
        if !p.iter().all(|v| v.is_finite()) {
            return Err(ErrorKind::NonFinite);
        }
        if !self.limits.in_workspace(&p) {
            return Err(ErrorKind::OutOfRange);
        }
        self.last_good = Some((p, 0));
        Ok(())
    }

    /// Checks a measured control period (s) against the plan's period.
    ///
    /// # Errors
    /// [`Check::Period`] when it is not finite, not positive (a timer that reads 0 is broken)
    /// or longer than allowed.
    pub fn period(&self, measured: Option<f32>, tick: u32) -> Result<(), MonitorFault> {
        let Some(p) = measured else { return Ok(()) };
        let limit = self.dt * self.limits.max_period_ratio;
        if p.is_finite() && p > 0.0 && p <= limit {
            return Ok(());
        }
        Err(MonitorFault {
            check: Check::Period,
            tick,
            value: p,
            limit,
        })
    }

    /// Checks finite joint readings against range, rate and the command (stall detection).
    /// Returns the largest tracking error of this tick.
    ///
    /// # Errors
    /// The first failed check.
    pub fn joints(&mut self, arm: &ArmModel, state: &JointState, command: &[f32; 3], tick: u32) -> Result<f32, MonitorFault> {
        let l = self.limits;
        let fault = |check, value, limit| MonitorFault { check, tick, value, limit };
        let mut worst = (0usize, 0.0f32);
        for (j, ((lim, &a), (&r, &c))) in arm
            .joints
            .iter()
            .zip(state.angles.iter())
            .zip(state.rates.iter().zip(command.iter()))
            .enumerate()
        {
            if !lim.contains(a, l.joint_margin) {
                let outside = if a < lim.lower { lim.lower - a } else { a - lim.upper };
                return Err(fault(Check::JointRange(j), outside, l.joint_margin));
            }
            if r.abs() > l.max_joint_rate {
                return Err(fault(Check::JointRate(j), r, l.max_joint_rate));
            }
            let e = (a - c).abs();
            if e > worst.1 {
                worst = (j, e);
            }
        }
        // Near the object a joint that does not follow may be pushing it: judge tracking only
        // while the arm is clear of the object.
        let clear = self.arm_clear(arm, &state.angles);
        self.frozen_check(state, command, tick, clear)?;
        if !clear {
            // Near the object the count pauses.
        } else if worst.1 > l.max_tracking_error {
            self.off_track = self.off_track.saturating_add(1);
            if self.off_track >= l.stall_ticks {
                return Err(fault(Check::Stall(worst.0), worst.1, l.max_tracking_error));
            }
        } else {
            self.off_track = 0;
        }
        Ok(worst.1)
    }

    /// Counts, per joint, the ticks in a row it stayed still while off its command and clear
    /// of the object (near it, a joint may be pressed against it: the count pauses).
    fn frozen_check(&mut self, state: &JointState, command: &[f32; 3], tick: u32, clear: bool) -> Result<(), MonitorFault> {
        let l = self.limits;
        let previous = self.previous.replace(state.angles);
        if l.frozen_ticks == 0 {
            return Ok(());
        }
        let Some(previous) = previous else { return Ok(()) };
        for (j, (((&a, &p), &c), n)) in state
            .angles
            .iter()
            .zip(previous.iter())
            .zip(command.iter())
            .zip(self.frozen.iter_mut())
            .enumerate()
        {
            // Near the object the count pauses (neither grows nor restarts).
            let still = (a - p).abs() < l.frozen_motion && (a - c).abs() > l.frozen_error;
            *n = match (clear, still) {
                (false, _) => *n,
                (true, true) => n.saturating_add(1),
                (true, false) => 0,
            };
            if *n >= l.frozen_ticks {
                return Err(MonitorFault {
                    check: Check::Stuck(j),
                    tick,
                    value: crate::num::ticks_f32(*n),
                    limit: crate::num::ticks_f32(l.frozen_ticks),
                });
            }
        }
        Ok(())
    }

    /// The distance (m) between the last good object reading and the nearer of the arm's links
    /// and end effector (measured angles); `None` before the first reading.
    pub(crate) fn clearance(&self, arm: &ArmModel, angles: &[f32; 3]) -> Option<f32> {
        let (object, _) = self.last_good?;
        let o = Vec3::from(object);
        let (sr, sz) = arm.shoulder();
        let (c, s) = (libm::cosf(angles[crate::arm::AZIMUTH]), libm::sinf(angles[crate::arm::AZIMUTH]));
        let shoulder = Vec3::new(sr * c, sr * s, sz);
        let (elbow, hand) = (arm.elbow(angles), arm.forward(angles));
        Some(segment_distance(&o, &shoulder, &elbow).min(segment_distance(&o, &elbow, &hand)))
    }

    /// True when the arm is farther than `contact_clearance` from the object (false before the
    /// first reading): outside the zone where it may touch it.
    pub(crate) fn arm_clear(&self, arm: &ArmModel, angles: &[f32; 3]) -> bool {
        self.clearance(arm, angles).is_some_and(|d| d > self.limits.contact_clearance)
    }

    /// Judges one object reading (`Err(kind)` when the sensor answered with an error), counts
    /// a bad one in `faults`, and bridges it while the policy allows.
    ///
    /// # Errors
    /// [`Check::ObjectLost`] when one more bad sample than the policy bridges came in a row,
    /// or the first sample of the trial is bad (nothing recorded to bridge with).
    pub fn object(&mut self, reading: Result<Sample, ErrorKind>, tick: u32, faults: &mut FaultCounts) -> Result<Reading, MonitorFault> {
        let problem = match reading {
            Err(kind) => Some(kind),
            Ok(p) if !p.iter().all(|v| v.is_finite()) => Some(ErrorKind::NonFinite),
            Ok(p) if !self.limits.in_workspace(&p) || !self.plausible_speed(&p, tick) => Some(ErrorKind::OutOfRange),
            Ok(_) => None,
        };
        match (problem, reading) {
            (None, Ok(p)) => {
                self.bad_in_row = 0;
                self.last_good = Some((p, tick));
                self.recorded = true;
                Ok(Reading::Good(p))
            }
            (kind, _) => {
                faults.record(kind.unwrap_or(ErrorKind::Other));
                self.bad_in_row = self.bad_in_row.saturating_add(1);
                if self.bad_in_row > self.policy.bridge || !self.recorded {
                    return Err(MonitorFault {
                        check: Check::ObjectLost,
                        tick,
                        value: f32::from(self.bad_in_row),
                        limit: f32::from(self.policy.bridge),
                    });
                }
                faults.bridged = faults.bridged.saturating_add(1);
                Ok(Reading::Bridged)
            }
        }
    }

    /// False when `p` is farther from the last good reading than the speed limit allows.
    fn plausible_speed(&self, p: &Sample, tick: u32) -> bool {
        let Some((q, at)) = self.last_good else { return true };
        let elapsed = crate::num::ticks_f32(tick.saturating_sub(at)) * self.dt;
        let d2: f32 = p.iter().zip(q.iter()).map(|(a, b)| (a - b) * (a - b)).sum();
        let reach = self.limits.max_object_speed * elapsed;
        d2 <= reach * reach
    }
}

/// Distance from `p` to the segment `a`-`b`.
#[allow(clippy::arithmetic_side_effects)] // nalgebra vector arithmetic on f32: no panic, no overflow trap
fn segment_distance(p: &Vec3, a: &Vec3, b: &Vec3) -> f32 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        crate::num::clip((p - a).dot(&ab) / len2, 0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> Monitor {
        Monitor::new(MonitorLimits::default(), FaultPolicy::default(), 1.0 / 240.0)
    }

    /// A monitor that has seen the object far from the arm (so tracking is judged).
    fn clear_monitor() -> Monitor {
        let mut m = monitor();
        m.object(Ok([5.0, 5.0, 0.125]), 0, &mut FaultCounts::ZERO.clone()).unwrap();
        m
    }

    #[test]
    fn bridges_two_bad_samples_then_fails() {
        let mut m = monitor();
        let mut f = FaultCounts::ZERO;
        let p = [1.4, 0.0, 0.125];
        assert_eq!(m.object(Ok(p), 12, &mut f), Ok(Reading::Good(p)));
        assert_eq!(m.object(Err(ErrorKind::SensorLost), 24, &mut f), Ok(Reading::Bridged));
        assert_eq!(m.object(Ok([1e30, 0.0, 0.0]), 36, &mut f), Ok(Reading::Bridged));
        let e = m.object(Ok([f32::NAN, 0.0, 0.0]), 48, &mut f).unwrap_err();
        assert_eq!(e.check, Check::ObjectLost);
        assert_eq!((f.sensor_lost, f.out_of_range, f.non_finite, f.bridged), (1, 1, 1, 2));
    }

    #[test]
    fn a_jump_faster_than_the_limit_is_an_outlier() {
        let mut m = monitor();
        let mut f = FaultCounts::ZERO;
        m.object(Ok([1.4, 0.0, 0.125]), 12, &mut f).unwrap();
        // 12 ticks = 0.05 s; 10 m/s allows 0.5 m.
        assert_eq!(m.object(Ok([1.85, 0.0, 0.125]), 24, &mut f), Ok(Reading::Good([1.85, 0.0, 0.125])));
        assert_eq!(m.object(Ok([2.7, 0.0, 0.125]), 36, &mut f), Ok(Reading::Bridged));
        assert_eq!(f.out_of_range, 1);
    }

    #[test]
    fn a_bad_first_sample_cannot_be_bridged() {
        let mut m = monitor();
        let mut f = FaultCounts::ZERO;
        let e = m.object(Err(ErrorKind::SensorLost), 12, &mut f).unwrap_err();
        assert_eq!((e.check, f.sensor_lost, f.bridged), (Check::ObjectLost, 1, 0));
    }

    #[test]
    fn a_joint_off_track_too_long_is_an_actuator_fault() {
        let mut m = clear_monitor();
        let arm = ArmModel::default();
        let cmd = [0.0, 0.85, -1.0];
        for tick in 1..120 {
            // Moving (not frozen), but 0.35 rad off its command.
            let state = JointState {
                angles: [0.0, 0.5 + 0.001 * (tick % 2) as f32, -1.0],
                rates: [0.0; 3],
            };
            assert!(m.joints(&arm, &state, &cmd, tick).is_ok(), "tick {tick}");
        }
        let state = JointState {
            angles: [0.0, 0.5, -1.0],
            rates: [0.0; 3],
        };
        let e = m.joints(&arm, &state, &cmd, 120).unwrap_err();
        assert_eq!(e.check, Check::Stall(1));
        // A joint that does not move at all while 0.06 rad off its command, clear of the
        // object, is stuck after 24 ticks; one that moves is not.
        let mut m = clear_monitor();
        let wobbling = |t: u32| JointState {
            angles: [0.0, 0.5 + 0.001 * (t % 2) as f32, -1.0],
            rates: [0.0; 3],
        };
        let held = [0.0, 0.56, -1.0];
        assert!((1..=100).all(|t| m.joints(&arm, &wobbling(t), &held, t).is_ok()));
        let mut m = clear_monitor();
        let moving = |t: u32| [0.0, 0.56 + 0.001 * t as f32, -1.0];
        let stuck = (1..=41).find(|&t| m.joints(&arm, &state, &moving(t), t).is_err());
        assert_eq!(stuck, Some(25), "24 ticks frozen after the first reading");
        // Next to the object, the same joint may be pushing it: the count pauses there.
        let mut m = monitor();
        m.object(Ok(arm.forward(&state.angles).into()), 0, &mut FaultCounts::ZERO.clone())
            .unwrap();
        assert!((1..=200).all(|t| m.joints(&arm, &state, &moving(t), t).is_ok()));
        assert_eq!(e.check.kind(), ErrorKind::ActuatorFault);
        let off = JointState {
            angles: [0.0, 1e30, -1.0],
            rates: [0.0; 3],
        };
        assert_eq!(m.joints(&arm, &off, &cmd, 1).unwrap_err().check, Check::JointRange(1));
        assert_eq!(m.period(Some(3.0 / 240.0), 5).unwrap_err().check, Check::Period);
        assert!(m.period(Some(1.0 / 240.0), 5).is_ok() && m.period(None, 5).is_ok());
    }
}
