//! `causal-probe flight`: the learner over a HIL link to `causal-probe plant`, the
//! environments one after the other on the single plant; writes the same outputs as `run`.

use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario, one_factor, plural};
use super::progress::Bars;
use super::{Failure, every_seed_a_result};
use causal_probe_core::trial::Executor;
use causal_probe_link::LinkStats;
use causal_probe_sim::link::flight::{FlightBatch, FlightRig, LinkBench};
use causal_probe_sim::link::report::LinkReport;
use causal_probe_sim::link::transport::{Address, Connector, LinkTiming};
use causal_probe_sim::replay::trials::{self, TrialLog};
use causal_probe_sim::runner::{self, RunError};
use causal_probe_sim::study::outputs::{run_title, write_outputs};
use causal_probe_sim::study::seeds::{Start, run_seeds};
use causal_probe_sim::{SAMPLES, WAYPOINTS, link, output, report};
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `flight`.
#[derive(clap::Args)]
pub struct FlightArgs {
    /// The plant: unix:PATH or tcp:HOST:PORT.
    #[arg(long)]
    pub link: Address,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub learning: LearningArgs,
    /// Seeds 0..S.
    #[arg(long, default_value_t = 4)]
    pub seeds: u64,
    /// Output folder.
    #[arg(long, default_value = "out/flight")]
    pub out: PathBuf,
    /// Keep the seeds an earlier run wrote to --out and run only the missing ones.
    #[arg(long)]
    pub resume: bool,
    /// Longest wait for a reply (ms): the tick deadline.
    #[arg(long, default_value_t = 500)]
    pub reply_timeout_ms: u64,
    /// Longest wait for the plant to (re)appear (s).
    #[arg(long, default_value_t = 10.0)]
    pub reconnect_s: f64,
    /// Record every trial (seed, batch, environment, class and factor, outcome, faults, the
    /// series read) to this MCAP file (docs/replay.md, "Recording a run").
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// Runs `flight`.
///
/// # Errors
/// A bad scenario or flag, a plant that is missing or of another version or scenario, a
/// failed seed.
pub fn execute(args: &FlightArgs) -> Result<(), Failure> {
    if args.seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let timing = LinkTiming::new(args.reply_timeout_ms, args.reconnect_s)?;
    let s = load_scenario(&args.scenario, &args.learning, &FaultArgs::default())?;
    one_factor(&s, "flight")?;
    output::prepare_dir(&args.out)?;
    let start = Start::in_dir(&args.out, &s, args.seeds, args.resume)?;
    let asset = runner::load_asset(s.scenario()).map_err(|e| e.to_string())?;
    let exec = Executor::new::<WAYPOINTS, SAMPLES>(s.arm(asset.arm), s.plan(), s.exec())
        .map_err(|e| format!("trial configuration refused by the core: {e}"))?;
    let mut rig = FlightRig::new(Connector::new(args.link.clone(), timing), link::setup_id(&s));
    let info = rig.connect().map_err(|e| connect_error(&args.link, &e))?;
    let mut batch = FlightBatch::new(rig, exec);
    println!(
        "causal-probe flight: case {} over {} ({} Hz, {}), {} actions x {} iterations x {} environments, {}",
        s.scenario().case.name,
        args.link,
        info.tick_hz,
        if info.realtime { "real time" } else { "lock-stepped" },
        s.scenario().learning.actions,
        s.scenario().learning.iterations,
        s.scenario().learning.environments,
        plural(args.seeds, "seed")
    );
    let started = Instant::now();
    let label = format!("{} {} over the link", s.scenario().case.name, s.scenario().learning.actions);
    let all: Vec<u64> = (0..args.seeds).collect();
    let log = args.record.as_deref().map(TrialLog::create).transpose()?;
    let (results, plot) = run_seeds(&s, &all, &label, &Bars::default(), start, &args.out, |seed, on_iteration| {
        let t = Instant::now();
        let mut bench = LinkBench::new(&mut batch, &s, seed).map_err(RunError::Sim)?;
        match &log {
            Some(log) => runner::learn_seed(&mut trials::recorded(&mut bench, log, seed), &s, seed, on_iteration, t),
            None => runner::learn_seed(&mut bench, &s, seed, on_iteration, t),
        }
    })?;
    if let Some(log) = log {
        log.finish()?;
    }
    print!("{}", report::seeds_table(s.scenario(), &results));
    let sc = s.scenario();
    write_outputs(sc, &results, &args.out, &run_title(sc, args.seeds), plot.as_ref())?;
    let secs = started.elapsed().as_secs_f64();
    let stats = *batch.rig_ref().stats();
    LinkReport::flight(stats, secs).write(&args.out.join("link.json"))?;
    println!("{}", link_summary(&stats, secs));
    every_seed_a_result(&results)
}

/// The error for a plant that cannot be reached or does not fit.
fn connect_error(addr: &Address, e: &causal_probe_link::LinkError<link::transport::IoError>) -> String {
    use causal_probe_link::LinkError as L;
    match e {
        L::Io(io) => format!("--link {addr}: {io}"),
        L::Version { ours, theirs } => format!("--link {addr}: the plant speaks protocol version {theirs}, this flight side {ours}"),
        L::Setup { ours, theirs } => format!(
            "--link {addr}: the plant simulates another scenario (setup {theirs:08x}, this flight side expects {ours:08x}): give both the same --case/--scenario/--profile"
        ),
        other => format!("--link {addr}: handshake failed: {other:?}"),
    }
}

/// One line on the link's traffic and faults.
fn link_summary(st: &LinkStats, secs: f64) -> String {
    format!(
        "link: {} frames out ({} B), {} in ({} B) in {secs:.1} s ({:.0} replies/s); faults: {} timeouts, {} corrupt frames, {} late replies dropped, {} sequence gaps, {} disconnects, {} handshakes after a fault",
        st.frames_out,
        st.bytes_out,
        st.frames_in,
        st.bytes_in,
        st.frames_in as f64 / secs,
        st.timeouts,
        st.corrupt,
        st.stale,
        st.gaps,
        st.disconnects,
        st.resyncs
    )
}
