//! Forking a world mid-trial: a copy of its whole physics state, for another environment whose
//! difference has not acted yet. The environments of the friction case differ only in the
//! ground's friction, and until the arm first touches the cube it rests the same way whatever
//! the friction (nothing pushes it sideways), so a copy of one environment's world taken before
//! the touch is another environment's world at that tick once its own friction is set. A mass
//! acts at once (the resting contact's impulses scale with it), so masses are not forked.

use super::{Live, World};
use rapier3d::prelude::*;

/// A copy of a physics world's state; the pipelines are workspace only and start empty. `None`
/// for a world with impulse joints (this scene has none, and rapier cannot copy them).
fn copy(p: &PhysicsWorld) -> Option<PhysicsWorld> {
    if !p.impulse_joints.is_empty() {
        return None;
    }
    Some(PhysicsWorld {
        gravity: p.gravity,
        integration_parameters: p.integration_parameters,
        physics_pipeline: PhysicsPipeline::new(),
        collision_pipeline: CollisionPipeline::new(),
        islands: p.islands.clone(),
        broad_phase: p.broad_phase.clone(),
        narrow_phase: p.narrow_phase.clone(),
        bodies: p.bodies.clone(),
        colliders: p.colliders.clone(),
        impulse_joints: ImpulseJointSet::new(),
        multibody_joints: p.multibody_joints.clone(),
        soft_bodies: p.soft_bodies.clone(),
        ccd_solver: p.ccd_solver.clone(),
    })
}

impl World {
    /// A copy of this world at its current tick; `None` before a trial started.
    pub fn snapshot(&self) -> Option<World> {
        let live = self.live.as_ref()?;
        Some(World {
            spec: self.spec.clone(),
            env: self.env,
            live: Some(Live {
                physics: copy(&live.physics)?,
                ..*live
            }),
            command: self.command,
            previous_command: self.previous_command,
            last_torque: self.last_torque,
            max_torque_ratio: self.max_torque_ratio,
            physics_time: std::time::Duration::ZERO,
            touched: self.touched,
            arm_on_ground: self.arm_on_ground,
            with_arm: self.with_arm,
            tick: self.tick,
        })
    }

    /// Whether [`World::fork`] can make this snapshot `env`'s world: `env` differs from this
    /// world's environment in the friction alone (the mass and the gravity act before any touch:
    /// the cube's resting contact and the arm), and the ground's friction has not acted on the
    /// arm (it never touched the ground).
    pub fn can_fork(&self, env: &super::EnvParams) -> bool {
        self.env.same_but_friction(env) && !self.arm_on_ground && self.live.is_some()
    }

    /// This snapshot as environment `env`'s world: the ground's friction set to its own. `None`
    /// when it [cannot be forked](World::can_fork).
    pub fn fork(&self, env: super::EnvParams) -> Option<World> {
        if !self.can_fork(&env) {
            return None;
        }
        let mut w = self.snapshot()?;
        w.env = env;
        let live = w.live.as_mut()?;
        let ground = live.ground_collider;
        let physics = &mut live.physics;
        physics.colliders.get_mut(ground)?.set_friction(env.friction);
        physics.narrow_phase.refresh_contact_friction(&physics.colliders, ground);
        Some(w)
    }
}
