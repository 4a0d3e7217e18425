//! The world as a per-trial rig: the core's HAL traits.

use super::{SimError, World};
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::{self, ControlClock, JointServos, JointState, ObjectSensor, TrialSetup};
use rapier3d::prelude::*;

impl hal::ErrorType for World {
    type Error = SimError;
}

impl TrialSetup for World {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), SimError> {
        self.live = Some(self.build(arm_angles)?);
        self.command = *arm_angles;
        self.previous_command = *arm_angles;
        self.last_torque = [0.0; 3];
        self.max_torque_ratio = 0.0;
        self.touched = false;
        self.arm_on_ground = false;
        self.tick = 0;
        Ok(())
    }
}

impl JointServos for World {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        self.read_joints()
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        self.previous_command = self.command;
        self.command = *angles;
        Ok(())
    }
}

impl ControlClock for World {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        {
            let live = self.live_mut()?;
            for (_, b) in live.physics.bodies.iter_mut() {
                b.reset_torques(false);
            }
        }
        let command_changed = self.command != self.previous_command;
        self.apply_servos(command_changed)?;
        // The feed-forward rate holds for one tick only.
        self.previous_command = self.command;
        self.tick += 1;
        let tick = self.tick;
        let start = self.spec.scenario.scenario().world.cube_start;
        let escape = self.spec.scenario.scenario().world.escape_distance as f32;
        let live = self
            .live
            .as_mut()
            .ok_or_else(|| SimError::Request("world used before start_trial".into()))?;
        let t0 = std::time::Instant::now();
        live.physics.step();
        self.physics_time += t0.elapsed();
        if !self.touched {
            let (ground, rover, cube) = (live.ground, live.rover, live.cube);
            let colliders = &live.physics.colliders;
            let is_arm = |h: ColliderHandle| {
                colliders
                    .get(h)
                    .and_then(|c| c.parent())
                    .is_some_and(|b| b != ground && b != rover && b != cube)
            };
            let arm_contact = |collider: ColliderHandle| {
                live.physics.narrow_phase.contact_pairs_with(collider).any(|p| {
                    let other = if p.collider1 == collider { p.collider2 } else { p.collider1 };
                    is_arm(other) && p.manifolds().iter().any(|m| !m.points.is_empty())
                })
            };
            self.touched = arm_contact(live.cube_collider);
            self.arm_on_ground |= arm_contact(live.ground_collider);
        }
        for (_, b) in live.physics.bodies.iter() {
            let p = b.translation();
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                let body = if b.is_dynamic() { "arm or cube" } else { "static body" };
                return Err(SimError::NonFinite { body: body.into(), tick });
            }
        }
        let p = live.physics.bodies.get(live.cube).map(|b| b.translation()).unwrap_or(Vector::ZERO);
        let d = ((p.x - start[0] as f32).powi(2) + (p.y - start[1] as f32).powi(2) + (p.z - start[2] as f32).powi(2)).sqrt();
        if d > escape {
            return Err(SimError::Escaped { distance: d, tick });
        }
        Ok(())
    }
}

impl ObjectSensor for World {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        let live = self.live()?;
        let p = live
            .physics
            .bodies
            .get(live.cube)
            .map(|b| b.translation())
            .ok_or_else(|| SimError::Request("cube lost".into()))?;
        Ok([p.x, p.y, p.z])
    }
}
