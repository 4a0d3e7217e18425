//! One learning session, as flight software runs it: the learner one request at a time over
//! the link (a draw, a trial, a bounded slice of scoring), a checkpoint in non-volatile storage
//! every few requests, then the final action scored on held-out objects, and the report.
//! Each request's computation is timed on the board's timer, waits for the link excluded.

use crate::clock::{Clock, TIMER_HZ};
use crate::host::File;
use crate::nvm::Nvm;
use crate::uart::Uart;
use causal_probe_core::batch::TrialStatus;
use causal_probe_core::face::FaceGeometry;
use causal_probe_core::fault::FaultStop;
use causal_probe_core::hal::{self, ErrorKind};
use causal_probe_core::learner::{Evaluator, ProposeError, Scored};
use causal_probe_core::learner::{Learner, LearnerError, Request};
use causal_probe_core::reference::{ACTIONS, ENVIRONMENTS, HELDOUT, ITERATIONS, SAMPLES, WAYPOINTS};
use causal_probe_core::rng::Xoshiro;
use causal_probe_core::series::Series;
use causal_probe_core::trial::Executor;
use causal_probe_link::protocol::WireKind;
use causal_probe_link::session::{Budget, MAX_RECORD, Record, Resume, SESSION_VERSION, SessionConfig};
use causal_probe_link::{LinkBatch, LinkRig};
use static_cell::ConstStaticCell;

/// The learner at the reference capacities (the host's `SimLearner`).
pub type FwLearner = Learner<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS>;
/// The held-out evaluator.
type HeldOut = Evaluator<SAMPLES, HELDOUT>;
/// The batch over the link: room for the held-out draw, the largest.
type Batch = LinkBatch<Uart, HELDOUT>;

static LEARNER: ConstStaticCell<FwLearner> = ConstStaticCell::new(FwLearner::BLANK);
static HELD: ConstStaticCell<HeldOut> = ConstStaticCell::new(HeldOut::NEW);

/// Why a session failed: where, and the portable kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Failure {
    /// The stage.
    pub stage: &'static str,
    /// The error's kind.
    pub kind: ErrorKind,
}

pub(crate) fn fail(stage: &'static str, kind: ErrorKind) -> Failure {
    Failure { stage, kind }
}

/// What serving one request came to: on to the next, or the learner stopped on faults.
enum Served {
    Next,
    Stopped(FaultStop),
}

/// `r` as [`Served`]: a stop on faults is an outcome of learning, any other error a failure of
/// `stage`.
fn served<T>(r: Result<T, LearnerError<ErrorKind>>, stage: &'static str) -> Result<Served, Failure> {
    match r {
        Ok(_) => Ok(Served::Next),
        Err(LearnerError::Faults(stop)) => Ok(Served::Stopped(stop)),
        Err(e) => Err(fail(stage, learner_kind(&e))),
    }
}

fn learner_kind(e: &LearnerError<ErrorKind>) -> ErrorKind {
    match e {
        LearnerError::Batch(k) => *k,
        LearnerError::Faults(_) => ErrorKind::Other,
        _ => ErrorKind::InvalidConfig,
    }
}

/// The report file: one postcard record after another, each with its length before it.
pub struct Report {
    file: File,
}

impl Report {
    /// Creates `report.bin`.
    ///
    /// # Errors
    /// The host cannot create it.
    pub fn create() -> Result<Self, Failure> {
        let file = File::create(c"report.bin").map_err(|_| fail("report", ErrorKind::Other))?;
        Ok(Self { file })
    }

    /// Appends one record.
    ///
    /// # Errors
    /// It does not fit [`MAX_RECORD`] or the host cannot write it.
    pub fn write(&mut self, record: &Record<'_, SAMPLES>) -> Result<(), Failure> {
        let mut buf = [0u8; MAX_RECORD];
        let used = postcard::to_slice(record, &mut buf).map_err(|_| fail("report", ErrorKind::OutOfRange))?;
        let len = u32::try_from(used.len()).unwrap_or(u32::MAX).to_le_bytes();
        let written = self.file.write_all(&len).and_then(|()| self.file.write_all(used));
        written.map_err(|_| fail("report", ErrorKind::Other))
    }
}

/// The timer and what was spent waiting on the link or for a control period, to time
/// computation alone.
struct Meter {
    clock: Clock,
    budget: Budget,
}

impl Meter {
    /// Runs `f` on `batch`; its result and the counts it took, less the waits for the link
    /// and for the control periods.
    fn time<T>(&self, batch: &mut Batch, f: impl FnOnce(&mut Batch) -> T) -> (T, u64) {
        let waits = |b: &mut Batch| b.rig().io().waited.saturating_add(self.clock.idle());
        let (start, waited_before) = (self.clock.now(), waits(batch));
        let out = f(batch);
        let waited = waits(batch).saturating_sub(waited_before);
        (out, self.clock.now().saturating_sub(start).saturating_sub(waited))
    }
}

/// Proposes the face pushes of `geometry` for the first iteration (a resumed session has
/// them in its checkpoint).
///
/// # Errors
/// A geometry the pushes cannot be built from, or a proposal the learner refuses.
fn propose_face(learner: &mut FwLearner, geometry: &FaceGeometry) -> Result<(), Failure> {
    learner.propose_face(geometry).map(drop).map_err(|e| match e {
        ProposeError::Face(_) => fail("face geometry", ErrorKind::InvalidConfig),
        _ => fail("face pushes", ErrorKind::InvalidConfig),
    })
}

/// Runs the session `cfg` to its end, writing `report`.
///
/// # Errors
/// The stage that failed and why.
pub fn run(cfg: &SessionConfig, clock: Clock, report: &mut Report) -> Result<(), Failure> {
    if cfg.version != SESSION_VERSION {
        return Err(fail("configuration version", ErrorKind::InvalidConfig));
    }
    let exec =
        Executor::new::<WAYPOINTS, SAMPLES>(cfg.arm, cfg.plan, cfg.exec).map_err(|e| fail("trial configuration", hal::Error::kind(&e)))?;
    let (Some(learner), Some(held)) = (LEARNER.try_take(), HELD.try_take()) else {
        return Err(fail("memory", ErrorKind::InvalidConfig));
    };
    let mut uart = Uart::new(clock, Clock::counts(f32::from(cfg.reply_timeout_ms) * 1e-3));
    uart.drain();
    let mut rig = LinkRig::new(uart, cfg.setup);
    if cfg.realtime {
        rig.set_pacer(crate::clock::pace);
    }
    let mut batch = Batch::new(rig, exec);
    let mut meter = Meter {
        clock,
        budget: Budget {
            timer_hz: TIMER_HZ,
            ..Budget::default()
        },
    };
    let mut nvm = Nvm::new();
    let (mut rng, mut requests) = match nvm.load(cfg, learner) {
        Some(resume) => {
            let runs = usize::from(resume.draw_runs);
            batch
                .resume(resume.seed, resume.draws, runs, resume.batches, resume.rollouts)
                .map_err(|_| fail("resume", ErrorKind::InvalidConfig))?;
            (Xoshiro::from_bytes(&resume.rng), resume.requests)
        }
        None => {
            learner
                .reset(cfg.learner)
                .map_err(|_| fail("learner options", ErrorKind::InvalidConfig))?;
            if let Some(geometry) = cfg.face {
                propose_face(learner, &geometry)?;
            }
            batch.begin(cfg.seed).map_err(|e| fail("link", hal::Error::kind(&e)))?;
            (Xoshiro::from_u64(cfg.seed), 0)
        }
    };
    report.write(&Record::Started {
        version: SESSION_VERSION,
        seed: cfg.seed,
        resumed: requests,
    })?;
    // A checkpoint once `checkpoint_every` requests have passed since the last, at the first
    // request boundary outside a scoring (none is taken between slices).
    let mut kept = requests;
    let mut stop = None;
    while learner.stopped().is_none() {
        let s = serve(learner, &mut batch, &mut rng, &mut meter)?;
        requests = requests.saturating_add(1);
        if let Served::Stopped(f) = s {
            stop = Some(f);
            break;
        }
        if cfg.checkpoint_every > 0 && requests.saturating_sub(kept) >= u64::from(cfg.checkpoint_every) {
            let start = clock.now();
            let (draws, runs) = batch.rig_ref().draw_log();
            let resume = Resume {
                seed: cfg.seed,
                rng: rng.to_bytes(),
                batches: batch.batches(),
                rollouts: batch.rollouts(),
                requests,
                draws,
                draw_runs: u8::try_from(runs).unwrap_or(u8::MAX),
            };
            if nvm.save(&resume, learner)? {
                meter.budget.checkpoint.add(clock.now().saturating_sub(start));
                kept = requests;
            }
        }
    }
    match stop {
        None => heldout(cfg, learner, held, &mut batch, &mut rng, &mut meter, report)?,
        Some(f) => report.write(&Record::Stopped {
            kind: WireKind::from(f.kind),
            consecutive: f.consecutive,
        })?,
    }
    let (stack_size, stack_bytes) = crate::stack::high_water();
    meter.budget.stack_size = stack_size;
    meter.budget.stack_bytes = stack_bytes;
    meter.budget.io = batch.rig().io().waited;
    meter.budget.overruns = batch.rig().io().overruns;
    (meter.budget.period, meter.budget.late) = clock.paced();
    nvm.save_final(learner)?;
    report.write(&Record::Finished {
        rollouts: batch.rollouts(),
        requests,
        link: *batch.rig_ref().stats(),
        budget: meter.budget,
    })
}

/// Serves the learner's next request, timing its computation.
fn serve(learner: &mut FwLearner, batch: &mut Batch, rng: &mut Xoshiro, meter: &mut Meter) -> Result<Served, Failure> {
    let request = learner
        .next_request::<ErrorKind>()
        .map_err(|e| fail("learning", learner_kind(&e)))?;
    match request {
        Request::Draw { count } => {
            let (submitted, spent) = meter.time(batch, |b| {
                let drawn = b.select(count).map_err(|e| hal::Error::kind(&e));
                learner.submit_draw(drawn, rng)
            });
            meter.budget.draw.add(spent);
            served(submitted, "draw")
        }
        Request::Trial { environment, action } => {
            let mut series = Series::<SAMPLES>::new();
            let (trial, spent) = meter.time(batch, |b| b.trial(environment, &action, &mut series));
            let trial = trial.map_err(|e| fail("trial", hal::Error::kind(&e)))?;
            let ticks = u64::from(batch.executor().ticks());
            meter.budget.trial.add(spent);
            meter.budget.tick.add(spent / ticks.max(1));
            let (received, spent) = meter.time(batch, |_| {
                learner.receive_trial(environment, &series, Some(trial.class), trial.outcome)
            });
            meter.budget.receive.add(spent);
            served(received, "trial")
        }
        Request::Work => {
            let (worked, spent) = meter.time(batch, |_| learner.work::<ErrorKind, _>(1, rng));
            meter.budget.slice.add(spent);
            served(worked, "scoring")
        }
    }
}

/// Scores the final action on fresh held-out objects and reports each trial.
fn heldout(
    cfg: &SessionConfig,
    learner: &FwLearner,
    held: &mut HeldOut,
    batch: &mut Batch,
    rng: &mut Xoshiro,
    meter: &mut Meter,
    report: &mut Report,
) -> Result<(), Failure> {
    let Some(best) = learner.last_best().copied() else {
        return report.write(&Record::HeldOut {
            score: None,
            count: 0,
            scored: 0,
        });
    };
    let n = usize::from(cfg.heldout);
    let (h, spent) = meter.time(batch, |b| held.evaluate_heldout(b, &best.action, n, &cfg.learner, rng));
    let h = h.map_err(|e| fail("held-out", hal::Error::kind(&e)))?;
    meter.budget.heldout.add(spent);
    let score = match h.scored {
        Scored::Ok(s) => Some(s),
        Scored::Failed(_) => None,
    };
    report.write(&Record::HeldOut {
        score,
        count: cfg.heldout,
        scored: u16::try_from(h.trials).unwrap_or(u16::MAX),
    })?;
    let labels = held.clustering.labels();
    // The good trials' series and labels are the first ones, in environment order.
    let mut good = 0;
    for i in 0..n {
        let (class, truth) = batch.environment(i).unwrap_or((0, None));
        let Some(outcome) = held.outcomes.get(i) else {
            break;
        };
        let mut samples = heapless::Vec::new();
        let mut label = 0;
        if outcome.status == TrialStatus::Ok
            && let Some(series) = held.series.get(good)
        {
            samples
                .extend_from_slice(series.samples())
                .map_err(|_| fail("report", ErrorKind::OutOfRange))?;
            label = labels.get(good).copied().unwrap_or(0);
            good += 1;
        }
        report.write(&Record::HeldOutTrial {
            index: u16::try_from(i).unwrap_or(u16::MAX),
            class,
            truth,
            label,
            failed: match outcome.status {
                TrialStatus::Failed(k) => Some(WireKind::from(k)),
                TrialStatus::Ok | TrialStatus::NotRun => None,
            },
            faults: outcome.faults,
            samples,
        })?;
    }
    Ok(())
}
