//! `causal-probe bench`: rollouts/s, physics share, time to score an action; `--learned`:
//! where a learned action's rollout time goes, by phase of the trial.

use super::Failure;
use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario};
use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::kmeans::{self, Clustering, KMeansOptions};
use causal_probe_core::score;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::phases::{PHASES, PhaseTimer, PhaseTimes};
use causal_probe_sim::report;
use causal_probe_sim::scenario::{Physics, RunConfig};
use causal_probe_sim::world::World;
use causal_probe_sim::{ENVIRONMENTS, SAMPLES, SimAction, SimSeries, WAYPOINTS};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Flags of `bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub faults: FaultArgs,
    /// Rollouts to time.
    #[arg(long, default_value_t = 64)]
    pub rollouts: usize,
    /// Also time the final learned actions of these results.json files (each in 16 fresh
    /// environments, one thread), tick by tick, by phase of the trial.
    #[arg(long, num_args = 1..)]
    pub learned: Vec<PathBuf>,
}

/// Runs `bench`.
///
/// # Errors
/// A bad scenario or flag, an unreadable `--learned` file.
pub fn execute(args: &BenchArgs) -> Result<(), Failure> {
    let (a, rollouts, learned) = (&args.scenario, args.rollouts, &args.learned[..]);
    let s = load_scenario(a, &LearningArgs::default(), &args.faults)?;
    let learned = learned_actions(learned)?;
    let actions_of_files: Vec<SimAction> = learned.iter().flat_map(|(_, a)| a.iter().copied()).collect();
    let mut bench = SimBench::new(&s, 7).map_err(|e| e.to_string())?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let actions: Vec<SimAction> = (0..rollouts).map(|_| SimAction::uniform(&mut rng, -0.5, 0.5)).collect();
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
    // All threads: the bench's parallel batches, with the shortcuts and without.
    let batches = rollouts.div_ceil(ENVIRONMENTS).max(1);
    let mut parallel = Interleaved::default();
    let (series, classes) = parallel.add(&s, &actions[..batches.min(actions.len())])?;
    let series = &series[..];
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
    println!("bench: case {}, {rollouts} random actions", s.scenario().case.name);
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
        "  {} threads:         {:.1} rollouts/s with the untouched shortcut, {:.1} without: x{:.2} ({batches} batches of {ENVIRONMENTS}; {} batches differ)",
        rayon::current_num_threads(),
        n / parallel.seconds[0],
        n / parallel.seconds[1],
        parallel.seconds[1] / parallel.seconds[0],
        parallel.mismatches
    );
    println!(
        "  score an action:   {:.1} us (k-means x4 restarts + F1 + silhouette, 16 x 50 x 3)",
        scoring * 1e6
    );
    if !learned.is_empty() {
        bench_phases(&bench, &actions_of_files)?;
        bench_batched(&learned, a.physics)?;
    }
    Ok(())
}

/// The final learned actions stored in `files` (results.json), each file's with the scenario
/// it was learned on, for `bench --learned`.
pub fn learned_actions(files: &[PathBuf]) -> Result<Vec<(RunConfig, Vec<SimAction>)>, Failure> {
    let mut out = Vec::new();
    for path in files {
        let results = report::read_results(path)?;
        let mut actions = Vec::new();
        for run in &results.runs {
            if let Some(l) = &run.final_best {
                let l = report::learned_from_json(l).map_err(|e| format!("{}: seed {}: {e}", path.display(), run.seed))?;
                actions.push(l.action);
            }
        }
        out.push((report::scenario_of(&results, path)?, actions));
    }
    if out.iter().all(|(_, a)| a.is_empty()) && !files.is_empty() {
        return Err("--learned: the files hold no learned action".into());
    }
    Ok(out)
}

/// Batches timed side by side, with the exact shortcuts (0) and without (1), interleaved batch by
/// batch so both see the same machine load.
#[derive(Default)]
struct Interleaved {
    seconds: [f64; 2],
    rollouts: usize,
    mismatches: usize,
    shared: u64,
    branched: u64,
}

impl Interleaved {
    /// Runs each of `actions` as one batch of 16 environments of `config` (one draw, seed 7),
    /// with the shortcuts and without; returns the last batch's series and classes.
    fn add(&mut self, config: &RunConfig, actions: &[SimAction]) -> Result<(Vec<SimSeries>, Vec<Option<u8>>), Failure> {
        let plain = config.with(|p| p.world.share_untouched = false).map_err(|e| e.to_string())?;
        let mut fast = SimBench::new(config, 7).map_err(|e| e.to_string())?;
        let mut full = SimBench::new(&plain, 7).map_err(|e| e.to_string())?;
        let mut series = [vec![SimSeries::new(); ENVIRONMENTS], vec![SimSeries::new(); ENVIRONMENTS]];
        let mut classes = vec![None; ENVIRONMENTS];
        let mut outcomes = vec![TrialOutcome::default(); ENVIRONMENTS];
        for b in [&mut fast, &mut full] {
            b.draw(ENVIRONMENTS).map_err(|e| e.to_string())?;
        }
        for act in actions {
            for (k, b) in [&mut fast, &mut full].into_iter().enumerate() {
                let started = Instant::now();
                b.run(act, &mut series[k], &mut classes, &mut outcomes).map_err(|e| e.to_string())?;
                self.seconds[k] += started.elapsed().as_secs_f64();
            }
            self.mismatches += usize::from(series[0] != series[1]);
            self.rollouts += ENVIRONMENTS;
        }
        self.shared += fast.shared_counter().load(Ordering::Relaxed);
        self.branched += fast.branched_counter().load(Ordering::Relaxed);
        let [first, _] = series;
        Ok((first, classes))
    }
}

/// `bench --learned`: each file's learned actions run as the learner runs them, one batch of
/// 16 environments of their own case each, with the exact shortcuts (untouched rollouts,
/// branching at the first touch) and without. `--physics`, when given, replaces the files' own.
fn bench_batched(learned: &[(RunConfig, Vec<SimAction>)], physics: Option<Physics>) -> Result<(), Failure> {
    let mut t = Interleaved::default();
    for (config, actions) in learned {
        let config = config
            .with(|p| physics.into_iter().for_each(|ph| ph.apply(&mut p.world)))
            .map_err(|e| e.to_string())?;
        t.add(&config, actions)?;
    }
    let (rollouts, shared, branched) = (t.rollouts, t.shared, t.branched);
    println!(
        "  learned, batched:  {:.1} rollouts/s with the exact shortcuts, {:.1} without: x{:.2} ({rollouts} rollouts in batches of {ENVIRONMENTS} on their own cases, {} threads; {} batches differ)",
        rollouts as f64 / t.seconds[0],
        rollouts as f64 / t.seconds[1],
        t.seconds[1] / t.seconds[0],
        rayon::current_num_threads(),
        t.mismatches
    );
    println!(
        "  of those:          {shared} answered from cube-only worlds (untouched), {branched} branched at the first touch, {} in full (the first of each batch, and branches refused)",
        rollouts as u64 - shared - branched
    );
    Ok(())
}

/// `bench --learned`: full rollouts of stored learned actions, their time by trial phase.
pub fn bench_phases(bench: &SimBench, actions: &[SimAction]) -> Result<(), Failure> {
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
