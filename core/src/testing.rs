//! Test doubles for rigs (behind the `testing` feature, outside the flight API): a kinematic
//! rig whose servos are perfect and whose object never moves.

use crate::arm::JointAngles;
use crate::hal;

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
        self.ticks = self.ticks.saturating_add(1);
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
