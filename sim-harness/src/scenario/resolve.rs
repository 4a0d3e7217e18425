//! A validated scenario resolved into the core's option structs.

use super::Scenario;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::CemOptions;
use causal_probe_core::fault::FaultPolicy;
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::LearnerOptions;
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::ExecOptions;

impl Scenario {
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
        ExecOptions {
            sensor: SensorModel {
                resolution: self.sensor.resolution as f32,
                noise_sigma: self.sensor.noise_sigma as f32,
            },
            monitor: self.monitor,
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

    /// Applies the speed limit of the scenario to an arm model read from the URDF.
    pub fn with_speed(&self, arm: ArmModel) -> ArmModel {
        ArmModel {
            max_effector_speed: self.trial.max_speed as f32,
            ..arm
        }
    }
}
