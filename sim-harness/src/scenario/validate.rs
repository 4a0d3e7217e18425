//! Checking every value of a scenario, naming the file, the field and the value.

use super::{Scenario, ScenarioError};
use causal_probe_core::series::SensorModel;

impl Scenario {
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
        if l.heldout_environments < 2 || l.heldout_environments > crate::HELDOUT || l.heldout_environments % 2 != 0 {
            return Err(self.err(
                "learning.heldout_environments",
                l.heldout_environments,
                &format!("must be even, in 2..={}", crate::HELDOUT),
            ));
        }
        for (field, v) in [("learning.kmeans_tolerance", l.kmeans_tolerance), ("learning.alpha", l.alpha)] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return Err(self.err(field, v, "must be finite and in [0, 1]"));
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
        self.learner_check()?;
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

    /// The learner's options, checked by the core itself (the checks live there once), its
    /// errors named by the file's fields; then the k-means work of the held-out evaluation.
    fn learner_check(&self) -> Result<(), ScenarioError> {
        use causal_probe_core::learner::LearnerError as E;
        let o = self.learner_options();
        let field = |core: &str| match core {
            "max_consecutive_failures" | "draw_retries" => format!("response.{core}"),
            "restarts" | "restarts x max_iterations" => "learning.kmeans_restarts".into(),
            "max_iterations" | "tolerance" => format!("learning.kmeans_{core}"),
            "low/high (within [-10, 10] m, low < high)" => "learning.action_low".into(),
            other => format!("learning.{other}"),
        };
        let checked = o.validate::<{ crate::SAMPLES }, { crate::ENVIRONMENTS }, { crate::ACTIONS }, { crate::ITERATIONS }>();
        let (name, value) = match checked {
            Ok(()) => return self.heldout_work_check(),
            Err(E::Option { field, value, .. }) => (field, value.to_string()),
            Err(E::RealOption { field, value }) => (field, value.to_string()),
            Err(E::Cem(causal_probe_core::cem::CemError::Option { field, value })) => (field, value.to_string()),
            Err(E::KMeans(causal_probe_core::kmeans::KMeansError::Option { field })) => (field, String::new()),
            Err(_) => ("", String::new()),
        };
        let e = checked.err().map(|e| e.to_string()).unwrap_or_default();
        Err(ScenarioError {
            field: field(name),
            value,
            reason: e,
            ..self.err("", "", "")
        })
    }

    fn heldout_work_check(&self) -> Result<(), ScenarioError> {
        let l = &self.learning;
        self.learner_options()
            .kmeans
            .check_work(crate::HELDOUT, crate::SAMPLES)
            .map_err(|e| self.err("learning.kmeans_restarts", l.kmeans_restarts, &e.to_string()))
    }

    fn fault_check(&self) -> Result<(), ScenarioError> {
        let o = self.exec_options();
        o.monitor
            .validate()
            .map_err(|e| self.err(&format!("monitor.{}", e.field), e.value, &e.to_string()))?;
        o.policy.validate().map_err(|e| self.err("response", e.value, &e.to_string()))?;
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
}
