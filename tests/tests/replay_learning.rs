//! `replay --iteration I [--action J]` re-simulates any action the learner scored, in the
//! environments of its batch with that batch's noise, and gets the series the learner got
//! (checked here against the same seed's `run --record` trial log, an independent record);
//! the recording names the action and its reward, which for the iteration's best is the
//! history's best.
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::replay::trials::{self, TrialLog};
use causal_probe_sim::replay::{self, Pick, ReplayError};
use causal_probe_sim::runner;
use causal_probe_sim::scenario::{Factor, RunConfig};
use causal_probe_sim::world::ArmAsset;
use causal_probe_tests::scenario;
use serde_json::Value;
use std::sync::Arc;
use std::time::Instant;

const SEED: u64 = 7;
const ACTIONS: usize = 4;
const ENVIRONMENTS: usize = 8;

fn small() -> (RunConfig, Arc<ArmAsset>) {
    let mut s = scenario(Factor::Friction);
    s.learning.iterations = 3;
    s.learning.actions = ACTIONS;
    s.learning.first_actions = ACTIONS;
    s.learning.rescore = 0;
    s.learning.environments = ENVIRONMENTS;
    s.learning.heldout_environments = 16;
    let asset = runner::load_asset(&s).unwrap();
    (causal_probe_tests::config(&s), asset)
}

/// The seed learned through `run --record`'s recorder: its result and every trial logged.
fn recorded(config: &RunConfig, asset: &Arc<ArmAsset>) -> (runner::SeedResult, Vec<Value>) {
    let file = std::env::temp_dir().join(format!("cp-replay-learning-{}.mcap", std::process::id()));
    let log = TrialLog::create(&file).unwrap();
    let mut bench = SimBench::with_asset(config, Arc::clone(asset), SEED).unwrap();
    let result = runner::learn_seed(&mut trials::recorded(&mut bench, &log, SEED), config, SEED, |_| {}, Instant::now()).unwrap();
    log.finish().unwrap();
    let bytes = std::fs::read(&file).unwrap();
    std::fs::remove_file(&file).unwrap();
    let trials = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| serde_json::from_slice(&m.unwrap().data).unwrap())
        .collect();
    (result, trials)
}

/// The logged series of `environment` in batch `batch` (one batch per action, from 1).
fn logged(trials: &[Value], batch: usize, environment: usize) -> Vec<[f32; 3]> {
    let t = trials
        .iter()
        .find(|t| t["batch"] == batch && t["environment"] == environment)
        .unwrap_or_else(|| panic!("batch {batch} environment {environment} is not in the log"));
    serde_json::from_value(t["series"].clone()).unwrap()
}

#[test]
fn any_iterations_action_replays_with_the_series_the_learner_got() {
    let (config, asset) = small();
    let (run, trials) = recorded(&config, &asset);
    assert_eq!(run.history.len(), 3);

    // Iteration 2's best, in every environment of its batch.
    let best = replay::replay_learning(&config, &asset, SEED, 2, None, None).unwrap();
    let Pick::Learning {
        iteration: 2,
        action,
        reward,
        best: Some(score),
    } = best.recording.pick
    else {
        panic!("not iteration 2's best: {:?}", best.recording.pick);
    };
    assert_eq!(score, run.history[1].best, "the iteration's best score is the history's");
    assert_eq!(reward.to_bits(), run.history[1].best.reward.to_bits());
    assert_eq!(best.recording.trials.len(), ENVIRONMENTS, "every environment of the batch");
    // Batches: iteration 1's actions, then iteration 2's in the order drawn.
    let batch = ACTIONS + action + 1;
    for t in &best.recording.trials {
        assert_eq!(
            t.series.samples().to_vec(),
            logged(&trials, batch, t.index),
            "environment {}",
            t.index
        );
        assert_eq!(t.label, None);
        assert_eq!(t.frames.len(), best.recording.trials[0].frames.len());
    }
    assert_eq!(best.result.heldout.score, run.heldout.score, "learning again gives the run");

    // Another action of the same iteration, in two of its environments.
    let other = (action + 1) % ACTIONS;
    let some = replay::replay_learning(&config, &asset, SEED, 2, Some(other), Some(&[1, 6])).unwrap();
    let Pick::Learning {
        action: a,
        reward: r,
        best: b,
        ..
    } = some.recording.pick
    else {
        panic!("not a learning pick");
    };
    assert_eq!((a, b), (other, None));
    assert!(r <= reward, "the best has the highest reward");
    assert_ne!(some.recording.action, best.recording.action);
    let indices: Vec<usize> = some.recording.trials.iter().map(|t| t.index).collect();
    assert_eq!(indices, [1, 6]);
    for t in &some.recording.trials {
        assert_eq!(t.series.samples().to_vec(), logged(&trials, ACTIONS + other + 1, t.index));
    }
}

#[test]
fn an_iteration_action_or_environment_the_seed_did_not_run_is_refused() {
    let (config, asset) = small();
    let e = replay::replay_learning(&config, &asset, SEED, 4, None, None).unwrap_err();
    assert!(matches!(e, ReplayError::NoSuchIteration { iteration: 4, ran: 3 }), "{e}");
    let e = replay::replay_learning(&config, &asset, SEED, 1, Some(ACTIONS), None).unwrap_err();
    assert!(
        matches!(
            e,
            ReplayError::NoSuchAction {
                iteration: 1,
                action: ACTIONS,
                count: ACTIONS
            }
        ),
        "{e}"
    );
    let e = replay::replay_learning(&config, &asset, SEED, 3, Some(0), Some(&[ENVIRONMENTS])).unwrap_err();
    assert!(
        matches!(
            e,
            ReplayError::NoSuchEnvironment {
                index: ENVIRONMENTS,
                count: ENVIRONMENTS
            }
        ),
        "{e}"
    );
}
