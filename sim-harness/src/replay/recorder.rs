//! The recording rig: a [`World`] that keeps a [`Frame`] at each trial's start and after every
//! control tick, driven by the core's executor like any other rig.

use super::Frame;
use crate::bench::{Environment, SimBench};
use crate::world::{SimError, World};
use crate::{SimAction, SimSeries};
use causal_probe_core::arm::{ArmModel, JointAngles};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{self, ControlClock, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::trial::TrialError;

/// A world that records a [`Frame`] at the trial's start and after every tick (a rig the
/// core's executor drives like any other).
pub struct Recorder {
    world: World,
    arm: ArmModel,
    frames: Vec<Frame>,
}

impl Recorder {
    /// Records the trials run on `world`.
    pub fn new(world: World) -> Self {
        Self {
            arm: world.arm(),
            world,
            frames: Vec::new(),
        }
    }

    /// The frames of the latest trial, from its start pose on.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    fn snapshot(&mut self) -> Result<(), SimError> {
        let command = self.world.commanded();
        let frame = Frame {
            tick: self.world.tick(),
            parts: self.world.parts()?,
            joints: self.world.joint_state()?,
            command,
            torque: self.world.last_torque,
            target: self.arm.forward(&command).into(),
            effector: self.world.effector_position()?,
            contacts: self.world.arm_contacts()?,
        };
        self.frames.push(frame);
        Ok(())
    }
}

impl hal::ErrorType for Recorder {
    type Error = SimError;
}

impl TrialSetup for Recorder {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), SimError> {
        self.world.start_trial(arm_angles)?;
        self.frames.clear();
        self.snapshot()
    }
}

impl JointServos for Recorder {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        self.world.joint_state()
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        self.world.command_angles(angles)
    }
}

impl ControlClock for Recorder {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        self.world.wait_tick()?;
        self.snapshot()
    }

    fn last_period(&mut self) -> Option<f32> {
        self.world.last_period()
    }
}

impl ObjectSensor for Recorder {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        self.world.object_position()
    }
}

/// Runs `action` in `env` with the noise of rollout number `run`, recording every tick.
///
/// # Errors
/// The core's [`TrialError`] around the world's [`SimError`].
pub fn record(bench: &SimBench, env: &Environment, action: &SimAction, run: u64) -> Result<(Vec<Frame>, SimSeries), TrialError<SimError>> {
    let mut rig = Recorder::new(World::new(bench.spec().clone(), env.params));
    let mut series = SimSeries::default();
    let mut faults = FaultCounts::ZERO;
    bench
        .executor()
        .run_trial(&mut rig, action, &SimBench::noise(env, run), &mut series, &mut faults)?;
    Ok((rig.frames, series))
}
