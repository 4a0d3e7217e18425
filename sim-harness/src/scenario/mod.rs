//! Scenario files (`assets/scenarios/*.toml`) -> validated configuration.
//!
//! Every number of docs/scenario.md lives in a scenario file; the built-in defaults are the same
//! numbers, so a file only has to name what it changes. Unknown fields are rejected, and
//! every bad value is reported with the file, the field and the value.

mod error;
mod faults;
mod limits;
mod overrides;
#[cfg(test)]
mod regressions;
mod resolve;
mod sections;
mod validate;

pub use error::{ErrorKind, Range, ScenarioError};
pub use faults::{FAULT_NAMES, FaultFlagError, FaultFlagProblem, FaultsConfig};
pub use overrides::{OverrideError, Overrides, Physics};
pub use resolve::RunConfig;
pub use sections::{CaseConfig, LearningConfig, ResponseConfig, SecondFactor, SensorConfig, TrialConfig, WorldConfig};

use causal_probe_core::fault::MonitorLimits;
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

    /// The factor's unit, as printed after a value ("" for a pure number).
    pub fn unit(self) -> &'static str {
        match self {
            Self::Mass => " kg",
            Self::Friction => "",
            Self::Gravity => " m/s^2",
        }
    }

    /// True when the factor changes only the cube (its mass, its friction with the ground):
    /// an arm motion that never touches the cube is then the same in every environment, which
    /// the untouched-rollout shortcut relies on (S-12). Gravity also loads the arm. A new
    /// factor must answer here (the match has no default).
    pub fn only_the_cube(self) -> bool {
        match self {
            Self::Mass | Self::Friction => true,
            Self::Gravity => false,
        }
    }
}

/// A profile: what is applied on top of a scenario file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// 1 mm sensor and the measured best learner options (the scenario file as it is).
    #[default]
    Default,
    /// Exact positions and the paper's method as docs/scenario.md fixes it (no options beyond it).
    Paper,
}

impl Profile {
    /// Lowercase name, as in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Default => "default",
            Self::Paper => "paper",
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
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
    /// Fault detection limits (the core's own struct; docs/faults.md).
    #[serde(default)]
    pub monitor: MonitorLimits,
    /// Fault responses.
    #[serde(default)]
    pub response: ResponseConfig,
    /// Fault injection (off by default).
    #[serde(default)]
    pub faults: FaultsConfig,
    /// The profile applied on top of the file's other fields: `default` (the file as it is) or
    /// `paper` ([`Scenario::paper_faithful`]), from the file or `--profile paper`; applied on
    /// loading and again on resolving, so both give the same configuration.
    #[serde(default)]
    pub profile: Profile,
    /// Where the file was read from (not in the file).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            case: CaseConfig::default(),
            world: WorldConfig::default(),
            trial: TrialConfig::default(),
            sensor: SensorConfig::default(),
            learning: LearningConfig::default(),
            monitor: MonitorLimits::default(),
            response: ResponseConfig::default(),
            faults: FaultsConfig::default(),
            profile: Profile::Default,
            source: None,
        }
    }
}

/// Directory of the shipped assets, found at run time: `$CAUSAL_PROBE_ASSETS`, else an
/// `assets/` folder beside the program or in a folder above it (a clone's `target/release`),
/// else the clone the program was built from.
pub fn assets_dir() -> PathBuf {
    let holds_assets = |d: &Path| d.join("scenarios").join("mass.toml").is_file();
    if let Some(dir) = std::env::var_os("CAUSAL_PROBE_ASSETS").map(PathBuf::from) {
        return dir;
    }
    if let Some(exe_dir) = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf))
        && let Some(found) = exe_dir.ancestors().map(|d| d.join("assets")).find(|d| holds_assets(d))
    {
        return found;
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
                peaks: vec![0.4, 0.6],
                sigma: 0.2 / 3.0,
                minimum: 0.05,
                second: None,
            },
            Factor::Gravity => CaseConfig {
                name: "gravity".into(),
                factor,
                peaks: vec![1.625, 3.721],
                sigma: 0.01,
                minimum: 0.1,
                second: None,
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
        let at = |field: String, value: String, kind| ScenarioError {
            file: file.clone(),
            field,
            value,
            kind,
        };
        let text =
            std::fs::read_to_string(path).map_err(|e| at(String::new(), String::new(), ErrorKind::Read { message: e.to_string() }))?;
        // Serde fills a fixed-size array from the first entries of a longer one: compare
        // every array's length with the built-in scenario's first.
        let shape = serde_json::to_value(Scenario::default()).unwrap_or_default();
        if let Some((field, value, expected, found)) = error::wrong_length(&text, &shape) {
            return Err(at(field, value, ErrorKind::Length { expected, found }));
        }
        let mut s: Scenario = toml::from_str(&text).map_err(|e| {
            let (field, value) = e.span().and_then(|span| error::locate(&text, span.start)).unwrap_or_default();
            let message = e.to_string().trim().replace('\n', " | ");
            at(field, value, ErrorKind::Parse { message })
        })?;
        s.source = Some(path.to_path_buf());
        s.apply_profile();
        s.validate()?;
        Ok(s)
    }

    /// Where a relative `world.urdf` is looked for, in order: against the scenario file's
    /// folder, then against the shipped scenarios' folder (`assets_dir()/scenarios`, as the
    /// shipped files' `../arm.urdf` means). An absolute path is the only candidate.
    pub fn urdf_candidates(&self) -> Vec<PathBuf> {
        let urdf = &self.world.urdf;
        if urdf.is_absolute() {
            return vec![urdf.clone()];
        }
        let shipped = assets_dir().join("scenarios").join(urdf);
        let own = self.source.as_ref().and_then(|p| p.parent()).map(|d| d.join(urdf));
        let mut tried: Vec<PathBuf> = own.into_iter().collect();
        if !tried.contains(&shipped) {
            tried.push(shipped);
        }
        tried
    }

    /// Path of the arm model: the first of [`Scenario::urdf_candidates`] that is a file (the
    /// first candidate when none is; validation refuses that).
    pub fn urdf_path(&self) -> PathBuf {
        let tried = self.urdf_candidates();
        tried.iter().find(|p| p.is_file()).or(tried.first()).cloned().unwrap_or_default()
    }

    /// The arm asset of this scenario (its URDF, with its arm friction): the one loader of it.
    ///
    /// # Errors
    /// [`crate::asset::AssetError`] naming the file and what is wrong.
    pub fn arm_asset(&self) -> Result<crate::asset::ArmAsset, crate::asset::AssetError> {
        crate::asset::ArmAsset::load(&self.urdf_path(), self.world.arm_friction as f32)
    }

    fn err(&self, field: &str, value: impl fmt::Debug, kind: ErrorKind) -> ScenarioError {
        ScenarioError {
            file: self.source.as_ref().map_or("<built-in>".into(), |p| p.display().to_string()),
            field: field.into(),
            value: format!("{value:?}"),
            kind,
        }
    }

    /// Switches to the paper-faithful profile: exact positions and the paper's method (no
    /// options beyond it). What `--profile paper` and a file's `profile = "paper"` both do.
    pub fn paper_faithful(&mut self) {
        self.profile = Profile::Paper;
        self.apply_profile();
    }

    /// Applies [`Scenario::profile`] over the other fields (nothing for `default`); applying
    /// it twice changes nothing.
    pub fn apply_profile(&mut self) {
        match self.profile {
            Profile::Default => {}
            Profile::Paper => {
                self.sensor.resolution = 0.0;
                self.sensor.noise_sigma = 0.0;
                self.learning.first_actions = 0;
                self.learning.keep_best = false;
                self.learning.hold_when_uninformative = false;
                self.learning.rescore = 0;
                self.learning.search_lead = false;
                self.learning.face_pushes = false;
                self.learning.reward_within_groups = false;
            }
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

    /// The variants docs/results.md reports load, resolve, and differ from their shipped case
    /// only where their first comment line says (a spot check of the fields they change).
    #[test]
    fn the_variant_scenarios_load_and_resolve() {
        let dir = assets_dir().join("scenarios").join("variants");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let s = Scenario::load(&path).unwrap();
            assert!(s.urdf_path().is_file(), "{}", path.display());
            let shipped = Scenario::reference(s.case.factor);
            assert_eq!(
                (&s.sensor, &s.learning, &s.trial),
                (&shipped.sensor, &shipped.learning, &shipped.trial),
                "{}",
                path.display()
            );
            names.push(s.case.name.clone());
            s.resolve().unwrap();
        }
        names.sort();
        assert_eq!(names, ["friction-wide", "gravity-close", "mass-15-45", "mass-small-cube"]);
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
        assert!(matches!(e.kind, ErrorKind::Parse { .. }), "{e}");
        assert_eq!(e.field, "world.mas", "{e}");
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
            ("[sensor]\nresolution = 1001.0\n", "sensor.resolution"),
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
