//! The arm asset: the URDF parsed once, and the core's arm model derived from it (below the
//! scenario, which checks a cube against the arm's reach, and the world, which builds it).

use causal_probe_core::arm::{ArmModel, JointLimit};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot, urdf_rs};
use std::path::{Path, PathBuf};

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

/// An unusable arm asset: the file and what is wrong with it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AssetError {
    /// The file.
    pub file: String,
    /// What is wrong.
    pub reason: String,
}

impl std::fmt::Display for AssetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.file, self.reason)
    }
}

impl std::error::Error for AssetError {}

/// The error for `path`.
pub(crate) fn asset_err(path: &Path, reason: impl Into<String>) -> AssetError {
    AssetError {
        file: path.display().to_string(),
        reason: reason.into(),
    }
}

impl ArmAsset {
    /// Loads the URDF and derives the arm model from it.
    ///
    /// # Errors
    /// [`AssetError`] naming the file and the missing or unsupported element.
    pub fn load(path: &Path, arm_friction: f32) -> Result<Self, AssetError> {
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
        let joint = |name: &str| -> Result<(usize, &urdf_rs::Joint), AssetError> {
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
