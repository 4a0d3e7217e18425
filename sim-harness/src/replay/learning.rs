//! Replay of a learning trial: any iteration's action, in the environments the learner scored it
//! on, with the noise of its own batch. The seed is learned again on a bench that keeps the
//! chosen iteration's batches (their environments, rollout numbers and series),
//! and the learner is read at the end of that iteration for its actions, rewards and best.
//! The bench is an [`Observed`] one, as the flight recorder's.

use super::trials::{Observed, Seen};
use super::{Pick, Recording, ReplayError, Replayed, Trial, first_difference, record};
use crate::bench::{Environment, SimBench};
use crate::runner::{RunError, learn_seed_watched};
use crate::scenario::RunConfig;
use crate::world::ArmAsset;
use crate::{SimAction, SimLearned, SimLearner};
use causal_probe_core::batch::TrialStatus;
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

/// One batch of the chosen iteration as the learner got it.
struct Batch {
    /// Its rollout number (the noise of its trials).
    run: u64,
    /// The action's displacement vectors.
    steps: Vec<[f32; 3]>,
    /// The action's contact lead.
    lead: f32,
    environments: Vec<Environment>,
    /// Each trial's samples, empty for a trial that failed.
    samples: Vec<Vec<[f32; 3]>>,
}

/// The learner at the end of the chosen iteration.
struct Chosen {
    actions: Vec<SimAction>,
    rewards: Vec<f32>,
    best: Option<SimLearned>,
}

/// What learning the seed again keeps of iteration `wanted`.
struct Capture {
    wanted: u32,
    /// The iteration in progress, from 1.
    iteration: u32,
    batches: Vec<Batch>,
    chosen: Option<Chosen>,
}

/// Whether displacements `steps` with contact `lead` are action `b`, bit for bit.
fn same_action(steps: &[[f32; 3]], lead: f32, b: &SimAction) -> bool {
    first_difference(steps, b.steps.as_slice()).is_none() && lead.to_bits() == b.lead.to_bits()
}

/// Learns `seed` of `config` again and replays action `action` of iteration `iteration`
/// (default: that iteration's best) in its environments `indices` (default: all), each with
/// the noise of its batch, checking each series against the one the learner got.
///
/// # Errors
/// [`ReplayError`]: the seed cannot be learned again, the scenario injects faults, no such
/// iteration, action or environment, or a replayed trial fails or differs.
pub fn replay_learning(
    config: &RunConfig,
    asset: &Arc<ArmAsset>,
    seed: u64,
    iteration: u32,
    action: Option<usize>,
    indices: Option<&[usize]>,
) -> Result<Replayed, ReplayError> {
    if config.scenario().faults.enabled() {
        return Err(ReplayError::Faults);
    }
    let learn = |source| ReplayError::Learn { seed, source };
    let mut bench = SimBench::with_asset(config, Arc::clone(asset), seed).map_err(|e| learn(RunError::Sim(e)))?;
    let capture = RefCell::new(Capture {
        wanted: iteration,
        iteration: 1,
        batches: Vec::new(),
        chosen: None,
    });
    let watch = |l: &SimLearner| {
        let mut c = capture.borrow_mut();
        let done = u32::try_from(l.history().len()).unwrap_or(u32::MAX);
        if done == c.wanted && c.chosen.is_none() {
            let (actions, rewards) = l.last_iteration();
            c.chosen = Some(Chosen {
                actions: actions.to_vec(),
                rewards: rewards.to_vec(),
                best: l.last_best().copied(),
            });
        }
        c.iteration = done.saturating_add(1);
    };
    let keep = |seen: &Seen<'_>| {
        let mut c = capture.borrow_mut();
        if c.iteration != c.wanted {
            return;
        }
        let samples = seen
            .series
            .iter()
            .zip(seen.outcomes)
            .map(|(s, o)| if o.status == TrialStatus::Ok { s.to_vec() } else { Vec::new() })
            .collect();
        c.batches.push(Batch {
            run: seen.batch,
            steps: seen.steps.to_vec(),
            lead: seen.lead,
            environments: seen.environments.to_vec(),
            samples,
        });
    };
    let mut observed = Observed::new(&mut bench, keep);
    let result = learn_seed_watched(&mut observed, config, seed, watch, Instant::now()).map_err(learn)?;
    let c = capture.borrow();
    let ran = result.history.len();
    let chosen = c.chosen.as_ref().ok_or(ReplayError::NoSuchIteration { iteration, ran })?;
    let index = match action {
        Some(j) => j,
        None => best_index(chosen).ok_or(ReplayError::NothingScored { iteration })?,
    };
    let (Some(&act), Some(&reward)) = (chosen.actions.get(index), chosen.rewards.get(index)) else {
        return Err(ReplayError::NoSuchAction {
            iteration,
            action: index,
            count: chosen.actions.len(),
        });
    };
    // The iteration's first batch of an action is its scoring (a re-scoring comes later).
    let batch = c
        .batches
        .iter()
        .find(|b| same_action(&b.steps, b.lead, &act))
        .ok_or(ReplayError::NotScored { iteration, action: index })?;
    let all: Vec<usize> = (0..batch.environments.len()).collect();
    let trials = replay_batch(&bench, batch, &act, indices.unwrap_or(&all))?;
    let best = chosen
        .best
        .as_ref()
        .filter(|b| same_action(b.action.steps.as_slice(), b.action.lead, &act));
    let pick = Pick::Learning {
        iteration,
        action: index,
        reward,
        best: best.map(|b| b.score),
    };
    Ok(Replayed {
        result,
        recording: Recording::new(&bench, act, trials, pick),
    })
}

/// The index of the iteration's best action (the first with its bits, should two be equal).
fn best_index(chosen: &Chosen) -> Option<usize> {
    let best = chosen.best.as_ref()?;
    chosen
        .actions
        .iter()
        .position(|a| same_action(a.steps.as_slice(), a.lead, &best.action))
}

/// Replays environments `indices` of `batch`, checking each series against the batch's.
fn replay_batch(bench: &SimBench, batch: &Batch, action: &SimAction, indices: &[usize]) -> Result<Vec<Trial>, ReplayError> {
    let count = batch.environments.len();
    let mut trials = Vec::with_capacity(indices.len());
    for &index in indices {
        let (Some(&environment), Some(stored)) = (batch.environments.get(index), batch.samples.get(index)) else {
            return Err(ReplayError::NoSuchEnvironment { index, count });
        };
        if stored.is_empty() {
            return Err(ReplayError::FailedTrial { index });
        }
        let (frames, series) = record(bench, &environment, action, batch.run).map_err(|error| ReplayError::Trial { index, error })?;
        if let Some(sample) = first_difference(series.samples(), stored) {
            return Err(ReplayError::Diverged { index, sample });
        }
        trials.push(Trial {
            index,
            environment,
            label: None,
            frames,
            series,
        });
    }
    Ok(trials)
}
