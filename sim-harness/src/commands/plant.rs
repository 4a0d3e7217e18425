//! `causal-probe plant`: serve one simulated rover over a HIL link (docs/hil.md).

use super::Failure;
use super::args::{FaultArgs, LearningArgs, ScenarioArgs, load_scenario, one_factor};
use causal_probe_link::LinkStats;
use causal_probe_sim::link::faults::{LinkFaults, LinkFaultsConfig};
use causal_probe_sim::link::plant::{SimPlant, serve_connection};
use causal_probe_sim::link::record::LinkRecorder;
use causal_probe_sim::link::report::LinkReport;
use causal_probe_sim::link::transport::{Address, Listener};
use causal_probe_sim::runner;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Flags of `plant`.
#[derive(clap::Args)]
pub struct PlantArgs {
    /// Where to listen: unix:PATH or tcp:HOST:PORT.
    #[arg(long)]
    pub listen: Address,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Pace ticks in real time at the plan's rate (240 Hz) instead of one step per tick message.
    #[arg(long)]
    pub realtime: bool,
    /// Inject link faults: NAME=VALUE, repeatable (drop_request, drop_reply, corrupt_reply,
    /// delay_reply: probabilities; delay_ms; exit_after: replies; seed).
    #[arg(long = "link-fault", value_name = "NAME=VALUE")]
    pub link_faults: Vec<String>,
    /// Serve one connection, then exit (default: serve connections until killed).
    #[arg(long)]
    pub once: bool,
    /// Write the link counts and the injected faults, summed over every connection, to
    /// this file (a `link.json`) after each connection.
    #[arg(long, value_name = "PATH")]
    pub stats: Option<PathBuf>,
    /// Record every frame in and out, with its time, and every logged event (faults injected
    /// and detected) to this MCAP file, written as the plant serves (docs/hil.md).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Drop a flight side that sends nothing for this long (s), so that an idle or half-open
    /// connection cannot keep the next flight side out.
    #[arg(long, default_value_t = 30.0)]
    pub idle_timeout_s: f64,
}

/// Runs `plant`.
///
/// # Errors
/// A bad scenario or flag, an address it cannot listen on.
pub fn execute(args: &PlantArgs) -> Result<(), Failure> {
    if !(args.idle_timeout_s.is_finite() && args.idle_timeout_s > 0.0 && args.idle_timeout_s <= 1e6) {
        return Err(format!("--idle-timeout-s {}: must be in (0, 1e6]", args.idle_timeout_s).into());
    }
    let idle = Duration::from_secs_f64(args.idle_timeout_s);
    let config = load_scenario(&args.scenario, &LearningArgs::default(), &FaultArgs::default())?;
    one_factor(&config, "plant")?;
    let faults = LinkFaultsConfig::parse(&args.link_faults)?;
    let asset = runner::load_asset(config.scenario()).map_err(|e| e.to_string())?;
    let listener = Listener::bind(&args.listen)?;
    let mut plant = SimPlant::new(config.clone(), asset, args.realtime);
    let mut faults = LinkFaults::new(faults);
    let started = Instant::now();
    let mut recorder = args.record.as_deref().map(|p| LinkRecorder::create(p, started)).transpose()?;
    let (mut connections, mut total) = (0u64, LinkStats::default());
    eprintln!(
        "plant: serving case {} ({}) on {}, setup {:08x}, protocol version {}",
        config.scenario().case.name,
        if args.realtime { "real time" } else { "lock-stepped" },
        args.listen,
        causal_probe_sim::link::setup_id(&config),
        causal_probe_link::VERSION
    );
    loop {
        let stream = match listener.accept() {
            Ok(s) => s,
            Err(e) => {
                eprintln!("plant: accept failed: {e}");
                continue;
            }
        };
        eprintln!("plant: [{:.3} s] flight side connected", started.elapsed().as_secs_f64());
        if let Err(e) = stream.set_read_timeout(Some(idle)) {
            eprintln!("plant: cannot set the idle timeout: {e}");
        }
        let stats = serve_connection(stream, &mut plant, &mut faults, started, recorder.as_mut());
        connections += 1;
        total.add(&stats);
        if let Some(r) = recorder.as_mut() {
            r.flush();
        }
        if let Some(path) = &args.stats {
            let secs = started.elapsed().as_secs_f64();
            LinkReport::plant(total, secs, connections, plant.trials, faults.injected).write(path)?;
        }
        eprintln!(
            "plant: [{:.3} s] connection closed: {} trials so far; frames in {} ({} B), out {} ({} B), bad frames {}, gaps {}, duplicated requests {}, handshakes {}; injected {:?}",
            started.elapsed().as_secs_f64(),
            plant.trials,
            stats.frames_in,
            stats.bytes_in,
            stats.frames_out,
            stats.bytes_out,
            stats.corrupt,
            stats.gaps,
            stats.duplicates,
            stats.resyncs,
            faults.injected
        );
        if let Some(p) = plant.pacer() {
            eprintln!("plant: real time: {}", p.summary());
        }
        if args.once {
            return recorder.map_or(Ok(()), |r| r.finish().map_err(Failure::from));
        }
    }
}
