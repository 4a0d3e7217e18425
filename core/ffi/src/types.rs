//! The C API's types: version, capacities, compile-time sizes, status codes (1-6 mirror the
//! core's fault kinds), options, requests, fault counts and the learned action, each
//! `#[repr(C)]`. Every field a host passes in has no invalid bit pattern (flags are `uint8_t`,
//! codes `uint32_t`), so the library checks values instead of trusting them.

use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{Learner, LearnerError, LearnerOptions};

/// Major version of the C API: a change that breaks source or binary compatibility.
pub const CP_VERSION_MAJOR: u32 = 4;
/// Minor version: additions that keep compatibility.
pub const CP_VERSION_MINOR: u32 = 0;
/// Patch version: fixes only.
pub const CP_VERSION_PATCH: u32 = 0;
/// `(major << 16) | (minor << 8) | patch`, what `cp_version()` returns for this header.
pub const CP_VERSION: u32 = 0x0004_0000;
const _: () = assert!(CP_VERSION == (CP_VERSION_MAJOR << 16) | (CP_VERSION_MINOR << 8) | CP_VERSION_PATCH);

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

/// Bytes of static storage that hold a learner on every supported target (`cp_learner_size()`
/// is at most this; equal on 64-bit targets).
pub const CP_LEARNER_SIZE: usize = 24184;
/// Alignment of a learner's storage (`cp_learner_align()` is at most this).
pub const CP_LEARNER_ALIGN: usize = 8;
/// Bytes of static storage that hold a trial on every supported target (`cp_trial_size()`
/// is at most this; equal on 64-bit targets).
pub const CP_TRIAL_SIZE: usize = 1240;
/// Alignment of a trial's storage (`cp_trial_align()` is at most this).
pub const CP_TRIAL_ALIGN: usize = 8;
/// Bytes of static storage that hold a loaded calibration on every supported target
/// (`cp_calibration_size()` is at most this; equal on 64-bit targets).
pub const CP_CALIBRATION_SIZE: usize = 9808;
/// Alignment of a loaded calibration's storage (`cp_calibration_align()` is at most this).
pub const CP_CALIBRATION_ALIGN: usize = 8;
/// Bytes of a stored calibration, the same on every target (what `cp_calibration_load` reads).
pub const CP_CALIBRATION_STORED_SIZE: usize = 9816;
/// Bytes of a learner checkpoint, the same on every target (`cp_checkpoint_size()`).
pub const CP_CHECKPOINT_SIZE: usize = 22334;
/// Bytes of a calibrated checkpoint (a learner with its calibration), the same on every target
/// (`cp_calibrated_checkpoint_size()`).
pub const CP_CALIBRATED_CHECKPOINT_SIZE: usize = 32162;

pub(crate) type CoreLearner = Learner<CP_WAYPOINTS, CP_SAMPLES, CP_ENVIRONMENTS, CP_ACTIONS, CP_ITERATIONS>;

/// What a call did. Codes 1-6 are the fault kinds of the hardware; they are also what a host
/// passes in to say why a reading, a draw or a trial failed.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CpStatus {
    /// Done.
    CpOk = 0,
    /// Fault: the object's position could not be read.
    CpSensorLost = 1,
    /// Fault: a joint did not do what it was told.
    CpActuatorFault = 2,
    /// Fault: something took too long (a control period overran).
    CpTimeout = 3,
    /// Fault: a value left its range (the object escaped, a joint left its range).
    CpOutOfRange = 4,
    /// Fault: a value was NaN or infinite.
    CpNonFinite = 5,
    /// Fault: any other.
    CpOther = 6,
    /// A learner option is out of range (see `CpLearnerOptions`).
    CpInvalidConfig = 7,
    /// A required pointer was null.
    CpNullPointer = 8,
    /// Memory given to an init call is too small or misaligned, or a handle is not one this
    /// library initialised (never initialised, zeroed, overwritten, moved or misaligned), or
    /// memories that must be apart overlap (a checkpoint or stored calibration and the handle
    /// it is written from or read into, or the two handles of a calibrated restore).
    CpBadMemory = 9,
    /// Learning has finished, or the trial is over.
    CpFinished = 10,
    /// A call came out of order: not what the learner or the trial is waiting for.
    CpOutOfOrder = 11,
    /// Too many failed trials (or draws) in a row: nothing learned is lost; fix the cause,
    /// then ask for the next request again (the iteration starts again).
    CpFaultStop = 12,
    /// A checkpoint is corrupted, truncated, of another version or of other capacities.
    CpBadCheckpoint = 13,
    /// The series could not be clustered (series of unequal lengths in one action).
    CpLearnerError = 14,
    /// An argument's value is outside its documented set (a status code, a class, a flag, a
    /// sample count, a non-finite series); nothing was changed.
    CpInvalidArgument = 15,
    /// An output buffer is smaller than what is to be written; nothing was written.
    CpBufferTooSmall = 16,
    /// The checkpoint was made with other options than the ones expected; nothing was changed.
    CpOptionsMismatch = 17,
    /// A stored calibration is corrupted, truncated, of another version or capacity, or its
    /// knots do not hold; nothing was loaded.
    CpBadCalibration = 18,
}

impl CpStatus {
    /// Every status, in code order.
    pub(crate) const ALL: [Self; 19] = [
        Self::CpOk,
        Self::CpSensorLost,
        Self::CpActuatorFault,
        Self::CpTimeout,
        Self::CpOutOfRange,
        Self::CpNonFinite,
        Self::CpOther,
        Self::CpInvalidConfig,
        Self::CpNullPointer,
        Self::CpBadMemory,
        Self::CpFinished,
        Self::CpOutOfOrder,
        Self::CpFaultStop,
        Self::CpBadCheckpoint,
        Self::CpLearnerError,
        Self::CpInvalidArgument,
        Self::CpBufferTooSmall,
        Self::CpOptionsMismatch,
        Self::CpBadCalibration,
    ];

    /// The status of a fault kind: codes 1-7 are `ErrorKind::ALL` in its order.
    pub(crate) fn of_kind(kind: ErrorKind) -> Self {
        let code = ErrorKind::ALL.iter().position(|k| *k == kind).map(|i| i.saturating_add(1));
        code.and_then(|c| Self::ALL.get(c)).copied().unwrap_or(Self::CpOther)
    }

    /// A result code from C (`CP_OK` or a fault code 1-6) as the core's reading of it; any
    /// other value is `CP_INVALID_ARGUMENT`.
    pub(crate) fn result_of_code(code: u32) -> Result<Result<(), ErrorKind>, Self> {
        match code.checked_sub(1) {
            None => Ok(Ok(())),
            Some(i) => usize::try_from(i)
                .ok()
                .and_then(|i| ErrorKind::ALL.get(i))
                .filter(|k| !k.is_config())
                .map(|k| Err(*k))
                .ok_or(Self::CpInvalidArgument),
        }
    }

    pub(crate) fn of_learner<E>(e: &LearnerError<E>) -> Self {
        match e {
            LearnerError::Option { .. } | LearnerError::RealOption { .. } | LearnerError::Cem(_) => Self::CpInvalidConfig,
            LearnerError::Finished => Self::CpFinished,
            LearnerError::OutOfOrder { .. } => Self::CpOutOfOrder,
            LearnerError::Faults(_) => Self::CpFaultStop,
            LearnerError::KMeans(_) | LearnerError::Batch(_) => Self::CpLearnerError,
        }
    }

    /// What the status means, as a NUL-terminated string.
    pub(crate) fn text(self) -> &'static core::ffi::CStr {
        match self {
            Self::CpOk => c"CP_OK: done",
            Self::CpSensorLost => c"CP_SENSOR_LOST: the object's position could not be read",
            Self::CpActuatorFault => c"CP_ACTUATOR_FAULT: a joint did not do what it was told",
            Self::CpTimeout => c"CP_TIMEOUT: a control period overran or something took too long",
            Self::CpOutOfRange => c"CP_OUT_OF_RANGE: a value left its range",
            Self::CpNonFinite => c"CP_NON_FINITE: a value was NaN or infinite",
            Self::CpOther => c"CP_OTHER: another fault",
            Self::CpInvalidConfig => c"CP_INVALID_CONFIG: a learner option is out of range",
            Self::CpNullPointer => c"CP_NULL_POINTER: a required pointer was null",
            Self::CpBadMemory => c"CP_BAD_MEMORY: memory too small or misaligned, or not a handle this library initialised",
            Self::CpFinished => c"CP_FINISHED: learning has finished, or the trial is over",
            Self::CpOutOfOrder => c"CP_OUT_OF_ORDER: not the call the learner or trial is waiting for",
            Self::CpFaultStop => c"CP_FAULT_STOP: too many failed trials or draws in a row; nothing learned is lost",
            Self::CpBadCheckpoint => c"CP_BAD_CHECKPOINT: corrupted, truncated, or of another version or capacities",
            Self::CpLearnerError => c"CP_LEARNER_ERROR: the series could not be clustered",
            Self::CpInvalidArgument => c"CP_INVALID_ARGUMENT: an argument is outside its documented values",
            Self::CpBufferTooSmall => c"CP_BUFFER_TOO_SMALL: an output buffer is too small; nothing was written",
            Self::CpOptionsMismatch => c"CP_OPTIONS_MISMATCH: the checkpoint was made with other options",
            Self::CpBadCalibration => c"CP_BAD_CALIBRATION: corrupted, truncated, or of another version or capacity",
        }
    }
}

/// A flag from C: 0 or 1, anything else `CP_INVALID_ARGUMENT`.
pub(crate) fn flag(v: u8) -> Result<bool, CpStatus> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(CpStatus::CpInvalidArgument),
    }
}

/// The learner's options (`cp_learner_options_default` fills the paper's method).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpLearnerOptions {
    /// CEM iterations, 1 to `CP_ITERATIONS`.
    pub iterations: u32,
    /// Actions per iteration, 1 to `CP_ACTIONS`.
    pub actions: u32,
    /// Environments per action, 2 to `CP_ENVIRONMENTS`.
    pub environments: u32,
    /// Actions in the uniform first iteration, 0 to `CP_ACTIONS` (0: `actions`).
    pub first_actions: u32,
    /// Best actions scored again on fresh environments each iteration (0: off).
    pub rescore: u32,
    /// Weight of the silhouette in the reward, 0 to 1.
    pub alpha: f32,
    /// 1: carry the best action so far into every iteration; 0: not.
    pub keep_best: u8,
    /// 1: no CEM update when every action of an iteration tied; 0: update anyway.
    pub hold_when_uninformative: u8,
    /// 1: search each action's contact lead in `[lead_low, lead_high]`; 0: stiff actions
    /// (every lead `INFINITY`, the paper's arm).
    pub search_lead: u8,
    /// Lower bound of the searched contact lead, rad, in (0, 1].
    pub lead_low: f32,
    /// Upper bound of the searched contact lead, rad, in (`lead_low`, 1].
    pub lead_high: f32,
    /// 1: the classes the host reports are groups (each object's cluster under an earlier
    /// learned action), and the reward is label-free within them; 0: classes are labels.
    pub reward_within_groups: u8,
}

impl CpLearnerOptions {
    /// The core's options, or `CP_INVALID_CONFIG` for a flag that is neither 0 nor 1 (the
    /// counts and alpha are checked by the core).
    pub(crate) fn core(&self) -> Result<LearnerOptions, CpStatus> {
        let bad = |_| CpStatus::CpInvalidConfig;
        let n = |v: u32| usize::try_from(v).unwrap_or(usize::MAX);
        let mut o = LearnerOptions {
            iterations: n(self.iterations),
            actions: n(self.actions),
            environments: n(self.environments),
            first_actions: n(self.first_actions),
            rescore: n(self.rescore),
            alpha: self.alpha,
            keep_best: flag(self.keep_best).map_err(bad)?,
            reward_within_groups: flag(self.reward_within_groups).map_err(bad)?,
            ..LearnerOptions::default()
        };
        o.cem.hold_when_uninformative = flag(self.hold_when_uninformative).map_err(bad)?;
        o.cem.search_lead = flag(self.search_lead).map_err(bad)?;
        o.cem.lead_low = self.lead_low;
        o.cem.lead_high = self.lead_high;
        Ok(o)
    }

    /// The C view of the core's options.
    pub(crate) fn of(o: &LearnerOptions) -> Self {
        let n = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
        Self {
            iterations: n(o.iterations),
            actions: n(o.actions),
            environments: n(o.environments),
            first_actions: n(o.first_actions),
            rescore: n(o.rescore),
            alpha: o.alpha,
            keep_best: u8::from(o.keep_best),
            hold_when_uninformative: u8::from(o.cem.hold_when_uninformative),
            search_lead: u8::from(o.cem.search_lead),
            lead_low: o.cem.lead_low,
            lead_high: o.cem.lead_high,
            reward_within_groups: u8::from(o.reward_within_groups),
        }
    }
}

/// The kind of a request.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CpRequestKind {
    /// Draw `count` environments (present new objects), then `cp_learner_submit_draw`.
    CpRequestDraw = 0,
    /// Run `action` in `environment`, then `cp_learner_submit_trial`.
    CpRequestTrial = 1,
    /// Score the action whose trials are all in: `cp_learner_work`, in bounded slices, until
    /// it says the work is done.
    CpRequestWork = 2,
}

/// What the learner needs next.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpRequest {
    /// What to do.
    pub kind: CpRequestKind,
    /// Environments to draw.
    pub count: u32,
    /// The environment to run the trial in (0..count of the last draw).
    pub environment: u32,
    /// The action: 3 displacement vectors (x, y, z), m.
    pub action: [f32; 9],
    /// The action's contact lead, rad (`INFINITY`: stiff); pass both to `cp_trial_start`.
    pub lead: f32,
}

/// How far learning is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpProgress {
    /// Learning has stopped (every iteration ran, or the target was reached).
    pub stopped: bool,
    /// Iterations finished.
    pub iterations: u32,
    /// Faults counted so far, in total.
    pub faults: CpFaultCounts,
}

/// Faults counted during one trial, or in total.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CpFaultCounts {
    /// Object readings lost.
    pub sensor_lost: u32,
    /// Actuator faults.
    pub actuator_fault: u32,
    /// Timeouts (period overruns).
    pub timeout: u32,
    /// Values out of range.
    pub out_of_range: u32,
    /// Non-finite values.
    pub non_finite: u32,
    /// Other faults.
    pub other: u32,
    /// Lost samples bridged by the previous one.
    pub bridged: u32,
    /// Trial retries (the host's, reported by it).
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
    /// Its contact lead, rad, positive (`INFINITY`: stiff).
    pub lead: f32,
    /// Its reward.
    pub reward: f32,
    /// Its F1, in 0 to 1; NaN when the classes were unknown while learning.
    pub f1: f32,
    /// Its silhouette, in -1 to 1.
    pub silhouette: f32,
    /// 1: cluster 0 stands for class 1; 0: cluster 0 stands for class 0.
    pub swapped: u8,
    /// Iteration that found it (from 1).
    pub iteration: u32,
    /// Samples per centroid, 1 to `CP_SAMPLES`.
    pub samples: u32,
    /// The two centroids: `CP_SAMPLES` samples of (x, y, z) each, m (the first `samples` used).
    pub centroids: [[[f32; 3]; CP_SAMPLES]; 2],
}

/// The verdict on one new object's series (`cp_classify_detail`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpClassification {
    /// The class (0 or 1), or -1 when the classes were unknown while learning.
    pub class_id: i32,
    /// The nearer centroid (0 or 1).
    pub cluster: u32,
    /// How clearly the series sits in that cluster, 0 (halfway) to 1 (on its centroid):
    /// `(far - near) / far` of the two distances.
    pub confidence: f32,
    /// Euclidean distance to each centroid, m.
    pub distances: [f32; 2],
}
