//! `causal-probe replay`: a seed's action re-simulated in some of its environments (the final
//! action in held-out ones, or any iteration's action in its batch), written as an MCAP file
//! for Foxglove (docs/replay.md).

use super::Failure;
use causal_probe_sim::replay::{self, Choice, Pick, first_of_each_class};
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
    /// Replay an action of this iteration (from 1) in the environments the learner scored it
    /// on, instead of the final action in held-out ones.
    #[arg(long)]
    pub iteration: Option<u32>,
    /// Which action of the iteration (from 0, in the order they were drawn); default: its
    /// best. Without `--iteration`, of the last iteration.
    #[arg(long)]
    pub action: Option<usize>,
    /// Environments to replay, by index (comma-separated); default: all of the action's (every
    /// held-out one, or the whole batch of a learning action).
    #[arg(long, value_delimiter = ',')]
    pub envs: Vec<usize>,
    /// Instead of all, the first K of each class (of the first held-out batch of 64).
    #[arg(long, value_name = "K")]
    pub per_class: Option<usize>,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a storyboard PNG here: side and top views at the start and the end of each
    /// segment, the cubes and their readings' paths coloured by class.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// What `args` ask to replay, for a scenario of `iterations`, `environments` per batch and
/// `heldout` environments.
fn choice(args: &ReplayArgs, iterations: usize, environments: usize, heldout: usize) -> Choice {
    let envs = |count: usize| match (args.envs.is_empty(), args.per_class) {
        (false, _) => args.envs.clone(),
        (true, Some(k)) => first_of_each_class(count, k),
        (true, None) => (0..count).collect(),
    };
    match (args.iteration, args.action) {
        (None, None) => Choice::Final(envs(heldout)),
        (iteration, action) => Choice::Learning {
            iteration: iteration.unwrap_or_else(|| u32::try_from(iterations).unwrap_or(u32::MAX)),
            action,
            envs: Some(envs(environments)),
        },
    }
}

/// Runs `replay`.
///
/// # Errors
/// An unreadable results file, a seed that cannot be replayed, a failed write.
pub fn execute(args: &ReplayArgs) -> Result<(), Failure> {
    let src = replay::source(&args.from, args.seed)?;
    let l = &src.config.scenario().learning;
    let choice = choice(args, l.iterations, l.environments, l.heldout_environments);
    let name = &src.config.scenario().case.name;
    match &choice {
        Choice::Final(envs) => println!(
            "replay: learning seed {} of {name} again, then its final action in held-out environments {envs:?}",
            src.seed
        ),
        Choice::Learning { iteration, .. } => println!(
            "replay: learning seed {} of {name} again, keeping iteration {iteration}'s batches",
            src.seed
        ),
    }
    let replayed = replay::replay_source(&src, &choice)?;
    let mut facts = replay::run_facts(&replayed);
    facts.insert("command".into(), std::env::args().collect::<Vec<_>>().join(" "));
    facts.insert("commit".into(), option_env!("CAUSAL_PROBE_COMMIT").unwrap_or("unknown").into());
    facts.insert("case".into(), name.clone());
    let rec = &replayed.recording;
    replay::write_mcap(&args.out, rec, &facts)?;
    let rounded = rec.action.steps.map(|s| s.map(|v| (v * 1000.0).round() / 1000.0));
    let steps = format!("{rounded:?} ({})", replay::lead_text(rec.action.lead));
    let what = match rec.pick {
        Pick::Final => format!(
            "final action {steps}, held-out R {}",
            replayed.result.heldout.score.map_or("-".into(), |s| format!("{:.3}", s.reward))
        ),
        Pick::Learning {
            iteration, action, reward, ..
        } => format!("iteration {iteration} action {action} {steps}, R {reward:.3}"),
    };
    if let Some(png) = &args.png {
        replay::storyboard::write_png(png, rec, &format!("{name} seed {}: {what}", src.seed))?;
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
    println!("wrote {} ({} environments; {what})", args.out.display(), rec.trials.len());
    Ok(())
}
