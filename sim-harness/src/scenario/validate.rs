//! Checking every value of a scenario, naming the file, the field and the value. The core's
//! own checks (plan, sensor, monitor, responses, learner) report typed errors whose variant and
//! field identifier name the file's field here.

use super::LearningConfig;
use super::{ErrorKind, Scenario, ScenarioError};
use crate::asset::ArmAsset;
use causal_probe_core::cem::CemError;
use causal_probe_core::kmeans::KMeansError;
use causal_probe_core::learner::LearnerError;
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::PlanError;
use std::convert::Infallible;

impl Scenario {
    /// Checks every value.
    ///
    /// # Errors
    /// The first bad field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let rule = |rule: String| ErrorKind::Rule { rule };
        self.physical_check()?;
        let c = &self.case;
        if !(2..=crate::CLUSTERS).contains(&c.peaks.len()) {
            let n = c.peaks.len();
            return Err(self.err(
                "case.peaks",
                &c.peaks,
                rule(format!("{n} peaks: this build learns 2 to {} kinds", crate::CLUSTERS)),
            ));
        }
        if c.peaks.iter().enumerate().any(|(i, p)| c.peaks[..i].contains(p)) {
            return Err(self.err("case.peaks", &c.peaks, rule("the peaks must differ".into())));
        }
        if c.second.is_some() && c.peaks.len() != 2 {
            return Err(self.err("case.peaks", &c.peaks, rule("a two-factor case has 2 peaks per factor".into())));
        }
        if let Some(second) = &c.second {
            if second.peaks[0] == second.peaks[1] {
                return Err(self.err("case.second.peaks", second.peaks, rule("the two peaks must differ".into())));
            }
            if second.factor == c.factor {
                return Err(self.err(
                    "case.second.factor",
                    second.factor.name(),
                    rule(format!("must differ from case.factor ({})", c.factor.name())),
                ));
            }
        }
        let w = &self.world;
        if w.rover_min.iter().zip(w.rover_max.iter()).any(|(a, b)| a >= b) {
            return Err(self.err(
                "world.rover_max",
                w.rover_max,
                rule("every coordinate must exceed world.rover_min".into()),
            ));
        }
        if w.solver_iterations == 0 || w.solver_iterations > 100 {
            return Err(self.err("world.solver_iterations", w.solver_iterations, rule("must be in 1..=100".into())));
        }
        self.cube_check()?;
        let t = &self.trial;
        if t.waypoints != crate::WAYPOINTS {
            return Err(self.err(
                "trial.waypoints",
                t.waypoints,
                rule(format!(
                    "this build is compiled for {} displacement vectors per action",
                    crate::WAYPOINTS
                )),
            ));
        }
        let ratio = t.rate_hz / t.sample_hz;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            return Err(self.err(
                "trial.sample_hz",
                t.sample_hz,
                rule("must divide trial.rate_hz into a whole number of ticks".into()),
            ));
        }
        for (field, secs) in [("trial.segment_seconds", t.segment_seconds), ("trial.hold_seconds", t.hold_seconds)] {
            let ticks = secs * t.rate_hz;
            if (ticks - ticks.round()).abs() > 1e-6 {
                return Err(self.err(field, secs, rule("must be a whole number of control ticks".into())));
            }
        }
        self.samples_check()?;
        self.sensor_check()?;
        let l = &self.learning;
        if l.environments < 2 || l.environments > crate::ENVIRONMENTS || !l.environments.is_multiple_of(2) {
            return Err(self.err(
                "learning.environments",
                l.environments,
                rule(format!("must be even, in 2..={}", crate::ENVIRONMENTS)),
            ));
        }
        if l.heldout_environments < 2 || l.heldout_environments > crate::HELDOUT || !l.heldout_environments.is_multiple_of(2) {
            return Err(self.err(
                "learning.heldout_environments",
                l.heldout_environments,
                rule(format!("must be even, in 2..={}", crate::HELDOUT)),
            ));
        }
        for (field, v) in [("learning.kmeans_tolerance", l.kmeans_tolerance), ("learning.alpha", l.alpha)] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return Err(self.err(field, v, rule("must be finite and in [0, 1]".into())));
            }
        }
        self.fault_check()?;
        self.plan_check()?;
        self.learner_check()?;
        let tried = self.urdf_candidates();
        let Some(urdf) = tried.iter().find(|p| p.is_file()) else {
            return Err(self.err("world.urdf", &self.world.urdf, ErrorKind::UrdfNotFound { tried }));
        };
        let asset = ArmAsset::load(urdf, self.world.arm_friction as f32)
            .map_err(|e| self.err("world.urdf", &self.world.urdf, ErrorKind::Asset { message: e.to_string() }))?;
        self.reach_check(&asset.arm)
    }

    /// A series holds at most `crate::SAMPLES` samples: the trial's length times the sample
    /// rate. The segments are blamed when they alone overflow it, else the hold.
    fn samples_check(&self) -> Result<(), ScenarioError> {
        let t = &self.trial;
        let plan = self.plan();
        let segments = u64::from(plan.segment_ticks) * t.waypoints as u64 / u64::from(plan.sample_every);
        if plan.samples <= crate::SAMPLES {
            return Ok(());
        }
        let kind = ErrorKind::Samples {
            samples: plan.samples,
            capacity: crate::SAMPLES,
            seconds: t.segment_seconds * t.waypoints as f64 + t.hold_seconds,
            sample_hz: t.sample_hz,
        };
        if segments > crate::SAMPLES as u64 {
            Err(self.err("trial.segment_seconds", t.segment_seconds, kind))
        } else {
            Err(self.err("trial.hold_seconds", t.hold_seconds, kind))
        }
    }

    /// The trial plan, checked by the core; its typed error named by the file's field.
    fn plan_check(&self) -> Result<(), ScenarioError> {
        let t = &self.trial;
        let Err(e) = self.plan().validate::<{ crate::WAYPOINTS }, { crate::SAMPLES }>() else {
            return Ok(());
        };
        let (field, value) = match e {
            PlanError::Field { field: "start", .. } => ("trial.start", format!("{:?}", t.start)),
            PlanError::Field { field: "dt", .. } => ("trial.rate_hz", format!("{:?}", t.rate_hz)),
            PlanError::Field {
                field: "segment_ticks", ..
            }
            | PlanError::TooLong { .. } => ("trial.segment_seconds", format!("{:?}", t.segment_seconds)),
            PlanError::Field { .. } | PlanError::SamplesExceedTrial { .. } | PlanError::Capacity { .. } => {
                ("trial.sample_hz", format!("{:?}", t.sample_hz))
            }
        };
        Err(ScenarioError {
            field: field.into(),
            value,
            ..self.err("", "", ErrorKind::Core { message: e.to_string() })
        })
    }

    /// The learner's options, checked by the core itself (the checks live there once), its
    /// typed errors named by the file's fields; then the k-means work of the held-out evaluation.
    fn learner_check(&self) -> Result<(), ScenarioError> {
        let checked = self
            .learner_options()
            .validate::<{ crate::SAMPLES }, { crate::ENVIRONMENTS }, { crate::ACTIONS }, { crate::ITERATIONS }>();
        let Err(e) = checked else {
            return self.heldout_work_check();
        };
        let (field, value) = learner_field(&e, &self.learning);
        Err(ScenarioError {
            field,
            value,
            ..self.err("", "", ErrorKind::Core { message: e.to_string() })
        })
    }

    fn heldout_work_check(&self) -> Result<(), ScenarioError> {
        let l = &self.learning;
        self.learner_options()
            .kmeans
            .check_work(crate::HELDOUT_BATCH, crate::SAMPLES)
            .map_err(|e| {
                self.err(
                    "learning.kmeans_restarts",
                    l.kmeans_restarts,
                    ErrorKind::Core { message: e.to_string() },
                )
            })
    }

    fn fault_check(&self) -> Result<(), ScenarioError> {
        let core = |e: &dyn std::fmt::Display| ErrorKind::Core { message: e.to_string() };
        let o = self.exec_options();
        o.monitor
            .validate()
            .map_err(|e| self.err(&format!("monitor.{}", e.field), e.value, core(&e)))?;
        o.policy.validate().map_err(|e| {
            let field = match e.field {
                "bridge" => "response.bridge_samples",
                "retries" => "response.trial_retries",
                _ => "response",
            };
            self.err(field, e.value, core(&e))
        })?;
        let rule = |rule: &str| ErrorKind::Rule { rule: rule.into() };
        for (field, p) in self.faults.rates() {
            if !(0.0..=1.0).contains(&p) {
                return Err(self.err(&format!("faults.{field}"), p, rule("must be a probability in [0, 1]")));
            }
        }
        let f = &self.faults;
        if !(f.outlier_gain.is_finite() && f.outlier_gain.abs() <= 1e30) {
            return Err(self.err("faults.outlier_gain", f.outlier_gain, rule("must be finite, |gain| <= 1e30")));
        }
        if !(f.encoder_offset_rad.is_finite() && f.encoder_offset_rad.abs() <= 1e30) {
            return Err(self.err(
                "faults.encoder_offset_rad",
                f.encoder_offset_rad,
                rule("must be finite, |offset| <= 1e30"),
            ));
        }
        Ok(())
    }

    /// The sensor, checked by the core (resolution 0 or in [1e-6, 1] m, noise in [0, 1] m).
    fn sensor_check(&self) -> Result<(), ScenarioError> {
        let s = &self.sensor;
        let model = SensorModel {
            resolution: s.resolution as f32,
            noise_sigma: s.noise_sigma as f32,
        };
        model.validate().map_err(|e| {
            let value = if e.field == "noise_sigma" { s.noise_sigma } else { s.resolution };
            self.err(&format!("sensor.{}", e.field), value, ErrorKind::Core { message: e.to_string() })
        })
    }
}

/// The file's field (and the value) of a learner option the core refused, by the error's
/// variant and the core's field identifier.
fn learner_field(e: &LearnerError<Infallible>, l: &LearningConfig) -> (String, String) {
    let learning = |name: &str| format!("learning.{name}");
    match *e {
        LearnerError::Option { field, value, .. } => {
            let name = match field {
                "max_consecutive_failures" | "draw_retries" => format!("response.{field}"),
                other => learning(other),
            };
            (name, value.to_string())
        }
        LearnerError::RealOption { field, value } => (learning(field), value.to_string()),
        LearnerError::Cem(CemError::Option { field, value }) => {
            let name = match field {
                "low" => "action_low",
                "high" => "action_high",
                other => other,
            };
            (learning(name), value.to_string())
        }
        LearnerError::KMeans(KMeansError::Option { field }) => {
            match field {
                "max_iterations" => (learning("kmeans_max_iterations"), l.kmeans_max_iterations.to_string()),
                "tolerance" => (learning("kmeans_tolerance"), l.kmeans_tolerance.to_string()),
                // `restarts`, and the work `restarts x max_iterations`.
                _ => (learning("kmeans_restarts"), l.kmeans_restarts.to_string()),
            }
        }
        _ => ("learning".into(), String::new()),
    }
}
