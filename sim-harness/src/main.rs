//! `causal-probe`: run the heap-free learner on the simulated planetary bench, reproduce the
//! paper's Tables 2-4, classify new objects with a learned action, and report the core's
//! resource budget and the bench's speed.

mod commands;

use causal_probe_sim::output;
use clap::{Parser, Subcommand};
use commands::{Failure, bench, budget as budget_cmd, calibrate, classify, factors, flight, plant, replay, reproduce, run, target};
use std::process::ExitCode;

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

#[derive(Subcommand)]
enum Command {
    /// Run S seeds of the learner and report final, last-iteration mean and held-out scores.
    Run(run::RunArgs),
    /// The paper's Tables 2-4: 3 cases x 10/20/40/60 actions, beside the paper's numbers.
    Reproduce(reproduce::ReproduceArgs),
    /// A two-factor case learned without labels, one action per factor (hierarchically), each
    /// scored on held-out objects against both factors' true classes.
    Factors(factors::FactorsArgs),
    /// Classify objects with a learned action and its centroids: K new random ones, or
    /// series recorded elsewhere (a CSV, a flight recorder's MCAP).
    Classify(classify::ClassifyArgs),
    /// Fit and score, per seed, the map from one trial of the learned action to the factor's
    /// value (calibration.json, which classify then reads).
    Calibrate(calibrate::CalibrateArgs),
    /// Re-simulate a seed's final action in some of its held-out environments and write an
    /// MCAP file (Foxglove's schemas) of every tick: arm, cubes, joints, contacts, readings.
    Replay(replay::ReplayArgs),
    /// The core's RAM per structure and the measured stack use of a learner run.
    Budget(budget_cmd::BudgetArgs),
    /// Run a core workload for instruction counting under callgrind (docs/budget.md).
    #[command(hide = true)]
    Workload(budget_cmd::WorkloadArgs),
    /// Rollouts/s, physics steps/s, share of time in the physics step, time to score an action.
    Bench(bench::BenchArgs),
    /// Serve one simulated rover over a HIL link (a Unix socket or TCP; docs/hil.md).
    Plant(plant::PlantArgs),
    /// Run the learner over a HIL link to a plant; writes the same outputs as `run`.
    Flight(flight::FlightArgs),
    /// Run the flight firmware on an emulated Cortex-M7 (qemu-system-arm) against the simulated
    /// plant; writes the same outputs as `run`, and target.json with its budget there.
    Target(target::TargetArgs),
}

/// On SIGINT or SIGTERM: wait for the file being written, say how to go on (for a command
/// that `--resume` continues), exit 130.
fn exit_cleanly_on_signals(resumable: bool) {
    let handler = move || {
        let _no_more_writes = output::hold_writes();
        if resumable {
            eprintln!(
                "interrupted: every file written is complete; results.json holds the finished seeds. Run the same command with --resume to go on."
            );
        } else {
            eprintln!("interrupted: every file written is complete.");
        }
        std::process::exit(130);
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        eprintln!("warning: cannot install the signal handler: {e}");
    }
}

fn main() -> ExitCode {
    // Exit codes: 0 done, 1 any error (bad flag, bad scenario, failed run), 3 outputs written
    // but some seed is not a result (stopped on faults, or no held-out score), 130 interrupted.
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::FAILURE } else { ExitCode::SUCCESS };
        }
    };
    // A closed stdout (`causal-probe ... | head`) ends the program as it ends any Unix tool,
    // instead of a panic at the next print; every output file is written atomically, so what
    // was written is whole (and `--resume` goes on with a run). Not for the HIL commands: a
    // write to a Unix socket whose peer is gone would then kill them too, where it is a link
    // error with a bounded response (docs/hil.md).
    if !matches!(cli.command, Command::Plant(_) | Command::Flight(_) | Command::Target(_)) {
        sigpipe::reset();
    }
    exit_cleanly_on_signals(matches!(cli.command, Command::Run(_) | Command::Reproduce(_) | Command::Flight(_)));
    let result = match cli.command {
        Command::Run(a) => run::execute(&a),
        Command::Reproduce(a) => reproduce::execute(&a),
        Command::Factors(a) => factors::execute(&a),
        Command::Classify(a) => classify::execute(&a),
        Command::Calibrate(a) => calibrate::execute(&a),
        Command::Replay(a) => replay::execute(&a),
        Command::Budget(a) => budget_cmd::execute(&a),
        Command::Workload(a) => budget_cmd::workload(&a),
        Command::Bench(a) => bench::execute(&a),
        Command::Plant(a) => plant::execute(&a),
        Command::Flight(a) => flight::execute(&a),
        Command::Target(a) => target::execute(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Error(e)) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
        Err(Failure::Incomplete(why)) => {
            eprintln!("incomplete: the outputs are written, but not every seed is a result: {why}; `--resume` runs those seeds again");
            ExitCode::from(3)
        }
    }
}
