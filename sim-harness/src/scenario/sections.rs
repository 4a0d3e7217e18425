//! The sections of a scenario file, each with the reference scenario's values as its defaults
//! (docs/scenario.md).

use super::Factor;
use causal_probe_core::fault::FaultPolicy;
use causal_probe_core::learner::LearnerOptions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The test case: which factor, and its distribution: 2 peaks (bimodal), or up to
/// [`crate::CLUSTERS`] (that many kinds of object, learned with as many clusters).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseConfig {
    /// Name of the case (for reports).
    pub name: String,
    /// The varied factor.
    pub factor: Factor,
    /// Means of the peaks: class 0, class 1, ...
    pub peaks: Vec<f64>,
    /// Standard deviation of each peak.
    pub sigma: f64,
    /// Smallest physical value; draws are clipped up to it.
    pub minimum: f64,
    /// A second factor, bimodal too and drawn independently of the first: four kinds of
    /// object, learned without labels (docs/scenario.md, "Two factors at once").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second: Option<SecondFactor>,
}

impl Default for CaseConfig {
    fn default() -> Self {
        Self {
            name: "mass".into(),
            factor: Factor::Mass,
            peaks: vec![25.0, 50.0],
            sigma: 25.0 / 3.0,
            minimum: 1.0,
            second: None,
        }
    }
}

/// The second factor of a two-factor case: which, and its bimodal distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondFactor {
    /// The factor.
    pub factor: Factor,
    /// Means of its two peaks: class 0, class 1.
    pub peaks: [f64; 2],
    /// Standard deviation of each peak.
    pub sigma: f64,
    /// Smallest physical value; draws are clipped up to it.
    pub minimum: f64,
}

impl CaseConfig {
    /// The second factor as a one-factor case of its own (for its draws, ranges and ceiling).
    pub fn second_case(&self) -> Option<CaseConfig> {
        self.second.as_ref().map(|s| CaseConfig {
            name: format!("{}/{}", self.name, s.factor.name()),
            factor: s.factor,
            peaks: s.peaks.to_vec(),
            sigma: s.sigma,
            minimum: s.minimum,
            second: None,
        })
    }

    /// One factor value from peak `class` (the last for a class beyond them) given a standard
    /// normal draw `z`, clipped up to the physical minimum.
    pub fn value(&self, class: u8, z: f64) -> f64 {
        let peak = self
            .peaks
            .get(usize::from(class))
            .or(self.peaks.last())
            .copied()
            .unwrap_or(self.minimum);
        (peak + self.sigma * z).max(self.minimum)
    }

    /// Kinds of object of the first factor: its peaks.
    pub fn kinds(&self) -> usize {
        self.peaks.len()
    }
}

/// The object and the world around it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Cube side (m).
    pub cube_side: f64,
    /// Cube start centre (m).
    pub cube_start: [f64; 3],
    /// Cube mass when it is not the factor (kg).
    pub mass: f64,
    /// Cube-ground friction when it is not the factor.
    pub friction: f64,
    /// Gravity when it is not the factor (m/s^2).
    pub gravity: f64,
    /// Arm-cube contact friction (every environment).
    pub arm_friction: f64,
    /// Rover body box: lower corner (m).
    pub rover_min: [f64; 3],
    /// Rover body box: upper corner (m).
    pub rover_max: [f64; 3],
    /// Arm model file, relative to the scenario file.
    pub urdf: PathBuf,
    /// Servo proportional gain per joint (N m / rad).
    pub servo_stiffness: [f64; 3],
    /// Servo derivative gain per joint (N m s / rad).
    pub servo_damping: [f64; 3],
    /// Solver iterations of the physics engine (rapier's substeps per tick).
    pub solver_iterations: usize,
    /// Joint limits act before they are crossed (a speculative constraint, vendor/README.md)
    /// rather than once crossed: what lets one solver iteration hold the joint ranges.
    pub speculative_joint_limits: bool,
    /// A trial whose object leaves this distance (m) from its start is a failed trial.
    pub escape_distance: f64,
    /// A body slower than this (m/s) ...
    pub sleep_linear: f64,
    /// ... and this (rad/s) ...
    pub sleep_angular: f64,
    /// ... for this long (s) falls asleep (rapier's sleeping; asleep, it does not move).
    pub sleep_after: f64,
    /// The exact speed shortcuts of the mass and friction cases: when the first environment's
    /// arm never touches the cube, every other environment gets the series of its resting cube
    /// instead of a full simulation (the arm moves identically); when it does, every other
    /// environment is branched from a snapshot of the first one's world taken before the
    /// touch. `--no-shortcuts` turns both off.
    pub share_untouched: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            cube_side: 0.25,
            cube_start: [1.40, 0.0, 0.125],
            mass: 50.0,
            friction: 0.5,
            gravity: 3.721,
            arm_friction: 0.5,
            rover_min: [-1.30, -0.50, 0.40],
            rover_max: [-0.10, 0.50, 0.80],
            urdf: PathBuf::from("../arm.urdf"),
            servo_stiffness: [30_000.0, 30_000.0, 12_000.0],
            servo_damping: [1_500.0, 1_500.0, 600.0],
            solver_iterations: Self::FAST_SOLVER_ITERATIONS,
            speculative_joint_limits: true,
            escape_distance: 50.0,
            sleep_linear: 0.002,
            sleep_angular: 0.005,
            sleep_after: 0.25,
            share_untouched: true,
        }
    }
}

impl WorldConfig {
    /// Solver iterations of the fast physics (the default; docs/performance.md).
    pub const FAST_SOLVER_ITERATIONS: usize = 1;
    /// Solver iterations of the accurate physics (rapier's default, this project's before).
    pub const ACCURATE_SOLVER_ITERATIONS: usize = 4;

    /// Switches to the fast physics (the shipped default): one solver iteration per tick,
    /// with speculative joint limits so that the joints still hold their ranges (S-4).
    pub fn fast_physics(&mut self) {
        self.solver_iterations = Self::FAST_SOLVER_ITERATIONS;
        self.speculative_joint_limits = true;
    }

    /// Switches to the accurate physics: rapier's 4 solver iterations per tick and its
    /// released joint limits (the physics of results before the fast one, S-14).
    pub fn accurate_physics(&mut self) {
        self.solver_iterations = Self::ACCURATE_SOLVER_ITERATIONS;
        self.speculative_joint_limits = false;
    }
}

/// Timing of a trial and the end-effector start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrialConfig {
    /// End-effector start (m).
    pub start: [f64; 3],
    /// Physics and control rate (Hz).
    pub rate_hz: f64,
    /// Duration of each displacement segment (s).
    pub segment_seconds: f64,
    /// Hold after the last segment (s).
    pub hold_seconds: f64,
    /// Object sampling rate (Hz).
    pub sample_hz: f64,
    /// Displacement vectors per action (must equal the compiled capacity).
    pub waypoints: usize,
    /// End-effector speed limit (m/s).
    pub max_speed: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            start: [1.0, 0.0, 0.3],
            rate_hz: 240.0,
            segment_seconds: 0.5,
            hold_seconds: 1.0,
            sample_hz: 20.0,
            waypoints: 3,
            max_speed: 2.0,
        }
    }
}

/// The position sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Resolution (m); 0 = exact positions (paper-faithful).
    pub resolution: f64,
    /// Gaussian noise before rounding (m).
    pub noise_sigma: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            resolution: 0.001,
            noise_sigma: 0.0005,
        }
    }
}

/// The learning loop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearningConfig {
    /// Environments per action (8 + 8).
    pub environments: usize,
    /// CEM iterations.
    pub iterations: usize,
    /// Actions per iteration.
    pub actions: usize,
    /// Silhouette weight alpha.
    pub alpha: f64,
    /// Stop once the best reward reaches this (none by default).
    pub target_reward: Option<f64>,
    /// k-means restarts.
    pub kmeans_restarts: u32,
    /// k-means Lloyd iterations.
    pub kmeans_max_iterations: u32,
    /// k-means inertia tolerance.
    pub kmeans_tolerance: f64,
    /// Action box lower bound (m).
    pub action_low: f64,
    /// Action box upper bound (m).
    pub action_high: f64,
    /// Elite share.
    pub elite_fraction: f64,
    /// Fewest elites.
    pub min_elites: usize,
    /// CEM smoothing beta.
    pub smoothing: f64,
    /// CEM sigma floor.
    pub sigma_floor: f64,
    /// Fresh environments for the held-out score of the final action.
    pub heldout_environments: usize,
    /// Actions in the first (uniform) iteration: the larger of this and `actions` (0: the paper).
    pub first_actions: usize,
    /// Carry the best action so far into every later iteration (not in the paper).
    pub keep_best: bool,
    /// Leave the CEM distribution alone after an iteration where every action tied (not in the paper).
    pub hold_when_uninformative: bool,
    /// Score the best this-many actions of each iteration again on fresh environments and rank
    /// them by the mean (against selection bias; not in the paper; 0 = off). Absent from a file,
    /// it is 0, so a `results.json` written before the option existed reads back as it was made.
    #[serde(default)]
    pub rescore: usize,
    /// Search each action's contact lead (rad): near the object every joint's command stays
    /// within this of its measured angle (not in the paper). Absent from a file, it is false
    /// (stiff, the paper's arm), so a `results.json` written before it reads back as made.
    #[serde(default)]
    pub search_lead: bool,
    /// Propose face pushes for the first iteration: come down behind the cube's near face, push
    /// it, hold (`causal_probe_core::face`; not in the paper). Absent from a file, it is false,
    /// so a `results.json` written before it reads back as made.
    #[serde(default)]
    pub face_pushes: bool,
    /// Lower bound of the searched contact lead (rad).
    #[serde(default = "default_lead_low")]
    pub lead_low: f64,
    /// Upper bound of the searched contact lead (rad).
    #[serde(default = "default_lead_high")]
    pub lead_high: f64,
    /// Read the classes a batch reports as groups (each object's cluster under an earlier
    /// learned action) and reward the split within them, label-free (not in the paper; the
    /// two-factor hierarchy's `within` method sets it for action B). Absent from a file, false.
    #[serde(default)]
    pub reward_within_groups: bool,
}

/// The default lower bound of the contact lead (rad; the core's, docs/scenario.md).
fn default_lead_low() -> f64 {
    0.003
}

/// The default upper bound of the contact lead (rad; the core's, docs/scenario.md).
fn default_lead_high() -> f64 {
    0.008
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            environments: 16,
            iterations: 20,
            actions: 20,
            alpha: 0.3,
            target_reward: None,
            kmeans_restarts: 4,
            kmeans_max_iterations: 50,
            kmeans_tolerance: 1e-6,
            action_low: -0.5,
            action_high: 0.5,
            elite_fraction: 0.2,
            min_elites: 2,
            smoothing: 0.7,
            sigma_floor: 1e-3,
            heldout_environments: crate::HELDOUT,
            first_actions: 40,
            keep_best: true,
            hold_when_uninformative: true,
            rescore: 0,
            search_lead: true,
            face_pushes: true,
            lead_low: default_lead_low(),
            lead_high: default_lead_high(),
            reward_within_groups: false,
        }
    }
}

/// The bounded responses to faults (`[response]`; the core's documented defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResponseConfig {
    /// Bad object samples in a row bridged with the last good one (D).
    pub bridge_samples: u8,
    /// Retries of a failed trial (K).
    pub trial_retries: u8,
    /// Failed trials in a row that stop the learner (F), once they reach past the action they
    /// began in.
    pub max_consecutive_failures: u32,
    /// Retries of a failed draw of environments.
    pub draw_retries: u8,
}

impl Default for ResponseConfig {
    fn default() -> Self {
        let (p, l) = (FaultPolicy::default(), LearnerOptions::default());
        Self {
            bridge_samples: p.bridge,
            trial_retries: p.retries,
            max_consecutive_failures: l.max_consecutive_failures,
            draw_retries: l.draw_retries,
        }
    }
}
