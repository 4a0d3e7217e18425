//! `causal-probe replay`: a seed's final action re-simulated in some of its held-out
//! environments, written as an MCAP file for Foxglove (docs/replay.md).

use super::Failure;
use causal_probe_sim::replay::{self, first_of_each_class};
use std::path::PathBuf;

/// Flags of `replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// A run folder, or the results.json in it.
    #[arg(long)]
    pub from: PathBuf,
    /// Which run (seed) of the file; default: its first.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Held-out environments to replay, by index (comma-separated); default: the first
    /// `--per-class` of each class.
    #[arg(long, value_delimiter = ',')]
    pub envs: Vec<usize>,
    /// Environments of each class replayed when `--envs` is not given.
    #[arg(long, default_value_t = 4)]
    pub per_class: usize,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a storyboard PNG here: side and top views at the start and the end of each
    /// segment, the cubes and their readings' paths coloured by class.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// Runs `replay`.
///
/// # Errors
/// An unreadable results file, a seed that cannot be replayed, a failed write.
pub fn execute(args: &ReplayArgs) -> Result<(), Failure> {
    let src = replay::source(&args.from, args.seed)?;
    let count = src.config.scenario().learning.heldout_environments;
    let envs = if args.envs.is_empty() {
        first_of_each_class(count, args.per_class)
    } else {
        args.envs.clone()
    };
    println!(
        "replay: learning seed {} of {} again, then its final action in held-out environments {envs:?}",
        src.seed,
        src.config.scenario().case.name
    );
    let replayed = replay::replay_source(&src, &envs)?;
    let mut facts = replay::run_facts(&replayed);
    facts.insert("command".into(), std::env::args().collect::<Vec<_>>().join(" "));
    facts.insert("commit".into(), option_env!("CAUSAL_PROBE_COMMIT").unwrap_or("unknown").into());
    facts.insert("case".into(), src.config.scenario().case.name.clone());
    let rec = &replayed.recording;
    replay::write_mcap(&args.out, rec, &facts)?;
    if let Some(png) = &args.png {
        let title = format!(
            "{} seed {}: final action {:?}, held-out R {}",
            src.config.scenario().case.name,
            src.seed,
            rec.action.steps.map(|s| s.map(|v| (v * 1000.0).round() / 1000.0)),
            replayed.result.heldout.score.map_or("-".into(), |s| format!("{:.3}", s.reward))
        );
        replay::storyboard::write_png(png, rec, &title)?;
        println!("wrote {}", png.display());
    }
    for t in &rec.trials {
        println!(
            "environment {:3}: class {} factor {:.3} cluster {} ({} ticks, series identical to the run's)",
            t.index,
            t.environment.class,
            t.environment.factor,
            t.label.map_or("-".into(), |l| l.to_string()),
            t.frames.len()
        );
    }
    println!(
        "wrote {} ({} environments, action {:?})",
        args.out.display(),
        rec.trials.len(),
        rec.action.steps
    );
    Ok(())
}
