//! Arm model: the geometry, joint ranges and torque limits of the azimuth-shoulder-elbow arm
//! (docs/scenario.md, "The arm"), and its forward kinematics.
//!
//! Frame: right-handed, z up, origin on the ground under the azimuth axis, +x forward. The
//! azimuth joint turns about +z; the shoulder and elbow turn about the horizontal axis normal
//! to the arm's plane. Shoulder angle = elevation of the upper arm above horizontal; elbow
//! angle = forearm relative to upper arm, 0 straight, negative folds it downwards.

use crate::Vec3;
use libm::{cosf, sinf};

/// Index of the azimuth joint in a joint vector.
pub const AZIMUTH: usize = 0;
/// Index of the shoulder joint in a joint vector.
pub const SHOULDER: usize = 1;
/// Index of the elbow joint in a joint vector.
pub const ELBOW: usize = 2;
/// Joint names, for messages.
pub const JOINT_NAMES: [&str; 3] = ["azimuth", "shoulder", "elbow"];

/// Joint angles (radians): `[azimuth, shoulder, elbow]`.
pub type JointAngles = [f32; 3];

/// One joint's range and actuator limit.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointLimit {
    /// Lowest angle (rad).
    pub lower: f32,
    /// Highest angle (rad).
    pub upper: f32,
    /// Largest torque the servo may apply (N·m).
    pub max_torque: f32,
}

impl JointLimit {
    /// True when `angle` lies in `[lower - tol, upper + tol]`.
    pub fn contains(&self, angle: f32, tol: f32) -> bool {
        angle >= self.lower - tol && angle <= self.upper + tol
    }

    /// `angle` clamped into the range. Never panics: NaN stays NaN, and an inverted range
    /// (which [`ArmModel::validate`] refuses) gives `lower`.
    pub fn clamp(&self, angle: f32) -> f32 {
        if angle < self.lower {
            self.lower
        } else if angle > self.upper {
            self.upper
        } else {
            angle
        }
    }
}

/// Kinematic model of the arm: everything IK and trajectory execution need.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArmModel {
    /// Height of the azimuth and shoulder axes above the ground (m).
    pub base_height: f32,
    /// Horizontal distance from the azimuth axis to the shoulder axis (m).
    pub shoulder_offset: f32,
    /// Upper-arm length, shoulder to elbow (m).
    pub upper_arm: f32,
    /// Forearm length, elbow to end-effector centre (m).
    pub forearm: f32,
    /// Radius of the end-effector sphere (m); its centre stays this far above the ground.
    pub effector_radius: f32,
    /// Height of the ground plane (m).
    pub ground_height: f32,
    /// Limits of `[azimuth, shoulder, elbow]`.
    pub joints: [JointLimit; 3],
    /// Largest commanded end-effector speed (m/s).
    pub max_effector_speed: f32,
}

const DEG: f32 = core::f32::consts::PI / 180.0;

impl Default for ArmModel {
    /// The reference arm of docs/scenario.md.
    fn default() -> Self {
        Self {
            base_height: 0.80,
            shoulder_offset: 0.20,
            upper_arm: 1.00,
            forearm: 0.80,
            effector_radius: 0.05,
            ground_height: 0.0,
            joints: [
                JointLimit {
                    lower: -90.0 * DEG,
                    upper: 90.0 * DEG,
                    max_torque: 460.0,
                },
                JointLimit {
                    lower: 0.0,
                    upper: 150.0 * DEG,
                    max_torque: 460.0,
                },
                JointLimit {
                    lower: -180.0 * DEG,
                    upper: 0.0,
                    max_torque: 240.0,
                },
            ],
            max_effector_speed: 2.0,
        }
    }
}

/// What is wrong with an arm model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmError {
    /// A field is NaN or infinite.
    NonFinite {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// A length, speed or torque that must be positive is not.
    NotPositive {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// A joint's lower limit is not below its upper one, or the range is not supported.
    BadRange {
        /// Which joint (index into `[azimuth, shoulder, elbow]`).
        joint: usize,
        /// Lower limit (rad).
        lower: f32,
        /// Upper limit (rad).
        upper: f32,
        /// Why the range is rejected.
        reason: &'static str,
    },
    /// Upper arm and forearm of equal length make the shoulder a singular reachable point.
    EqualLinks,
    /// A length beyond [`MAX_LENGTH`] (its squares and sums would leave `f32`'s range).
    TooLong {
        /// The field's name.
        field: &'static str,
        /// Its value (m).
        value: f32,
    },
}

/// Largest length or height of an arm model (m): 10 km, far beyond any arm, and small enough
/// that every sum and square the kinematics form stays finite.
pub const MAX_LENGTH: f32 = 1.0e4;

impl core::fmt::Display for ArmError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite { field, value } => write!(f, "arm field `{field}` is not finite ({value})"),
            Self::NotPositive { field, value } => write!(f, "arm field `{field}` must be > 0, got {value}"),
            Self::BadRange {
                joint,
                lower,
                upper,
                reason,
            } => write!(
                f,
                "{} joint range [{lower}, {upper}] rad: {reason}",
                JOINT_NAMES.get(*joint).copied().unwrap_or("?")
            ),
            Self::EqualLinks => write!(f, "upper arm and forearm must differ in length"),
            Self::TooLong { field, value } => write!(f, "arm field `{field}` is {value} m: at most {MAX_LENGTH} m in magnitude"),
        }
    }
}

impl ArmModel {
    /// Checks that the model is finite and physically meaningful.
    ///
    /// # Errors
    /// [`ArmError`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ArmError> {
        let fields = [
            ("base_height", self.base_height),
            ("shoulder_offset", self.shoulder_offset),
            ("upper_arm", self.upper_arm),
            ("forearm", self.forearm),
            ("effector_radius", self.effector_radius),
            ("ground_height", self.ground_height),
            ("max_effector_speed", self.max_effector_speed),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(ArmError::NonFinite { field, value });
            }
            if field != "max_effector_speed" && value.abs() > MAX_LENGTH {
                return Err(ArmError::TooLong { field, value });
            }
        }
        for (field, value) in [
            ("upper_arm", self.upper_arm),
            ("forearm", self.forearm),
            ("max_effector_speed", self.max_effector_speed),
        ] {
            if value <= 0.0 {
                return Err(ArmError::NotPositive { field, value });
            }
        }
        if self.effector_radius < 0.0 {
            return Err(ArmError::NotPositive {
                field: "effector_radius",
                value: self.effector_radius,
            });
        }
        if (self.upper_arm - self.forearm).abs() < 1e-4 {
            return Err(ArmError::EqualLinks);
        }
        if self.min_effector_height() >= self.base_height + self.upper_arm + self.forearm {
            return Err(ArmError::NotPositive {
                field: "base_height + upper_arm + forearm - (ground_height + effector_radius): the arm reaches nothing above the ground",
                value: self.base_height + self.upper_arm + self.forearm - self.min_effector_height(),
            });
        }
        for (joint, lim) in self.joints.iter().enumerate() {
            for (field, value) in [("lower", lim.lower), ("upper", lim.upper), ("max_torque", lim.max_torque)] {
                if !value.is_finite() {
                    return Err(ArmError::NonFinite { field, value });
                }
            }
            if lim.max_torque <= 0.0 {
                return Err(ArmError::NotPositive {
                    field: "max_torque",
                    value: lim.max_torque,
                });
            }
            let bad = |reason| ArmError::BadRange {
                joint,
                lower: lim.lower,
                upper: lim.upper,
                reason,
            };
            if lim.lower >= lim.upper {
                return Err(bad("lower limit must be below upper limit"));
            }
            let pi = core::f32::consts::PI;
            match joint {
                AZIMUTH if lim.lower < -pi || lim.upper > pi => return Err(bad("azimuth must lie in [-pi, pi]")),
                SHOULDER if lim.lower < -pi || lim.upper > pi => return Err(bad("shoulder must lie in [-pi, pi]")),
                ELBOW if lim.lower < -pi - 1e-6 || lim.upper > 1e-6 => {
                    return Err(bad("elbow must fold downwards: range within [-pi, 0]"));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The shoulder axis in the arm's plane: `(radial, height)`.
    pub fn shoulder(&self) -> (f32, f32) {
        (self.shoulder_offset, self.base_height)
    }

    /// End-effector centre in the arm's plane, `(signed radial distance, height)`, for
    /// shoulder angle `a` and elbow angle `b`.
    pub fn planar(&self, a: f32, b: f32) -> (f32, f32) {
        let (sr, sz) = self.shoulder();
        (
            sr + self.upper_arm * cosf(a) + self.forearm * cosf(a + b),
            sz + self.upper_arm * sinf(a) + self.forearm * sinf(a + b),
        )
    }

    /// Forward kinematics: the end-effector centre for joint angles `q`.
    pub fn forward(&self, q: &JointAngles) -> Vec3 {
        let (r, z) = self.planar(q[SHOULDER], q[ELBOW]);
        Vec3::new(r * cosf(q[AZIMUTH]), r * sinf(q[AZIMUTH]), z)
    }

    /// Elbow (end of the upper arm) position for joint angles `q`.
    pub fn elbow(&self, q: &JointAngles) -> Vec3 {
        let (sr, sz) = self.shoulder();
        let r = sr + self.upper_arm * cosf(q[SHOULDER]);
        let z = sz + self.upper_arm * sinf(q[SHOULDER]);
        Vec3::new(r * cosf(q[AZIMUTH]), r * sinf(q[AZIMUTH]), z)
    }

    /// Lowest height the end-effector centre may take (ground plus sphere radius).
    pub fn min_effector_height(&self) -> f32 {
        self.ground_height + self.effector_radius
    }

    /// True when every angle of `q` is inside its range (with tolerance `tol`).
    pub fn within_limits(&self, q: &JointAngles, tol: f32) -> bool {
        self.joints.iter().zip(q).all(|(lim, &a)| lim.contains(a, tol))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_arm_is_valid_and_reaches_forward() {
        let arm = ArmModel::default();
        arm.validate().unwrap();
        let p = arm.forward(&[0.0, 0.0, 0.0]);
        assert!((p - Vec3::new(2.0, 0.0, 0.8)).norm() < 1e-6);
        let p = arm.forward(&[core::f32::consts::FRAC_PI_2, 0.0, -core::f32::consts::FRAC_PI_2]);
        assert!((p - Vec3::new(0.0, 1.2, 0.0)).norm() < 1e-5, "{p:?}");
    }

    #[test]
    fn bad_models_are_rejected_with_their_field() {
        let arm = ArmModel {
            forearm: f32::NAN,
            ..ArmModel::default()
        };
        assert!(matches!(arm.validate(), Err(ArmError::NonFinite { field: "forearm", .. })));
        let mut arm = ArmModel::default();
        arm.joints[2].upper = 0.5;
        assert!(matches!(arm.validate(), Err(ArmError::BadRange { joint: 2, .. })));
        let mut arm = ArmModel::default();
        arm.forearm = arm.upper_arm;
        assert_eq!(arm.validate(), Err(ArmError::EqualLinks));
    }

    #[test]
    fn regression_an_arm_of_f32_max_lengths_is_refused_not_solved_to_infinity() {
        // Found by the property test `arm_validate_then_ik`: base height and forearm of
        // f32::MAX passed validation, and IK reached a point at infinity.
        let arm = ArmModel {
            base_height: f32::MAX,
            forearm: f32::MAX,
            ..ArmModel::default()
        };
        assert_eq!(
            arm.validate(),
            Err(ArmError::TooLong {
                field: "base_height",
                value: f32::MAX
            })
        );
        let arm = ArmModel {
            ground_height: -2.0e4,
            ..ArmModel::default()
        };
        assert!(matches!(
            arm.validate(),
            Err(ArmError::TooLong {
                field: "ground_height",
                ..
            })
        ));
        let arm = ArmModel {
            base_height: MAX_LENGTH * 0.5,
            ..ArmModel::default()
        };
        assert!(arm.validate().is_ok());
    }
}
