//! The flight firmware on an emulated Cortex-M7 against the simulated plant (docs/target.md):
//! one seed is one session of `qemu-system-arm` running `core/firmware`, its UART joined to a
//! plant served in this process, its configuration in and its report out through semihosting
//! files in the seed's folder. The report becomes the seed's result, as `run` writes it.

use super::faults::{LinkFaults, LinkFaultsConfig};
use super::plant::{SimPlant, serve_connection};
use super::record::LinkRecorder;
use super::transport::Stream;
use crate::bench::Environment;
use crate::runner::{HeldOut, RunError, SeedResult, SeedStop};
use crate::scenario::RunConfig;
use crate::world::{ArmAsset, EnvParams, SimError};
use crate::{ACTIONS, ENVIRONMENTS, ITERATIONS, SAMPLES, SimSeries, WAYPOINTS};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{IterationRecord, Learned, Learner, StopReason};
use causal_probe_core::reference;
use causal_probe_link::LinkStats;
use causal_probe_link::session::{Budget, Record, SESSION_VERSION, SessionConfig};
use std::os::unix::net::UnixListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

/// The firmware's learner: the core's default of 2 clusters (the case is refused otherwise).
type FirmwareLearner = Learner<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS>;

/// How to run the firmware.
#[derive(Clone, Debug)]
pub struct TargetOptions {
    /// The emulator (`qemu-system-arm`).
    pub qemu: PathBuf,
    /// The firmware ELF.
    pub elf: PathBuf,
    /// Folder of the sessions' files (one sub-folder per seed).
    pub work: PathBuf,
    /// Longest wall time of one seed.
    pub timeout: Duration,
    /// Link faults injected at the plant.
    pub link_faults: LinkFaultsConfig,
    /// Kill the emulator once and start it again (a board reset: the firmware resumes from its
    /// checkpoint in storage).
    pub reset: Option<ResetAt>,
    /// A checkpoint after every this many learner requests (0: none).
    pub checkpoint_every: u32,
    /// The firmware's longest wait for a byte of the link (ms of the board's clock).
    pub reply_timeout_ms: u16,
    /// Pace the control ticks by the board's timer (SysTick) instead of lock-stepping them.
    pub realtime: bool,
    /// Keep a seed's non-volatile storage from an earlier session, so that its board resumes
    /// from the checkpoint there (`target --resume`).
    pub resume: bool,
    /// The plant's flight recorder, shared by the seeds' sessions (`target --record`).
    pub record: Option<Arc<Mutex<LinkRecorder>>>,
}

/// When a session's board is reset (its emulator killed and started again), once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResetAt {
    /// This long into the session.
    Elapsed(Duration),
    /// As soon as the board has kept a checkpoint in this session: a reset that always has a
    /// checkpoint to resume from, whatever this machine's speed.
    FirstCheckpoint,
}

/// What one seed on the target gave beyond its result.
#[derive(Clone, Debug)]
pub struct TargetSeed {
    /// The result, as `run` would report it.
    pub result: SeedResult,
    /// What the work cost on the target (the last life of the session).
    pub budget: Budget,
    /// The firmware's link counts (the last life).
    pub link: LinkStats,
    /// The plant's link counts (every connection).
    pub plant: LinkStats,
    /// Faults the plant injected.
    pub injected: super::faults::LinkInjected,
    /// Emulator starts after the first (board resets).
    pub resets: u32,
    /// Requests served before the last reset (0: none).
    pub resumed: u64,
}

fn failed(what: String) -> RunError {
    RunError::Sim(SimError::Link {
        kind: ErrorKind::Other,
        what,
    })
}

/// A scenario beyond the firmware's capacities (beyond the core's own checks).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} {value}: the firmware holds at most {limit}; give {flag} {limit} or fewer")]
pub struct BoardLimit {
    /// The scenario field.
    pub field: &'static str,
    /// The flag that sets it.
    pub flag: &'static str,
    /// Its value.
    pub value: usize,
    /// The firmware's capacity.
    pub limit: usize,
}

/// Checks that `scenario` fits the firmware's capacities beyond the core's own checks: its
/// held-out environments (the bench scores up to [`crate::HELDOUT`], the board up to
/// [`reference::HELDOUT`]).
///
/// # Errors
/// [`BoardLimit`]: the field, its value and the board's limit.
pub fn fits_the_board(scenario: &RunConfig) -> Result<(), BoardLimit> {
    let n = scenario.scenario().learning.heldout_environments;
    if n > reference::HELDOUT {
        return Err(BoardLimit {
            field: "learning.heldout_environments",
            flag: "--heldout",
            value: n,
            limit: reference::HELDOUT,
        });
    }
    Ok(())
}

/// The session configuration of `seed` under `scenario`.
///
/// # Errors
/// More held-out environments than the format carries.
pub fn session_config(scenario: &RunConfig, asset: &ArmAsset, seed: u64, opts: &TargetOptions) -> Result<SessionConfig, RunError> {
    let heldout = u16::try_from(scenario.scenario().learning.heldout_environments)
        .map_err(|_| failed("held-out environments beyond 65535".into()))?;
    Ok(SessionConfig {
        version: SESSION_VERSION,
        seed,
        setup: super::setup_id(scenario),
        arm: scenario.arm(asset.arm),
        plan: scenario.plan(),
        exec: scenario.exec(),
        learner: scenario.learner(),
        face: scenario.face(),
        heldout,
        checkpoint_every: opts.checkpoint_every,
        reply_timeout_ms: opts.reply_timeout_ms,
        realtime: opts.realtime,
    })
}

/// Runs seed `seed` of `scenario` on the emulated board to its end.
///
/// # Errors
/// The emulator or the plant cannot start, the session times out, or the firmware reports a
/// failure.
pub fn run_seed(
    scenario: &RunConfig,
    asset: &Arc<ArmAsset>,
    seed: u64,
    opts: &TargetOptions,
    on_iteration: &mut dyn FnMut(&IterationRecord),
) -> Result<TargetSeed, RunError> {
    let started = Instant::now();
    let dir = opts.work.join(format!("seed-{seed}"));
    std::fs::create_dir_all(&dir).map_err(|e| failed(format!("{}: {e}", dir.display())))?;
    // A resumed session keeps its storage (the board's checkpoint), never its report.
    let storage: &[&str] = if opts.resume { &[] } else { &["nvm.bin", "nvm.tmp"] };
    for stale in storage.iter().chain(&["report.bin", "learner.ckpt"]) {
        let _ = std::fs::remove_file(dir.join(stale));
    }
    let cfg = session_config(scenario, asset, seed, opts)?;
    let bytes = postcard::to_allocvec(&cfg).map_err(|e| failed(format!("configuration: {e}")))?;
    let config = dir.join("config.bin");
    if opts.resume && std::fs::read(&config).is_ok_and(|earlier| earlier != bytes) {
        return Err(failed(format!(
            "{}: the earlier session of seed {seed} ran another configuration, so its board's checkpoint is not this run's: drop --resume or use another --out",
            config.display()
        )));
    }
    crate::output::write_atomic(&config, &bytes).map_err(|e| failed(e.to_string()))?;
    let socket = std::env::temp_dir().join(format!("causal-probe-fw-{}-{seed}.sock", std::process::id()));
    let _ = std::fs::remove_file(&socket);
    let listener = UnixListener::bind(&socket).map_err(|e| failed(format!("{}: {e}", socket.display())))?;
    let stop = Arc::new(AtomicBool::new(false));
    let plant = spawn_plant(
        listener,
        scenario.clone(),
        Arc::clone(asset),
        opts.link_faults.clone(),
        opts.record.clone(),
        Arc::clone(&stop),
    );
    let outcome = drive_qemu(opts, &dir, &socket, started);
    stop.store(true, Ordering::Release);
    let _ = std::os::unix::net::UnixStream::connect(&socket);
    let (plant_stats, injected) = plant.join().unwrap_or_default();
    let _ = std::fs::remove_file(&socket);
    let resets = outcome?;
    let (result, budget, link, resumed) = read_session(scenario, &dir, seed, started, on_iteration)?;
    Ok(TargetSeed {
        result,
        budget,
        link,
        plant: plant_stats,
        injected,
        resets,
        resumed,
    })
}

type PlantLog = (LinkStats, super::faults::LinkInjected);

/// What the firmware's report and learner checkpoint give: the seed's result, the budget it
/// measured, its side's link counts, and the requests it had served before a reset.
type Session = (SeedResult, Budget, LinkStats, u64);

/// Serves the plant to every connection until `stop`; the summed counts and injected faults.
fn spawn_plant(
    listener: UnixListener,
    config: RunConfig,
    asset: Arc<ArmAsset>,
    faults: LinkFaultsConfig,
    record: Option<Arc<Mutex<LinkRecorder>>>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<PlantLog> {
    std::thread::spawn(move || {
        let mut plant = SimPlant::new(config, asset, false);
        let mut faults = LinkFaults::new(faults);
        let started = Instant::now();
        let mut total = LinkStats::default();
        while let Ok((s, _)) = listener.accept() {
            if stop.load(Ordering::Acquire) {
                break;
            }
            let mut recorder = record.as_ref().and_then(|r| r.lock().ok());
            let st = serve_connection(Stream::Unix(s), &mut plant, &mut faults, started, recorder.as_deref_mut());
            if let Some(r) = recorder.as_mut() {
                r.flush();
            }
            drop(recorder);
            eprintln!(
                "plant: [{:.3} s] the firmware's connection closed: {} trials so far, {} frames in, {} out",
                started.elapsed().as_secs_f64(),
                plant.trials,
                st.frames_in,
                st.frames_out
            );
            // Each connection that closed is one disconnect, however it ended.
            total.add(&LinkStats { disconnects: 1, ..st });
        }
        (total, faults.injected)
    })
}

fn qemu_command(opts: &TargetOptions, dir: &Path, socket: &Path) -> Command {
    let mut c = Command::new(&opts.qemu);
    c.current_dir(dir)
        .args(["-machine", "mps2-an500", "-display", "none", "-monitor", "none"])
        .args(["-chardev", &format!("socket,id=u0,path={},reconnect=1", socket.display())])
        .args(["-serial", "chardev:u0", "-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=0,align=off,sleep=off", "-kernel"])
        .arg(&opts.elf)
        .stdin(Stdio::null());
    c
}

/// Runs the emulator to the firmware's exit (killed and started again once for a reset);
/// the number of resets.
fn drive_qemu(opts: &TargetOptions, dir: &Path, socket: &Path, started: Instant) -> Result<u32, RunError> {
    let log = std::fs::File::create(dir.join("qemu.log")).map_err(|e| failed(format!("qemu.log: {e}")))?;
    let spawn = || -> Result<Child, RunError> {
        let err = log.try_clone().map_err(|e| failed(e.to_string()))?;
        let out = log.try_clone().map_err(|e| failed(e.to_string()))?;
        qemu_command(opts, dir, socket)
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|e| failed(format!("{}: {e} (install qemu-system-arm)", opts.qemu.display())))
    };
    let wall_started = SystemTime::now();
    let mut child = spawn()?;
    let mut resets = 0;
    loop {
        if let Some(status) = child.try_wait().map_err(|e| failed(e.to_string()))? {
            return match status.code() {
                Some(0) => Ok(resets),
                Some(1) => Ok(resets), // the report says why
                code => Err(failed(format!(
                    "the emulator ended with {code:?} (see {})",
                    dir.join("qemu.log").display()
                ))),
            };
        }
        let elapsed = started.elapsed();
        if elapsed > opts.timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Err(failed(format!(
                "the firmware did not finish within {:.0} s",
                opts.timeout.as_secs_f64()
            )));
        }
        if resets == 0 && opts.reset.is_some_and(|at| reset_due(at, dir, elapsed, wall_started)) {
            let _ = child.kill();
            let _ = child.wait();
            resets += 1;
            child = spawn()?;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether a reset at `at` is due: `elapsed` into the session, whose emulator started at
/// `wall_started` in `dir`.
fn reset_due(at: ResetAt, dir: &Path, elapsed: Duration, wall_started: SystemTime) -> bool {
    match at {
        ResetAt::Elapsed(t) => elapsed >= t,
        // The firmware renames each checkpoint it keeps into nvm.bin (storage by semihosting).
        ResetAt::FirstCheckpoint => std::fs::metadata(dir.join("nvm.bin"))
            .and_then(|m| m.modified())
            .is_ok_and(|kept| kept >= wall_started),
    }
}

/// Reads the session's report and the learner's final checkpoint into a seed result.
fn read_session(
    scenario: &RunConfig,
    dir: &Path,
    seed: u64,
    started: Instant,
    on_iteration: &mut dyn FnMut(&IterationRecord),
) -> Result<Session, RunError> {
    let report = std::fs::read(dir.join("report.bin")).map_err(|e| {
        let log = std::fs::read_to_string(dir.join("qemu.log")).unwrap_or_default();
        failed(format!(
            "{}: {e}; the emulator said: {}",
            dir.join("report.bin").display(),
            log.trim()
        ))
    })?;
    let records = parse_report(&report)?;
    let mut resumed = 0;
    let mut heldout = HeldOut::none();
    let mut held_faults = FaultCounts::ZERO;
    let mut finished = None;
    let mut stopped = None;
    for r in records {
        match r {
            Record::Started { version, .. } if version != SESSION_VERSION => {
                return Err(failed(format!(
                    "the firmware speaks session format {version}, this host {SESSION_VERSION}: build both from one commit"
                )));
            }
            Record::Started { resumed: n, .. } => resumed = n,
            Record::HeldOut { score, count, scored } => {
                (heldout.score, heldout.count, heldout.scored) = (score, usize::from(count), usize::from(scored));
            }
            Record::HeldOutTrial {
                class,
                truth,
                label,
                faults,
                samples,
                failed: failure,
                ..
            } => {
                held_faults.add(&faults);
                if failure.is_some() {
                    continue; // left out of the held-out score, as run leaves it out
                }
                let truth = truth.ok_or_else(|| failed("a held-out trial without the plant's truth".into()))?;
                heldout.environments.push(Environment {
                    params: EnvParams::with_factor(scenario.scenario(), truth.factor),
                    class,
                    factor: truth.factor,
                    seed: truth.noise_seed,
                    second: None,
                });
                let mut s = SimSeries::new();
                for p in &samples {
                    s.push(*p).map_err(|_| failed("a held-out series beyond its capacity".into()))?;
                }
                heldout.series.push(s);
                heldout.labels.push(label);
            }
            Record::Stopped { kind, consecutive } => {
                stopped = Some(SeedStop::Faults {
                    kind: kind.into(),
                    consecutive,
                    last: None, // the firmware reports a failure's kind, not the plant's words
                });
            }
            Record::Finished {
                rollouts, link, budget, ..
            } => finished = Some((rollouts, link, budget)),
            Record::Failed { stage, kind } => {
                return Err(RunError::Sim(SimError::Link {
                    kind: kind.into(),
                    what: format!("the firmware failed at its {stage}: {}", ErrorKind::from(kind)),
                }));
            }
        }
    }
    heldout.accuracy = crate::runner::class_accuracy(heldout.score, &heldout.labels, &heldout.environments);
    let (rollouts, link, budget) = finished.ok_or_else(|| failed("the firmware's report ends before the session did".into()))?;
    let ckpt = std::fs::read(dir.join("learner.ckpt")).map_err(|e| failed(format!("learner.ckpt: {e}")))?;
    let learner = FirmwareLearner::restore(&ckpt).map_err(|e| failed(format!("learner.ckpt: {e}")))?;
    for r in learner.history() {
        on_iteration(r);
    }
    let mut faults = *learner.faults();
    faults.add(&held_faults);
    let stop = match (stopped, learner.stopped()) {
        (Some(faults), _) => faults,
        _ if learner.best_ever().is_none() => SeedStop::NothingScored {
            failed: learner.history().iter().map(|h| h.failed).sum(),
            last: None,
        },
        (None, Some(reason)) => SeedStop::Finished(reason),
        (None, None) => SeedStop::Finished(StopReason::Iterations),
    };
    let result = SeedResult {
        seed,
        history: learner.history().to_vec(),
        final_best: learner.last_best().and_then(Learned::with_capacity),
        best_ever: learner.best_ever().and_then(Learned::with_capacity),
        stop,
        heldout,
        rollouts,
        seconds: started.elapsed().as_secs_f64(),
        faults,
        injected: crate::inject::Injected::default(),
    };
    Ok((result, budget, link, resumed))
}

/// The report's records: each a little-endian length, then postcard.
fn parse_report(bytes: &[u8]) -> Result<Vec<Record<'_, SAMPLES>>, RunError> {
    let mut out = Vec::new();
    let mut rest = bytes;
    while !rest.is_empty() {
        let (len, tail) = rest
            .split_at_checked(4)
            .ok_or_else(|| failed("report.bin: a truncated record length".into()))?;
        let n = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
        let (body, tail) = tail
            .split_at_checked(n)
            .ok_or_else(|| failed("report.bin: a truncated record".into()))?;
        out.push(postcard::from_bytes(body).map_err(|e| failed(format!("report.bin: record {}: {e}", out.len())))?);
        rest = tail;
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
