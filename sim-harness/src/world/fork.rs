//! Forking a world mid-trial: a copy of its whole physics state, for another environment of the
//! mass or friction case before the arm first touches the cube. Until then the arm moves the
//! same way in every environment. The resting cube moves the same bits whatever its friction
//! (nothing pushes it sideways), so for another friction the copy needs only that friction. A
//! mass acts at once (the resting contact's impulses scale with it, and the cube's positions
//! differ in their last bits unless the masses are a power of two apart), so for another mass
//! the cube's state and its ground contact come from a cube-only world of that mass at the same
//! tick.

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

    /// Whether [`World::fork`] can make this snapshot `env`'s world: `env` has this world's
    /// gravity (it acts on the arm from the start), and the ground's friction has not acted on
    /// the arm (it never touched the ground).
    pub fn can_fork(&self, env: &super::EnvParams) -> bool {
        env.gravity == self.env.gravity && !self.arm_on_ground && self.live.is_some()
    }

    /// Whether a fork to `env` needs `env`'s own resting cube ([`World::fork`]): its mass differs.
    pub fn needs_resting(&self, env: &super::EnvParams) -> bool {
        env.mass != self.env.mass
    }

    /// Whether the cube sleeps.
    fn cube_sleeps(&self) -> bool {
        self.live
            .as_ref()
            .and_then(|l| l.physics.bodies.get(l.cube))
            .is_some_and(|b| b.is_sleeping())
    }

    /// This snapshot as environment `env`'s world: the ground's friction set to its own and, for
    /// another mass, the cube's resting state and ground contact taken from `resting`, `env`'s
    /// cube-only world at the same tick (a mass acts from the start: the resting contact's
    /// impulses scale with it). `None` when it [cannot be forked](World::can_fork), or for
    /// another mass without such a `resting` world or unless both cubes sleep (an awake cube's
    /// island would carry this world's sleep timers).
    pub fn fork(&self, env: super::EnvParams, resting: Option<&World>) -> Option<World> {
        if !self.can_fork(&env) {
            return None;
        }
        let mut w = self.snapshot()?;
        w.env = env;
        let live = w.live.as_mut()?;
        let ground = live.ground_collider;
        let physics = &mut live.physics;
        if self.needs_resting(&env) {
            let r = resting.filter(|r| r.tick == self.tick && r.cube_sleeps() && self.cube_sleeps())?;
            let rl = r.live.as_ref()?;
            if (rl.cube, rl.cube_collider, rl.ground_collider) != (live.cube, live.cube_collider, ground) {
                return None;
            }
            if !physics.transplant_resting_state(&rl.physics, live.cube, live.cube_collider, ground) {
                return None;
            }
        }
        physics.colliders.get_mut(ground)?.set_friction(env.friction);
        physics.narrow_phase.refresh_contact_friction(&physics.colliders, ground);
        Some(w)
    }
}
