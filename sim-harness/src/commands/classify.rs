//! `causal-probe classify`: new random objects classified with a learned action's centroids.

use super::Failure;
use causal_probe_core::classify::classify;
use causal_probe_core::rng;
use causal_probe_sim::SimSeries;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::report;
use causal_probe_sim::scenario::case_file;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};

/// Flags of `classify`.
#[derive(clap::Args)]
pub struct ClassifyArgs {
    /// A results.json written by `run`.
    #[arg(long)]
    pub results: PathBuf,
    /// Objects to classify (1 to 10,000).
    #[arg(long, default_value_t = 32)]
    pub objects: usize,
    /// Which run (seed) of the file to use; default: the best held-out one.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Seed of the new objects.
    #[arg(long, default_value_t = 1000)]
    pub draw_seed: u64,
}

/// Most objects `classify` takes (each is one simulated trial, printed as it ends).
pub const MAX_OBJECTS: usize = 10_000;

/// Runs `classify`.
///
/// # Errors
/// An unreadable or inconsistent results file, a failed trial.
pub fn execute(args: &ClassifyArgs) -> Result<(), Failure> {
    let ClassifyArgs {
        ref results,
        objects,
        seed,
        draw_seed,
    } = *args;
    let path: &Path = results;
    if !(1..=MAX_OBJECTS).contains(&objects) {
        return Err(format!("--objects {objects}: must be 1 to {MAX_OBJECTS} (each is a simulated trial)").into());
    }
    let results = report::read_results(path)?;
    let mut s = results.scenario.clone();
    s.source = Some(case_file(s.case.factor));
    let s = s.resolve().map_err(|e| format!("{}: scenario inside: {e}", path.display()))?;
    let run = match seed {
        Some(k) => results
            .runs
            .iter()
            .find(|r| r.seed == k)
            .ok_or_else(|| format!("{}: no run with seed {k}", path.display()))?,
        None => results
            .runs
            .iter()
            .filter(|r| r.final_best.is_some())
            .max_by(|a, b| {
                a.heldout
                    .map_or(f32::MIN, |h| h.reward)
                    .total_cmp(&b.heldout.map_or(f32::MIN, |h| h.reward))
            })
            .ok_or_else(|| format!("{}: no run has a learned action", path.display()))?,
    };
    let learned_json = run
        .final_best
        .as_ref()
        .ok_or_else(|| format!("{}: seed {} has no learned action", path.display(), run.seed))?;
    let learned = report::learned_from_json(learned_json).map_err(|e| format!("{}: seed {}: {e}", path.display(), run.seed))?;
    if learned.class_of_cluster(0).is_none() {
        return Err(format!(
            "{}: seed {} learned without true classes; its clusters name no class",
            path.display(),
            run.seed
        )
        .into());
    }
    let mut bench = SimBench::new(&s, draw_seed).map_err(|e| e.to_string())?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(draw_seed);
    let envs: Vec<_> = (0..objects)
        .map(|_| {
            let class = rng::index(&mut rng, 2) as u8;
            bench.draw_environment(class)
        })
        .collect();
    let mut correct = 0;
    println!(
        "classifying {objects} new {} objects with seed {}'s learned action {:?} ({})",
        s.scenario().case.name,
        run.seed,
        learned.action.steps,
        causal_probe_sim::replay::lead_text(learned.action.lead)
    );
    for (i, env) in envs.iter().enumerate() {
        let mut series = SimSeries::new();
        bench
            .rollout(env, &learned.action, i as u64 + 1, &mut series)
            .map_err(|e| format!("object {i}: {e}"))?;
        let c = classify(&learned, &series).map_err(|e| format!("object {i}: {e}"))?;
        let ok = c.class == Some(env.class);
        correct += usize::from(ok);
        println!(
            "object {i:3}: {} = {:8.3}{}, true class {}, predicted {} (distances {:.3} / {:.3}) {}",
            s.scenario().case.factor.name(),
            env.factor,
            s.scenario().case.factor.unit(),
            env.class,
            c.class.map_or("-".into(), |k| k.to_string()),
            c.distances[0],
            c.distances[1],
            if ok { "ok" } else { "WRONG" }
        );
    }
    println!("accuracy: {correct}/{objects} = {:.3}", correct as f64 / objects as f64);
    Ok(())
}
