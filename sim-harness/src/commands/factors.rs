//! `causal-probe factors`: a two-factor case learned without labels (action A on every kind of
//! object, action B on every kind rewarded for splitting within A's clusters, or with
//! `--hierarchy` on the objects A sorts into one cluster), each action scored on held-out
//! objects against both factors' true classes.

use super::Failure;
use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario, plural};
use causal_probe_sim::hierarchy::{FactorsJson, MeanCi, Method, learn_labelled, learn_two_factors, learn_within};
use causal_probe_sim::output;
use causal_probe_sim::runner::load_asset;
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `factors`.
#[derive(clap::Args)]
pub struct FactorsArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub faults: FaultArgs,
    #[command(flatten)]
    pub learning: LearningArgs,
    /// Seeds 0..S.
    #[arg(long, default_value_t = 4)]
    pub seeds: u64,
    /// The labelled oracle instead: A learned with the first factor's labels, B with the
    /// second's, both on every kind (what the actions reach when labels are given).
    #[arg(long, conflicts_with = "hierarchy")]
    pub labelled: bool,
    /// Without labels, B on the objects A sorts into one of its clusters only, instead of B on
    /// every kind rewarded for splitting within A's clusters (the default).
    #[arg(long)]
    pub hierarchy: bool,
    /// Output folder (factors.json).
    #[arg(long, default_value = "out/factors")]
    pub out: PathBuf,
}

fn cell(m: &MeanCi) -> String {
    m.ci95.map_or(format!("{:.3}", m.mean), |h| format!("{:.3} ± {h:.3}", m.mean))
}

/// Runs `factors`.
///
/// # Errors
/// A bad scenario or flag (a case without `[case.second]`), an unusable `--out`, a failed seed.
pub fn execute(args: &FactorsArgs) -> Result<(), Failure> {
    if args.seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let s = load_scenario(&args.scenario, &args.learning, &args.faults)?;
    let Some(second) = s.scenario().case.second.as_ref() else {
        return Err(format!(
            "case {} has one factor: `factors` needs a scenario with [case.second] (assets/scenarios/mass-friction.toml)",
            s.scenario().case.name
        )
        .into());
    };
    output::prepare_dir(&args.out)?;
    let asset = load_asset(s.scenario()).map_err(|e| e.to_string())?;
    let (method, how, learn): (_, _, fn(_, _, _) -> _) = match (args.labelled, args.hierarchy) {
        (true, _) => (Method::Labelled, "the labelled oracle", learn_labelled),
        (false, true) => (Method::Hierarchy, "no labels, B on one of A's clusters", learn_two_factors),
        (false, false) => (Method::Within, "no labels, B within A's clusters", learn_within),
    };
    println!(
        "causal-probe factors: case {} ({} and {}, four kinds, {how}), {} actions x {} iterations x {} environments, {}",
        s.scenario().case.name,
        s.scenario().case.factor.name(),
        second.factor.name(),
        s.scenario().learning.actions,
        s.scenario().learning.iterations,
        s.scenario().learning.environments,
        plural(args.seeds, "seed")
    );
    let started = Instant::now();
    let mut seeds = Vec::new();
    for seed in 0..args.seeds {
        let r = learn(&s, &asset, seed).map_err(|e| format!("seed {seed}: {e}"))?;
        match r.reading() {
            Some(x) => println!(
                "seed {seed}: A recovers {} (F1 {:.3}, MI {:.3} bits; on the other {:.3} bits), B F1 {:.3} (MI {:.3}; on the other {:.3}), {:.0} s",
                if x.first_factor == 0 {
                    s.scenario().case.factor.name()
                } else {
                    second.factor.name()
                },
                x.f1[x.first_factor],
                x.mutual_information[x.first_factor],
                x.cross_mutual_information[1 - x.first_factor],
                x.f1[1 - x.first_factor],
                x.mutual_information[1 - x.first_factor],
                x.cross_mutual_information[x.first_factor],
                r.seconds
            ),
            None => println!("seed {seed}: no reading ({})", r.first.stop),
        }
        seeds.push(r);
    }
    let json = FactorsJson::new(&s, method, &seeds);
    println!("| factor | first action in | held-out F1 | accuracy (Bayes) | MI (bits) | other action's F1 | other action's MI |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (f, c) in json.summary.iter().zip(&json.ceilings) {
        println!(
            "| {} | {} of {} | {} | {} ({:.3}) | {} | {} | {} |",
            f.factor,
            f.first_in,
            args.seeds,
            cell(&f.f1),
            cell(&f.accuracy),
            c.accuracy,
            cell(&f.mutual_information),
            cell(&f.cross_f1),
            cell(&f.cross_mutual_information)
        );
    }
    let path = args.out.join("factors.json");
    output::write_atomic(&path, output::to_json(&path, &json)?.as_bytes())?;
    let rollouts: u64 = seeds.iter().map(|r| r.rollouts).sum();
    println!(
        "{rollouts} rollouts in {:.1} s; wrote {}",
        started.elapsed().as_secs_f64(),
        path.display()
    );
    Ok(())
}
