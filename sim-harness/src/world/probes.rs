//! Read-outs of a world for the validation tests (cube velocity, effector position, contact
//! frictions, sleep state).

use super::{SimError, World};
use rapier3d::prelude::*;

impl World {
    /// Sets the cube's velocity (for validation tests).
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn set_cube_velocity(&mut self, v: [f32; 3]) -> Result<(), SimError> {
        let live = self.live_mut()?;
        if let Some(b) = live.physics.bodies.get_mut(live.cube) {
            b.set_linvel(Vector::new(v[0], v[1], v[2]), true);
        }
        Ok(())
    }

    /// The cube's velocity.
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn cube_velocity(&self) -> Result<[f32; 3], SimError> {
        let live = self.live()?;
        let v = live.physics.bodies.get(live.cube).map(|b| b.linvel()).unwrap_or(Vector::ZERO);
        Ok([v.x, v.y, v.z])
    }

    /// The end-effector centre, from the physics (not from FK).
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn effector_position(&self) -> Result<[f32; 3], SimError> {
        let live = self.live()?;
        // The sphere sits `forearm` along the x axis of the link that carries it.
        let offset = Vector::new(self.spec.asset.arm.forearm, 0.0, 0.0);
        let p = live
            .physics
            .bodies
            .get(live.effector)
            .map(|b| *b.position() * offset)
            .unwrap_or(Vector::ZERO);
        Ok([p.x, p.y, p.z])
    }

    /// The combined friction of every touching contact pair, named by its bodies
    /// (`cube-ground`, `arm-cube`, `arm-ground`, ...), for validation tests.
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn contact_frictions(&self) -> Result<Vec<(String, f32)>, SimError> {
        let live = self.live()?;
        let name = |h: ColliderHandle| -> &'static str {
            match live.physics.colliders.get(h).and_then(|c| c.parent()) {
                Some(b) if b == live.cube => "cube",
                Some(b) if b == live.ground => "ground",
                Some(b) if b == live.rover => "rover",
                _ => "arm",
            }
        };
        let mut out = Vec::new();
        for pair in live.physics.narrow_phase.contact_pairs() {
            let mut names = [name(pair.collider1), name(pair.collider2)];
            names.sort_unstable();
            for m in pair.manifolds().iter().filter(|m| !m.data.solver_contacts.is_empty()) {
                out.push((format!("{}-{}", names[0], names[1]), m.data.friction));
            }
        }
        Ok(out)
    }

    /// Whether the cube, and every arm link, is asleep (rapier's sleeping: not integrated).
    ///
    /// # Errors
    /// [`SimError::Request`] before a trial started.
    pub fn asleep(&self) -> Result<(bool, bool), SimError> {
        let live = self.live()?;
        let cube = live.physics.bodies.get(live.cube).is_some_and(|b| b.is_sleeping());
        let arm = live
            .physics
            .bodies
            .iter()
            .filter(|(h, b)| b.is_dynamic() && *h != live.cube)
            .all(|(_, b)| b.is_sleeping());
        Ok((cube, arm))
    }
}
