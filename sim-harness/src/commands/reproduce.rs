//! `causal-probe reproduce`: the paper's Tables 2-4, every row a run of its own folder.

use super::Failure;
use super::args::{Profile, plural};
use super::progress::Bars;
use causal_probe_sim::scenario::{Factor, RunConfig};
use causal_probe_sim::study::plan::{Flags, Plan, ShardSpec};
use causal_probe_sim::study::reproduce::full_rollout_rate;
use causal_probe_sim::study::seeds::rollouts_per_seed;
use causal_probe_sim::study::{self, merge, shard};
use std::path::PathBuf;

/// Flags of `reproduce`.
#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// Seeds per row.
    #[arg(long, default_value_t = 16)]
    pub seeds: u64,
    /// Output folder.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Cases to run.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["mass", "friction", "gravity"])]
    pub cases: Vec<Factor>,
    /// Actions per iteration, one row each.
    #[arg(long, value_delimiter = ',', default_values_t = [10usize, 20, 40, 60])]
    pub actions: Vec<usize>,
    /// Profiles to run.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["default", "paper"])]
    pub profiles: Vec<Profile>,
    /// CEM iterations.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Keep the seeds an earlier run already wrote to OUT (same scenario, same version)
    /// and run only the missing ones: the same numbers as one uninterrupted run.
    #[arg(long)]
    pub resume: bool,
    /// Run the default profile with this learner `rescore` (rows and figures are then
    /// labelled `rescore` instead of `default`; docs/results.md).
    #[arg(long)]
    pub rescore: Option<usize>,
    /// Run the default profile without face pushes (rows and figures are then labelled
    /// `no-face`, or `no-face-rescore` with `--rescore`; docs/results.md).
    #[arg(long)]
    pub no_face_pushes: bool,
    /// Run only shard I of N (I from 0 to N-1) of the (row, seed) cells, balanced by
    /// rollouts, into --out; `--merge` assembles the shard folders (docs/results-format.md).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<ShardSpec>,
    /// Assemble shard folders (written by `--shard`, every shard once) into --out: the files
    /// one run without --shard writes. The flags are the shards' own (shard.json).
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = MERGE_CONFLICTS)]
    pub merge: Vec<PathBuf>,
}

/// The flags `--merge` takes from the shards instead (giving them too is an error).
const MERGE_CONFLICTS: [&str; 9] = [
    "seeds",
    "cases",
    "actions",
    "profiles",
    "iterations",
    "resume",
    "rescore",
    "no_face_pushes",
    "shard",
];

/// The flags that decide the rows and seeds.
fn flags(a: &ReproduceArgs) -> Flags {
    Flags {
        seeds: a.seeds,
        cases: a.cases.clone(),
        profiles: a.profiles.clone(),
        actions: a.actions.clone(),
        iterations: a.iterations,
        rescore: a.rescore,
        no_face_pushes: a.no_face_pushes,
    }
}

/// Prints the rollouts a reproduction will run and a time bound from a quick measurement of
/// full rollouts on this machine (the untouched-cube shortcut makes many rollouts cheaper).
pub fn print_estimate(rows: &[RunConfig], seeds: u64) -> Result<(), Failure> {
    let total: u64 = rows.iter().map(|s| rollouts_per_seed(s) * seeds).sum();
    let Some(first) = rows.first() else { return Ok(()) };
    let rate = full_rollout_rate(first)?;
    let secs = total as f64 / rate;
    let bound = match secs {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s => format!("{:.1} h", s / 3600.0),
    };
    println!(
        "causal-probe reproduce: {} x {}, {total} rollouts; at {rate:.0} full rollouts/s measured here, at most about {bound}",
        plural(rows.len() as u64, "row"),
        plural(seeds, "seed"),
    );
    Ok(())
}

/// Runs `reproduce`: the whole reproduction, one shard of it (`--shard`), or the assembly of
/// shards (`--merge`).
///
/// # Errors
/// A bad flag, an unusable `--out`, a refused `--resume` or `--merge`, a failed seed.
pub fn execute(args: &ReproduceArgs) -> Result<(), Failure> {
    if !args.merge.is_empty() {
        let md = merge::execute(&args.merge, &args.out, &Bars::default())?;
        print!("{md}");
        return Ok(());
    }
    let plan = Plan::new(flags(args))?;
    if let Some(spec) = args.shard {
        return Ok(shard::execute(&plan, spec, &args.out, args.resume, &Bars::default())?);
    }
    let scenarios: Vec<RunConfig> = plan.rows.iter().map(|r| r.scenario.clone()).collect();
    print_estimate(&scenarios, plan.flags.seeds)?;
    let (md, incomplete) = study::reproduce::run(&plan, &args.out, args.resume, &Bars::default())?;
    print!("{md}");
    match incomplete {
        None => Ok(()),
        Some(why) => Err(Failure::Incomplete(why)),
    }
}
