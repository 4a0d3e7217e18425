//! `causal-probe classify`: objects classified with a learned action's centroids: new random
//! objects simulated here, or series recorded elsewhere (a CSV, a flight recorder's MCAP).

use super::Failure;
use causal_probe_core::calibrate::ResponseCurve;
use causal_probe_core::classify::{Classification, classify};
use causal_probe_core::rng;
use causal_probe_sim::SimSeries;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::calibration::CalibrationFile;
use causal_probe_sim::output;
use causal_probe_sim::recorded::{self, RecordedSeries};
use causal_probe_sim::report;
use causal_probe_sim::scenario::RunConfig;
use causal_probe_sim::{CLUSTERS, SimLearned};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};

/// Flags of `classify`.
#[derive(clap::Args)]
pub struct ClassifyArgs {
    /// A results.json written by `run` or `flight`.
    #[arg(long)]
    pub results: PathBuf,
    /// Objects to simulate and classify (1 to 10,000).
    #[arg(long, default_value_t = 32)]
    pub objects: usize,
    /// Which run (seed) of the file to use; default: the best held-out one.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Seed of the new objects.
    #[arg(long, default_value_t = 1000)]
    pub draw_seed: u64,
    /// Also write each simulated object's series into this folder as `object_NNN.csv` (what
    /// `--series` reads).
    #[arg(long, value_name = "DIR", conflicts_with = "series")]
    pub write_series: Option<PathBuf>,
    /// Classify recorded series instead of simulated objects: a CSV of `t,x,y,z` (s since the
    /// action began, the object's position as sensed, m), or a flight recorder's MCAP (its
    /// trials of the learned action); repeatable (docs/classify.md).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["objects", "draw_seed"])]
    pub series: Vec<PathBuf>,
    /// The factor's value maps (`calibrate`); default: calibration.json beside --results,
    /// when there is one.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
}

/// Most objects `classify` takes (each is one simulated trial, printed as it ends).
pub const MAX_OBJECTS: usize = 10_000;

/// Runs `classify`.
///
/// # Errors
/// An unreadable or inconsistent results file or recording, a failed trial.
pub fn execute(args: &ClassifyArgs) -> Result<(), Failure> {
    if !(1..=MAX_OBJECTS).contains(&args.objects) {
        return Err(format!("--objects {}: must be 1 to {MAX_OBJECTS} (each is a simulated trial)", args.objects).into());
    }
    let (s, seed, learned) = learned_of(&args.results, args.seed)?;
    let curve = curve_of(args, seed)?;
    let mut all = Vec::new();
    for path in &args.series {
        all.extend(recorded::read(path, &s.plan(), &learned.action)?);
    }
    println!(
        "classifying with seed {seed}'s learned action {:?} ({}), case {}",
        learned.action.steps,
        causal_probe_sim::replay::lead_text(learned.action.lead),
        s.scenario().case.name
    );
    if curve.is_none() {
        println!(
            "(no value map: `causal-probe calibrate --results {}` fits one)",
            args.results.display()
        );
    }
    let read = Reader {
        s: &s,
        learned: &learned,
        curve: curve.as_ref(),
    };
    if args.series.is_empty() {
        simulated(args, &read)
    } else {
        recorded_series(&read, &all)
    }
}

/// The scenario, the seed and the learned action of `path`'s run `seed` (default: the best
/// held-out one).
fn learned_of(path: &Path, seed: Option<u64>) -> Result<(RunConfig, u64, SimLearned), Failure> {
    let results = report::read_results(path)?;
    let s = report::scenario_of(&results, path)?;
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
    Ok((s, run.seed, learned))
}

/// What reads a series: the scenario, the learned action, the value map when there is one.
struct Reader<'a> {
    s: &'a RunConfig,
    learned: &'a SimLearned,
    curve: Option<&'a Curve>,
}

type Curve = ResponseCurve<{ causal_probe_sim::SAMPLES }>;

/// The seed's value map from `--calibration` or calibration.json beside the results.
fn curve_of(args: &ClassifyArgs, seed: u64) -> Result<Option<Curve>, Failure> {
    let path = match &args.calibration {
        Some(p) => p.clone(),
        None => {
            let p = args.results.with_file_name("calibration.json");
            if !p.exists() {
                return Ok(None);
            }
            p
        }
    };
    let file: CalibrationFile = output::read_json(&path, "calibration.json")?;
    let v = file
        .seeds
        .iter()
        .find(|v| v.seed == seed)
        .ok_or_else(|| format!("{}: no calibration of seed {seed}", path.display()))?;
    let curve = v.calibration.curve().map_err(|e| format!("{}: seed {seed}: {e}", path.display()))?;
    Ok(Some(curve))
}

impl Reader<'_> {
    /// One verdict as words: the cluster, its class where known, the confidence, the distances,
    /// the value where there is a map.
    fn verdict(&self, series: &SimSeries) -> Result<(Classification<CLUSTERS>, String), String> {
        let c = classify(self.learned, series).map_err(|e| e.to_string())?;
        let case = &self.s.scenario().case;
        let (name, unit) = (case.factor.name(), case.factor.unit());
        let class = c.class.map_or(String::new(), |k| {
            let peak = case.peaks.get(usize::from(k)).copied().unwrap_or(f64::NAN);
            format!(" = class {k} ({name} near {peak}{unit})")
        });
        let value = match self.curve {
            Some(curve) => format!(", {name} read as {:.3}{unit}", curve.value(series).map_err(|e| e.to_string())?),
            None => String::new(),
        };
        let distances: Vec<String> = c.distances[..self.learned.clusters].iter().map(|d| format!("{d:.4}")).collect();
        let words = format!(
            "cluster {}{class}, confidence {:.2} (distances {} m){value}",
            c.cluster,
            c.confidence,
            distances.join(" / ")
        );
        Ok((c, words))
    }
}

/// Classifies recorded series, and scores the verdicts against the classes the recording knows.
fn recorded_series(read: &Reader<'_>, all: &[RecordedSeries]) -> Result<(), Failure> {
    let (mut known, mut correct) = (0usize, 0usize);
    let case = &read.s.scenario().case;
    for r in all {
        let (c, words) = read.verdict(&r.series).map_err(|e| format!("{}: {e}", r.name))?;
        let truth = match (r.class, r.factor) {
            (Some(k), f) => {
                known += 1;
                let ok = c.class == Some(k);
                correct += usize::from(ok);
                let value = f.map_or(String::new(), |v| format!(", {} {v:.3}{}", case.factor.name(), case.factor.unit()));
                format!("; recorded class {k}{value}: {}", if ok { "ok" } else { "WRONG" })
            }
            (None, _) => String::new(),
        };
        println!("{}: {words}{truth}", r.name);
    }
    println!("{} recorded series classified", all.len());
    if known > 0 && read.learned.class_of_cluster(0).is_some() {
        println!(
            "accuracy against the recorded classes: {correct}/{known} = {:.3}",
            correct as f64 / known as f64
        );
    }
    Ok(())
}

/// Simulates `args.objects` new objects, classifies them, and scores the verdicts.
fn simulated(args: &ClassifyArgs, read: &Reader<'_>) -> Result<(), Failure> {
    if read.learned.class_of_cluster(0).is_none() {
        return Err(format!(
            "{}: the action was learned without true classes; its clusters name no class",
            args.results.display()
        )
        .into());
    }
    if let Some(dir) = &args.write_series {
        output::prepare_dir(dir)?;
    }
    let s = read.s;
    let mut bench = SimBench::new(s, args.draw_seed).map_err(|e| e.to_string())?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(args.draw_seed);
    let envs: Vec<_> = (0..args.objects)
        .map(|_| {
            let class = rng::index(&mut rng, 2) as u8;
            bench.draw_environment(class)
        })
        .collect();
    let mut correct = 0;
    for (i, env) in envs.iter().enumerate() {
        let mut series = SimSeries::new();
        bench
            .rollout(env, &read.learned.action, i as u64 + 1, &mut series)
            .map_err(|e| format!("object {i}: {e}"))?;
        if let Some(dir) = &args.write_series {
            recorded::write_csv(&dir.join(format!("object_{i:03}.csv")), &series, &s.plan())?;
        }
        let (c, words) = read.verdict(&series).map_err(|e| format!("object {i}: {e}"))?;
        let ok = c.class == Some(env.class);
        correct += usize::from(ok);
        println!(
            "object {i:3}: {} = {:8.3}{}, true class {}: {words} {}",
            s.scenario().case.factor.name(),
            env.factor,
            s.scenario().case.factor.unit(),
            env.class,
            if ok { "ok" } else { "WRONG" }
        );
    }
    println!("accuracy: {correct}/{} = {:.3}", args.objects, correct as f64 / args.objects as f64);
    Ok(())
}
