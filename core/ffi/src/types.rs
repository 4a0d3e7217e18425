//! The C API's types: capacities, status codes (mirroring `hal::ErrorKind`), options,
//! requests, fault counts and the learned action, each `#[repr(C)]`.

use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{Learner, LearnerError, LearnerOptions};

/// Displacement vectors per action (W).
pub const CP_WAYPOINTS: usize = 3;
/// Samples per series (T).
pub const CP_SAMPLES: usize = 50;
/// Most environments per action (N).
pub const CP_ENVIRONMENTS: usize = 16;
/// Most actions per iteration (M).
pub const CP_ACTIONS: usize = 60;
/// Most iterations (I).
pub const CP_ITERATIONS: usize = 20;

pub(crate) type CoreLearner = Learner<CP_WAYPOINTS, CP_SAMPLES, CP_ENVIRONMENTS, CP_ACTIONS, CP_ITERATIONS>;

/// What a call did. 1-7 are the portable fault kinds of the core (`hal::ErrorKind`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CpStatus {
    /// Done.
    CpOk = 0,
    /// The object's position could not be read.
    CpSensorLost = 1,
    /// A joint did not do what it was told.
    CpActuatorFault = 2,
    /// Something took too long.
    CpTimeout = 3,
    /// A value left its range (the object escaped).
    CpOutOfRange = 4,
    /// A value was NaN or infinite.
    CpNonFinite = 5,
    /// Any other fault.
    CpOther = 6,
    /// A bad option or request (not a fault of the hardware).
    CpInvalidConfig = 7,
    /// A pointer was null.
    CpNullPointer = 8,
    /// The memory given is too small or misaligned.
    CpBadMemory = 9,
    /// Learning has finished (or the trial is over).
    CpFinished = 10,
    /// A call came out of order (a trial other than the one requested, a tick before begin).
    CpOutOfOrder = 11,
    /// Too many failed trials (or draws) in a row: nothing learned is lost; call again.
    CpFaultStop = 12,
    /// A checkpoint is corrupted, truncated, of another version or of other capacities.
    CpBadCheckpoint = 13,
    /// The series could not be clustered, or another learner error.
    CpLearnerError = 14,
}

impl CpStatus {
    pub(crate) fn of_kind(kind: ErrorKind) -> Self {
        match kind {
            ErrorKind::SensorLost => Self::CpSensorLost,
            ErrorKind::ActuatorFault => Self::CpActuatorFault,
            ErrorKind::Timeout => Self::CpTimeout,
            ErrorKind::OutOfRange => Self::CpOutOfRange,
            ErrorKind::NonFinite => Self::CpNonFinite,
            ErrorKind::InvalidConfig => Self::CpInvalidConfig,
            _ => Self::CpOther,
        }
    }

    /// The status of a code from C (`CpInvalidConfig` for a code that names none: an enum
    /// value Rust never trusts from foreign memory).
    pub(crate) fn from_code(code: u32) -> Self {
        const ALL: [CpStatus; 15] = [
            CpStatus::CpOk,
            CpStatus::CpSensorLost,
            CpStatus::CpActuatorFault,
            CpStatus::CpTimeout,
            CpStatus::CpOutOfRange,
            CpStatus::CpNonFinite,
            CpStatus::CpOther,
            CpStatus::CpInvalidConfig,
            CpStatus::CpNullPointer,
            CpStatus::CpBadMemory,
            CpStatus::CpFinished,
            CpStatus::CpOutOfOrder,
            CpStatus::CpFaultStop,
            CpStatus::CpBadCheckpoint,
            CpStatus::CpLearnerError,
        ];
        usize::try_from(code)
            .ok()
            .and_then(|i| ALL.get(i))
            .copied()
            .unwrap_or(CpStatus::CpInvalidConfig)
    }

    /// The fault kind of a status code from C, `None` for `CP_OK`.
    pub(crate) fn kind_of_code(code: u32) -> Option<ErrorKind> {
        Self::from_code(code).kind()
    }

    /// The fault kind of a status, `None` for `CpOk`.
    pub(crate) fn kind(self) -> Option<ErrorKind> {
        match self {
            Self::CpOk => None,
            Self::CpSensorLost => Some(ErrorKind::SensorLost),
            Self::CpActuatorFault => Some(ErrorKind::ActuatorFault),
            Self::CpTimeout => Some(ErrorKind::Timeout),
            Self::CpOutOfRange => Some(ErrorKind::OutOfRange),
            Self::CpNonFinite => Some(ErrorKind::NonFinite),
            Self::CpOther => Some(ErrorKind::Other),
            _ => Some(ErrorKind::InvalidConfig),
        }
    }

    pub(crate) fn of_learner<E>(e: &LearnerError<E>) -> Self {
        match e {
            LearnerError::Option { .. } | LearnerError::RealOption { .. } | LearnerError::Cem(_) => Self::CpInvalidConfig,
            LearnerError::Finished => Self::CpFinished,
            LearnerError::Faults(_) => Self::CpFaultStop,
            LearnerError::KMeans(_) | LearnerError::Batch(_) => Self::CpLearnerError,
        }
    }
}

/// The learner's options (`cp_learner_options_default` fills the paper's method).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpLearnerOptions {
    /// CEM iterations (1..=20).
    pub iterations: u32,
    /// Actions per iteration (1..=60).
    pub actions: u32,
    /// Environments per action (2..=16).
    pub environments: u32,
    /// Actions in the uniform first iteration (0: `actions`).
    pub first_actions: u32,
    /// Best actions scored again on fresh environments each iteration (0: off).
    pub rescore: u32,
    /// Weight of the silhouette in the reward.
    pub alpha: f32,
    /// Carry the best action so far into every iteration.
    pub keep_best: bool,
    /// No CEM update when every action tied.
    pub hold_when_uninformative: bool,
}

impl CpLearnerOptions {
    pub(crate) fn core(&self) -> LearnerOptions {
        let d = LearnerOptions::default();
        let n = |v: u32| usize::try_from(v).unwrap_or(usize::MAX);
        let mut o = LearnerOptions {
            iterations: n(self.iterations),
            actions: n(self.actions),
            environments: n(self.environments),
            first_actions: n(self.first_actions),
            rescore: n(self.rescore),
            alpha: self.alpha,
            keep_best: self.keep_best,
            ..d
        };
        o.cem.hold_when_uninformative = self.hold_when_uninformative;
        o
    }
}

/// What the learner needs next.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpRequest {
    /// True: draw `count` environments; false: run `action` in `environment`.
    pub draw: bool,
    /// Environments to draw.
    pub count: u32,
    /// The environment to run the trial in.
    pub environment: u32,
    /// The action: 3 displacement vectors (x, y, z), m.
    pub action: [f32; 9],
}

/// Faults counted during one trial (as `fault::FaultCounts`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CpFaultCounts {
    /// Object readings lost.
    pub sensor_lost: u32,
    /// Actuator faults.
    pub actuator_fault: u32,
    /// Timeouts.
    pub timeout: u32,
    /// Values out of range.
    pub out_of_range: u32,
    /// Non-finite values.
    pub non_finite: u32,
    /// Other faults.
    pub other: u32,
    /// Samples bridged.
    pub bridged: u32,
    /// Trial retries.
    pub retries: u32,
    /// Trials failed after every retry.
    pub failed_trials: u32,
}

impl From<FaultCounts> for CpFaultCounts {
    fn from(f: FaultCounts) -> Self {
        Self {
            sensor_lost: f.sensor_lost,
            actuator_fault: f.actuator_fault,
            timeout: f.timeout,
            out_of_range: f.out_of_range,
            non_finite: f.non_finite,
            other: f.other,
            bridged: f.bridged,
            retries: f.retries,
            failed_trials: f.failed_trials,
        }
    }
}

impl From<CpFaultCounts> for FaultCounts {
    fn from(f: CpFaultCounts) -> Self {
        Self {
            sensor_lost: f.sensor_lost,
            actuator_fault: f.actuator_fault,
            timeout: f.timeout,
            out_of_range: f.out_of_range,
            non_finite: f.non_finite,
            other: f.other,
            bridged: f.bridged,
            retries: f.retries,
            failed_trials: f.failed_trials,
        }
    }
}

/// A learned action and what classification needs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpLearned {
    /// The action (3 displacement vectors, m).
    pub action: [f32; 9],
    /// Its reward, F1 (NaN when the classes were unknown) and silhouette.
    pub reward: f32,
    /// F1.
    pub f1: f32,
    /// Silhouette.
    pub silhouette: f32,
    /// Cluster 0 stands for class 1.
    pub swapped: bool,
    /// Iteration that found it (from 1).
    pub iteration: u32,
    /// Samples per centroid.
    pub samples: u32,
    /// The two centroids: 50 samples of (x, y, z) each, m.
    pub centroids: [[[f32; 3]; CP_SAMPLES]; 2],
}
