//! `causal-probe target`: the flight firmware on an emulated Cortex-M7 (`qemu-system-arm`)
//! against the simulated plant, one emulator session per seed; writes the same outputs as
//! `run`, and target.json with what the work cost on the target (docs/target.md).

use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario, one_factor, plural};
use super::progress::Bars;
use super::{Failure, every_seed_a_result};
use causal_probe_link::session::{Budget, Cost};
use causal_probe_sim::link::faults::LinkFaultsConfig;
use causal_probe_sim::link::firmware::{self, ResetAt, TargetOptions, TargetSeed};
use causal_probe_sim::link::record::LinkRecorder;
use causal_probe_sim::study::outputs::{run_title, write_outputs};
use causal_probe_sim::study::seeds::{Start, run_seeds};
use causal_probe_sim::{output, report, runner};
use serde_json::json;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// QEMU's `-icount shift` the emulator runs with: an instruction takes 2^0 ns of virtual time.
const ICOUNT_SHIFT: u32 = 0;

/// Flags of `target`.
#[derive(clap::Args)]
pub struct TargetArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub learning: LearningArgs,
    /// Seeds 0..S, one emulator session each.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Output folder.
    #[arg(long, default_value = "out/target")]
    pub out: PathBuf,
    /// The firmware (scripts/firmware.sh builds it).
    #[arg(long, default_value = "target/firmware/thumbv7em-none-eabihf/release/causal-probe-firmware")]
    pub elf: PathBuf,
    /// The emulator.
    #[arg(long, default_value = "qemu-system-arm")]
    pub qemu: PathBuf,
    /// Longest wall time of one seed (s).
    #[arg(long, default_value_t = 14_400)]
    pub timeout_s: u64,
    /// Inject link faults at the plant: NAME=VALUE, repeatable (as `plant --link-fault`).
    #[arg(long = "link-fault", value_name = "NAME=VALUE")]
    pub link_faults: Vec<String>,
    /// Kill the emulator this many seconds into each seed and start it again (a board reset).
    #[arg(long, conflicts_with = "reset_after_checkpoint")]
    pub reset_after_s: Option<f64>,
    /// Kill the emulator of each seed once its board kept its first checkpoint, and start it
    /// again (a board reset that always has a checkpoint to resume from).
    #[arg(long)]
    pub reset_after_checkpoint: bool,
    /// A checkpoint in non-volatile storage after every this many learner requests (0: none).
    #[arg(long, default_value_t = 64)]
    pub checkpoint_every: u32,
    /// The firmware's longest wait for a byte of the link (ms of the board's clock, which under
    /// `-icount` runs slower than the wall clock): the tick deadline.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u16).range(1..))]
    pub reply_timeout_ms: u16,
    /// Keep the seeds an earlier (or killed) `target` run in `--out` finished, and resume a
    /// seed it left unfinished from the checkpoint its board kept in storage.
    #[arg(long)]
    pub resume: bool,
    /// Real time on the board: each control tick waits for the board's timer (SysTick wraps
    /// once per period) and the monitor checks the periods it measured; the plant stays
    /// lock-stepped, so the results are those of `run` unless a period overran.
    #[arg(long)]
    pub realtime: bool,
    /// Record the plant's side of every seed's link to this MCAP file (every frame, the faults
    /// injected and detected, the handshakes), as `plant --record`.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// Runs `target`.
///
/// # Errors
/// A bad scenario or flag, an emulator or firmware that is missing, a failed seed.
pub fn execute(args: &TargetArgs) -> Result<(), Failure> {
    if args.seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let reset = match args.reset_after_s {
        Some(s) if !(s.is_finite() && s > 0.0 && s < 1e6) => return Err(format!("--reset-after-s {s}: must be in (0, 1e6)").into()),
        Some(s) => Some(ResetAt::Elapsed(Duration::from_secs_f64(s))),
        None if args.reset_after_checkpoint && args.checkpoint_every == 0 => {
            return Err("--reset-after-checkpoint with --checkpoint-every 0: the board keeps no checkpoint".into());
        }
        None => args.reset_after_checkpoint.then_some(ResetAt::FirstCheckpoint),
    };
    // The emulator runs in each seed's folder: the firmware's path must not be relative.
    let elf = std::fs::canonicalize(&args.elf)
        .ok()
        .filter(|p| p.is_file())
        .ok_or_else(|| format!("--elf {}: no such firmware (build it with scripts/firmware.sh)", args.elf.display()))?;
    let s = load_scenario(&args.scenario, &args.learning, &FaultArgs::default())?;
    one_factor(&s, "target")?;
    firmware::fits_the_board(&s)?;
    output::prepare_dir(&args.out)?;
    let opts = TargetOptions {
        qemu: args.qemu.clone(),
        elf,
        work: args.out.join("sessions"),
        timeout: Duration::from_secs(args.timeout_s),
        link_faults: LinkFaultsConfig::parse(&args.link_faults)?,
        reset,
        checkpoint_every: args.checkpoint_every,
        reply_timeout_ms: args.reply_timeout_ms,
        realtime: args.realtime,
        resume: args.resume,
        record: args
            .record
            .as_deref()
            .map(|p| LinkRecorder::create(p, Instant::now()))
            .transpose()?
            .map(|r| Arc::new(Mutex::new(r))),
    };
    let asset = runner::load_asset(s.scenario()).map_err(|e| e.to_string())?;
    println!(
        "causal-probe target: case {} on an emulated Cortex-M7 (mps2-an500), {} actions x {} iterations x {} environments, {}",
        s.scenario().case.name,
        s.scenario().learning.actions,
        s.scenario().learning.iterations,
        s.scenario().learning.environments,
        plural(args.seeds, "seed")
    );
    let mut sessions: Vec<TargetSeed> = Vec::new();
    let label = format!("{} {} on the target", s.scenario().case.name, s.scenario().learning.actions);
    let start = Start::in_dir(&args.out, &s, args.seeds, args.resume)?;
    let all: Vec<u64> = (0..args.seeds).collect();
    let (results, plot) = run_seeds(&s, &all, &label, &Bars::default(), start, &args.out, |seed, on_iteration| {
        let t = firmware::run_seed(&s, &asset, seed, &opts, on_iteration)?;
        let result = t.result.clone();
        sessions.push(t);
        Ok(result)
    })?;
    if let Some(r) = opts.record.and_then(|r| Arc::into_inner(r)?.into_inner().ok()) {
        r.finish()?;
    }
    print!("{}", report::seeds_table(s.scenario(), &results));
    for t in &sessions {
        println!("{}", summary(t));
    }
    let sc = s.scenario();
    write_outputs(sc, &results, &args.out, &run_title(sc, args.seeds), plot.as_ref())?;
    let doc = json!({
        "schema": "causal-probe target/2",
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "board": "mps2-an500 (Cortex-M7) under qemu-system-arm",
        "icount_shift": ICOUNT_SHIFT,
        "realtime": args.realtime,
        "instructions_per_count": instructions_per_count(&Budget::default()),
        "seeds": sessions.iter().map(session_json).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
    output::write_atomic(&args.out.join("target.json"), text.as_bytes())?;
    every_seed_a_result(&results)
}

/// Instructions per timer count: the timer counts the 25 MHz core clock of virtual time, and
/// under `-icount shift=N` one instruction is 2^N ns of it.
fn instructions_per_count(b: &Budget) -> f64 {
    let hz = if b.timer_hz == 0 { 25_000_000.0 } else { f64::from(b.timer_hz) };
    1e9 / f64::from(1u32 << ICOUNT_SHIFT) / hz
}

fn cost_json(c: &Cost, k: f64) -> serde_json::Value {
    let mean = if c.count == 0 { 0.0 } else { c.total as f64 / c.count as f64 };
    json!({"count": c.count, "mean_instructions": mean * k, "max_instructions": c.max as f64 * k})
}

fn session_json(t: &TargetSeed) -> serde_json::Value {
    let b = &t.budget;
    let k = instructions_per_count(b);
    json!({
        "seed": t.result.seed,
        "resets": t.resets,
        "resumed_after_requests": t.resumed,
        "stack_bytes": b.stack_bytes,
        "stack_size": b.stack_size,
        "per_tick": cost_json(&b.tick, k),
        "per_trial": cost_json(&b.trial, k),
        "draw": cost_json(&b.draw, k),
        "receive_trial": cost_json(&b.receive, k),
        "scoring_slice": cost_json(&b.slice, k),
        "checkpoint": cost_json(&b.checkpoint, k),
        "heldout": cost_json(&b.heldout, k),
        "link_wait_instructions": b.io as f64 * k,
        "uart_overruns": b.overruns,
        "control_period": period_json(&b.period, b.timer_hz),
        "late_periods": b.late,
        "firmware_link": t.link,
        "plant_link": t.plant,
        "plant_injected": t.injected,
    })
}

/// The control periods the board measured, in ms of its clock (none when lock-stepped).
fn period_json(c: &Cost, timer_hz: u32) -> serde_json::Value {
    if c.count == 0 {
        return serde_json::Value::Null;
    }
    let ms = |counts: f64| counts * 1e3 / f64::from(timer_hz.max(1));
    json!({"count": c.count, "mean_ms": ms(c.total as f64 / c.count as f64), "max_ms": ms(c.max as f64)})
}

/// One line per seed: the budget in instructions and at 300 MHz (one instruction a cycle).
fn summary(t: &TargetSeed) -> String {
    let b = &t.budget;
    let k = instructions_per_count(b);
    let mean = |c: &Cost| if c.count == 0 { 0.0 } else { c.total as f64 / c.count as f64 * k };
    let us = |instr: f64| instr / 300.0;
    format!(
        "seed {}: per control tick {:.0} instructions (worst trial's mean {:.0}; {:.1} us of the 4,167 us period at 300 MHz), \
         per scoring slice {:.0} (worst {:.0}: {:.0} us), per draw {:.0}, per checkpoint {:.0}; stack {} of {} bytes; \
         link faults seen {} timeouts, {} corrupt, {} handshakes, {} UART overruns; plant injected {:?}; {} reset(s)",
        t.result.seed,
        mean(&b.tick),
        b.tick.max as f64 * k,
        us(mean(&b.tick)),
        mean(&b.slice),
        b.slice.max as f64 * k,
        us(b.slice.max as f64 * k),
        mean(&b.draw),
        mean(&b.checkpoint),
        b.stack_bytes,
        b.stack_size,
        t.link.timeouts,
        t.link.corrupt,
        t.link.resyncs,
        b.overruns,
        t.injected,
        t.resets
    )
}
