//! One rapier world: the arm multibody loaded from the URDF asset, the cube, the ground and
//! the rover body, with per-environment mass, friction and gravity.
//!
//! The world implements the core's per-trial HAL traits, so `causal_probe_core::trajectory::
//! execute` drives it exactly as it would drive the rover. [`World::start_trial`] builds the
//! whole physics state afresh, so no contact or solver state survives from one trial to the
//! next. This is the one place where the core's nalgebra/array types meet rapier's glam types.

use crate::scenario::{Factor, Scenario};
use causal_probe_core::arm::{ArmModel, JOINT_NAMES, JointAngles, JointLimit};
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, JointState, ObjectSensor, TrialSetup};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, urdf_rs};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
        }
    }
}

impl std::error::Error for SimError {}

impl hal::Error for SimError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Escaped { .. } => ErrorKind::OutOfRange,
            Self::NonFinite { .. } => ErrorKind::NonFinite,
            Self::Asset { .. } | Self::Request(_) => ErrorKind::InvalidConfig,
            Self::Injected { kind, .. } => *kind,
        }
    }
}

/// Names of the URDF joints the core's three joints map to.
pub const URDF_JOINTS: [&str; 3] = ["azimuth", "shoulder", "elbow"];

/// The arm asset: the parsed URDF (as a template to instantiate per trial) and the kinematic
/// model the core needs, both from the same file.
#[derive(Clone, Debug)]
pub struct ArmAsset {
    /// The file it came from.
    pub path: PathBuf,
    /// Rapier bodies and joints, not yet in any world.
    pub robot: UrdfRobot,
    /// Index in `robot.joints` of each of the three joints.
    pub joint_slots: [usize; 3],
    /// Index in `robot.links` of the link carrying the end-effector sphere.
    pub effector_slot: usize,
    /// Kinematics, joint ranges and torque limits (efforts) read from the URDF.
    pub arm: ArmModel,
}

fn asset_err(path: &Path, reason: impl Into<String>) -> SimError {
    SimError::Asset {
        file: path.display().to_string(),
        reason: reason.into(),
    }
}

impl ArmAsset {
    /// Loads the URDF and derives the arm model from it.
    ///
    /// # Errors
    /// [`SimError::Asset`] naming the file and the missing or unsupported element.
    pub fn load(path: &Path, arm_friction: f32) -> Result<Self, SimError> {
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            enable_joint_collisions: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic(),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(arm_friction)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(0.0),
            ..UrdfLoaderOptions::default()
        };
        if !path.exists() {
            return Err(asset_err(path, "file not found"));
        }
        let (robot, urdf) = UrdfRobot::from_file(path, options, None).map_err(|e| asset_err(path, format!("not a valid URDF: {e}")))?;
        let joint = |name: &str| -> Result<(usize, &urdf_rs::Joint), SimError> {
            let (ui, j) = urdf
                .joints
                .iter()
                .enumerate()
                .find(|(_, j)| j.name == name)
                .ok_or_else(|| asset_err(path, format!("no joint named `{name}`")))?;
            let slot = robot
                .joints
                .iter()
                .position(|rj| rj.urdf_joint_index == ui)
                .ok_or_else(|| asset_err(path, format!("joint `{name}` was dropped by the loader")))?;
            Ok((slot, j))
        };
        let (az_slot, az) = joint("azimuth")?;
        let (sh_slot, sh) = joint("shoulder")?;
        let (el_slot, el) = joint("elbow")?;
        let expect_axis = |j: &urdf_rs::Joint, axis: [f64; 3]| {
            if j.axis.xyz.0 == axis {
                Ok(())
            } else {
                Err(asset_err(
                    path,
                    format!("joint `{}` axis {:?}: the core's kinematics need {axis:?}", j.name, j.axis.xyz.0),
                ))
            }
        };
        expect_axis(az, [0.0, 0.0, 1.0])?;
        expect_axis(sh, [0.0, -1.0, 0.0])?;
        expect_axis(el, [0.0, -1.0, 0.0])?;
        for j in [az, sh, el] {
            if j.origin.rpy.0 != [0.0; 3] {
                return Err(asset_err(
                    path,
                    format!("joint `{}` has a rotated origin; the core's kinematics need rpy 0", j.name),
                ));
            }
        }
        // The end effector: the sphere collision of the elbow's child link, on its x axis.
        let effector_link = &el.child.link;
        let effector_slot = robot
            .links
            .iter()
            .position(|l| urdf.links.get(l.urdf_link_index).is_some_and(|u| &u.name == effector_link))
            .ok_or_else(|| asset_err(path, format!("end-effector link `{effector_link}` missing")))?;
        let (radius, centre) = urdf
            .links
            .iter()
            .find(|l| &l.name == effector_link)
            .and_then(|l| {
                l.collision.iter().find_map(|c| match c.geometry {
                    urdf_rs::Geometry::Sphere { radius } => Some((radius, c.origin.xyz.0)),
                    _ => None,
                })
            })
            .ok_or_else(|| asset_err(path, format!("link `{effector_link}` needs a sphere collision (the end effector)")))?;
        if centre[1] != 0.0 || centre[2] != 0.0 {
            return Err(asset_err(
                path,
                format!("end-effector sphere at {centre:?}: the core's kinematics need it on the link's x axis"),
            ));
        }
        let limit = |j: &urdf_rs::Joint| JointLimit {
            lower: j.limit.lower as f32,
            upper: j.limit.upper as f32,
            max_torque: j.limit.effort as f32,
        };
        let arm = ArmModel {
            base_height: az.origin.xyz.0[2] as f32,
            shoulder_offset: sh.origin.xyz.0[0] as f32,
            upper_arm: el.origin.xyz.0[0] as f32,
            forearm: centre[0] as f32,
            effector_radius: radius as f32,
            ground_height: 0.0,
            joints: [limit(az), limit(sh), limit(el)],
            max_effector_speed: ArmModel::default().max_effector_speed,
        };
        arm.validate().map_err(|e| asset_err(path, e.to_string()))?;
        Ok(Self {
            path: path.to_path_buf(),
            robot,
            joint_slots: [az_slot, sh_slot, el_slot],
            effector_slot,
            arm,
        })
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
        match scenario.case.factor {
            Factor::Mass => p.mass = value as f32,
            Factor::Friction => p.friction = value as f32,
            Factor::Gravity => p.gravity = value as f32,
        }
        p
    }
}

/// Everything a world is built from that does not change between environments.
#[derive(Clone, Debug)]
pub struct WorldSpec {
    /// The arm asset.
    pub asset: Arc<ArmAsset>,
    /// The scenario.
    pub scenario: Arc<Scenario>,
}

/// Live handles of a built world.
struct Live {
    physics: PhysicsWorld,
    cube: RigidBodyHandle,
    cube_collider: ColliderHandle,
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
    /// A world for one environment; call [`TrialSetup::start_trial`] before stepping it.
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
        self.spec.scenario.with_speed(self.spec.asset.arm)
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

    /// Builds the physics state: ground, rover body, cube at its start, arm at `angles`, at rest.
    fn build(&self, angles: &JointAngles) -> Result<Live, SimError> {
        let sc = &self.spec.scenario;
        let w = &sc.world;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -self.env.gravity);
        physics.integration_parameters.dt = (1.0 / sc.trial.rate_hz) as f32;
        physics.integration_parameters.num_solver_iterations = w.solver_iterations;
        // Ground: top face at z = 0. All contacts multiply friction, so cube-ground = 1 * mu and
        // arm-cube = arm_friction * 1 exactly.
        let ground = physics
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
        physics.colliders.insert_with_parent(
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

    /// Joint angles and rates of the live world.
    fn read_joints(&self) -> Result<JointState, SimError> {
        let live = self.live()?;
        let mut state = JointState::default();
        if !live.has_arm {
            return Ok(state);
        }
        for (j, h) in live.joints.iter().enumerate() {
            let (mb, link) = joint_link(&live.physics, *h)?;
            state.angles[j] = link.joint().coords()[DIM];
            state.rates[j] = mb.joint_velocity(link).get(0).copied().unwrap_or(0.0);
        }
        Ok(state)
    }

    /// Applies the servo torques for the current command: PD with velocity feed-forward,
    /// saturated at each joint's limit, as equal and opposite torques on the joint's two links.
    fn apply_servos(&mut self, wake: bool) -> Result<(), SimError> {
        if !self.with_arm {
            return Ok(());
        }
        let state = self.read_joints()?;
        let dt = (1.0 / self.spec.scenario.trial.rate_hz) as f32;
        let w = &self.spec.scenario.world;
        let limits = self.spec.asset.arm.joints;
        let mut torque = [0.0f32; 3];
        for j in 0..3 {
            let target_rate = (self.command[j] - self.previous_command[j]) / dt;
            let kp = w.servo_stiffness[j] as f32;
            let kd = w.servo_damping[j] as f32;
            let raw = kp * (self.command[j] - state.angles[j]) + kd * (target_rate - state.rates[j]);
            let max = limits[j].max_torque;
            torque[j] = raw.clamp(-max, max);
            self.max_torque_ratio = self.max_torque_ratio.max(torque[j].abs() / max);
        }
        self.last_torque = torque;
        let live = self.live_mut()?;
        // Read every joint's bodies and axis first (the multibody borrow), then push torques.
        let mut pairs = [(RigidBodyHandle::invalid(), None, Vector::ZERO, 0.0f32); 3];
        for ((pair, h), t) in pairs.iter_mut().zip(live.joints.iter()).zip(torque) {
            let (mb, link) = joint_link(&live.physics, *h)?;
            let parent = link.parent_id().and_then(|p| mb.link(p)).map(|p| p.rigid_body_handle());
            *pair = (
                link.rigid_body_handle(),
                parent,
                link.joint().data.local_frame2.rotation * Vector::X,
                t,
            );
        }
        for (child, parent, local_axis, t) in pairs {
            let axis = live
                .physics
                .bodies
                .get(child)
                .map(|b| *b.rotation() * local_axis)
                .unwrap_or(Vector::ZERO);
            if let Some(b) = live.physics.bodies.get_mut(child) {
                b.add_torque(axis * t, wake);
            }
            if let Some(b) = parent.and_then(|p| live.physics.bodies.get_mut(p)) {
                b.add_torque(-axis * t, wake);
            }
        }
        Ok(())
    }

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

    /// Ticks stepped since the trial started.
    pub fn tick(&self) -> u32 {
        self.tick
    }

    /// Steps the physics once without touching the servos' command (for validation tests).
    ///
    /// # Errors
    /// As [`ControlClock::wait_tick`].
    pub fn step_physics(&mut self) -> Result<(), SimError> {
        self.wait_tick()
    }
}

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
        let start = self.spec.scenario.world.cube_start;
        let escape = self.spec.scenario.world.escape_distance as f32;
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
            self.touched = live.physics.narrow_phase.contact_pairs_with(live.cube_collider).any(|p| {
                let other = if p.collider1 == live.cube_collider {
                    p.collider2
                } else {
                    p.collider1
                };
                is_arm(other) && p.manifolds().iter().any(|m| !m.points.is_empty())
            });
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
