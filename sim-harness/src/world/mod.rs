//! One rapier world: the arm multibody loaded from the URDF asset, the cube, the ground and
//! the rover body, with per-environment mass, friction and gravity.
//!
//! The world implements the core's per-trial HAL traits, so the core's `trial::Executor`
//! drives it exactly as it would drive the rover. Starting a trial
//! ([`hal::TrialSetup::start_trial`]) builds the whole physics state afresh, so no contact or
//! solver state survives from one trial to the next. This is the one place where the core's
//! nalgebra/array types meet rapier's glam types. By concern: `asset` (URDF -> arm model),
//! `scene` (building a trial's bodies), `servo` (the servo model), `rig` (the HAL traits),
//! `probes` (read-outs for the validation tests).

use crate::scenario::{Factor, RunConfig, Scenario};
use causal_probe_core::arm::{ArmModel, JointAngles};
use causal_probe_core::hal::{self, ErrorKind};
use rapier3d::prelude::*;
use std::fmt;
use std::sync::Arc;

mod fork;
mod probes;
mod rig;
mod scene;
mod servo;
mod view;

pub use crate::asset::{ArmAsset, URDF_JOINTS};
pub use view::{Part, Placement, Role, Shape};

/// Why the simulated bench failed.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The object left the workspace (a physics blow-up or a launch).
    Escaped {
        /// Distance from its start (m).
        distance: f32,
        /// The tick.
        tick: u32,
    },
    /// A body's state became NaN or infinite.
    NonFinite {
        /// Which body.
        body: String,
        /// The tick.
        tick: u32,
    },
    /// The arm asset is unusable.
    Asset {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A request the bench cannot serve.
    Request(String),
    /// A fault of the HIL link, or the plant's error seen through it.
    Link {
        /// Its portable kind.
        kind: ErrorKind,
        /// What happened.
        what: String,
    },
    /// A fault injected by [`crate::inject::FaultyRig`].
    Injected {
        /// Its kind.
        kind: ErrorKind,
        /// The tick.
        tick: u32,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Escaped { distance, tick } => write!(f, "failed trial: object escaped {distance:.2} m from its start at tick {tick}"),
            Self::NonFinite { body, tick } => write!(f, "failed trial: {body} state is not finite at tick {tick}"),
            Self::Asset { file, reason } => write!(f, "{file}: {reason}"),
            Self::Request(r) => write!(f, "{r}"),
            Self::Injected { kind, tick } => write!(f, "injected fault: {kind} at tick {tick}"),
            Self::Link { kind, what } => write!(f, "link: {what} ({kind})"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<crate::asset::AssetError> for SimError {
    fn from(e: crate::asset::AssetError) -> Self {
        Self::Asset {
            file: e.file,
            reason: e.reason,
        }
    }
}

impl hal::Error for SimError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Escaped { .. } => ErrorKind::OutOfRange,
            Self::NonFinite { .. } => ErrorKind::NonFinite,
            Self::Asset { .. } | Self::Request(_) => ErrorKind::InvalidConfig,
            Self::Injected { kind, .. } | Self::Link { kind, .. } => *kind,
        }
    }
}

/// One environment's physical parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvParams {
    /// Cube mass (kg).
    pub mass: f32,
    /// Cube-ground friction.
    pub friction: f32,
    /// Gravity (m/s^2, pointing -z).
    pub gravity: f32,
}

impl EnvParams {
    /// The scenario's fixed values with `factor` set to `value`.
    pub fn with_factor(scenario: &Scenario, value: f64) -> Self {
        let w = &scenario.world;
        let mut p = Self {
            mass: w.mass as f32,
            friction: w.friction as f32,
            gravity: w.gravity as f32,
        };
        p.set(scenario.case.factor, value);
        p
    }

    /// Sets `factor` to `value`.
    pub fn set(&mut self, factor: Factor, value: f64) {
        match factor {
            Factor::Mass => self.mass = value as f32,
            Factor::Friction => self.friction = value as f32,
            Factor::Gravity => self.gravity = value as f32,
        }
    }
}

/// Everything a world is built from that does not change between environments.
#[derive(Clone, Debug)]
pub struct WorldSpec {
    /// The arm asset.
    pub asset: Arc<ArmAsset>,
    /// The scenario.
    pub scenario: Arc<RunConfig>,
}

/// Live handles of a built world.
struct Live {
    physics: PhysicsWorld,
    cube: RigidBodyHandle,
    cube_collider: ColliderHandle,
    ground_collider: ColliderHandle,
    has_arm: bool,
    joints: [MultibodyJointHandle; 3],
    effector: RigidBodyHandle,
    ground: RigidBodyHandle,
    rover: RigidBodyHandle,
}

/// A simulated rig: one environment, rebuilt at every trial start.
pub struct World {
    spec: WorldSpec,
    env: EnvParams,
    live: Option<Live>,
    command: JointAngles,
    previous_command: JointAngles,
    /// Torque applied by each servo at the last tick (N m).
    pub last_torque: [f32; 3],
    /// Largest |torque| / limit seen since the trial started.
    pub max_torque_ratio: f32,
    /// Time spent inside the physics step since the world was made (for `bench`).
    pub physics_time: std::time::Duration,
    /// True once any part of the arm has been in contact (or within the contact prediction
    /// distance) of the cube since the trial started.
    pub touched: bool,
    /// True once the arm has been in contact with the ground since the trial started (the
    /// ground's friction then acted on the arm: see [`World::fork`]).
    arm_on_ground: bool,
    with_arm: bool,
    tick: u32,
}

const DIM: usize = 3;

/// The multibody and link of a joint.
fn joint_link(physics: &PhysicsWorld, h: MultibodyJointHandle) -> Result<(&Multibody, &MultibodyLink), SimError> {
    let (mb, link_id) = physics
        .multibody_joints
        .get(h)
        .ok_or_else(|| SimError::Request("joint handle lost".into()))?;
    let link = mb.link(link_id).ok_or_else(|| SimError::Request("joint link lost".into()))?;
    Ok((mb, link))
}

impl World {
    /// A world for one environment; call [`hal::TrialSetup::start_trial`] before stepping it.
    pub fn new(spec: WorldSpec, env: EnvParams) -> Self {
        Self {
            spec,
            env,
            live: None,
            command: [0.0; 3],
            previous_command: [0.0; 3],
            last_torque: [0.0; 3],
            max_torque_ratio: 0.0,
            physics_time: std::time::Duration::ZERO,
            touched: false,
            arm_on_ground: false,
            with_arm: true,
            tick: 0,
        }
    }

    /// A world with the cube, the ground and the rover body but no arm: what the cube does
    /// when nothing touches it (used to share untouched rollouts between environments).
    pub fn without_arm(spec: WorldSpec, env: EnvParams) -> Self {
        Self {
            with_arm: false,
            ..Self::new(spec, env)
        }
    }

    /// The environment.
    pub fn env(&self) -> EnvParams {
        self.env
    }

    /// The arm model of the asset, with the scenario's speed limit.
    pub fn arm(&self) -> ArmModel {
        self.spec.scenario.arm(self.spec.asset.arm)
    }

    fn live(&self) -> Result<&Live, SimError> {
        self.live
            .as_ref()
            .ok_or_else(|| SimError::Request("world used before start_trial".into()))
    }

    fn live_mut(&mut self) -> Result<&mut Live, SimError> {
        self.live
            .as_mut()
            .ok_or_else(|| SimError::Request("world used before start_trial".into()))
    }

    /// Ticks stepped since the trial started.
    pub fn tick(&self) -> u32 {
        self.tick
    }
}
