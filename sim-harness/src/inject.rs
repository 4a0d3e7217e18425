//! Deterministic fault injection: a rig wrapper that makes a simulated trial misbehave the
//! way rover hardware does (sensor dropout, NaN telemetry, outliers, control-period overruns,
//! transient actuator faults, a joint stuck for a whole trial, an encoder offset).
//!
//! Its random stream is its own (seeded from the scenario's `[faults] seed`, the environment
//! and the rollout), separate from the learner's, the bench's and the sensor noise, so a
//! retried trial is the same trial with fresh faults, and the faults do not depend on the
//! thread count. Every draw happens whatever the outcome, so the stream never shifts.

use crate::scenario::FaultsConfig;
use crate::world::SimError;
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::rng;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// The faults of one trial attempt, drawn at its start.
#[derive(Clone, Copy, Debug, Default)]
struct TrialFaults {
    nan_at: Option<u32>,
    nan_in_object: bool,
    timeout_at: Option<u32>,
    actuator_at: Option<u32>,
    stuck: Option<usize>,
    offset: Option<(usize, f32)>,
}

/// What was injected, by kind (the ground truth that tests compare detection with).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Injected {
    /// Trial attempts with a stuck joint.
    pub stuck: u32,
    /// Trial attempts with an encoder offset.
    pub offset: u32,
    /// Trial attempts with a NaN reading planned.
    pub nan: u32,
    /// Trial attempts with an overrun planned.
    pub timeout: u32,
    /// Trial attempts with a rejected command planned.
    pub actuator: u32,
    /// Object samples dropped.
    pub dropout: u32,
    /// Object samples replaced by outliers.
    pub outlier: u32,
}

/// A rig that injects the faults of a [`FaultsConfig`] into another rig's answers.
pub struct FaultyRig<'a, R> {
    /// The wrapped rig.
    pub inner: R,
    cfg: &'a FaultsConfig,
    rng: Xoshiro256PlusPlus,
    ticks: u32,
    dt: f32,
    tick: u32,
    start: JointAngles,
    trial: TrialFaults,
    nan_pending: bool,
    /// What was injected so far.
    pub injected: Injected,
}

impl Injected {
    /// Adds `other`, field by field.
    pub fn add(&mut self, o: &Self) {
        self.stuck += o.stuck;
        self.offset += o.offset;
        self.nan += o.nan;
        self.timeout += o.timeout;
        self.actuator += o.actuator;
        self.dropout += o.dropout;
        self.outlier += o.outlier;
    }

    /// `name count` pairs of the non-zero fields ("none" when nothing was injected).
    pub fn line(&self) -> String {
        let all = [
            ("stuck_joint", self.stuck),
            ("encoder_offset", self.offset),
            ("nan_telemetry", self.nan),
            ("timeout", self.timeout),
            ("actuator_fault", self.actuator),
            ("sensor_dropout", self.dropout),
            ("outlier", self.outlier),
        ];
        crate::counts::nonzero(all.iter())
    }
}

impl<'a, R> FaultyRig<'a, R> {
    /// Wraps `inner` for trials of `ticks` ticks of `dt` seconds; `seed` selects this
    /// rollout's stream (mixed with the configuration's seed).
    pub fn new(inner: R, cfg: &'a FaultsConfig, seed: u64, ticks: u32, dt: f32) -> Self {
        Self {
            inner,
            cfg,
            rng: Xoshiro256PlusPlus::seed_from_u64(cfg.seed ^ seed.wrapping_mul(0xD1B5_4A32_D192_ED03)),
            ticks: ticks.max(1),
            dt,
            tick: 0,
            start: [0.0; 3],
            trial: TrialFaults::default(),
            nan_pending: false,
            injected: Injected::default(),
        }
    }

    fn chance(&mut self, p: f64) -> bool {
        f64::from(rng::unit(&mut self.rng)) < p
    }

    /// A tick in `1..=ticks`, drawn whether or not it is used.
    fn some_tick(&mut self, happens: bool) -> Option<u32> {
        let t = 1 + (rng::index(&mut self.rng, self.ticks as usize) as u32);
        happens.then_some(t)
    }

    fn draw_trial(&mut self) {
        let c = self.cfg;
        let nan = self.chance(c.nan_telemetry);
        let nan_at = self.some_tick(nan);
        let nan_in_object = self.chance(0.5);
        let timeout = self.chance(c.timeout);
        let timeout_at = self.some_tick(timeout);
        let actuator = self.chance(c.actuator_fault);
        let actuator_at = self.some_tick(actuator);
        let stuck = self.chance(c.stuck_joint);
        let stuck_joint = 1 + rng::index(&mut self.rng, 2);
        let offset = self.chance(c.encoder_offset);
        let offset_joint = rng::index(&mut self.rng, 3);
        let sign = if self.chance(0.5) { 1.0 } else { -1.0 };
        self.trial = TrialFaults {
            nan_at,
            nan_in_object,
            timeout_at,
            actuator_at,
            stuck: stuck.then_some(stuck_joint),
            offset: offset.then_some((offset_joint, sign * c.encoder_offset_rad as f32)),
        };
        let i = &mut self.injected;
        i.nan += u32::from(nan);
        i.timeout += u32::from(timeout);
        i.actuator += u32::from(actuator);
        i.stuck += u32::from(stuck);
        i.offset += u32::from(offset);
        self.nan_pending = false;
    }
}

impl<R: hal::ErrorType<Error = SimError>> hal::ErrorType for FaultyRig<'_, R> {
    type Error = SimError;
}

impl<R: TrialSetup + hal::ErrorType<Error = SimError>> TrialSetup for FaultyRig<'_, R> {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), SimError> {
        self.draw_trial();
        self.tick = 0;
        self.start = *arm_angles;
        self.inner.start_trial(arm_angles)
    }
}

impl<R: JointServos + hal::ErrorType<Error = SimError>> JointServos for FaultyRig<'_, R> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        let mut s = self.inner.joint_state()?;
        if let Some((j, o)) = self.trial.offset {
            s.angles[j] += o;
        }
        if self.trial.nan_at == Some(self.tick) {
            if self.trial.nan_in_object {
                self.nan_pending = true;
            } else {
                s.angles[0] = f32::NAN;
            }
        }
        Ok(s)
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        if self.trial.actuator_at == Some(self.tick + 1) {
            return Err(SimError::Injected {
                kind: ErrorKind::ActuatorFault,
                tick: self.tick + 1,
            });
        }
        let mut a = *angles;
        if let Some(j) = self.trial.stuck {
            a[j] = self.start[j];
        }
        self.inner.command_angles(&a)
    }
}

impl<R: ControlClock + hal::ErrorType<Error = SimError>> ControlClock for FaultyRig<'_, R> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        self.inner.wait_tick()?;
        self.tick += 1;
        Ok(())
    }

    fn last_period(&mut self) -> Option<f32> {
        if self.trial.timeout_at == Some(self.tick) {
            return Some(3.0 * self.dt);
        }
        self.inner.last_period()
    }
}

impl<R: ObjectSensor + hal::ErrorType<Error = SimError>> ObjectSensor for FaultyRig<'_, R> {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        let dropped = self.chance(self.cfg.sensor_dropout);
        let outlier = self.chance(self.cfg.outlier);
        let scaled = self.chance(0.5);
        let mut p = self.inner.object_position()?;
        if dropped {
            self.injected.dropout += 1;
            return Err(SimError::Injected {
                kind: ErrorKind::SensorLost,
                tick: self.tick,
            });
        }
        if outlier {
            self.injected.outlier += 1;
            let gain = if scaled { self.cfg.outlier_gain as f32 } else { 1e30 };
            p = p.map(|v| v * gain);
        }
        if std::mem::take(&mut self.nan_pending) {
            p[0] = f32::NAN;
        }
        Ok(p)
    }
}
