//! Scenario files (`assets/scenarios/*.toml`) -> validated configuration.
//!
//! Every number of docs/scenario.md lives in a scenario file; the built-in defaults are the same
//! numbers, so a file only has to name what it changes. Unknown fields are rejected, and
//! every bad value is reported with the file, the field and the value.

mod faults;
mod overrides;
mod resolve;
mod sections;
mod validate;

pub use faults::{FAULT_NAMES, FaultsConfig};
pub use overrides::{OverrideError, Overrides, Physics, Profile};
pub use resolve::RunConfig;
pub use sections::{CaseConfig, LearningConfig, ResponseConfig, SensorConfig, TrialConfig, WorldConfig};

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
            monitor: MonitorLimits::default(),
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
