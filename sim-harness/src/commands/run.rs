//! `causal-probe run`: S seeds of the learner, their final, last-iteration and held-out scores.

use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario, plural};
use super::progress::Bars;
use super::{Failure, every_seed_a_result};
use causal_probe_sim::replay::trials::TrialLog;
use causal_probe_sim::study::outputs::{run_title, write_outputs};
use causal_probe_sim::study::seeds::{Start, run_seeds_here};
use causal_probe_sim::{output, report};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Flags of `run`.
#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub faults: FaultArgs,
    #[command(flatten)]
    pub learning: LearningArgs,
    /// Seeds 0..S.
    #[arg(long, default_value_t = 4)]
    pub seeds: u64,
    /// Output folder.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Keep the seeds an earlier run wrote to --out (results.json is rewritten after every
    /// seed) and run only the missing ones.
    #[arg(long)]
    pub resume: bool,
    /// Record every trial (seed, batch, environment, class and factor, outcome, faults, the
    /// series read) to this MCAP file (docs/replay.md, "Recording a run").
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// Runs `run`.
///
/// # Errors
/// A bad scenario or flag, an unusable `--out`, a refused `--resume`, a failed seed.
pub fn execute(args: &RunArgs) -> Result<(), Failure> {
    let RunArgs {
        scenario: ref a,
        faults: ref f,
        learning: ref l,
        seeds,
        ref out,
        resume,
        ref record,
    } = *args;
    let out: &Path = out;
    if seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let s = load_scenario(a, l, f)?;
    output::prepare_dir(out)?;
    let start = Start::in_dir(out, &s, seeds, resume)?;
    let started = Instant::now();
    println!(
        "causal-probe run: case {} ({}), {} actions x {} iterations x {} environments, sensor noise {} m then resolution {} m, {}",
        s.scenario().case.name,
        s.scenario().source.as_ref().map_or("built-in".into(), |p| p.display().to_string()),
        s.scenario().learning.actions,
        s.scenario().learning.iterations,
        s.scenario().learning.environments,
        s.scenario().sensor.noise_sigma,
        s.scenario().sensor.resolution,
        plural(seeds, "seed")
    );
    if s.scenario().faults.enabled() {
        println!("injecting faults: {:?}", s.scenario().faults);
    }
    let all: Vec<u64> = (0..seeds).collect();
    let label = format!("{} {}", s.scenario().case.name, s.scenario().learning.actions);
    let log = record.as_deref().map(TrialLog::create).transpose()?;
    let (results, plot) = run_seeds_here(&s, &all, &label, &Bars::default(), start, out, log.as_ref())?;
    if let Some(log) = log {
        log.finish()?;
    }
    print!("{}", report::seeds_table(s.scenario(), &results));
    let title = run_title(s.scenario(), seeds);
    let written = write_outputs(s.scenario(), &results, out, &title, plot.as_ref())?;
    let rollouts: u64 = results.iter().map(|r| r.rollouts).sum();
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{rollouts} rollouts in {secs:.1} s ({:.0} rollouts/s); wrote {}/{{{}}}",
        rollouts as f64 / secs,
        out.display(),
        written.join(", ")
    );
    every_seed_a_result(&results)
}
