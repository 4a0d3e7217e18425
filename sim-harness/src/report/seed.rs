//! The stored form of one seed of `results.json`: its scores, iterations, learned actions and
//! stop reason, the conversions to and from the runner's results, and what can be wrong with
//! them when read back (docs/results-format.md).

use crate::inject::Injected;
use crate::runner::{HeldOut, SeedResult, SeedStop};
use crate::{SimAction, SimLearned};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{IterationRecord, Learned, StopReason};
use causal_probe_core::score::Score;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, ActionError, NO_LEAD};
use serde::{Deserialize, Serialize};

/// What is wrong with a learned action stored in a results file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LearnedError {
    /// The action has another number of displacement vectors than this build.
    #[error("action has {found} displacement vectors, this build needs {needed}")]
    Waypoints {
        /// Vectors stored.
        found: usize,
        /// Vectors this build holds.
        needed: usize,
    },
    /// A displacement or the contact lead is out of range.
    #[error(transparent)]
    Action(#[from] ActionError),
    /// A centroid is longer than this build's series.
    #[error("centroid {centroid} has {found} samples, this build holds {capacity}")]
    CentroidLength {
        /// The centroid (from 0).
        centroid: usize,
        /// Samples stored.
        found: usize,
        /// Samples this build holds.
        capacity: usize,
    },
    /// Fewer than 2 centroids, or more than this build's clusters.
    #[error("{found} centroids: this build holds 2 to {capacity}")]
    Clusters {
        /// Centroids stored.
        found: usize,
        /// Clusters this build holds.
        capacity: usize,
    },
    /// A centroid sample is NaN or infinite.
    #[error("centroid {centroid} holds a non-finite value")]
    NonFiniteCentroid {
        /// The centroid (from 0).
        centroid: usize,
    },
}

/// What is wrong with a seed stored in a results file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SeedJsonError {
    /// `stop.faults.kind` names no fault kind.
    #[error("seed {seed}: stop.faults.kind `{kind}` is not a fault kind")]
    FaultKind {
        /// The seed.
        seed: u64,
        /// The name stored.
        kind: String,
    },
    /// One of its learned actions is wrong.
    #[error("seed {seed} {field}: {source}")]
    Learned {
        /// The seed.
        seed: u64,
        /// `final_best` or `best_ever`.
        field: &'static str,
        /// What is wrong.
        source: LearnedError,
    },
}

/// A score as stored.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScoreJson {
    /// Reward R.
    pub reward: f32,
    /// F1 (null when the classes were unknown).
    pub f1: Option<f32>,
    /// Silhouette S.
    pub silhouette: f32,
    /// Cluster 0 stands for class 1.
    pub swapped: bool,
}

impl From<Score> for ScoreJson {
    fn from(s: Score) -> Self {
        Self {
            reward: s.reward,
            f1: s.f1,
            silhouette: s.silhouette,
            swapped: s.swapped,
        }
    }
}

impl From<ScoreJson> for Score {
    fn from(s: ScoreJson) -> Self {
        Self {
            reward: s.reward,
            f1: s.f1,
            silhouette: s.silhouette,
            swapped: s.swapped,
        }
    }
}

/// An iteration as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationJson {
    /// From 1.
    pub iteration: u32,
    /// Best action's score.
    pub best: ScoreJson,
    /// Mean reward of the iteration's actions.
    pub mean_reward: f32,
    /// Mean F1.
    pub mean_f1: Option<f32>,
    /// Mean silhouette.
    pub mean_silhouette: f32,
    /// Mean CEM sigma after the update.
    pub mean_sigma: f32,
    /// Failed actions.
    pub failed: u32,
    /// Faults counted in the iteration (absent in files written before fault handling).
    #[serde(default)]
    pub faults: FaultCounts,
}

impl From<&IterationRecord> for IterationJson {
    fn from(r: &IterationRecord) -> Self {
        Self {
            iteration: r.iteration,
            best: r.best.into(),
            mean_reward: r.mean_reward,
            mean_f1: r.mean_f1,
            mean_silhouette: r.mean_silhouette,
            mean_sigma: r.mean_sigma,
            failed: r.failed,
            faults: r.faults,
        }
    }
}

/// A learned action as stored: the action, its score, its centroids (2 to 4, 50 x 3 each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedJson {
    /// Displacements (m).
    pub action: Vec<[f32; 3]>,
    /// Contact lead (rad); null for a stiff action (absent in files written before it: stiff).
    #[serde(default)]
    pub lead: Option<f32>,
    /// Score when found.
    pub score: ScoreJson,
    /// Centroid series of cluster 0, 1, ...
    pub centroids: Vec<Vec<[f32; 3]>>,
    /// Iteration that found it.
    pub iteration: u32,
}

impl From<&SimLearned> for LearnedJson {
    fn from(l: &SimLearned) -> Self {
        Self {
            action: l.action.steps.to_vec(),
            lead: l.action.is_compliant().then_some(l.action.lead),
            score: l.score.into(),
            centroids: l.centroids().iter().map(|c| c.samples().to_vec()).collect(),
            iteration: l.iteration,
        }
    }
}

/// A stored learned action read back, checked against this build's capacities.
///
/// # Errors
/// [`LearnedError`]: what is wrong with it.
pub fn learned_from_json(j: &LearnedJson) -> Result<SimLearned, LearnedError> {
    let steps: [[f32; 3]; crate::WAYPOINTS] = j.action.clone().try_into().map_err(|v: Vec<[f32; 3]>| LearnedError::Waypoints {
        found: v.len(),
        needed: crate::WAYPOINTS,
    })?;
    let action: SimAction = Action {
        steps,
        lead: j.lead.unwrap_or(NO_LEAD),
    };
    action.validate()?;
    let clusters = j.centroids.len();
    if !(2..=crate::CLUSTERS).contains(&clusters) {
        return Err(LearnedError::Clusters {
            found: clusters,
            capacity: crate::CLUSTERS,
        });
    }
    let mut centroids = [Series::new(); crate::CLUSTERS];
    for (k, c) in j.centroids.iter().enumerate() {
        let too_long = LearnedError::CentroidLength {
            centroid: k,
            found: c.len(),
            capacity: crate::SAMPLES,
        };
        if c.len() > crate::SAMPLES {
            return Err(too_long);
        }
        for s in c {
            if !s.iter().all(|v| v.is_finite()) {
                return Err(LearnedError::NonFiniteCentroid { centroid: k });
            }
            centroids[k].push(*s).map_err(|_| too_long.clone())?;
        }
    }
    Ok(Learned {
        action,
        score: j.score.into(),
        clusters,
        centroids,
        iteration: j.iteration,
    })
}

/// Why a seed's learning ended, as stored: `"iterations"`, `"target_reached"`, or an object
/// for a seed that stopped early (`{"faults": {..}}`, `{"nothing_scored": {..}}`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopJson {
    /// It ran every iteration.
    Iterations,
    /// The best reward reached the target.
    TargetReached,
    /// It stopped on faults; what it learned before is kept.
    Faults {
        /// The kind of the last failure (`timeout`, `sensor_lost`, ...).
        kind: String,
        /// Failed trials in a row.
        consecutive: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
    /// No action could be scored.
    NothingScored {
        /// Failed actions.
        failed: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
}

impl From<&SeedStop> for StopJson {
    fn from(s: &SeedStop) -> Self {
        match s {
            SeedStop::Finished(StopReason::Iterations) => Self::Iterations,
            SeedStop::Finished(StopReason::TargetReached) => Self::TargetReached,
            SeedStop::Faults { kind, consecutive, last } => Self::Faults {
                kind: kind_name(*kind).into(),
                consecutive: *consecutive,
                last: last.clone(),
            },
            SeedStop::NothingScored { failed, last } => Self::NothingScored {
                failed: *failed,
                last: last.clone(),
            },
        }
    }
}

impl TryFrom<&StopJson> for SeedStop {
    /// The fault kind's name stored, when it names none.
    type Error = String;
    fn try_from(s: &StopJson) -> Result<Self, String> {
        Ok(match s {
            StopJson::Iterations => Self::Finished(StopReason::Iterations),
            StopJson::TargetReached => Self::Finished(StopReason::TargetReached),
            StopJson::Faults { kind, consecutive, last } => Self::Faults {
                kind: ErrorKind::ALL
                    .into_iter()
                    .find(|k| kind_name(*k) == kind)
                    .ok_or_else(|| kind.clone())?,
                consecutive: *consecutive,
                last: last.clone(),
            },
            StopJson::NothingScored { failed, last } => Self::NothingScored {
                failed: *failed,
                last: last.clone(),
            },
        })
    }
}

/// An error kind's name in files: the counter's name of [`FaultCounts::named`].
fn kind_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::SensorLost => "sensor_lost",
        ErrorKind::ActuatorFault => "actuator_fault",
        ErrorKind::Timeout => "timeout",
        ErrorKind::OutOfRange => "out_of_range",
        ErrorKind::NonFinite => "non_finite",
        ErrorKind::InvalidConfig => "invalid_config",
        _ => "other",
    }
}

/// One seed as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedJson {
    /// The seed.
    pub seed: u64,
    /// Every iteration.
    pub history: Vec<IterationJson>,
    /// Best action of the last iteration.
    pub final_best: Option<LearnedJson>,
    /// Best action of any iteration.
    pub best_ever: Option<LearnedJson>,
    /// Held-out score of `final_best` over its trials that did not fail (null when fewer
    /// than two did not, or when learning stopped early).
    pub heldout: Option<ScoreJson>,
    /// Held-out environments.
    pub heldout_environments: usize,
    /// Held-out trials scored: `heldout_environments` less the failed ones (absent in files
    /// written before it: all of them).
    #[serde(default)]
    pub heldout_scored: Option<usize>,
    /// The fraction of the held-out objects its clusters classify right (null without a
    /// held-out score; absent in files written before it).
    #[serde(default)]
    pub heldout_accuracy: Option<f64>,
    /// The number of kinds each held-out batch's series show without labels (the k of 2 to 4
    /// of the highest silhouette), one per scored batch (absent in files written before it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heldout_kinds: Vec<usize>,
    /// The same by the gap statistic (k of 2 to 4), one per scored batch (absent in files
    /// written before it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heldout_gap_kinds: Vec<usize>,
    /// Why learning stopped.
    pub stop: StopJson,
    /// Rollouts.
    pub rollouts: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Every fault counted in learning and the held-out evaluation (absent in files written
    /// before fault handling).
    #[serde(default)]
    pub faults: FaultCounts,
    /// Faults the harness injected: the ground truth to compare `faults` with.
    #[serde(default)]
    pub injected: Injected,
}

impl From<&IterationJson> for IterationRecord {
    fn from(j: &IterationJson) -> Self {
        Self {
            iteration: j.iteration,
            best: j.best.into(),
            mean_reward: j.mean_reward,
            mean_f1: j.mean_f1,
            mean_silhouette: j.mean_silhouette,
            mean_sigma: j.mean_sigma,
            failed: j.failed,
            faults: j.faults,
        }
    }
}

/// A stored seed read back as a result: its scores, history and actions (not the held-out
/// series, which `results.json` does not keep).
///
/// # Errors
/// What is wrong with the stored seed (its stop reason or a learned action).
pub fn seed_from_json(j: &SeedJson) -> Result<SeedResult, SeedJsonError> {
    let stop = SeedStop::try_from(&j.stop).map_err(|kind| SeedJsonError::FaultKind { seed: j.seed, kind })?;
    let learned = |l: &Option<LearnedJson>, field| {
        l.as_ref()
            .map(learned_from_json)
            .transpose()
            .map_err(|source| SeedJsonError::Learned {
                seed: j.seed,
                field,
                source,
            })
    };
    Ok(SeedResult {
        seed: j.seed,
        history: j.history.iter().map(IterationRecord::from).collect(),
        final_best: learned(&j.final_best, "final_best")?,
        best_ever: learned(&j.best_ever, "best_ever")?,
        stop,
        heldout: HeldOut {
            score: j.heldout.map(Score::from),
            scored: j.heldout_scored.unwrap_or(j.heldout_environments),
            count: j.heldout_environments,
            accuracy: j.heldout_accuracy,
            kinds: j.heldout_kinds.clone(),
            gap_kinds: j.heldout_gap_kinds.clone(),
            ..HeldOut::none()
        },
        rollouts: j.rollouts,
        seconds: j.seconds,
        faults: j.faults,
        injected: j.injected,
    })
}
