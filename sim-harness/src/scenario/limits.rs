//! The physically sensible range of every physical quantity of a scenario file, and the
//! geometry of the cube against the ground, the rover body and the arm's reach
//! (docs/scenario.md, "Ranges").

use super::error::Range;
use super::{CaseConfig, ErrorKind, Factor, Scenario, ScenarioError};
use causal_probe_core::arm::ArmModel;

const fn range(lo: f64, hi: f64, unit: &'static str) -> Range {
    Range { lo, hi, unit }
}

/// Cube mass (a 100 g sample to a 10 t boulder; the arm's links are 12 and 13 kg).
pub const MASS: Range = range(0.1, 10_000.0, "kg");
/// Cube-ground Coulomb coefficient (ice on ice to rubber on rough rock, and some margin).
pub const FRICTION: Range = range(0.01, 5.0, "");
/// Arm-cube Coulomb coefficient (0: frictionless contact).
pub const ARM_FRICTION: Range = range(0.0, 5.0, "");
/// Gravity (a small moon's 0.01 m/s^2 to beyond Jupiter's 24.8).
pub const GRAVITY: Range = range(0.01, 30.0, "m/s^2");
/// Cube side (within the arm's links' scale: 1 cm to 2 m).
pub const CUBE_SIDE: Range = range(0.01, 2.0, "m");
/// Any coordinate of a position: the ground is a 200 m square centred on the origin
/// (`world/scene.rs`, a cuboid of half-extent 100 m).
pub const COORDINATE: Range = range(-100.0, 100.0, "m");
/// Servo proportional gain (the reference's 12000-30000, about two decades either way).
pub const SERVO_STIFFNESS: Range = range(1.0, 1e6, "N m/rad");
/// Servo derivative gain (the reference's 600-1500, about two decades up).
pub const SERVO_DAMPING: Range = range(0.0, 1e5, "N m s/rad");
/// Escape distance: beyond 100 m an object could leave the ground without failing its trial.
pub const ESCAPE_DISTANCE: Range = range(0.01, 100.0, "m");
/// Sleep threshold, linear.
pub const SLEEP_LINEAR: Range = range(0.0, 1.0, "m/s");
/// Sleep threshold, angular.
pub const SLEEP_ANGULAR: Range = range(0.0, 10.0, "rad/s");
/// Time slow before sleeping.
pub const SLEEP_AFTER: Range = range(1e-3, 60.0, "s");
/// Physics and control rate: a decade either side of the reference's 240 Hz (2400 Hz times
/// the longest trial, 3 x 60 s + 60 s, stays within the core's `MAX_TICKS`, 2^20).
pub const RATE_HZ: Range = range(24.0, 2400.0, "Hz");
/// Duration of one displacement segment.
pub const SEGMENT_SECONDS: Range = range(1e-3, 60.0, "s");
/// Hold after the last segment.
pub const HOLD_SECONDS: Range = range(0.0, 60.0, "s");
/// Object sampling rate (at most `trial.rate_hz`, checked beside).
pub const SAMPLE_HZ: Range = range(0.1, 2400.0, "Hz");
/// End-effector speed limit (the paper's 2 m/s, from a crawl to 5x it).
pub const MAX_SPEED: Range = range(0.01, 10.0, "m/s");

/// The range of a case's factor (its peaks and its minimum).
pub fn factor_range(f: Factor) -> Range {
    match f {
        Factor::Mass => MASS,
        Factor::Friction => FRICTION,
        Factor::Gravity => GRAVITY,
    }
}

/// The cube's lowest z: resting on the ground, within 1 nm.
const GROUND_TOLERANCE: f64 = 1e-9;

impl Scenario {
    /// `Ok` when `v` is in `r`.
    pub(super) fn in_range(&self, field: &str, v: f64, r: Range) -> Result<(), ScenarioError> {
        if r.contains(v) {
            Ok(())
        } else {
            Err(self.err(field, v, ErrorKind::OutOfRange { range: r }))
        }
    }

    /// `Ok` when every coordinate of `v` is in `r`.
    pub(super) fn in_range3(&self, field: &str, v: [f64; 3], r: Range) -> Result<(), ScenarioError> {
        if v.iter().all(|x| r.contains(*x)) {
            Ok(())
        } else {
            Err(self.err(field, v, ErrorKind::OutOfRange { range: r }))
        }
    }

    /// One factor's peaks, sigma and minimum (fields under `section`) against its range.
    fn factor_check(&self, section: &str, c: &CaseConfig) -> Result<(), ScenarioError> {
        let fr = factor_range(c.factor);
        for (i, p) in c.peaks.iter().enumerate() {
            self.in_range(&format!("{section}.peaks[{i}]"), *p, fr)?;
        }
        self.in_range(&format!("{section}.sigma"), c.sigma, range(0.0, fr.hi - fr.lo, fr.unit))?;
        self.in_range(&format!("{section}.minimum"), c.minimum, fr)
    }

    /// The physical quantities of `[case]` and `[world]` against their ranges.
    pub(super) fn physical_check(&self) -> Result<(), ScenarioError> {
        self.factor_check("case", &self.case)?;
        if let Some(second) = self.case.second_case() {
            self.factor_check("case.second", &second)?;
        }
        let (w, t) = (&self.world, &self.trial);
        for (field, v, r) in [
            ("world.cube_side", w.cube_side, CUBE_SIDE),
            ("world.mass", w.mass, MASS),
            ("world.friction", w.friction, FRICTION),
            ("world.gravity", w.gravity, GRAVITY),
            ("world.arm_friction", w.arm_friction, ARM_FRICTION),
            ("world.escape_distance", w.escape_distance, ESCAPE_DISTANCE),
            ("world.sleep_linear", w.sleep_linear, SLEEP_LINEAR),
            ("world.sleep_angular", w.sleep_angular, SLEEP_ANGULAR),
            ("world.sleep_after", w.sleep_after, SLEEP_AFTER),
            ("trial.rate_hz", t.rate_hz, RATE_HZ),
            ("trial.segment_seconds", t.segment_seconds, SEGMENT_SECONDS),
            ("trial.hold_seconds", t.hold_seconds, HOLD_SECONDS),
            ("trial.sample_hz", t.sample_hz, SAMPLE_HZ),
            ("trial.max_speed", t.max_speed, MAX_SPEED),
        ] {
            self.in_range(field, v, r)?;
        }
        for (field, v) in [
            ("world.cube_start", w.cube_start),
            ("world.rover_min", w.rover_min),
            ("world.rover_max", w.rover_max),
            ("trial.start", t.start),
        ] {
            self.in_range3(field, v, COORDINATE)?;
        }
        for j in 0..3 {
            self.in_range(&format!("world.servo_stiffness[{j}]"), w.servo_stiffness[j], SERVO_STIFFNESS)?;
            self.in_range(&format!("world.servo_damping[{j}]"), w.servo_damping[j], SERVO_DAMPING)?;
        }
        Ok(())
    }

    /// The cube at its start: not below the ground, not in the rover body.
    pub(super) fn cube_check(&self) -> Result<(), ScenarioError> {
        let w = &self.world;
        let h = w.cube_side / 2.0;
        let bottom = w.cube_start[2] - h;
        if bottom < -GROUND_TOLERANCE {
            return Err(self.err("world.cube_start", w.cube_start, ErrorKind::BelowGround { bottom, min_z: h }));
        }
        let overlaps = (0..3).all(|i| w.cube_start[i] - h < w.rover_max[i] && w.cube_start[i] + h > w.rover_min[i]);
        if overlaps {
            return Err(self.err(
                "world.cube_start",
                w.cube_start,
                ErrorKind::InsideRover {
                    rover: Box::new([w.rover_min, w.rover_max]),
                },
            ));
        }
        Ok(())
    }

    /// The cube within the reach of `arm` (the URDF's): some point of the cube within
    /// upper arm + forearm + end-effector radius of the shoulder axis, at any azimuth (an outer
    /// bound of the workspace: the shoulder's 150 degrees reach behind the azimuth axis too).
    pub(super) fn reach_check(&self, arm: &ArmModel) -> Result<(), ScenarioError> {
        let w = &self.world;
        let h = w.cube_side / 2.0;
        let (lo, hi) = (w.cube_start.map(|v| v - h), w.cube_start.map(|v| v + h));
        // The cube's horizontal distances from the azimuth axis span [near, far].
        let near = f64::hypot(0f64.clamp(lo[0], hi[0]), 0f64.clamp(lo[1], hi[1]));
        let far = [lo[0], hi[0]]
            .iter()
            .flat_map(|x| [lo[1], hi[1]].map(|y| f64::hypot(*x, y)))
            .fold(0.0, f64::max);
        let (offset, height) = (f64::from(arm.shoulder_offset), f64::from(arm.base_height));
        let distance = f64::hypot(offset.clamp(near, far) - offset, height.clamp(lo[2], hi[2]) - height);
        let reach = f64::from(arm.upper_arm) + f64::from(arm.forearm) + f64::from(arm.effector_radius);
        if distance > reach {
            return Err(self.err("world.cube_start", w.cube_start, ErrorKind::OutOfReach { distance, reach }));
        }
        Ok(())
    }
}
