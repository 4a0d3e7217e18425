//! `causal-probe calibrate`: for every seed of a run, the map from one trial of its learned
//! action to the factor's value, fitted and scored on simulated objects (`calibration.json`).

use super::Failure;
use causal_probe_core::calibrate::{MAX_FIT, MIN_FIT};
use causal_probe_sim::calibration::{CalibrationFile, ValueScore, calibrate_seed};
use causal_probe_sim::hierarchy::MeanCi;
use causal_probe_sim::report;
use std::path::PathBuf;

/// Flags of `calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// A results.json written by `run` or `flight`.
    #[arg(long)]
    pub results: PathBuf,
    /// Objects each seed's map is fitted on (4 to 512).
    #[arg(long, default_value_t = 256)]
    pub objects: usize,
    /// Fresh objects each seed's map is scored on (1 to 10,000).
    #[arg(long, default_value_t = 256)]
    pub test_objects: usize,
    /// Seed of the objects (each learner seed draws its own from it).
    #[arg(long, default_value_t = 2000)]
    pub draw_seed: u64,
    /// Where to write calibration.json; default: beside --results.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn row(s: &ValueScore) -> String {
    format!("{:8.3} {:9.3}", s.spearman, s.mae)
}

fn cell(m: &MeanCi) -> String {
    m.ci95.map_or(format!("{:.3}", m.mean), |h| format!("{:.3} ± {h:.3}", m.mean))
}

/// Runs `calibrate`.
///
/// # Errors
/// An unreadable results file, a count out of range, a failed trial or fit, a failed write.
pub fn execute(args: &CalibrateArgs) -> Result<(), Failure> {
    if !(MIN_FIT..=MAX_FIT).contains(&args.objects) || !(1..=10_000).contains(&args.test_objects) {
        return Err(format!(
            "--objects {} / --test-objects {}: must be {MIN_FIT} to {MAX_FIT} / 1 to 10,000",
            args.objects, args.test_objects
        )
        .into());
    }
    let path = &args.results;
    let results = report::read_results(path)?;
    let s = report::scenario_of(&results, path)?;
    let unit = s.scenario().case.factor.unit().trim().to_string();
    println!(
        "calibrating {}: {} objects per fit, {} to score it (Spearman, MAE in {unit})",
        s.scenario().case.name,
        args.objects,
        args.test_objects
    );
    println!("seed | curve: rho  MAE | neighbours (k): rho  MAE");
    let mut seeds = Vec::new();
    for run in results.runs.iter() {
        let Some(j) = run.final_best.as_ref() else { continue };
        let learned = report::learned_from_json(j).map_err(|e| format!("{}: seed {}: {e}", path.display(), run.seed))?;
        let v = calibrate_seed(&s, &learned, run.seed, args.objects, args.test_objects, args.draw_seed)
            .map_err(|e| format!("seed {}: {e}", run.seed))?;
        println!("{:4} | {} | ({:2}) {}", v.seed, row(&v.curve), v.k, row(&v.neighbours));
        seeds.push(v);
    }
    if seeds.is_empty() {
        return Err(format!("{}: no seed has a learned action", path.display()).into());
    }
    let file = CalibrationFile::new(&s, args.objects, args.test_objects, seeds);
    for (name, m) in ["response curve", "neighbours"].iter().zip(&file.summary) {
        println!("{name}: Spearman {}, MAE {} {unit}", cell(&m.spearman), cell(&m.mae));
    }
    let out = args.out.clone().unwrap_or_else(|| path.with_file_name("calibration.json"));
    let stored = file.write(&out)?;
    println!("wrote {}", out.display());
    for p in stored {
        println!("wrote {} (the core's stored form: cp_calibration_load)", p.display());
    }
    Ok(())
}
