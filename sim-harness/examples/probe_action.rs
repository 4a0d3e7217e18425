//! Scores hand-written actions on fresh held-out objects, as the learner's final action is
//! scored (256 objects in batches of 64): for exploring which motions reveal a factor.
//!
//! `cargo run --release -p causal-probe-sim --example probe_action -- CASE|SCENARIO.toml dx1 dy1 dz1 dx2 dy2 dz2 dx3 dy3 dz3 lead ...`
//! (any number of 10-number actions after the case: 9 displacements, m, and the contact lead,
//! rad, `inf` for a stiff arm). `PROBE_DUMP=1` prints every object's factor, class and end position.
use causal_probe_core::fault::FaultCounts;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::runner::evaluate_heldout;
use causal_probe_sim::scenario::{Factor, Scenario, case_file};
use causal_probe_sim::{SimAction, SimLearned};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let file = match args.first().map(String::as_str) {
        Some(path) if path.ends_with(".toml") => PathBuf::from(path),
        Some("friction") => case_file(Factor::Friction),
        Some("gravity") => case_file(Factor::Gravity),
        _ => case_file(Factor::Mass),
    };
    let numbers: Vec<f32> = args.iter().skip(1).map(|a| a.parse().expect("a number")).collect();
    let s = Scenario::load(&file).and_then(Scenario::resolve).expect("scenario");
    for (k, a) in numbers.chunks_exact(10).enumerate() {
        let action = SimAction {
            steps: [[a[0], a[1], a[2]], [a[3], a[4], a[5]], [a[6], a[7], a[8]]],
            lead: a[9],
        };
        let learned = SimLearned {
            action,
            ..SimLearned::default()
        };
        let mut bench = SimBench::new(&s, 1000 + k as u64).expect("bench");
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut faults = FaultCounts::ZERO;
        let h = evaluate_heldout(&mut bench, &learned, &s, &mut rng, &mut faults).expect("held-out");
        let mut ends: Vec<(f64, u8, f32, f32)> = h
            .environments
            .iter()
            .zip(&h.series)
            .map(|(e, sr)| {
                let last = sr.samples().last().copied().unwrap_or_default();
                (e.factor, e.class, last[0], last[2])
            })
            .collect();
        ends.sort_by(|a, b| a.0.total_cmp(&b.0));
        let sc = h.score.unwrap_or_default();
        println!(
            "action {k} {:?} lead {}: held-out R {:.3} F {:.3} S {:.3} acc {:.3} failed {}",
            action.steps,
            action.lead,
            sc.reward,
            sc.f1.unwrap_or(0.0),
            sc.silhouette,
            h.accuracy.unwrap_or(0.0),
            faults.failed_trials
        );
        if let Some(why) = bench.last_failure() {
            println!("  last failed trial: {why}");
        }
        if std::env::var_os("PROBE_DUMP").is_some() {
            for (f, c, x, z) in &ends {
                println!("  end {f:.3} {c} {x:.4} {z:.4}");
            }
        }
        if ends.is_empty() {
            continue;
        }
        for q in [
            0,
            ends.len() / 4,
            ends.len() / 2 - 1,
            ends.len() / 2,
            3 * ends.len() / 4,
            ends.len() - 1,
        ] {
            let (f, c, x, z) = ends[q];
            println!("  factor {f:7.3} class {c}: final x {x:.3} z {z:.3}");
        }
    }
}
