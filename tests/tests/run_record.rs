//! `run --record` (and `flight --record`) write every trial the learner asked for, its
//! held-out trials too, with the series it read, to an MCAP file; and recording changes no
//! result (a run without it runs the bare bench).
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::replay::trials::{self, TrialLog};
use causal_probe_sim::runner;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;
use serde_json::Value;
use std::sync::Arc;
use std::time::Instant;

#[test]
fn a_recorded_run_has_every_trial_and_the_results_of_a_run_without() {
    let mut s = scenario(Factor::Friction);
    causal_probe_tests::small(&mut s, 2, 4, 8, 16);
    let config = causal_probe_tests::config(&s);
    let asset = runner::load_asset(&s).unwrap();
    let plain = runner::run_seed(&config, &asset, 7, |_| {}).unwrap();

    let file = std::env::temp_dir().join(format!("cp-run-record-{}.mcap", std::process::id()));
    let log = TrialLog::create(&file).unwrap();
    let mut bench = SimBench::with_asset(&config, Arc::clone(&asset), 7).unwrap();
    let recorded = runner::learn_seed(&mut trials::recorded(&mut bench, &log, 7), &config, 7, |_| {}, Instant::now()).unwrap();
    log.finish().unwrap();
    assert_eq!(recorded.history, plain.history);
    assert_eq!(recorded.final_best, plain.final_best);
    assert_eq!(recorded.heldout.score, plain.heldout.score);

    let bytes = std::fs::read(&file).unwrap();
    let trials: Vec<Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| serde_json::from_slice(&m.unwrap().data).unwrap())
        .collect();
    assert_eq!(trials.len() as u64, plain.rollouts, "one message per trial run");
    let batches: Vec<u64> = trials.iter().map(|t| t["batch"].as_u64().unwrap()).collect();
    assert!(batches.windows(2).all(|w| w[0] <= w[1]), "in batch order");
    assert!(trials.iter().all(|t| t["seed"] == 7 && t["status"] == "ok"));
    // The last batch is the held-out one: its series are the held-out series, in order.
    let heldout = &trials[trials.len() - 16..];
    for (t, (sr, env)) in heldout.iter().zip(plain.heldout.series.iter().zip(&plain.heldout.environments)) {
        let read: Vec<[f32; 3]> = serde_json::from_value(t["series"].clone()).unwrap();
        assert_eq!(read, sr.samples().to_vec());
        assert_eq!(t["class"].as_u64(), Some(u64::from(env.class)));
        assert_eq!(t["factor"].as_f64(), Some(env.factor));
    }
    std::fs::remove_file(&file).unwrap();
}
