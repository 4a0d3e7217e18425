//! Running a scenario's seeds with progress and a checkpoint after each.

use crate::checkpoint;
use crate::runner::{self, RunError, SeedResult};
use crate::scenario::RunConfig;
use causal_probe_core::learner::IterationRecord;
use std::path::Path;

/// Where a run of seeds reports its progress, in rollouts: a bar, log lines, or nothing.
pub trait Progress {
    /// A run labelled `label` of `total` rollouts begins.
    fn start(&self, label: &str, total: u64);
    /// `n` more rollouts ran.
    fn advance(&self, n: u64);
    /// The run ended.
    fn finish(&self);
    /// A line for the user (a row's summary, where a shard's seeds went).
    fn note(&self, line: &str);
}

/// No progress reports.
pub struct Quiet;

impl Progress for Quiet {
    fn start(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64) {}
    fn finish(&self) {}
    fn note(&self, _: &str) {}
}

/// Runs seeds `0..seeds`, reusing the results in `earlier` for the seeds it holds; with a
/// `checkpoint` folder, rewrites its results.json after every new seed.
pub fn run_seeds_after(
    s: &RunConfig,
    seeds: u64,
    label: &str,
    progress: &dyn Progress,
    earlier: Vec<SeedResult>,
    checkpoint: Option<&Path>,
) -> Result<Vec<SeedResult>, String> {
    let all: Vec<u64> = (0..seeds).collect();
    run_seed_list(s, &all, label, progress, earlier, |done, _| match checkpoint {
        Some(dir) => checkpoint::write(dir, s, done),
        None => Ok(()),
    })
}

/// Runs the seeds of `wanted` (ascending), reusing the results in `earlier` for the seeds it
/// holds; after every new seed calls `after_seed` with the results so far and the new one.
/// A seed's results depend only on its number (the learner's RNG is seeded with it).
pub fn run_seed_list(
    s: &RunConfig,
    wanted: &[u64],
    label: &str,
    progress: &dyn Progress,
    earlier: Vec<SeedResult>,
    after_seed: impl FnMut(&[SeedResult], &SeedResult) -> Result<(), String>,
) -> Result<Vec<SeedResult>, String> {
    let asset = runner::load_asset(s).map_err(|e| e.to_string())?;
    run_seed_list_with(s, wanted, label, progress, earlier, after_seed, |seed, on_iteration| {
        runner::run_seed(s, &asset, seed, on_iteration)
    })
}

/// Runs seeds `0..seeds` with `run_one` (a plant over a HIL link), reusing `earlier` and
/// rewriting `checkpoint`'s results.json after every new seed, as [`run_seeds_after`].
pub fn run_seeds_with(
    s: &RunConfig,
    seeds: u64,
    label: &str,
    progress: &dyn Progress,
    earlier: Vec<SeedResult>,
    checkpoint: &Path,
    run_one: impl FnMut(u64, &mut dyn FnMut(&IterationRecord)) -> Result<SeedResult, RunError>,
) -> Result<Vec<SeedResult>, String> {
    let all: Vec<u64> = (0..seeds).collect();
    let after = |done: &[SeedResult], _: &SeedResult| checkpoint::write(checkpoint, s, done);
    run_seed_list_with(s, &all, label, progress, earlier, after, run_one)
}

/// [`run_seed_list`] with `run_one` running a seed (the bench in this process, or a plant
/// over a link).
fn run_seed_list_with(
    s: &RunConfig,
    wanted: &[u64],
    label: &str,
    progress: &dyn Progress,
    mut earlier: Vec<SeedResult>,
    mut after_seed: impl FnMut(&[SeedResult], &SeedResult) -> Result<(), String>,
    mut run_one: impl FnMut(u64, &mut dyn FnMut(&IterationRecord)) -> Result<SeedResult, RunError>,
) -> Result<Vec<SeedResult>, String> {
    let l = &s.learning;
    let o = s.learner();
    let missing = wanted.iter().filter(|k| !earlier.iter().any(|r| r.seed == **k)).count() as u64;
    progress.start(label, rollouts_per_seed(s) * missing);
    let mut results = Vec::new();
    for &seed in wanted {
        if let Some(i) = earlier.iter().position(|r| r.seed == seed) {
            results.push(earlier.swap_remove(i));
            continue;
        }
        let mut on_iteration = |r: &IterationRecord| progress.advance((o.evaluations_in(r.iteration as usize) * l.environments) as u64);
        let r = run_one(seed, &mut on_iteration).map_err(|e| format!("seed {seed}: {e}"))?;
        progress.advance(l.heldout_environments as u64);
        results.push(r);
        if let Some(new) = results.last() {
            after_seed(&results, new)?;
        }
    }
    progress.finish();
    Ok(results)
}

/// Rollouts of one seed of `s` (learning and held-out).
pub fn rollouts_per_seed(s: &RunConfig) -> u64 {
    let (l, o) = (&s.learning, s.learner());
    ((1..=l.iterations).map(|i| o.evaluations_in(i)).sum::<usize>() * l.environments + l.heldout_environments) as u64
}
