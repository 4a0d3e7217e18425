//! `causal-probe budget`: the core's RAM per structure and measured stack; `workload`: the
//! core workloads counted under callgrind (docs/budget.md).

use super::Failure;
use causal_probe_sim::{budget, report};
use std::path::PathBuf;

/// Flags of `budget`.
#[derive(clap::Args)]
pub struct BudgetArgs {
    /// Also write the report to this markdown file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Flags of `workload`.
#[derive(clap::Args)]
pub struct WorkloadArgs {
    /// `score` (one scored action), `trial` (one 600-tick trial on the kinematic rig),
    /// `kmeans-cap` (one k-means fit at its work cap), `slice-check`, `slice-seed`,
    /// `slice-lloyd`, `slice-score` (one slice of an action's scoring of each kind),
    /// `checkpoint` (one learner checkpoint), `draw` (a draw's result: the CEM sampling),
    /// `value` (one value read off a calibration) or `calibration-load` (one stored calibration
    /// loaded).
    pub what: String,
    /// Repetitions.
    #[arg(long, default_value_t = 100)]
    pub reps: u32,
}

/// Runs `workload`: prints the workload's result (so that it is not optimised away).
///
/// # Errors
/// An unknown workload.
pub fn workload(args: &WorkloadArgs) -> Result<(), Failure> {
    let reps = args.reps;
    let value = match args.what.as_str() {
        "score" => budget::workload::scored_actions(reps),
        "trial" => budget::workload::trials(reps) as f32,
        "kmeans-cap" => budget::workload::kmeans_cap(reps),
        "slice-check" | "slice-seed" | "slice-lloyd" | "slice-score" => budget::workload::slices(&args.what[6..], reps),
        "checkpoint" | "draw" => budget::workload::learner_calls(&args.what, reps),
        "value" => budget::workload::calibration("value", reps),
        "calibration-load" => budget::workload::calibration("load", reps),
        other => {
            return Err(format!(
                "workload `{other}`: expected `score`, `trial`, `kmeans-cap`, `slice-check`, `slice-seed`, `slice-lloyd`, `slice-score`, `checkpoint`, `draw`, `value` or `calibration-load`"
            )
            .into());
        }
    };
    println!("{value}");
    Ok(())
}

/// Runs `budget`.
///
/// # Errors
/// `--out` cannot be written.
pub fn execute(args: &BudgetArgs) -> Result<(), Failure> {
    let out = args.out.as_deref();
    let md = budget::markdown();
    print!("{md}");
    if let Some(p) = out {
        report::write(p, &md)?;
    }
    Ok(())
}
