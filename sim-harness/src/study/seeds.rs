//! Running a scenario's seeds with progress and a checkpoint after each.

use super::best_plot::BestPlot;
use crate::bench::SimBench;
use crate::checkpoint;
use crate::replay::trials::{self, TrialLog};
use crate::runner::{self, RunError, SeedResult};
use crate::scenario::RunConfig;
use causal_probe_core::learner::IterationRecord;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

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

/// Where a run of seeds starts: the seeds an earlier run already finished and the figure data
/// of the best of them.
#[derive(Debug, Default)]
pub struct Start {
    /// Finished seeds, reused as they are.
    pub earlier: Vec<SeedResult>,
    /// The clustered-series figure's data of the best of them (`heldout_plot.json`).
    pub plot: Option<BestPlot>,
}

/// Why a run of seeds could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum SeedsError {
    /// The folder holds an earlier run's results and `--resume` was not given.
    #[error("{}: holds the results of an earlier run: `--resume` continues it; to start again, remove the file or give another --out", .0.display())]
    Existing(std::path::PathBuf),
    /// The earlier results.json is refused for a resume.
    #[error("{0}: cannot resume (remove it or run without --resume)")]
    Resume(#[from] checkpoint::StoredError),
    /// The earlier figure data (heldout_plot.json) is refused for a resume.
    #[error("{0}: cannot resume (remove it or run without --resume)")]
    Plot(crate::output::ReadError),
    /// A seed failed (its learner or its bench).
    #[error("seed {seed}: {source}")]
    Seed {
        /// The seed.
        seed: u64,
        /// Why.
        source: RunError,
    },
    /// The arm asset cannot be loaded.
    #[error("{0}")]
    Asset(RunError),
    /// Writing results.json or the figure data, or removing the earlier figure data, failed.
    #[error(transparent)]
    Write(#[from] crate::output::OutputError),
}

impl Start {
    /// With `resume`, what `dir` holds of an earlier run of scenario `s` (its seeds below
    /// `seeds` that finished, and the figure data if it shows one of them); without, nothing:
    /// a `dir` that holds an earlier run's results is refused (they are never replaced
    /// silently), and an earlier figure data is removed.
    ///
    /// # Errors
    /// [`SeedsError::Existing`] for results in `dir` without `resume`; [`SeedsError::Resume`]
    /// for a refused results.json, [`SeedsError::Plot`] for a refused heldout_plot.json,
    /// [`SeedsError::Write`] for a failed removal.
    pub fn in_dir(dir: &Path, s: &RunConfig, seeds: u64, resume: bool) -> Result<Self, SeedsError> {
        if !resume {
            let file = dir.join("results.json");
            if file.exists() {
                return Err(SeedsError::Existing(file));
            }
            BestPlot::remove(dir)?;
            return Ok(Self::default());
        }
        let earlier = checkpoint::earlier_seeds(&dir.join("results.json"), s.scenario(), seeds)?;
        let plot = BestPlot::read(dir)
            .map_err(SeedsError::Plot)?
            .filter(|p| earlier.iter().any(|r| r.seed == p.seed));
        Ok(Self { earlier, plot })
    }
}

/// What a run of seeds gives: every seed's result, ascending, and the best one's figure data.
pub type Ran = (Vec<SeedResult>, Option<BestPlot>);

/// Runs the seeds of `wanted` (ascending) in this process into folder `dir`, as [`run_seeds`],
/// every trial also going to `record` when given.
///
/// # Errors
/// [`SeedsError::Asset`] for an unusable asset, else as [`run_seeds`].
pub fn run_seeds_here(
    s: &RunConfig,
    wanted: &[u64],
    label: &str,
    progress: &dyn Progress,
    start: Start,
    dir: &Path,
    record: Option<&TrialLog>,
) -> Result<Ran, SeedsError> {
    let asset = runner::load_asset(s.scenario()).map_err(SeedsError::Asset)?;
    run_seeds(s, wanted, label, progress, start, dir, |seed, on_iteration| {
        let Some(log) = record else {
            return runner::run_seed(s, &asset, seed, on_iteration);
        };
        let started = Instant::now();
        let mut bench = SimBench::with_asset(s, Arc::clone(&asset), seed).map_err(RunError::Sim)?;
        runner::learn_seed(&mut trials::recorded(&mut bench, log, seed), s, seed, on_iteration, started)
    })
}

/// Runs the seeds of `wanted` (ascending) with `run_one` (the bench in this process, or a
/// plant over a link) into folder `dir`, reusing the seeds `start` holds. After every new seed
/// it writes the best seed's figure data (`heldout_plot.json`, first: a kill between the two
/// writes runs the seed again, which draws the same) and results.json, so a resumed run ends
/// with the files of an uninterrupted one. A seed's results depend only on its number (the
/// learner's RNG is seeded with it).
///
/// # Errors
/// [`SeedsError::Seed`] for a failed seed, [`SeedsError::Plot`] or [`SeedsError::Write`] for a
/// failed write.
pub fn run_seeds(
    s: &RunConfig,
    wanted: &[u64],
    label: &str,
    progress: &dyn Progress,
    start: Start,
    dir: &Path,
    mut run_one: impl FnMut(u64, &mut dyn FnMut(&IterationRecord)) -> Result<SeedResult, RunError>,
) -> Result<Ran, SeedsError> {
    let (l, o) = (&s.scenario().learning, s.learner());
    let Start { earlier, mut plot } = start;
    // The kept seeds, and each new one in its place: results.json holds every seed so far.
    let mut results: Vec<SeedResult> = earlier.into_iter().filter(|r| wanted.contains(&r.seed)).collect();
    results.sort_by_key(|r| r.seed);
    let missing = wanted.iter().filter(|k| !results.iter().any(|r| r.seed == **k)).count() as u64;
    progress.start(label, rollouts_per_seed(s) * missing);
    for &seed in wanted {
        if results.iter().any(|r| r.seed == seed) {
            continue;
        }
        let mut on_iteration = |r: &IterationRecord| progress.advance((o.evaluations_in(r.iteration as usize) * l.environments) as u64);
        let new = run_one(seed, &mut on_iteration).map_err(|source| SeedsError::Seed { seed, source })?;
        progress.advance(l.heldout_environments as u64);
        if new.heldout.score.is_some() && !new.heldout.series.is_empty() {
            let candidate = BestPlot::of(&new);
            if plot.as_ref().is_none_or(|p| candidate.beats(p)) {
                candidate.write(dir)?;
                plot = Some(candidate);
            }
        }
        results.push(new);
        results.sort_by_key(|r| r.seed);
        checkpoint::write(dir, s.scenario(), &results)?;
    }
    if missing == 0 {
        // Every seed came from the file: these, exactly.
        checkpoint::write(dir, s.scenario(), &results)?;
    }
    progress.finish();
    Ok((results, plot))
}

/// Rollouts of one seed of `s` (learning and held-out).
pub fn rollouts_per_seed(s: &RunConfig) -> u64 {
    let (l, o) = (&s.scenario().learning, s.learner());
    ((1..=l.iterations).map(|i| o.evaluations_in(i)).sum::<usize>() * l.environments + l.heldout_environments) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Factor, Scenario};

    #[test]
    fn a_folder_with_results_is_refused_without_resume_and_read_with_it() {
        let dir = std::env::temp_dir().join(format!("cp-start-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Scenario::reference(Factor::Mass).resolve().unwrap();
        assert!(
            Start::in_dir(&dir, &s, 2, false).unwrap().earlier.is_empty(),
            "an empty folder starts fresh"
        );
        std::fs::write(dir.join("results.json"), "not json").unwrap();
        assert!(matches!(Start::in_dir(&dir, &s, 2, false), Err(SeedsError::Existing(f)) if f == dir.join("results.json")));
        assert!(matches!(
            Start::in_dir(&dir, &s, 2, true),
            Err(SeedsError::Resume(checkpoint::StoredError::Unreadable(..)))
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Regression: resuming a run whose seed 9 of 16 had stopped on faults ran seed 9 again and
    /// wrote results.json with seeds 0-9 only: the kept seeds after a re-run one were left out
    /// of the file (the outputs and the printed summary had all 16).
    #[test]
    fn regression_a_resumed_seed_keeps_the_earlier_seeds_after_it_in_results_json() {
        let dir = std::env::temp_dir().join(format!("cp-resume-middle-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut sc = Scenario::reference(Factor::Mass);
        (sc.learning.actions, sc.learning.first_actions, sc.learning.iterations) = (2, 2, 1);
        (sc.learning.environments, sc.learning.heldout_environments) = (4, 4);
        let s = sc.resolve().unwrap();
        let asset = runner::load_asset(s.scenario()).unwrap();
        let run_one = |seed, on: &mut dyn FnMut(&IterationRecord)| runner::run_seed(&s, &asset, seed, on);
        let (all, _) = run_seeds(&s, &[0, 1, 2], "all", &Quiet, Start::default(), &dir, run_one).unwrap();
        // A folder holding seeds 0 and 2 (seed 1 to run again, as after a stop).
        checkpoint::write(&dir, s.scenario(), &[all[0].clone(), all[2].clone()]).unwrap();
        let start = Start::in_dir(&dir, &s, 3, true).unwrap();
        assert_eq!(start.earlier.len(), 2);
        run_seeds(&s, &[0, 1, 2], "resumed", &Quiet, start, &dir, run_one).unwrap();
        let kept = checkpoint::stored_seeds(&dir.join("results.json"), s.scenario()).unwrap();
        assert_eq!(kept.iter().map(|r| r.seed).collect::<Vec<_>>(), [0, 1, 2]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
