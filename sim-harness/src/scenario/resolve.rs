//! A validated scenario resolved, once, into the run configuration: the scenario as given (for
//! the record and the harness's own sections) and the core's own option structs.

use super::Scenario;
use crate::SimAction;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::CemOptions;
use causal_probe_core::face::{FaceGeometry, MAX_FACE_PUSHES};
use causal_probe_core::fault::FaultPolicy;
use causal_probe_core::kmeans::KMeansOptions;
use causal_probe_core::learner::{LearnerOptions, first_face_pushes};
use causal_probe_core::series::SensorModel;
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::ExecOptions;

impl Scenario {
    /// The trial plan for the core.
    pub(super) fn plan(&self) -> TrialPlan {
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
    pub(super) fn exec_options(&self) -> ExecOptions {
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
    pub(super) fn learner_options(&self) -> LearnerOptions {
        let l = &self.learning;
        LearnerOptions {
            iterations: l.iterations,
            actions: l.actions,
            environments: l.environments,
            alpha: l.alpha as f32,
            target_reward: l.target_reward.map(|r| r as f32),
            kmeans: KMeansOptions {
                clusters: self.case.kinds(),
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
                search_lead: l.search_lead,
                lead_low: l.lead_low as f32,
                lead_high: l.lead_high as f32,
            },
            first_actions: l.first_actions,
            keep_best: l.keep_best,
            rescore: l.rescore,
            max_consecutive_failures: self.response.max_consecutive_failures,
            draw_retries: self.response.draw_retries,
            reward_within_groups: l.reward_within_groups,
        }
    }

    /// Applies the speed limit of the scenario to an arm model read from the URDF.
    pub(super) fn with_speed(&self, arm: ArmModel) -> ArmModel {
        ArmModel {
            max_effector_speed: self.trial.max_speed as f32,
            ..arm
        }
    }
}

/// A validated scenario and the core options resolved from it, once. It cannot be changed
/// afterwards, so the two never disagree; the harness's own sections are read through
/// [`RunConfig::scenario`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    scenario: Scenario,
    plan: TrialPlan,
    exec: ExecOptions,
    learner: LearnerOptions,
    face: Option<FaceGeometry>,
    proposals: Vec<SimAction>,
}

impl Scenario {
    /// Applies the profile ([`Scenario::apply_profile`]: a file's `profile = "paper"` and
    /// `--profile paper` resolve alike), validates the scenario and resolves it into the run
    /// configuration.
    ///
    /// # Errors
    /// The first bad field ([`Scenario::validate`]).
    pub fn resolve(mut self) -> Result<RunConfig, super::ScenarioError> {
        self.apply_profile();
        self.validate()?;
        let learner = self.learner_options();
        let face = self.learning.face_pushes.then(|| self.face_geometry());
        Ok(RunConfig {
            plan: self.plan(),
            exec: self.exec_options(),
            proposals: self.proposals(&learner, face.as_ref())?,
            face,
            learner,
            scenario: self,
        })
    }

    /// Where the cube starts, seen from the end effector's start: what face pushes are built from.
    fn face_geometry(&self) -> FaceGeometry {
        FaceGeometry {
            start: self.trial.start.map(|v| v as f32),
            object: self.world.cube_start.map(|v| v as f32),
            half_extent: (self.world.cube_side / 2.0) as f32,
        }
    }

    /// The first iteration's proposed actions: the face pushes of `face`, as many as the first
    /// iteration holds (none without a geometry: `learning.face_pushes` off).
    fn proposals(&self, learner: &LearnerOptions, face: Option<&FaceGeometry>) -> Result<Vec<SimAction>, super::ScenarioError> {
        let Some(geometry) = face else {
            return Ok(Vec::new());
        };
        let mut pushes = [SimAction::default(); MAX_FACE_PUSHES];
        let n = first_face_pushes(learner, geometry, &mut pushes).map_err(|e| {
            let message = format!("{e} (world.cube_start, trial.start)");
            self.err("learning.face_pushes", true, super::ErrorKind::Core { message })
        })?;
        Ok(pushes.get(..n).unwrap_or_default().to_vec())
    }
}

impl RunConfig {
    /// The scenario as given (file, flags and profile applied): what results record.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The trial plan.
    pub fn plan(&self) -> TrialPlan {
        self.plan
    }

    /// Trial execution options.
    pub fn exec(&self) -> ExecOptions {
        self.exec
    }

    /// Learner options.
    pub fn learner(&self) -> LearnerOptions {
        self.learner
    }

    /// The actions proposed for the first iteration (`learning.face_pushes`; empty when off).
    pub fn proposals(&self) -> &[SimAction] {
        &self.proposals
    }

    /// The geometry the face pushes are built from (`learning.face_pushes`; `None` when off):
    /// what a flight computer is told so that it builds the same pushes itself.
    pub fn face(&self) -> Option<FaceGeometry> {
        self.face
    }

    /// An arm model read from the URDF with the scenario's end-effector speed limit.
    pub fn arm(&self, urdf_arm: ArmModel) -> ArmModel {
        self.scenario.with_speed(urdf_arm)
    }

    /// The scenario changed by `edit` and resolved again (tests and studies that vary one
    /// option).
    ///
    /// # Errors
    /// The first bad field after the edit.
    pub fn with(&self, edit: impl FnOnce(&mut Scenario)) -> Result<Self, super::ScenarioError> {
        let mut s = self.scenario.clone();
        edit(&mut s);
        s.resolve()
    }
}
