//! `causal-probe`: run the heap-free learner on the simulated planetary bench, reproduce the
//! paper's Tables 2-4, classify new objects with a learned action, and report the core's
//! resource budget and the bench's speed.

use causal_probe_core::classify::classify;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{Environments, TrialOutcome};
use causal_probe_core::kmeans::{self, Clustering, KMeansOptions};
use causal_probe_core::rng;
use causal_probe_core::score;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::phases::{PHASES, PhaseTimer, PhaseTimes};
use causal_probe_sim::report::{self, TableRow};
use causal_probe_sim::runner::{self, SeedResult};
use causal_probe_sim::scenario::{Factor, Scenario, case_file};
use causal_probe_sim::world::World;
use causal_probe_sim::{ENVIRONMENTS, SAMPLES, SimAction, SimSeries, WAYPOINTS, budget, plot};
use causal_probe_sim::{checkpoint, output};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "causal-probe",
    version,
    about = "Interaction-based causal learning for a planetary rover arm, on a simulated bench"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Case {
    Mass,
    Friction,
    Gravity,
}

impl From<Case> for Factor {
    fn from(c: Case) -> Self {
        match c {
            Case::Mass => Factor::Mass,
            Case::Friction => Factor::Friction,
            Case::Gravity => Factor::Gravity,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Profile {
    /// 1 mm sensor and the measured best learner options (the scenario file as it is).
    Default,
    /// Exact positions and the paper's method as docs/scenario.md fixes it (no options beyond it).
    Paper,
}

#[derive(clap::Args, Clone)]
struct ScenarioArgs {
    /// Test case (its scenario file in assets/scenarios).
    #[arg(long, value_enum, default_value = "mass")]
    case: Case,
    /// A scenario file to use instead of the case's shipped one.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Sensor profile.
    #[arg(long, value_enum, default_value = "default")]
    profile: Profile,
    /// Turn off the exact speed shortcut (untouched rollouts answered from a cube-only world).
    #[arg(long)]
    no_shortcuts: bool,
    /// Inject faults: NAME=VALUE, repeatable, over the scenario's `[faults]` (for example
    /// `--fault sensor_dropout=0.02 --fault timeout=0.005`; docs/faults.md lists the names).
    #[arg(long = "fault", value_name = "NAME=VALUE")]
    faults: Vec<String>,
}

/// Learning flags (of `run`), over the scenario file's `[learning]`.
#[derive(clap::Args, Clone, Default)]
struct LearningArgs {
    /// Actions per iteration.
    #[arg(long)]
    actions: Option<usize>,
    /// CEM iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// Environments per action (even).
    #[arg(long)]
    envs: Option<usize>,
    /// Carry the best action so far into every iteration (default profile: on).
    #[arg(long, overrides_with = "no_keep_best")]
    keep_best: bool,
    /// Do not carry the best action so far into later iterations.
    #[arg(long)]
    no_keep_best: bool,
    /// No CEM update after an iteration where every action tied (default profile: on).
    #[arg(long, overrides_with = "no_hold_uninformative")]
    hold_uninformative: bool,
    /// Update the CEM after every iteration, even when every action tied.
    #[arg(long)]
    no_hold_uninformative: bool,
    /// Actions in the first iteration (the larger of this and --actions; 0 = --actions).
    #[arg(long)]
    first_actions: Option<usize>,
    /// Score the best K actions of each iteration again on fresh environments (0 = off).
    #[arg(long)]
    rescore: Option<usize>,
}

/// Flags of `reproduce`.
#[derive(clap::Args)]
struct ReproduceArgs {
    /// Seeds per row.
    #[arg(long, default_value_t = 16)]
    seeds: u64,
    /// Output folder.
    #[arg(long, default_value = "out/reproduce")]
    out: PathBuf,
    /// Cases to run.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["mass", "friction", "gravity"])]
    cases: Vec<Case>,
    /// Actions per iteration, one row each.
    #[arg(long, value_delimiter = ',', default_values_t = [10usize, 20, 40, 60])]
    actions: Vec<usize>,
    /// Profiles to run.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["default", "paper"])]
    profiles: Vec<Profile>,
    /// CEM iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// Keep the seeds an earlier run already wrote to OUT (same scenario, same version)
    /// and run only the missing ones: the same numbers as one uninterrupted run.
    #[arg(long)]
    resume: bool,
    /// Run the default profile with this learner `rescore` (rows and figures are then
    /// labelled `rescore` instead of `default`; docs/results.md).
    #[arg(long)]
    rescore: Option<usize>,
}

#[derive(Subcommand)]
enum Command {
    /// Run S seeds of the learner and report final, last-iteration mean and held-out scores.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        learning: LearningArgs,
        /// Seeds 0..S.
        #[arg(long, default_value_t = 4)]
        seeds: u64,
        /// Output folder.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
        /// Keep the seeds an earlier run wrote to --out (results.json is rewritten after every
        /// seed) and run only the missing ones.
        #[arg(long)]
        resume: bool,
    },
    /// The paper's Tables 2-4: 3 cases x 10/20/40/60 actions, beside the paper's numbers.
    Reproduce(ReproduceArgs),
    /// Classify K new random objects with a learned action and its centroids.
    Classify {
        /// A results.json written by `run`.
        #[arg(long)]
        results: PathBuf,
        /// Objects to classify.
        #[arg(long, default_value_t = 32)]
        objects: usize,
        /// Which run (seed) of the file to use; default: the best held-out one.
        #[arg(long)]
        seed: Option<u64>,
        /// Seed of the new objects.
        #[arg(long, default_value_t = 1000)]
        draw_seed: u64,
    },
    /// The core's RAM per structure and the measured stack use of a learner run.
    Budget {
        /// Also write the report to this markdown file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a core workload for instruction counting under callgrind (docs/budget.md).
    #[command(hide = true)]
    Workload {
        /// `score` (one scored action) or `trial` (one 600-tick trial on the kinematic rig).
        what: String,
        /// Repetitions.
        #[arg(long, default_value_t = 100)]
        reps: u32,
    },
    /// Rollouts/s, physics steps/s, share of time in the physics step, time to score an action.
    Bench {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Rollouts to time.
        #[arg(long, default_value_t = 64)]
        rollouts: usize,
        /// Also time the final learned actions of these results.json files (each in 16 fresh
        /// environments, one thread), tick by tick, by phase of the trial.
        #[arg(long, num_args = 1..)]
        learned: Vec<PathBuf>,
    },
}

/// On SIGINT or SIGTERM: wait for the file being written, say how to go on, exit 130.
fn exit_cleanly_on_signals() {
    let handler = || {
        let _no_more_writes = output::hold_writes();
        eprintln!(
            "interrupted: every file written is complete; results.json holds the finished seeds. Run the same command with --resume to go on."
        );
        std::process::exit(130);
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        eprintln!("warning: cannot install the signal handler: {e}");
    }
}

fn main() -> ExitCode {
    exit_cleanly_on_signals();
    // Exit codes: 0 done, 1 any error (bad flag, bad scenario, failed run), 130 interrupted.
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::FAILURE } else { ExitCode::SUCCESS };
        }
    };
    let result = match cli.command {
        Command::Run {
            scenario,
            learning,
            seeds,
            out,
            resume,
        } => cmd_run(&scenario, &learning, seeds, &out, resume),
        Command::Reproduce(args) => cmd_reproduce(&args),
        Command::Classify {
            results,
            objects,
            seed,
            draw_seed,
        } => cmd_classify(&results, objects, seed, draw_seed),
        Command::Budget { out } => cmd_budget(out.as_deref()),
        Command::Bench {
            scenario,
            rollouts,
            learned,
        } => cmd_bench(&scenario, rollouts, &learned),
        Command::Workload { what, reps } => match what.as_str() {
            "score" => {
                println!("{}", budget::workload::scored_actions(reps));
                Ok(())
            }
            "trial" => {
                println!("{}", budget::workload::trials(reps));
                Ok(())
            }
            "kmeans-cap" => {
                println!("{}", budget::workload::kmeans_cap(reps));
                Ok(())
            }
            other => Err(format!("workload `{other}`: expected `score`, `trial` or `kmeans-cap`")),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `n thing` or `n things`.
fn plural(n: u64, thing: &str) -> String {
    if n == 1 { format!("1 {thing}") } else { format!("{n} {thing}s") }
}

/// A `--flag` / `--no-flag` pair: `Some(true)`, `Some(false)`, or `None` (the file decides).
fn switch(yes: bool, no: bool) -> Option<bool> {
    match (yes, no) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}

fn load_scenario(a: &ScenarioArgs, l: &LearningArgs) -> Result<Scenario, String> {
    let path = a.scenario.clone().unwrap_or_else(|| case_file(a.case.into()));
    let mut s = Scenario::load(&path).map_err(|e| e.to_string())?;
    if let Some(m) = l.actions {
        s.learning.actions = m;
    }
    if let Some(i) = l.iterations {
        s.learning.iterations = i;
    }
    if let Some(n) = l.envs {
        s.learning.environments = n;
    }
    if let Some(v) = switch(l.keep_best, l.no_keep_best) {
        s.learning.keep_best = v;
    }
    if let Some(v) = switch(l.hold_uninformative, l.no_hold_uninformative) {
        s.learning.hold_when_uninformative = v;
    }
    if let Some(v) = l.first_actions {
        s.learning.first_actions = v;
    }
    if let Some(v) = l.rescore {
        s.learning.rescore = v;
    }
    if a.no_shortcuts {
        s.world.share_untouched = false;
    }
    if a.profile == Profile::Paper {
        s.paper_faithful();
    }
    for f in &a.faults {
        s.faults.set(f)?;
    }
    // Flags override the file: validate again, naming the flag's field.
    s.validate().map_err(|e| format!("{e} (after command-line flags)"))?;
    Ok(s)
}

/// A progress bar on a terminal; elsewhere (a log, CI) a line every 10 s: done, total, ETA.
fn progress(total: u64, what: &str) -> ProgressBar {
    use std::io::IsTerminal as _;
    if !std::io::stderr().is_terminal() {
        let pb = ProgressBar::hidden();
        pb.set_length(total);
        let (bar, what) = (pb.clone(), what.to_string());
        std::thread::spawn(move || progress_lines(&bar, &what));
        return pb;
    }
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} rollouts, eta {eta}") {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb
}

/// Prints `bar`'s progress every 10 s until it finishes (for output that is not a terminal).
fn progress_lines(bar: &ProgressBar, what: &str) {
    let started = Instant::now();
    loop {
        for _ in 0..100 {
            std::thread::sleep(std::time::Duration::from_millis(100));
            if bar.is_finished() {
                return;
            }
        }
        let (done, total) = (bar.position(), bar.length().unwrap_or(0));
        let secs = started.elapsed().as_secs_f64();
        let eta = if done > 0 {
            secs * (total.saturating_sub(done)) as f64 / done as f64
        } else {
            f64::NAN
        };
        eprintln!("{what}: {done}/{total} rollouts, {secs:.0} s elapsed, eta {eta:.0} s");
    }
}

/// Runs seeds `0..seeds`, reusing the results in `earlier` for the seeds it holds; with a
/// `checkpoint` folder, rewrites its results.json after every new seed.
fn run_seeds_after(
    s: &Scenario,
    seeds: u64,
    label: &str,
    earlier: Vec<SeedResult>,
    checkpoint: Option<&Path>,
) -> Result<Vec<SeedResult>, String> {
    let asset = runner::load_asset(s).map_err(|e| e.to_string())?;
    let l = &s.learning;
    let o = s.learner_options();
    let per_seed = rollouts_per_seed(s);
    let missing = (0..seeds).filter(|k| !earlier.iter().any(|r| r.seed == *k)).count() as u64;
    let pb = progress(per_seed * missing, label);
    let mut earlier = earlier;
    let mut results = Vec::new();
    for seed in 0..seeds {
        if let Some(i) = earlier.iter().position(|r| r.seed == seed) {
            results.push(earlier.swap_remove(i));
            continue;
        }
        let on_iteration =
            |r: &causal_probe_core::learner::IterationRecord| pb.inc((o.evaluations_in(r.iteration as usize) * l.environments) as u64);
        let r = runner::run_seed(s, &asset, seed, on_iteration).map_err(|e| format!("seed {seed}: {e}"))?;
        pb.inc(l.heldout_environments as u64);
        results.push(r);
        if let Some(dir) = checkpoint {
            checkpoint::write(dir, s, &results)?;
        }
    }
    pb.finish_and_clear();
    Ok(results)
}

fn dt_sample(s: &Scenario) -> f64 {
    1.0 / s.trial.sample_hz
}

fn write_run_outputs(s: &Scenario, results: &[SeedResult], out: &Path, title: &str) -> Result<(), String> {
    output::prepare_dir(out)?;
    checkpoint::write(out, s, results)?;
    report::write(
        &out.join("history.csv"),
        &report::history_csv(s, results).map_err(|e| format!("history.csv: {e}"))?,
    )?;
    let curve = runner::mean_curve(results, s.learning.iterations);
    plot::reward_curves(
        &out.join("reward_curve"),
        title,
        &[(format!("{} actions", s.learning.actions), curve)],
    )?;
    // (Seeds read back by `reproduce --resume` have no held-out series to plot.)
    if let Some(best) = results
        .iter()
        .filter(|r| r.heldout.score.is_some() && !r.heldout.series.is_empty())
        .max_by(|a, b| {
            let ra = a.heldout.score.map_or(f32::MIN, |x| x.reward);
            let rb = b.heldout.score.map_or(f32::MIN, |x| x.reward);
            ra.total_cmp(&rb)
        })
    {
        let classes: Vec<u8> = best.heldout.environments.iter().map(|e| e.class).collect();
        let series = report::series_for_plot(&best.heldout.series, &best.heldout.labels, &classes);
        let t = format!("{title}: seed {} best action on {} held-out objects", best.seed, series.len());
        plot::clustered_series(&out.join("clustered_series"), &t, &series, dt_sample(s))?;
    }
    Ok(())
}

fn cmd_run(a: &ScenarioArgs, l: &LearningArgs, seeds: u64, out: &Path, resume: bool) -> Result<(), String> {
    if seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let s = load_scenario(a, l)?;
    output::prepare_dir(out)?;
    let earlier = if resume {
        checkpoint::earlier_seeds(&out.join("results.json"), &s, seeds)?
    } else {
        Vec::new()
    };
    let started = Instant::now();
    println!(
        "causal-probe run: case {} ({}), {} actions x {} iterations x {} environments, sensor resolution {} m, {}",
        s.case.name,
        s.source.as_ref().map_or("built-in".into(), |p| p.display().to_string()),
        s.learning.actions,
        s.learning.iterations,
        s.learning.environments,
        s.sensor.resolution,
        plural(seeds, "seed")
    );
    if s.faults.enabled() {
        println!("injecting faults: {:?}", s.faults);
    }
    let results = run_seeds_after(&s, seeds, &format!("{} {}", s.case.name, s.learning.actions), earlier, Some(out))?;
    print!("{}", report::seeds_table(&results));
    let title = format!(
        "{}: {} actions per iteration, {}",
        s.case.name,
        s.learning.actions,
        plural(seeds, "seed")
    );
    write_run_outputs(&s, &results, out, &title)?;
    let rollouts: u64 = results.iter().map(|r| r.rollouts).sum();
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{rollouts} rollouts in {secs:.1} s ({:.0} rollouts/s); wrote {}/{{results.json, history.csv, reward_curve.png/svg, clustered_series.png/svg}}",
        rollouts as f64 / secs,
        out.display()
    );
    Ok(())
}

/// The label of a reproduction's rows and figures: `paper`, `default`, or `rescore` for the
/// default profile with `--rescore`.
fn profile_label(profile: Profile, rescore: Option<usize>) -> &'static str {
    match (profile, rescore) {
        (Profile::Paper, _) => "paper",
        (Profile::Default, Some(k)) if k > 0 => "rescore",
        (Profile::Default, _) => "default",
    }
}

/// The scenario of one reproduction row.
fn row_scenario(
    case: Case,
    profile: Profile,
    actions: usize,
    iterations: Option<usize>,
    rescore: Option<usize>,
) -> Result<Scenario, String> {
    let args = ScenarioArgs {
        case,
        scenario: None,
        profile,
        no_shortcuts: false,
        faults: Vec::new(),
    };
    let learning = LearningArgs {
        actions: Some(actions),
        iterations,
        rescore: if profile == Profile::Paper { None } else { rescore },
        ..LearningArgs::default()
    };
    load_scenario(&args, &learning)
}

/// Rollouts of one seed of `s` (learning and held-out).
fn rollouts_per_seed(s: &Scenario) -> u64 {
    let (l, o) = (&s.learning, s.learner_options());
    ((1..=l.iterations).map(|i| o.evaluations_in(i)).sum::<usize>() * l.environments + l.heldout_environments) as u64
}

/// Prints the rollouts a reproduction will run and a time bound from a quick measurement of
/// full rollouts on this machine (the untouched-cube shortcut makes many rollouts cheaper).
fn print_estimate(rows: &[Scenario], seeds: u64) -> Result<(), String> {
    let total: u64 = rows.iter().map(|s| rollouts_per_seed(s) * seeds).sum();
    let Some(first) = rows.first() else { return Ok(()) };
    let mut bench = SimBench::new(first, 99).map_err(|e| e.to_string())?;
    bench.draw(ENVIRONMENTS).map_err(|e| e.to_string())?;
    let push = SimAction {
        steps: [[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]],
    };
    let (mut series, mut classes) = (vec![SimSeries::new(); ENVIRONMENTS], vec![None; ENVIRONMENTS]);
    let mut outcomes = vec![TrialOutcome::default(); ENVIRONMENTS];
    let started = Instant::now();
    bench
        .run(&push, &mut series, &mut classes, &mut outcomes)
        .map_err(|e| e.to_string())?;
    let rate = ENVIRONMENTS as f64 / started.elapsed().as_secs_f64();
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

fn cmd_reproduce(args: &ReproduceArgs) -> Result<(), String> {
    let ReproduceArgs {
        seeds,
        ref out,
        ref cases,
        ref actions,
        ref profiles,
        iterations,
        resume,
        rescore,
    } = *args;
    if seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    output::prepare_dir(out)?;
    let mut planned = Vec::new();
    for &case in cases {
        for &profile in profiles {
            for &m in actions {
                planned.push(row_scenario(case, profile, m, iterations, rescore)?);
            }
        }
    }
    print_estimate(&planned, seeds)?;
    let started = Instant::now();
    let mut md = String::from("# causal-probe reproduction of Tables 2-4\n\n");
    md.push_str(&format!("Command: `causal-probe reproduce --seeds {seeds}`; R/F/S = mean over seeds of the best action of the last iteration; held-out = that action on fresh environments.\n\n"));
    for &case in cases {
        for &profile in profiles {
            let profile_name = match profile {
                Profile::Default => "default (1 mm sensor)",
                Profile::Paper => "paper-faithful (exact)",
            };
            let mut rows = Vec::new();
            let mut curves = Vec::new();
            for &m in actions {
                let s = row_scenario(case, profile, m, iterations, rescore)?;
                let label = format!("{} {} {m}", s.case.name, profile_label(profile, rescore));
                let sub = out.join(format!("{}-{}-{m}", s.case.name, profile_label(profile, rescore)));
                output::prepare_dir(&sub)?;
                let earlier = if resume {
                    checkpoint::earlier_seeds(&sub.join("results.json"), &s, seeds)?
                } else {
                    Vec::new()
                };
                let results = run_seeds_after(&s, seeds, &label, earlier, Some(&sub))?;
                write_run_outputs(&s, &results, &sub, &label)?;
                let row = TableRow {
                    actions: m,
                    final_rfs: runner::mean_final(&results),
                    heldout_rfs: runner::mean_heldout(&results),
                    seeds: results.len(),
                };
                println!(
                    "{label}: final R {:.3} F {:.3} S {:.3} | held-out R {:.3} F {:.3} S {:.3}",
                    row.final_rfs[0], row.final_rfs[1], row.final_rfs[2], row.heldout_rfs[0], row.heldout_rfs[1], row.heldout_rfs[2]
                );
                curves.push((format!("{m} actions"), runner::mean_curve(&results, s.learning.iterations)));
                rows.push(row);
            }
            let factor: Factor = case.into();
            md.push_str(&format!("## {} — {profile_name}\n\n", factor.name()));
            md.push_str(&report::markdown_table(factor, "causal-probe", &rows));
            md.push('\n');
            let stem = out.join(format!("curves-{}-{}", factor.name(), profile_label(profile, rescore)));
            plot::reward_curves(&stem, &format!("{} ({profile_name})", factor.name()), &curves)?;
            md.push_str(&format!(
                "![{}]({}.png)\n\n",
                factor.name(),
                stem.file_name().map_or(String::new(), |f| f.to_string_lossy().into_owned())
            ));
        }
    }
    let secs = started.elapsed().as_secs_f64();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    md.push_str(&format!(
        "Wall time: {secs:.0} s on {} threads ({cpu}).\n",
        rayon::current_num_threads()
    ));
    report::write(&out.join("results.md"), &md)?;
    print!("{md}");
    Ok(())
}

fn cmd_classify(path: &Path, objects: usize, seed: Option<u64>, draw_seed: u64) -> Result<(), String> {
    if objects == 0 {
        return Err("--objects must be at least 1".into());
    }
    let results = report::read_results(path)?;
    let mut s = results.scenario.clone();
    s.source = Some(case_file(s.case.factor));
    s.validate().map_err(|e| format!("{}: scenario inside: {e}", path.display()))?;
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
        ));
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
        "classifying {objects} new {} objects with seed {}'s learned action {:?}",
        s.case.name, run.seed, learned.action.steps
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
            "object {i:3}: {} = {:8.3}, true class {}, predicted {} (distances {:.3} / {:.3}) {}",
            s.case.name,
            env.factor,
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

fn cmd_budget(out: Option<&Path>) -> Result<(), String> {
    let md = budget::markdown();
    print!("{md}");
    if let Some(p) = out {
        report::write(p, &md)?;
    }
    Ok(())
}

fn cmd_bench(a: &ScenarioArgs, rollouts: usize, learned: &[PathBuf]) -> Result<(), String> {
    let s = load_scenario(a, &LearningArgs::default())?;
    let learned = learned_actions(learned)?;
    let mut bench = SimBench::new(&s, 7).map_err(|e| e.to_string())?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let actions: Vec<SimAction> = (0..rollouts)
        .map(|_| {
            let mut act = SimAction::default();
            for v in act.flat_mut() {
                *v = rng::uniform(&mut rng, -0.5, 0.5);
            }
            act
        })
        .collect();
    bench.draw(ENVIRONMENTS).map_err(|e| e.to_string())?;
    let envs = bench.environments().to_vec();
    // Single thread: full simulations, per-core rollouts/s and the physics share.
    let exec = *bench.executor();
    let mut physics = std::time::Duration::ZERO;
    let mut ticks = 0u64;
    let started = Instant::now();
    for (i, act) in actions.iter().enumerate() {
        let env = &envs[i % envs.len()];
        let mut world = World::new(bench.spec().clone(), env.params);
        let mut noise = Xoshiro256PlusPlus::seed_from_u64(i as u64);
        let mut out = SimSeries::new();
        if let Err(e) = exec.execute(&mut world, act, &mut noise, &mut out, &mut FaultCounts::default()) {
            println!("rollout {i} failed: {e}");
        }
        physics += world.physics_time;
        ticks += u64::from(world.tick());
    }
    let single = started.elapsed().as_secs_f64();
    // All threads: the bench's parallel batches, shortcut on (k = 0) and off (k = 1)
    // interleaved batch by batch so both see the same machine load.
    let mut plain = s.clone();
    plain.world.share_untouched = false;
    let mut plain_bench = SimBench::new(&plain, 7).map_err(|e| e.to_string())?;
    plain_bench.draw(ENVIRONMENTS).map_err(|e| e.to_string())?;
    let batches = rollouts.div_ceil(ENVIRONMENTS).max(1);
    let mut series = [vec![SimSeries::new(); ENVIRONMENTS], vec![SimSeries::new(); ENVIRONMENTS]];
    let mut classes = vec![None; ENVIRONMENTS];
    let mut outcomes = vec![TrialOutcome::default(); ENVIRONMENTS];
    let mut parallel = [0.0f64; 2];
    let mut mismatches = 0;
    for act in actions.iter().take(batches) {
        for (k, b) in [&mut bench, &mut plain_bench].into_iter().enumerate() {
            let started = Instant::now();
            b.run(act, &mut series[k], &mut classes, &mut outcomes).map_err(|e| e.to_string())?;
            parallel[k] += started.elapsed().as_secs_f64();
        }
        mismatches += usize::from(series[0] != series[1]);
    }
    let series = &series[0];
    // Scoring one action: k-means (4 restarts) + F1 + silhouette on 16 series.
    let opts = KMeansOptions::default();
    let mut cl = Clustering::<ENVIRONMENTS, 2, SAMPLES>::default();
    let reps = 2000;
    let started = Instant::now();
    for _ in 0..reps {
        kmeans::fit(series, &opts, &mut rng, &mut cl).map_err(|e| e.to_string())?;
        std::hint::black_box(score::score::<ENVIRONMENTS, SAMPLES>(series, cl.labels(), &classes, 0.3));
    }
    let scoring = started.elapsed().as_secs_f64() / f64::from(reps);
    let n = (batches * ENVIRONMENTS) as f64;
    println!("bench: case {}, {rollouts} random actions", s.case.name);
    println!(
        "  single thread:     {:.1} rollouts/s per core ({:.2} ms per full rollout)",
        rollouts as f64 / single,
        1e3 * single / rollouts as f64
    );
    println!("  physics steps:     {:.0} steps/s per core", ticks as f64 / single);
    println!(
        "  physics share:     {:.1}% of rollout time inside the physics step",
        100.0 * physics.as_secs_f64() / single
    );
    println!(
        "  {} threads:         {:.1} rollouts/s with the untouched shortcut, {:.1} without: x{:.2} ({batches} batches of {ENVIRONMENTS}; {mismatches} batches differ)",
        rayon::current_num_threads(),
        n / parallel[0],
        n / parallel[1],
        parallel[1] / parallel[0]
    );
    println!(
        "  score an action:   {:.1} us (k-means x4 restarts + F1 + silhouette, 16 x 50 x 3)",
        scoring * 1e6
    );
    if !learned.is_empty() {
        bench_phases(&bench, &learned)?;
    }
    Ok(())
}

/// The final learned actions stored in `files` (results.json), for `bench --learned`.
fn learned_actions(files: &[PathBuf]) -> Result<Vec<SimAction>, String> {
    let mut actions = Vec::new();
    for path in files {
        let results = report::read_results(path)?;
        for run in &results.runs {
            if let Some(l) = &run.final_best {
                let l = report::learned_from_json(l).map_err(|e| format!("{}: seed {}: {e}", path.display(), run.seed))?;
                actions.push(l.action);
            }
        }
    }
    if actions.is_empty() && !files.is_empty() {
        return Err("--learned: the files hold no learned action".into());
    }
    Ok(actions)
}

/// `bench --learned`: full rollouts of stored learned actions, their time by trial phase.
fn bench_phases(bench: &SimBench, actions: &[SimAction]) -> Result<(), String> {
    let (plan, exec) = (bench.plan(), *bench.executor());
    let hold_from = (plan.total_ticks(WAYPOINTS) - u64::from(plan.hold_ticks)) as u32;
    let mut times = PhaseTimes::default();
    let mut touches = Vec::new();
    let started = Instant::now();
    for act in actions {
        for env in bench.environments() {
            let mut world = World::new(bench.spec().clone(), env.params);
            let mut timer = PhaseTimer::new(&mut world, hold_from);
            let mut noise = Xoshiro256PlusPlus::seed_from_u64(env.seed);
            let mut out = SimSeries::new();
            if let Err(e) = exec.execute(&mut timer, act, &mut noise, &mut out, &mut FaultCounts::default()) {
                println!("  a learned action failed: {e}");
            }
            times.add(&timer.times);
            touches.push(timer.first_touch.unwrap_or(u32::MAX));
        }
    }
    let total = started.elapsed().as_secs_f64();
    let ticks: u64 = times.ticks.iter().sum();
    println!(
        "  learned actions:   {} actions x {} environments, {:.1} rollouts/s on one thread",
        actions.len(),
        bench.environments().len(),
        touches.len() as f64 / total
    );
    println!("  | phase | share of rollout time | share of ticks | us per tick |");
    println!("  | --- | --- | --- | --- |");
    for (k, name) in PHASES.iter().enumerate() {
        println!(
            "  | {name} | {:.1}% | {:.1}% | {:.1} |",
            100.0 * times.seconds[k] / total,
            100.0 * times.ticks[k] as f64 / ticks.max(1) as f64,
            1e6 * times.seconds[k] / times.ticks[k].max(1) as f64
        );
    }
    touches.sort_unstable();
    let at = |q: usize| {
        touches
            .get(touches.len() * q / 10)
            .map_or("-".into(), |t| if *t == u32::MAX { "never".into() } else { t.to_string() })
    };
    println!(
        "  first touch tick:  p10 {}, median {}, p90 {} (of {}); hold ticks with every body asleep: {:.1}%",
        at(1),
        at(5),
        at(9),
        plan.total_ticks(WAYPOINTS),
        100.0 * times.hold_all_asleep as f64 / times.hold.max(1) as f64
    );
    Ok(())
}
