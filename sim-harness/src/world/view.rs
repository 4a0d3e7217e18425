//! What a viewer draws of a live world: every collider's role, shape and pose, and the
//! points where the arm touches the cube (read by the replay recorder).

use super::{SimError, World};
use causal_probe_core::arm::JointAngles;

/// What a collider belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The ground (a fixed slab whose top face is z = 0).
    Ground,
    /// The rover body (fixed).
    Rover,
    /// The object.
    Cube,
    /// A link of the arm, or its end effector.
    Arm,
}

/// A collider's shape in its own frame (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A box of these half extents.
    Box([f32; 3]),
    /// A ball of this radius.
    Ball(f32),
    /// A shape the viewer has no primitive for (drawn as nothing).
    Other,
}

/// A pose in the world frame: position (m) and unit quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Placement {
    /// Position (m).
    pub position: [f32; 3],
    /// Orientation as a unit quaternion `[x, y, z, w]`.
    pub rotation: [f32; 4],
}

/// One collider as a viewer draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Part {
    /// What it belongs to.
    pub role: Role,
    /// Its shape.
    pub shape: Shape,
    /// Its pose now.
    pub pose: Placement,
}

impl World {
    /// Every collider of the live world, in the world's (deterministic) collider order.
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn parts(&self) -> Result<Vec<Part>, SimError> {
        let live = self.live()?;
        let parts = live
            .physics
            .colliders
            .iter()
            .map(|(_, c)| {
                let role = match c.parent() {
                    Some(b) if b == live.cube => Role::Cube,
                    Some(b) if b == live.ground => Role::Ground,
                    Some(b) if b == live.rover => Role::Rover,
                    _ => Role::Arm,
                };
                let shape = if let Some(b) = c.shape().as_cuboid() {
                    Shape::Box(b.half_extents.into())
                } else if let Some(b) = c.shape().as_ball() {
                    Shape::Ball(b.radius)
                } else {
                    Shape::Other
                };
                // From the parent body's pose, which is current even before the first step
                // (a collider's own pose is synchronised with its body during a step).
                let p = match (c.parent().and_then(|b| live.physics.bodies.get(b)), c.position_wrt_parent()) {
                    (Some(b), Some(rel)) => *b.position() * *rel,
                    _ => *c.position(),
                };
                Part {
                    role,
                    shape,
                    pose: Placement {
                        position: p.translation.into(),
                        rotation: p.rotation.to_array(),
                    },
                }
            })
            .collect();
        Ok(parts)
    }

    /// The world points where the arm touches the cube now (one per contact point).
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn arm_contacts(&self) -> Result<Vec<[f32; 3]>, SimError> {
        let live = self.live()?;
        let colliders = &live.physics.colliders;
        let mut out = Vec::new();
        for pair in live.physics.narrow_phase.contact_pairs_with(live.cube_collider) {
            let other = if pair.collider1 == live.cube_collider {
                pair.collider2
            } else {
                pair.collider1
            };
            let arm = colliders
                .get(other)
                .and_then(|c| c.parent())
                .is_some_and(|b| b != live.ground && b != live.rover && b != live.cube);
            let Some(c1) = colliders.get(pair.collider1) else {
                continue;
            };
            if !arm {
                continue;
            }
            for m in pair.manifolds() {
                for p in m.points.iter().filter(|p| p.dist <= 0.0) {
                    out.push((*c1.position() * p.local_p1).into());
                }
            }
        }
        Ok(out)
    }

    /// The joint angles commanded at the last tick (rad).
    pub fn commanded(&self) -> JointAngles {
        self.command
    }
}
