//! A whole reproduction in one process: every row's seeds into its folder, then the tables.

use super::StudyError;
use super::plan::Plan;
use super::seeds::{Progress, Start, run_seeds_here};
use super::status::not_results;
use super::tables::write_tables;
use crate::bench::SimBench;
use crate::scenario::RunConfig;
use crate::{ENVIRONMENTS, SimAction, SimSeries, output, report};
use causal_probe_core::batch::{Environments, TrialOutcome};
use std::path::Path;
use std::time::Instant;

/// Runs every row of `plan` into its folder under `out` (with `resume`, keeping the seeds
/// each folder already holds) and writes results.md; returns it, and the seeds that are not
/// results (named by row, [`super::status::not_results`]), if any.
///
/// # Errors
/// [`StudyError`]: an unusable `out`, a refused `--resume`, a failed seed, a failed write.
pub fn run(plan: &Plan, out: &Path, resume: bool, progress: &dyn Progress) -> Result<(String, Option<String>), StudyError> {
    output::prepare_dir(out)?;
    let started = Instant::now();
    let seeds = plan.flags.seeds;
    let mut incomplete = Vec::new();
    let mut md = write_tables(
        out,
        plan,
        |row| {
            let sub = out.join(&row.name);
            output::prepare_dir(&sub)?;
            let start = Start::in_dir(&sub, &row.scenario, seeds, resume)?;
            let all: Vec<u64> = (0..seeds).collect();
            let (results, plot) = run_seeds_here(&row.scenario, &all, &row.label, progress, start, &sub, None)?;
            if let Some(why) = not_results(&results) {
                incomplete.push(format!("{}: {why}", row.label));
            }
            Ok((results, plot))
        },
        progress,
    )?;
    let secs = started.elapsed().as_secs_f64();
    md.push_str(&format!(
        "Wall time: {secs:.0} s on {} threads ({}).\n",
        rayon::current_num_threads(),
        cpu_name()
    ));
    report::write(&out.join("results.md"), &md)?;
    Ok((md, (!incomplete.is_empty()).then(|| incomplete.join("; "))))
}

/// This machine's CPU model, from /proc/cpuinfo.
fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Full rollouts per second of `s` on this machine, from one batch of a touching push (the
/// untouched-cube shortcut makes many rollouts of a run cheaper: an upper bound on time).
///
/// # Errors
/// [`StudyError::Sim`] or [`StudyError::Bench`]: the bench's error.
pub fn full_rollout_rate(s: &RunConfig) -> Result<f64, StudyError> {
    let mut bench = SimBench::new(s, 99)?;
    bench.draw(ENVIRONMENTS)?;
    let push = SimAction::stiff([[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]]);
    let (mut series, mut classes) = (vec![SimSeries::new(); ENVIRONMENTS], vec![None; ENVIRONMENTS]);
    let mut outcomes = vec![TrialOutcome::default(); ENVIRONMENTS];
    let started = Instant::now();
    bench.run(&push, &mut series, &mut classes, &mut outcomes)?;
    Ok(ENVIRONMENTS as f64 / started.elapsed().as_secs_f64())
}
