//! Runs trials with the monitor's default limits (and variants), fault-free and with a stuck
//! joint or an encoder offset in every trial, and counts what the monitor flags: the false
//! alarm and detection rates of docs/faults.md.
//!
//! `cargo run --release -p causal-probe-sim --example monitor_check -- [RANDOM_ACTIONS] [results.json ...]`
use causal_probe_core::batch::Environments;
use causal_probe_core::fault::{FaultCounts, MonitorLimits};
use causal_probe_core::trial::{ExecOptions, Executor, TrialError};
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::inject::FaultyRig;
use causal_probe_sim::report;
use causal_probe_sim::scenario::FaultsConfig;
use causal_probe_sim::scenario::{Factor, Scenario, case_file};
use causal_probe_sim::world::World;
use causal_probe_sim::{SAMPLES, SimAction, SimSeries, WAYPOINTS};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let random: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(40);
    let mut learned = Vec::new();
    for f in args.iter().skip(1) {
        let r = report::read_results(std::path::Path::new(f)).expect("results");
        for run in &r.runs {
            for l in [&run.final_best, &run.best_ever].into_iter().flatten() {
                learned.push(report::learned_from_json(l).expect("learned").action);
            }
        }
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
    let mut actions: Vec<SimAction> = (0..random).map(|_| SimAction::uniform(&mut rng, -0.5, 0.5)).collect();
    let n_random = actions.len();
    actions.extend(learned);
    let variants: [(&str, MonitorLimits); 2] = [
        ("default", MonitorLimits::default()),
        (
            "default without the contact gate",
            MonitorLimits {
                contact_clearance: 0.0,
                ..MonitorLimits::default()
            },
        ),
    ];
    println!(
        "{n_random} random actions, {} learned; 16 environments each",
        actions.len() - n_random
    );
    println!("| case | monitor | fault-free trials flagged | stuck joint detected | encoder offset 0.5 rad detected |");
    println!("| --- | --- | --- | --- | --- |");
    for factor in [Factor::Mass, Factor::Friction, Factor::Gravity] {
        let s = Scenario::load(&case_file(factor)).and_then(Scenario::resolve).expect("scenario");
        let mut bench = SimBench::new(&s, 3).expect("bench");
        bench.draw(16).expect("draw");
        let envs = bench.environments().to_vec();
        for (name, limits) in variants {
            let options = ExecOptions {
                monitor: limits,
                ..*bench.executor().options()
            };
            let exec = Executor::new::<WAYPOINTS, SAMPLES>(bench.arm(), bench.plan(), options).expect("executor");
            let mut counts = Vec::new();
            for fault in ["", "stuck_joint=1", "encoder_offset=1"] {
                let mut cfg = FaultsConfig::default();
                if !fault.is_empty() {
                    cfg.set(fault).expect("fault");
                    cfg.encoder_offset_rad = 0.5;
                }
                let flagged: Vec<Option<String>> = actions
                    .par_iter()
                    .flat_map_iter(|a| envs.iter().map(move |e| (a, e)))
                    .map(|(a, e)| {
                        let world = World::new(bench.spec().clone(), e.params);
                        let mut rig = FaultyRig::new(world, &cfg, e.seed, exec.ticks(), 1.0 / 240.0);
                        let mut noise = Xoshiro256PlusPlus::seed_from_u64(e.seed);
                        let mut out = SimSeries::new();
                        match exec.execute(&mut rig, a, &mut noise, &mut out, &mut FaultCounts::default()) {
                            Err(TrialError::Monitor(m)) => Some(format!("{:?}", m.check)),
                            Err(e) => Some(format!("{e}")),
                            Ok(_) => None,
                        }
                    })
                    .collect();
                let hits = flagged.iter().filter(|f| f.is_some()).count();
                let example = flagged.iter().flatten().next().cloned().unwrap_or_default();
                counts.push(format!("{hits} / {} {example}", flagged.len()));
            }
            println!("| {} | {name} | {} | {} | {} |", factor.name(), counts[0], counts[1], counts[2]);
        }
    }
}
