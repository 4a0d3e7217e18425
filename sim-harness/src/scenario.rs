//! Scenario files (`assets/scenarios/*.toml`) -> validated configuration.
//!
//! Every number of docs/scenario.md lives in a scenario file; the built-in defaults are the same
//! numbers, so a file only has to name what it changes. Unknown fields are rejected, and
//! every bad value is reported with the file, the field and the value.

use crate::inject::FaultsConfig;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::CemOptions;
use causal_probe_core::fault::{FaultPolicy, MonitorLimits};
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::LearnerOptions;
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::ExecOptions;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The causal factor a test case varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Factor {
    /// Cube mass (kg).
    Mass,
    /// Cube-ground Coulomb friction coefficient.
    Friction,
    /// Gravity of the whole world (m/s^2).
    Gravity,
}

impl Factor {
    /// Lowercase name, as in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mass => "mass",
            Self::Friction => "friction",
            Self::Gravity => "gravity",
        }
    }
}

/// The test case: which factor, and its bimodal distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseConfig {
    /// Name of the case (for reports).
    pub name: String,
    /// The varied factor.
    pub factor: Factor,
    /// Means of the two peaks: class 0, class 1.
    pub peaks: [f64; 2],
    /// Standard deviation of each peak.
    pub sigma: f64,
    /// Smallest physical value; draws are clipped up to it.
    pub minimum: f64,
}

impl Default for CaseConfig {
    fn default() -> Self {
        Self {
            name: "mass".into(),
            factor: Factor::Mass,
            peaks: [25.0, 50.0],
            sigma: 25.0 / 3.0,
            minimum: 1.0,
        }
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
    /// Solver iterations of the physics engine.
    pub solver_iterations: usize,
    /// A trial whose object leaves this distance (m) from its start is a failed trial.
    pub escape_distance: f64,
    /// A body slower than this (m/s) ...
    pub sleep_linear: f64,
    /// ... and this (rad/s) ...
    pub sleep_angular: f64,
    /// ... for this long (s) falls asleep (rapier's sleeping; asleep, it does not move).
    pub sleep_after: f64,
    /// In the mass and friction cases, when the first environment's arm never touches the
    /// cube, give every other environment the series of its resting cube instead of a full
    /// simulation (exact: the arm moves identically). `--no-shortcuts` turns it off.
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
            solver_iterations: 4,
            escape_distance: 50.0,
            sleep_linear: 0.002,
            sleep_angular: 0.005,
            sleep_after: 0.25,
            share_untouched: true,
        }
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
            noise_sigma: 0.0,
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
            heldout_environments: 64,
            first_actions: 40,
            keep_best: true,
            hold_when_uninformative: true,
            rescore: 0,
        }
    }
}

/// The fault monitor's limits (`[monitor]`; the core's documented defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorConfig {
    /// Largest |commanded - measured| joint angle (rad) of a tick on track.
    pub max_tracking_error: f64,
    /// Ticks in a row off track before a joint counts as failed.
    pub stall_ticks: u32,
    /// A joint is frozen in a tick when more than this (rad) off its command ...
    pub frozen_error: f64,
    /// ... it moved less than this (rad) since the last tick.
    pub frozen_motion: f64,
    /// Ticks in a row frozen before a joint counts as stuck (0 = off).
    pub frozen_ticks: u32,
    /// Tracking is judged only while the arm is farther than this (m) from the object.
    pub contact_clearance: f64,
    /// How far (rad) a measured angle may lie outside its range.
    pub joint_margin: f64,
    /// Largest measured joint rate (rad/s).
    pub max_joint_rate: f64,
    /// Lower corner of the plausible object box (m).
    pub workspace_min: [f64; 3],
    /// Upper corner of the plausible object box (m).
    pub workspace_max: [f64; 3],
    /// Largest plausible object speed between readings (m/s).
    pub max_object_speed: f64,
    /// Largest measured control period, as a multiple of the plan's.
    pub max_period_ratio: f64,
}

impl Default for MonitorConfig {
    fn default() -> Self {
        let m = MonitorLimits::default();
        Self {
            max_tracking_error: f64::from(m.max_tracking_error),
            stall_ticks: m.stall_ticks,
            frozen_error: f64::from(m.frozen_error),
            frozen_motion: f64::from(m.frozen_motion),
            frozen_ticks: m.frozen_ticks,
            contact_clearance: f64::from(m.contact_clearance),
            joint_margin: f64::from(m.joint_margin),
            max_joint_rate: f64::from(m.max_joint_rate),
            workspace_min: m.workspace_min.map(f64::from),
            workspace_max: m.workspace_max.map(f64::from),
            max_object_speed: f64::from(m.max_object_speed),
            max_period_ratio: f64::from(m.max_period_ratio),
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
    /// Failed trials in a row that stop the learner (F).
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

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// The test case.
    pub case: CaseConfig,
    /// Object and world.
    pub world: WorldConfig,
    /// Trial timing.
    pub trial: TrialConfig,
    /// Sensor.
    pub sensor: SensorConfig,
    /// Learning.
    pub learning: LearningConfig,
    /// Fault detection limits.
    #[serde(default)]
    pub monitor: MonitorConfig,
    /// Fault responses.
    #[serde(default)]
    pub response: ResponseConfig,
    /// Fault injection (off by default).
    #[serde(default)]
    pub faults: FaultsConfig,
    /// The profile applied on top of the file: `default` (the file as it is) or `paper`
    /// (set by `--profile paper`, [`Scenario::paper_faithful`]).
    #[serde(default = "default_profile")]
    pub profile: String,
    /// Where the file was read from (not in the file).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

fn default_profile() -> String {
    "default".into()
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            case: CaseConfig::default(),
            world: WorldConfig::default(),
            trial: TrialConfig::default(),
            sensor: SensorConfig::default(),
            learning: LearningConfig::default(),
            monitor: MonitorConfig::default(),
            response: ResponseConfig::default(),
            faults: FaultsConfig::default(),
            profile: default_profile(),
            source: None,
        }
    }
}

/// A bad scenario: which file, which field, what value, why.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// The file (or `<built-in>`).
    pub file: String,
    /// The field, as `section.name`.
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// Why it is rejected.
    pub reason: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file, self.reason)
        } else {
            write!(f, "{}: field `{}` = {}: {}", self.file, self.field, self.value, self.reason)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Directory of the shipped assets, found at run time: `$CAUSAL_PROBE_ASSETS`, else an
/// `assets/` folder beside the program or in a folder above it (a clone's `target/release`),
/// else the clone the program was built from.
pub fn assets_dir() -> PathBuf {
    let holds_assets = |d: &Path| d.join("scenarios").join("mass.toml").is_file();
    if let Some(dir) = std::env::var_os("CAUSAL_PROBE_ASSETS").map(PathBuf::from) {
        return dir;
    }
    if let Some(exe_dir) = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)) {
        if let Some(found) = exe_dir.ancestors().map(|d| d.join("assets")).find(|d| holds_assets(d)) {
            return found;
        }
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("assets")
}

/// The shipped scenario file of a factor.
pub fn case_file(factor: Factor) -> PathBuf {
    assets_dir().join("scenarios").join(format!("{}.toml", factor.name()))
}

impl Scenario {
    /// The reference scenario of a test case, without reading a file.
    pub fn reference(factor: Factor) -> Self {
        let case = match factor {
            Factor::Mass => CaseConfig::default(),
            Factor::Friction => CaseConfig {
                name: "friction".into(),
                factor,
                peaks: [0.4, 0.6],
                sigma: 0.2 / 3.0,
                minimum: 0.05,
            },
            Factor::Gravity => CaseConfig {
                name: "gravity".into(),
                factor,
                peaks: [1.625, 3.721],
                sigma: 0.01,
                minimum: 0.1,
            },
        };
        Self {
            case,
            source: Some(case_file(factor)),
            ..Self::default()
        }
    }

    /// Reads and validates a scenario file.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file and, where it can, the field and value.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            field: String::new(),
            value: String::new(),
            reason: format!(
                "cannot read: {e} (the shipped scenarios are looked for in $CAUSAL_PROBE_ASSETS, an assets/ folder beside the program or above it, then {})",
                Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("assets").display()
            ),
        })?;
        let mut s: Scenario = toml::from_str(&text).map_err(|e| ScenarioError {
            file: file.clone(),
            field: String::new(),
            value: String::new(),
            reason: e.to_string().trim().replace('\n', " | "),
        })?;
        s.source = Some(path.to_path_buf());
        s.validate()?;
        Ok(s)
    }

    /// Path of the arm model, resolved against the scenario file's folder.
    pub fn urdf_path(&self) -> PathBuf {
        if self.world.urdf.is_absolute() {
            return self.world.urdf.clone();
        }
        let base = self
            .source
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .unwrap_or_else(|| assets_dir().join("scenarios"));
        base.join(&self.world.urdf)
    }

    fn err(&self, field: &str, value: impl fmt::Debug, reason: &str) -> ScenarioError {
        ScenarioError {
            file: self.source.as_ref().map_or("<built-in>".into(), |p| p.display().to_string()),
            field: field.into(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// The first bad field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        // Every real goes to the core as f32: finite there too, and not lost to underflow.
        let f32_ok = |v: f64| v.is_finite() && v.abs() <= f64::from(f32::MAX) && (v == 0.0 || v.abs() >= 1e-30);
        let pos = |field: &str, v: f64| {
            if f32_ok(v) && v > 0.0 {
                Ok(())
            } else {
                Err(self.err(field, v, "must be finite and > 0 (within f32 range)"))
            }
        };
        let nonneg = |field: &str, v: f64| {
            if f32_ok(v) && v >= 0.0 {
                Ok(())
            } else {
                Err(self.err(field, v, "must be finite and >= 0 (within f32 range)"))
            }
        };
        let finite3 = |field: &str, v: [f64; 3]| {
            if v.iter().all(|x| f32_ok(*x)) {
                Ok(())
            } else {
                Err(self.err(field, v, "must be finite (within f32 range)"))
            }
        };
        let c = &self.case;
        for (i, p) in c.peaks.iter().enumerate() {
            pos(&format!("case.peaks[{i}]"), *p)?;
        }
        nonneg("case.sigma", c.sigma)?;
        pos("case.minimum", c.minimum)?;
        if c.peaks[0] == c.peaks[1] {
            return Err(self.err("case.peaks", c.peaks, "the two peaks must differ"));
        }
        let w = &self.world;
        pos("world.cube_side", w.cube_side)?;
        finite3("world.cube_start", w.cube_start)?;
        pos("world.mass", w.mass)?;
        pos("world.friction", w.friction)?;
        pos("world.gravity", w.gravity)?;
        nonneg("world.arm_friction", w.arm_friction)?;
        finite3("world.rover_min", w.rover_min)?;
        finite3("world.rover_max", w.rover_max)?;
        if w.rover_min.iter().zip(w.rover_max.iter()).any(|(a, b)| a >= b) {
            return Err(self.err("world.rover_max", w.rover_max, "every coordinate must exceed world.rover_min"));
        }
        for j in 0..3 {
            pos(&format!("world.servo_stiffness[{j}]"), w.servo_stiffness[j])?;
            nonneg(&format!("world.servo_damping[{j}]"), w.servo_damping[j])?;
        }
        if w.solver_iterations == 0 || w.solver_iterations > 100 {
            return Err(self.err("world.solver_iterations", w.solver_iterations, "must be in 1..=100"));
        }
        pos("world.escape_distance", w.escape_distance)?;
        nonneg("world.sleep_linear", w.sleep_linear)?;
        nonneg("world.sleep_angular", w.sleep_angular)?;
        pos("world.sleep_after", w.sleep_after)?;
        let t = &self.trial;
        finite3("trial.start", t.start)?;
        pos("trial.rate_hz", t.rate_hz)?;
        pos("trial.segment_seconds", t.segment_seconds)?;
        nonneg("trial.hold_seconds", t.hold_seconds)?;
        pos("trial.sample_hz", t.sample_hz)?;
        pos("trial.max_speed", t.max_speed)?;
        if t.waypoints != crate::WAYPOINTS {
            return Err(self.err(
                "trial.waypoints",
                t.waypoints,
                &format!("this build is compiled for {} displacement vectors per action", crate::WAYPOINTS),
            ));
        }
        let ratio = t.rate_hz / t.sample_hz;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            return Err(self.err(
                "trial.sample_hz",
                t.sample_hz,
                "must divide trial.rate_hz into a whole number of ticks",
            ));
        }
        for (field, secs) in [("trial.segment_seconds", t.segment_seconds), ("trial.hold_seconds", t.hold_seconds)] {
            let ticks = secs * t.rate_hz;
            if (ticks - ticks.round()).abs() > 1e-6 {
                return Err(self.err(field, secs, "must be a whole number of control ticks"));
            }
        }
        nonneg("sensor.resolution", self.sensor.resolution)?;
        nonneg("sensor.noise_sigma", self.sensor.noise_sigma)?;
        let l = &self.learning;
        if l.environments < 2 || l.environments > crate::ENVIRONMENTS || l.environments % 2 != 0 {
            return Err(self.err(
                "learning.environments",
                l.environments,
                &format!("must be even, in 2..={}", crate::ENVIRONMENTS),
            ));
        }
        if l.iterations == 0 || l.iterations > crate::ITERATIONS {
            return Err(self.err(
                "learning.iterations",
                l.iterations,
                &format!("must be in 1..={}", crate::ITERATIONS),
            ));
        }
        if l.first_actions > crate::ACTIONS || l.first_actions == 1 {
            return Err(self.err(
                "learning.first_actions",
                l.first_actions,
                &format!("must be 0 (same as actions) or in 2..={}", crate::ACTIONS),
            ));
        }
        if l.rescore > l.actions.max(l.first_actions) {
            return Err(self.err(
                "learning.rescore",
                l.rescore,
                &format!("must be at most the actions per iteration ({})", l.actions.max(l.first_actions)),
            ));
        }
        if l.actions < 2 || l.actions > crate::ACTIONS {
            return Err(self.err("learning.actions", l.actions, &format!("must be in 2..={}", crate::ACTIONS)));
        }
        if l.heldout_environments < 2 || l.heldout_environments > crate::HELDOUT || l.heldout_environments % 2 != 0 {
            return Err(self.err(
                "learning.heldout_environments",
                l.heldout_environments,
                &format!("must be even, in 2..={}", crate::HELDOUT),
            ));
        }
        if !(0.0..=1.0).contains(&l.alpha) {
            return Err(self.err("learning.alpha", l.alpha, "must be in [0, 1]"));
        }
        if let Some(r) = l.target_reward {
            if !r.is_finite() {
                return Err(self.err("learning.target_reward", r, "must be finite"));
            }
        }
        let samples = self.plan().samples;
        if samples > crate::SAMPLES {
            return Err(self.err(
                "trial.sample_hz",
                t.sample_hz,
                &format!("gives {samples} samples per series; this build holds {}", crate::SAMPLES),
            ));
        }
        self.arm_speed_check()?;
        self.fault_check()?;
        if self.profile != "default" && self.profile != "paper" {
            return Err(self.err("profile", &self.profile, "must be `default` or `paper`"));
        }
        self.plan()
            .validate::<{ crate::WAYPOINTS }, { crate::SAMPLES }>()
            .map_err(|e| self.err("trial", "", &e.to_string()))?;
        let learner = self.learner_options();
        learner.cem.validate().map_err(|e| self.err("learning", "", &e.to_string()))?;
        learner
            .kmeans
            .validate()
            .and_then(|()| learner.kmeans.check_work(crate::HELDOUT, crate::SAMPLES))
            .map_err(|e| self.err("learning.kmeans_restarts", l.kmeans_restarts, &e.to_string()))?;
        for (field, v) in [("learning.kmeans_tolerance", l.kmeans_tolerance), ("learning.alpha", l.alpha)] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return Err(self.err(field, v, "must be finite and in [0, 1]"));
            }
        }
        let r = &self.response;
        if r.max_consecutive_failures == 0 || r.max_consecutive_failures > causal_probe_core::learner::MAX_CONSECUTIVE_FAILURES {
            return Err(self.err(
                "response.max_consecutive_failures",
                r.max_consecutive_failures,
                &format!("must be in 1..={}", causal_probe_core::learner::MAX_CONSECUTIVE_FAILURES),
            ));
        }
        if r.draw_retries > causal_probe_core::fault::MAX_RETRIES {
            return Err(self.err("response.draw_retries", r.draw_retries, "must be in 0..=8"));
        }
        let urdf = self.urdf_path();
        if !urdf.is_file() {
            return Err(self.err(
                "world.urdf",
                &self.world.urdf,
                &format!(
                    "resolves (against the scenario file's folder) to {}, which is not a file",
                    urdf.display()
                ),
            ));
        }
        Ok(())
    }

    fn fault_check(&self) -> Result<(), ScenarioError> {
        let o = self.exec_options();
        o.monitor
            .validate()
            .map_err(|e| self.err(&format!("monitor.{}", e.field), e.value, &e.to_string()))?;
        o.policy.validate().map_err(|e| self.err("response", e.value, &e.to_string()))?;
        let m = &self.monitor;
        for (i, (lo, hi)) in m.workspace_min.iter().zip(m.workspace_max.iter()).enumerate() {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(self.err(&format!("monitor.workspace[{i}]"), (lo, hi), "must be finite"));
            }
        }
        for (field, p) in self.faults.rates() {
            if !(0.0..=1.0).contains(&p) {
                return Err(self.err(&format!("faults.{field}"), p, "must be a probability in [0, 1]"));
            }
        }
        let f = &self.faults;
        if !(f.outlier_gain.is_finite() && f.outlier_gain.abs() <= 1e30) {
            return Err(self.err("faults.outlier_gain", f.outlier_gain, "must be finite, |gain| <= 1e30"));
        }
        if !(f.encoder_offset_rad.is_finite() && f.encoder_offset_rad.abs() <= 1e30) {
            return Err(self.err(
                "faults.encoder_offset_rad",
                f.encoder_offset_rad,
                "must be finite, |offset| <= 1e30",
            ));
        }
        Ok(())
    }

    fn arm_speed_check(&self) -> Result<(), ScenarioError> {
        let s = &self.sensor;
        SensorModel {
            resolution: s.resolution as f32,
            noise_sigma: s.noise_sigma as f32,
        }
        .validate()
        .map_err(|e| self.err("sensor", "", &e.to_string()))
    }

    /// The trial plan for the core.
    pub fn plan(&self) -> TrialPlan {
        let t = &self.trial;
        let every = (t.rate_hz / t.sample_hz).round() as u32;
        let segment_ticks = (t.segment_seconds * t.rate_hz).round() as u32;
        let hold_ticks = (t.hold_seconds * t.rate_hz).round() as u32;
        let total = u64::from(segment_ticks) * t.waypoints as u64 + u64::from(hold_ticks);
        TrialPlan {
            start: t.start.map(|v| v as f32),
            dt: (1.0 / t.rate_hz) as f32,
            segment_ticks,
            hold_ticks,
            sample_every: every.max(1),
            samples: (total / u64::from(every.max(1))) as usize,
        }
    }

    /// Execution options (IK defaults, the sensor, the monitor, the trial responses).
    pub fn exec_options(&self) -> ExecOptions {
        let m = &self.monitor;
        ExecOptions {
            sensor: SensorModel {
                resolution: self.sensor.resolution as f32,
                noise_sigma: self.sensor.noise_sigma as f32,
            },
            monitor: MonitorLimits {
                max_tracking_error: m.max_tracking_error as f32,
                stall_ticks: m.stall_ticks,
                frozen_error: m.frozen_error as f32,
                frozen_motion: m.frozen_motion as f32,
                frozen_ticks: m.frozen_ticks,
                contact_clearance: m.contact_clearance as f32,
                joint_margin: m.joint_margin as f32,
                max_joint_rate: m.max_joint_rate as f32,
                workspace_min: m.workspace_min.map(|v| v as f32),
                workspace_max: m.workspace_max.map(|v| v as f32),
                max_object_speed: m.max_object_speed as f32,
                max_period_ratio: m.max_period_ratio as f32,
            },
            policy: FaultPolicy {
                bridge: self.response.bridge_samples,
                retries: self.response.trial_retries,
            },
            ..ExecOptions::default()
        }
    }

    /// Learner options.
    pub fn learner_options(&self) -> LearnerOptions {
        let l = &self.learning;
        LearnerOptions {
            iterations: l.iterations,
            actions: l.actions,
            environments: l.environments,
            alpha: l.alpha as f32,
            target_reward: l.target_reward.map(|r| r as f32),
            kmeans: KMeansOptions {
                restarts: l.kmeans_restarts,
                max_iterations: l.kmeans_max_iterations,
                tolerance: l.kmeans_tolerance as f32,
            },
            cem: CemOptions {
                low: l.action_low as f32,
                high: l.action_high as f32,
                elite_fraction: l.elite_fraction as f32,
                min_elites: l.min_elites,
                smoothing: l.smoothing as f32,
                sigma_floor: l.sigma_floor as f32,
                hold_when_uninformative: l.hold_when_uninformative,
            },
            first_actions: l.first_actions,
            keep_best: l.keep_best,
            rescore: l.rescore,
            max_consecutive_failures: self.response.max_consecutive_failures,
            draw_retries: self.response.draw_retries,
        }
    }

    /// Switches to the paper-faithful profile: exact positions and the paper's method (no
    /// options beyond it).
    pub fn paper_faithful(&mut self) {
        self.profile = "paper".into();
        self.sensor.resolution = 0.0;
        self.sensor.noise_sigma = 0.0;
        self.learning.first_actions = 0;
        self.learning.keep_best = false;
        self.learning.hold_when_uninformative = false;
        self.learning.rescore = 0;
    }

    /// Applies the speed limit of the scenario to an arm model read from the URDF.
    pub fn with_speed(&self, arm: ArmModel) -> ArmModel {
        ArmModel {
            max_effector_speed: self.trial.max_speed as f32,
            ..arm
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_files_equal_the_reference() {
        for f in [Factor::Mass, Factor::Friction, Factor::Gravity] {
            let s = Scenario::load(&case_file(f)).unwrap();
            let mut r = Scenario::reference(f);
            r.source = s.source.clone();
            assert_eq!(s, r, "{}", f.name());
        }
    }

    #[test]
    fn errors_name_file_field_and_value() {
        let dir = std::env::temp_dir().join(format!("cp-scn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.toml");
        std::fs::write(&p, "[learning]\nactions = 500\n").unwrap();
        let e = Scenario::load(&p).unwrap_err();
        assert_eq!(e.field, "learning.actions");
        assert_eq!(e.value, "500");
        assert!(e.to_string().contains("bad.toml"));
        std::fs::write(&p, "[world]\nmas = 3\n").unwrap();
        let e = Scenario::load(&p).unwrap_err();
        assert!(e.reason.contains("mas"), "{e}");
        std::fs::write(&p, "[world]\nfriction = -0.1\n").unwrap();
        assert_eq!(Scenario::load(&p).unwrap_err().field, "world.friction");
        std::fs::write(&p, "[trial]\nsample_hz = 7\n").unwrap();
        assert_eq!(Scenario::load(&p).unwrap_err().field, "trial.sample_hz");
    }

    /// Regression: values the core used to accept (issue "flight-grade fault handling") are now
    /// refused at load time, naming the field.
    #[test]
    fn regression_unbounded_and_non_finite_options_are_refused() {
        let dir = std::env::temp_dir().join(format!("cp-scn-f-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.toml");
        for (text, field) in [
            ("[learning]\nkmeans_restarts = 4000000000\n", "learning.kmeans_restarts"),
            ("[sensor]\nresolution = 1001.0\n", "sensor"),
            ("[sensor]\nresolution = 1e-39\n", "sensor.resolution"),
            ("[trial]\nmax_speed = inf\n", "trial.max_speed"),
            ("[trial]\nmax_speed = nan\n", "trial.max_speed"),
            ("[world]\nmass = 1e300\n", "world.mass"),
            ("[faults]\nsensor_dropout = 2.0\n", "faults.sensor_dropout"),
            ("[monitor]\nmax_object_speed = inf\n", "monitor.max_object_speed"),
            ("[response]\nmax_consecutive_failures = 0\n", "response.max_consecutive_failures"),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = Scenario::load(&p).unwrap_err();
            assert_eq!(e.field, field, "{text}: {e}");
        }
    }
}
