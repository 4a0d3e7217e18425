//! Running a scenario's seeds with progress and a checkpoint after each, and writing a run's
//! outputs (results.json, history.csv, figures).

use super::best_plot::BestPlot;
use causal_probe_core::learner::IterationRecord;
use causal_probe_sim::runner::{self, RunError, SeedResult};
use causal_probe_sim::scenario::{RunConfig, Scenario};
use causal_probe_sim::{checkpoint, output, plot, report};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::time::Instant;

/// A progress bar on a terminal; elsewhere (a log, CI) a line every 10 s: done, total, ETA.
pub fn progress(total: u64, what: &str) -> ProgressBar {
    use std::io::IsTerminal as _;
    if !std::io::stderr().is_terminal() {
        let pb = ProgressBar::hidden();
        pb.set_length(total);
        let (bar, what) = (pb.clone(), what.to_string());
        std::thread::spawn(move || progress_lines(&bar, &what));
        return pb;
    }
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} rollouts, eta {eta}") {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb
}

/// Prints `bar`'s progress every 10 s until it finishes (for output that is not a terminal).
pub fn progress_lines(bar: &ProgressBar, what: &str) {
    let started = Instant::now();
    loop {
        for _ in 0..100 {
            std::thread::sleep(std::time::Duration::from_millis(100));
            if bar.is_finished() {
                return;
            }
        }
        let (done, total) = (bar.position(), bar.length().unwrap_or(0));
        let secs = started.elapsed().as_secs_f64();
        let eta = if done > 0 {
            secs * (total.saturating_sub(done)) as f64 / done as f64
        } else {
            f64::NAN
        };
        eprintln!("{what}: {done}/{total} rollouts, {secs:.0} s elapsed, eta {eta:.0} s");
    }
}

/// Runs seeds `0..seeds`, reusing the results in `earlier` for the seeds it holds; with a
/// `checkpoint` folder, rewrites its results.json after every new seed.
pub fn run_seeds_after(
    s: &RunConfig,
    seeds: u64,
    label: &str,
    earlier: Vec<SeedResult>,
    checkpoint: Option<&Path>,
) -> Result<Vec<SeedResult>, String> {
    let all: Vec<u64> = (0..seeds).collect();
    run_seed_list(s, &all, label, earlier, |done, _| match checkpoint {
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
    earlier: Vec<SeedResult>,
    after_seed: impl FnMut(&[SeedResult], &SeedResult) -> Result<(), String>,
) -> Result<Vec<SeedResult>, String> {
    let asset = runner::load_asset(s).map_err(|e| e.to_string())?;
    run_seed_list_with(s, wanted, label, earlier, after_seed, |seed, on_iteration| {
        runner::run_seed(s, &asset, seed, on_iteration)
    })
}

/// Runs seeds `0..seeds` with `run_one` (a plant over a HIL link), reusing `earlier` and
/// rewriting `checkpoint`'s results.json after every new seed, as [`run_seeds_after`].
pub fn run_seeds_with(
    s: &RunConfig,
    seeds: u64,
    label: &str,
    earlier: Vec<SeedResult>,
    checkpoint: &Path,
    run_one: impl FnMut(u64, &mut dyn FnMut(&IterationRecord)) -> Result<SeedResult, RunError>,
) -> Result<Vec<SeedResult>, String> {
    let all: Vec<u64> = (0..seeds).collect();
    let after = |done: &[SeedResult], _: &SeedResult| checkpoint::write(checkpoint, s, done);
    run_seed_list_with(s, &all, label, earlier, after, run_one)
}

/// [`run_seed_list`] with `run_one` running a seed (the bench in this process, or a plant
/// over a link).
fn run_seed_list_with(
    s: &RunConfig,
    wanted: &[u64],
    label: &str,
    mut earlier: Vec<SeedResult>,
    mut after_seed: impl FnMut(&[SeedResult], &SeedResult) -> Result<(), String>,
    mut run_one: impl FnMut(u64, &mut dyn FnMut(&IterationRecord)) -> Result<SeedResult, RunError>,
) -> Result<Vec<SeedResult>, String> {
    let l = &s.learning;
    let o = s.learner();
    let missing = wanted.iter().filter(|k| !earlier.iter().any(|r| r.seed == **k)).count() as u64;
    let pb = progress(rollouts_per_seed(s) * missing, label);
    let mut results = Vec::new();
    for &seed in wanted {
        if let Some(i) = earlier.iter().position(|r| r.seed == seed) {
            results.push(earlier.swap_remove(i));
            continue;
        }
        let mut on_iteration = |r: &IterationRecord| pb.inc((o.evaluations_in(r.iteration as usize) * l.environments) as u64);
        let r = run_one(seed, &mut on_iteration).map_err(|e| format!("seed {seed}: {e}"))?;
        pb.inc(l.heldout_environments as u64);
        results.push(r);
        if let Some(new) = results.last() {
            after_seed(&results, new)?;
        }
    }
    pb.finish_and_clear();
    Ok(results)
}

pub fn dt_sample(s: &Scenario) -> f64 {
    1.0 / s.trial.sample_hz
}

/// Writes a run's outputs to `out`: results.json, history.csv, the reward curve, and the
/// clustered series of the seed with the best held-out reward.
pub fn write_run_outputs(s: &Scenario, results: &[SeedResult], out: &Path, title: &str) -> Result<(), String> {
    write_row_outputs(s, results, out, title, BestPlot::best_of(results).as_ref())
}

/// [`write_run_outputs`] with the clustered-series figure drawn from `plot` (none: no figure),
/// for results read back from files, which keep no held-out series.
pub fn write_row_outputs(s: &Scenario, results: &[SeedResult], out: &Path, title: &str, plot: Option<&BestPlot>) -> Result<(), String> {
    output::prepare_dir(out)?;
    checkpoint::write(out, s, results)?;
    report::write(
        &out.join("history.csv"),
        &report::history_csv(s, results).map_err(|e| format!("history.csv: {e}"))?,
    )?;
    let curve = runner::mean_curve(results, s.learning.iterations);
    plot::reward_curves(
        &out.join("reward_curve"),
        title,
        &[(format!("{} actions", s.learning.actions), curve)],
    )?;
    if let Some(best) = plot {
        let t = format!("{title}: seed {} best action on {} held-out objects", best.seed, best.series.len());
        plot::clustered_series(&out.join("clustered_series"), &t, &best.series, dt_sample(s))?;
    }
    Ok(())
}

/// Rollouts of one seed of `s` (learning and held-out).
pub fn rollouts_per_seed(s: &RunConfig) -> u64 {
    let (l, o) = (&s.learning, s.learner());
    ((1..=l.iterations).map(|i| o.evaluations_in(i)).sum::<usize>() * l.environments + l.heldout_environments) as u64
}
