//! Replay: a seed's action re-simulated, deterministically, with every control tick recorded
//! (each collider's pose, the joints, the commands and torques, the end-effector target, the
//! arm-cube contacts, the sensor's readings), and written as an MCAP file of Foxglove's
//! well-known schemas (`mcap.rs`). The action is the final one in chosen held-out environments,
//! or any iteration's action in the environments the learner scored it on (`learning.rs`).
//!
//! The seed is learned again from its scenario (the same seed gives the same bits), so the
//! environments and the sensor noise of each trial are the run's own; every recorded trial's
//! series is checked against the one the run got, bit for bit.
//!
//! Beside it: `storyboard` (the same trials as a PNG of side and top views) and `trials` (the
//! learning run's flight recorder, `run --record`).

mod learning;
pub(crate) mod mcap;
mod recorder;
pub mod storyboard;
pub mod trials;

pub use learning::replay_learning;
pub use mcap::{McapError, TOPICS, lead_text, run_facts, write_mcap};
pub use recorder::{Recorder, record};

use crate::bench::{Environment, SimBench};
use crate::report;
use crate::runner::{RunError, SeedResult, learn_seed, load_asset};
use crate::scenario::{RunConfig, case_file};
use crate::world::{ArmAsset, Part, SimError};
use crate::{HELDOUT_BATCH, SimAction, SimSeries};
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::JointState;
use causal_probe_core::score::Score;
use causal_probe_core::trial::TrialError;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Why a replay could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Learning the seed again failed.
    #[error("learning seed {seed} again: {source}")]
    Learn {
        /// The seed.
        seed: u64,
        /// Why.
        #[source]
        source: RunError,
    },
    /// The seed has no held-out evaluation to replay (it stopped early, or scored nothing).
    #[error("seed {seed} has no held-out evaluation to replay: {why}")]
    NoHeldOut {
        /// The seed.
        seed: u64,
        /// Why learning ended.
        why: String,
    },
    /// The scenario injects faults: the replay would not see the run's trials.
    #[error("the scenario injects faults ([faults] or --fault): a replay simulates without them, so it would not show the run's trials")]
    Faults,
    /// An environment index outside the action's environments.
    #[error("environment {index} does not exist: the action ran in {count} (0..{count})")]
    NoSuchEnvironment {
        /// The index asked for.
        index: usize,
        /// Environments the action ran in.
        count: usize,
    },
    /// The seed's learning ended before the iteration asked for.
    #[error("iteration {iteration} does not exist: the seed ran {ran} (1..={ran})")]
    NoSuchIteration {
        /// The iteration asked for.
        iteration: u32,
        /// Iterations the seed ran.
        ran: usize,
    },
    /// An action index beyond the iteration's actions.
    #[error("iteration {iteration} has no action {action}: it ran {count} (0..{count})")]
    NoSuchAction {
        /// The iteration.
        iteration: u32,
        /// The index asked for.
        action: usize,
        /// Actions of the iteration.
        count: usize,
    },
    /// The iteration scored no action, so it has no best to replay.
    #[error("iteration {iteration} scored no action (every one failed): name one with --action")]
    NothingScored {
        /// The iteration.
        iteration: u32,
    },
    /// The learner holds an action no batch of its iteration ran (a fault of this program).
    #[error("action {action} of iteration {iteration} was not run in any batch of it")]
    NotScored {
        /// The iteration.
        iteration: u32,
        /// The action.
        action: usize,
    },
    /// The chosen environment's trial failed in the run: there is no series to match.
    #[error("environment {index}: its trial failed in the run, so a replay cannot be checked against it")]
    FailedTrial {
        /// Which environment.
        index: usize,
    },
    /// Some held-out trials failed, so the held-out environments cannot be matched to their
    /// trials one for one.
    #[error("{failed} of the seed's {count} held-out trials failed: replay needs every one")]
    FailedTrials {
        /// Failed trials.
        failed: usize,
        /// Held-out environments.
        count: usize,
    },
    /// A replayed trial failed.
    #[error("environment {index}: the replayed trial failed: {error}")]
    Trial {
        /// Which environment.
        index: usize,
        /// Why.
        error: TrialError<SimError>,
    },
    /// The results file cannot be read, or its scenario is unusable.
    #[error("{file}: {why}")]
    Results {
        /// The file.
        file: String,
        /// What is wrong.
        why: String,
    },
    /// Learned again, the seed scores differently from the file: another build or scenario.
    #[error(
        "seed {seed} learned again scores held-out R {now} where the file has {stored}: the file was made by another build, so this replay would not show its trials"
    )]
    NotTheRun {
        /// The seed.
        seed: u64,
        /// The file's held-out R.
        stored: f32,
        /// The replay's.
        now: f32,
    },
    /// A replayed trial's series differs from the run's: the replay is not the run.
    #[error("environment {index}: the replayed series differs from the run's at sample {sample}")]
    Diverged {
        /// Which environment.
        index: usize,
        /// The first sample that differs.
        sample: usize,
    },
}

/// The world at one control tick.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Ticks since the trial started (0: the start pose, before the first step).
    pub tick: u32,
    /// Every collider, posed.
    pub parts: Vec<Part>,
    /// Joint angles and rates read back.
    pub joints: JointState,
    /// Joint angles commanded (rad).
    pub command: JointAngles,
    /// Servo torques applied at this tick (N m).
    pub torque: [f32; 3],
    /// Where the command puts the end effector (forward kinematics of `command`, m).
    pub target: [f32; 3],
    /// The end-effector centre, from the physics (m).
    pub effector: [f32; 3],
    /// Where the arm touches the cube (m).
    pub contacts: Vec<[f32; 3]>,
}

/// One replayed trial.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The environment's index among the action's (the seed's held-out set, or the batch the
    /// learner scored the action on).
    pub index: usize,
    /// The environment.
    pub environment: Environment,
    /// The cluster the run's held-out scoring put it in (read as a class: 1 is class 1); none
    /// for a learning trial (the learner keeps no labels of its batches).
    pub label: Option<u8>,
    /// Every tick, from the start pose on.
    pub frames: Vec<Frame>,
    /// The series the learner read (rounded, noisy), equal to the run's.
    pub series: SimSeries,
}

/// A seed learned again and some of its held-out trials replayed.
#[derive(Debug)]
pub struct Replayed {
    /// The seed's result (the same as the run's).
    pub result: SeedResult,
    /// The trials of its final action.
    pub recording: Recording,
}

/// Which of a seed's actions a recording is of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pick {
    /// The final action (the last iteration's best), in held-out environments.
    Final,
    /// An action the learner scored, in the environments of its batch.
    Learning {
        /// The iteration, from 1.
        iteration: u32,
        /// The action's place in the iteration, from 0 (the order the CEM drew them).
        action: usize,
        /// Its reward at the end of the iteration (the mean of both scores if re-scored).
        reward: f32,
        /// Its score, when it is the iteration's best.
        best: Option<Score>,
    },
}

/// Recorded trials of one action, with the timing of its trials.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The action.
    pub action: SimAction,
    /// Which action of the seed it is.
    pub pick: Pick,
    /// The trials.
    pub trials: Vec<Trial>,
    /// Control period (s).
    pub dt: f32,
    /// Ticks between two sensor samples.
    pub sample_every: u32,
    /// Ticks of one segment of the action (one displacement vector).
    pub segment_ticks: u32,
    /// Segments of the action.
    pub segments: usize,
}

/// Learns `seed` of `config` again and replays its final action in the held-out environments
/// `indices` (indices into the seed's held-out set; class 0 first in each batch of
/// [`HELDOUT_BATCH`]), checking each series against the run's.
///
/// # Errors
/// [`ReplayError`]: the seed cannot be learned again or has no held-out evaluation, the
/// scenario injects faults, an index is out of range, or a replayed trial fails or differs.
pub fn replay_heldout(config: &RunConfig, asset: &Arc<ArmAsset>, seed: u64, indices: &[usize]) -> Result<Replayed, ReplayError> {
    if config.scenario().faults.enabled() {
        return Err(ReplayError::Faults);
    }
    let learn = |source| ReplayError::Learn { seed, source };
    let mut bench = SimBench::with_asset(config, Arc::clone(asset), seed).map_err(|e| learn(RunError::Sim(e)))?;
    let result = learn_seed(&mut bench, config, seed, |_| {}, Instant::now()).map_err(learn)?;
    let h = &result.heldout;
    let action = match (&result.final_best, h.score) {
        (Some(b), Some(_)) => b.action,
        _ => {
            return Err(ReplayError::NoHeldOut {
                seed,
                why: result.stop.to_string(),
            });
        }
    };
    if h.scored != h.count {
        return Err(ReplayError::FailedTrials {
            failed: h.count - h.scored,
            count: h.count,
        });
    }
    // The held-out batches were the bench's last ones, one rollout number each.
    let batches = h.count.div_ceil(HELDOUT_BATCH) as u64;
    let first_run = bench.batches() + 1 - batches;
    let mut trials = Vec::with_capacity(indices.len());
    for &index in indices {
        let environment = *h
            .environments
            .get(index)
            .ok_or(ReplayError::NoSuchEnvironment { index, count: h.count })?;
        let run = first_run + (index / HELDOUT_BATCH) as u64;
        let (frames, series) = record(&bench, &environment, &action, run).map_err(|error| ReplayError::Trial { index, error })?;
        if let Some(sample) = first_difference(series.samples(), h.series[index].samples()) {
            return Err(ReplayError::Diverged { index, sample });
        }
        trials.push(Trial {
            index,
            environment,
            label: h.labels.get(index).copied(),
            frames,
            series,
        });
    }
    Ok(Replayed {
        result,
        recording: Recording::new(&bench, action, trials, Pick::Final),
    })
}

impl Recording {
    /// Trials of `action` (which one: `pick`) recorded on `bench`, with its plan's timing.
    pub fn new(bench: &SimBench, action: SimAction, trials: Vec<Trial>, pick: Pick) -> Self {
        let plan = bench.plan();
        Self {
            action,
            pick,
            trials,
            dt: plan.dt,
            sample_every: plan.sample_every,
            segment_ticks: plan.segment_ticks,
            segments: action.steps.len(),
        }
    }
}

/// The run a replay starts from: the scenario of a `results.json` and one of its seeds.
#[derive(Debug)]
pub struct Source {
    /// The run's configuration.
    pub config: RunConfig,
    /// The seed.
    pub seed: u64,
    /// The held-out R the file holds for it, if it has one.
    pub stored: Option<f32>,
}

/// Reads `path` (a `results.json`, or the run folder holding one) and picks `seed` (default:
/// the file's first seed).
///
/// # Errors
/// [`ReplayError::Results`]: unreadable file, unusable scenario, no such seed.
pub fn source(path: &Path, seed: Option<u64>) -> Result<Source, ReplayError> {
    let file = if path.is_dir() {
        path.join("results.json")
    } else {
        path.to_path_buf()
    };
    let bad = |why: String| ReplayError::Results {
        file: file.display().to_string(),
        why,
    };
    let results = report::read_results(&file).map_err(|e| bad(e.to_string()))?;
    let mut s = results.scenario.clone();
    if s.source.is_none() {
        s.source = Some(case_file(s.case.factor));
    }
    let config = s.resolve().map_err(|e| bad(format!("scenario inside: {e}")))?;
    let run = match seed {
        Some(k) => results
            .runs
            .iter()
            .find(|r| r.seed == k)
            .ok_or_else(|| bad(format!("no run with seed {k}")))?,
        None => results.runs.first().ok_or_else(|| bad("no runs".into()))?,
    };
    Ok(Source {
        config,
        seed: run.seed,
        stored: run.heldout.map(|h| h.reward),
    })
}

/// Which action to replay, and where.
#[derive(Clone, Debug, PartialEq)]
pub enum Choice {
    /// The final action in these held-out environments.
    Final(Vec<usize>),
    /// Action `action` of `iteration` (default: its best) in these environments of its batch
    /// (default: all).
    Learning {
        /// The iteration, from 1.
        iteration: u32,
        /// The action's place in it, from 0.
        action: Option<usize>,
        /// Environments of its batch.
        envs: Option<Vec<usize>>,
    },
}

/// The replay of `choice` from a [`Source`], checked against the held-out R its file holds.
///
/// # Errors
/// [`ReplayError`], and [`ReplayError::NotTheRun`] when the seed learned again scores otherwise.
pub fn replay_source(src: &Source, choice: &Choice) -> Result<Replayed, ReplayError> {
    let asset = load_asset(src.config.scenario()).map_err(|source| ReplayError::Learn { seed: src.seed, source })?;
    let replayed = match choice {
        Choice::Final(indices) => replay_heldout(&src.config, &asset, src.seed, indices)?,
        Choice::Learning { iteration, action, envs } => {
            replay_learning(&src.config, &asset, src.seed, *iteration, *action, envs.as_deref())?
        }
    };
    let now = replayed.result.heldout.score.map(|s| s.reward);
    if let (Some(stored), Some(now)) = (src.stored, now)
        && stored.to_bits() != now.to_bits()
    {
        return Err(ReplayError::NotTheRun {
            seed: src.seed,
            stored,
            now,
        });
    }
    Ok(replayed)
}

/// The first sample where two series differ in any bit (or in length).
fn first_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> Option<usize> {
    let bits = |s: &[f32; 3]| s.map(f32::to_bits);
    a.iter()
        .zip(b)
        .position(|(x, y)| bits(x) != bits(y))
        .or((a.len() != b.len()).then_some(a.len().min(b.len())))
}

/// The first `per_class` environments of each class in the first batch of `count`
/// environments (each batch's first half is class 0, held-out or learning).
pub fn first_of_each_class(count: usize, per_class: usize) -> Vec<usize> {
    let batch = count.min(HELDOUT_BATCH);
    let half = batch / 2;
    let k = per_class.min(half);
    (0..k).chain(half..half + k).collect()
}
