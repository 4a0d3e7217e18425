//! Building a trial's scene: ground, rover body, cube, and the arm multibody at its start pose.

use super::{Live, SimError, World};
use crate::asset::asset_err;
use causal_probe_core::arm::{JOINT_NAMES, JointAngles};
use rapier3d::prelude::*;
use rapier3d_urdf::UrdfMultibodyOptions;

impl World {
    /// Builds the physics state: ground, rover body, cube at its start, arm at `angles`, at rest.
    pub(super) fn build(&self, angles: &JointAngles) -> Result<Live, SimError> {
        let sc = &self.spec.scenario;
        let w = &sc.scenario().world;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -self.env.gravity);
        physics.integration_parameters.dt = (1.0 / sc.scenario().trial.rate_hz) as f32;
        physics.integration_parameters.num_solver_iterations = w.solver_iterations;
        physics.integration_parameters.speculative_joint_limits = w.speculative_joint_limits;
        // Ground: top face at z = 0. All contacts multiply friction, so cube-ground = 1 * mu and
        // arm-cube = arm_friction * 1 exactly.
        let ground = physics
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
        let ground_collider = physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(100.0, 100.0, 0.5)
                .friction(self.env.friction)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(0.0),
            ground,
            &mut physics.bodies,
        );
        let (lo, hi) = (w.rover_min, w.rover_max);
        let centre = Vector::new(
            ((lo[0] + hi[0]) / 2.0) as f32,
            ((lo[1] + hi[1]) / 2.0) as f32,
            ((lo[2] + hi[2]) / 2.0) as f32,
        );
        let half = [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, (hi[2] - lo[2]) / 2.0].map(|v| v as f32);
        let rover = physics.bodies.insert(RigidBodyBuilder::fixed().translation(centre));
        physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(half[0], half[1], half[2])
                .friction(0.5)
                .friction_combine_rule(CoefficientCombineRule::Multiply),
            rover,
            &mut physics.bodies,
        );
        let s = w.cube_start.map(|v| v as f32);
        let cube = physics.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(s[0], s[1], s[2]))
                .linear_damping(0.0)
                .angular_damping(0.0),
        );
        let h = (w.cube_side / 2.0) as f32;
        let cube_collider = physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(h, h, h)
                .mass(self.env.mass)
                .friction(1.0)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(0.0),
            cube,
            &mut physics.bodies,
        );
        let mut joints = [MultibodyJointHandle::invalid(); 3];
        let mut effector = cube;
        if self.with_arm {
            (joints, effector) = self.insert_arm(&mut physics, angles)?;
        }
        // Bodies fall asleep once slow for a while (rapier's sleeping, with tighter thresholds
        // than its defaults); a command change or a contact wakes them.
        let (lin, ang, after) = (w.sleep_linear as f32, w.sleep_angular as f32, w.sleep_after as f32);
        for (_, b) in physics.bodies.iter_mut() {
            if b.is_dynamic() {
                let a = b.activation_mut();
                a.normalized_linear_threshold = lin;
                a.angular_threshold = ang;
                a.time_until_sleep = after;
            }
        }
        Ok(Live {
            physics,
            cube,
            cube_collider,
            ground_collider,
            has_arm: self.with_arm,
            joints,
            effector,
            ground,
            rover,
        })
    }

    /// Inserts the arm multibody at `angles`, at rest, with no joint damping.
    fn insert_arm(
        &self,
        physics: &mut PhysicsWorld,
        angles: &JointAngles,
    ) -> Result<([MultibodyJointHandle; 3], RigidBodyHandle), SimError> {
        let asset = &self.spec.asset;
        let handles = asset.robot.clone().insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let mut joints = [MultibodyJointHandle::invalid(); 3];
        for (j, slot) in asset.joint_slots.iter().enumerate() {
            joints[j] = handles
                .joints
                .get(*slot)
                .and_then(|h| h.joint)
                .ok_or_else(|| asset_err(&asset.path, format!("joint `{}` is not a multibody joint", JOINT_NAMES[j])))?;
        }
        let effector = handles
            .links
            .get(asset.effector_slot)
            .map(|l| l.body)
            .ok_or_else(|| asset_err(&asset.path, "no end-effector body"))?;
        for (j, h) in joints.iter().enumerate() {
            let (mb, link) = physics
                .multibody_joints
                .get_mut(*h)
                .ok_or_else(|| asset_err(&asset.path, "joint handle lost"))?;
            if j == 0 {
                mb.damping_mut().fill(0.0); // no joint damping (rapier adds 0.1 by default)
            }
            let link = mb.link_mut(link).ok_or_else(|| asset_err(&asset.path, "joint link lost"))?;
            link.joint.apply_displacement(&[angles[j]]);
        }
        if let Some((mb, _)) = physics.multibody_joints.get_mut(joints[0]) {
            mb.forward_kinematics(&physics.bodies, true);
            mb.update_rigid_bodies(&mut physics.bodies, true);
        }
        Ok((joints, effector))
    }
}
