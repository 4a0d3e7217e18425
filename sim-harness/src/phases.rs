//! Where a rollout's time goes: a rig around a [`World`] that times every tick and files it
//! under the phase of the trial it belongs to (for `causal-probe bench --learned`).
//!
//! The phases are the candidates for a speed shortcut: ticks before the arm first touches the
//! cube (shared by every environment of the mass and friction cases), ticks of the moving
//! segments after it, and ticks of the hold, split by whether the cube still moves.

use crate::world::{SimError, World};
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::{ControlClock, ErrorType, JointServos, JointState, ObjectSensor, TrialSetup};
use std::time::Instant;

/// The phases a tick can fall in.
pub const PHASES: [&str; 4] = [
    "before the first touch",
    "touched, segments",
    "hold, cube moving",
    "hold, cube at rest",
];

/// Time and ticks per phase, summed over trials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Seconds per phase (inside `wait_tick`: physics and servos).
    pub seconds: [f64; 4],
    /// Ticks per phase.
    pub ticks: [u64; 4],
    /// Hold ticks in which every body (cube and arm) was asleep.
    pub hold_all_asleep: u64,
    /// Hold ticks.
    pub hold: u64,
}

impl PhaseTimes {
    /// Adds another trial's times.
    pub fn add(&mut self, other: &Self) {
        for k in 0..4 {
            self.seconds[k] += other.seconds[k];
            self.ticks[k] += other.ticks[k];
        }
        self.hold_all_asleep += other.hold_all_asleep;
        self.hold += other.hold;
    }
}

/// A [`World`] that times its ticks by phase; every other call passes straight through.
pub struct PhaseTimer<'a> {
    world: &'a mut World,
    hold_from: u32,
    /// The times so far.
    pub times: PhaseTimes,
    /// Tick of the first touch, if any.
    pub first_touch: Option<u32>,
}

impl<'a> PhaseTimer<'a> {
    /// Times `world`, whose hold starts after tick `hold_from`.
    pub fn new(world: &'a mut World, hold_from: u32) -> Self {
        Self {
            world,
            hold_from,
            times: PhaseTimes::default(),
            first_touch: None,
        }
    }
}

impl ErrorType for PhaseTimer<'_> {
    type Error = SimError;
}

impl TrialSetup for PhaseTimer<'_> {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), SimError> {
        self.first_touch = None;
        self.world.start_trial(arm_angles)
    }
}

impl JointServos for PhaseTimer<'_> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        self.world.joint_state()
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        self.world.command_angles(angles)
    }
}

impl ObjectSensor for PhaseTimer<'_> {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        self.world.object_position()
    }
}

impl ControlClock for PhaseTimer<'_> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        let started = Instant::now();
        let r = self.world.wait_tick();
        let seconds = started.elapsed().as_secs_f64();
        r?;
        let tick = self.world.tick();
        if self.world.touched && self.first_touch.is_none() {
            self.first_touch = Some(tick);
        }
        let hold = tick > self.hold_from;
        let phase = if !self.world.touched && !hold {
            0
        } else if !hold {
            1
        } else {
            let v = self.world.cube_velocity()?;
            let (cube, arm) = self.world.asleep()?;
            self.times.hold += 1;
            self.times.hold_all_asleep += u64::from(cube && arm);
            if cube || v.iter().all(|c| *c == 0.0) { 3 } else { 2 }
        };
        self.times.seconds[phase] += seconds;
        self.times.ticks[phase] += 1;
        Ok(())
    }
}
