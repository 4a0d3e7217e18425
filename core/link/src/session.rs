//! A learning session on a flight computer: what the ground (here the host) tells it to run
//! ([`SessionConfig`]), what it reports back ([`Record`]), and what it keeps in non-volatile
//! storage to survive a reset ([`Resume`]). All postcard, so one definition serves the
//! firmware and the host.

use crate::endpoint::LinkStats;
use crate::protocol::{Truth, WireKind};
use crate::rig::DRAW_RUNS;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::face::FaceGeometry;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::learner::LearnerOptions;
use causal_probe_core::score::Score;
use causal_probe_core::series::Sample;
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::ExecOptions;
use serde::{Deserialize, Serialize};

/// The session format's version; a firmware refuses a configuration of another.
pub const SESSION_VERSION: u16 = 4;

/// Largest encoded [`Record`] (a held-out trial of 50 samples takes about 640 bytes).
pub const MAX_RECORD: usize = 2048;

/// One seed of a learning run, as the flight computer is told to run it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionConfig {
    /// [`SESSION_VERSION`].
    pub version: u16,
    /// The seed: the plant's object choices and the learner's generator.
    pub seed: u64,
    /// The plant setup expected (0: any).
    pub setup: u32,
    /// The arm.
    pub arm: ArmModel,
    /// The trial plan.
    pub plan: TrialPlan,
    /// Trial execution: IK, sensor model, monitor, fault policy.
    pub exec: ExecOptions,
    /// The learning loop.
    pub learner: LearnerOptions,
    /// Where the object is before learning, when the first iteration starts with its face
    /// pushes ([`causal_probe_core::face`]); `None`: no proposal.
    pub face: Option<FaceGeometry>,
    /// Held-out environments to score the final action on.
    pub heldout: u16,
    /// Keep a checkpoint in non-volatile storage after every this many requests (0: never).
    pub checkpoint_every: u32,
    /// Longest wait for a byte of the link (ms of the board's clock): the tick deadline.
    pub reply_timeout_ms: u16,
    /// Pace the control ticks by the board's timer (real time) instead of lock-stepping them
    /// to the plant; the monitor then checks the periods the board measured.
    pub realtime: bool,
}

/// Cost of one kind of work on the target, in timer counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cost {
    /// Times measured.
    pub count: u64,
    /// Sum of their counts.
    pub total: u64,
    /// The largest.
    pub max: u64,
}

impl Cost {
    /// Adds one measurement of `counts`.
    pub fn add(&mut self, counts: u64) {
        self.count = self.count.saturating_add(1);
        self.total = self.total.saturating_add(counts);
        self.max = self.max.max(counts);
    }
}

/// What the work of a session cost on the target: timer counts outside waits for the link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Budget {
    /// Timer counts per second.
    pub timer_hz: u32,
    /// One control tick's computation (the core's tick and the link's framing), per tick.
    pub tick: Cost,
    /// A trial's computation outside its ticks (IK plan, start, retries' holds).
    pub trial: Cost,
    /// A draw request.
    pub draw: Cost,
    /// A bounded slice of an action's scoring (`Learner::work(1)`).
    pub slice: Cost,
    /// A trial handed to the learner (`Learner::receive_trial`).
    pub receive: Cost,
    /// A checkpoint written to storage (encoding, not the storage's own time).
    pub checkpoint: Cost,
    /// The held-out scoring (clustering and score of every held-out trial).
    pub heldout: Cost,
    /// Counts spent waiting for the link (reads and writes of the UART).
    pub io: u64,
    /// Bytes the link's receiver lost (overruns: a byte came before the last was read).
    pub overruns: u32,
    /// The control periods the board's timer measured (real time; none when lock-stepped).
    pub period: Cost,
    /// Periods that began late: the tick before them overran its deadline.
    pub late: u64,
    /// Stack used at most over the session (bytes), from the painted stack.
    pub stack_bytes: u32,
    /// The stack's size (bytes).
    pub stack_size: u32,
}

/// One entry of the session's report, in this order: `Started`, then `HeldOut` and a
/// `HeldOutTrial` per held-out environment (or `Stopped`, when the learner stopped on faults),
/// then `Finished` (or `Failed` at any point).
// One record at a time is built and written: the big variant's size costs nothing else.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Record<'a, const T: usize> {
    /// The session began (`resumed`: from a checkpoint in storage, after this many requests).
    Started {
        /// [`SESSION_VERSION`].
        version: u16,
        /// The seed.
        seed: u64,
        /// Requests already served before a reset (0 on a fresh start).
        resumed: u64,
    },
    /// The held-out score of the final action, over its trials that did not fail (`None`:
    /// fewer than two did not).
    HeldOut {
        /// Its score.
        score: Option<Score>,
        /// Held-out environments run.
        count: u16,
        /// Held-out trials scored (`count` less the failed ones).
        scored: u16,
    },
    /// One held-out trial.
    HeldOutTrial {
        /// Environment index.
        index: u16,
        /// True class.
        class: u8,
        /// The plant's truth of the object.
        truth: Option<Truth>,
        /// Its cluster.
        label: u8,
        /// Why it failed, if it did.
        failed: Option<WireKind>,
        /// Faults counted in it.
        faults: FaultCounts,
        /// The series.
        samples: heapless::Vec<Sample, T>,
    },
    /// The learner stopped on faults (too many failed trials in a row): what it learned before
    /// is kept (its final checkpoint), no held-out evaluation follows.
    Stopped {
        /// The kind of the last failure.
        kind: WireKind,
        /// Failed trials in a row.
        consecutive: u32,
    },
    /// The session ended.
    Finished {
        /// Trials run (learning and held-out).
        rollouts: u64,
        /// Requests of the learner served (over every life of the session).
        requests: u64,
        /// The link's counts (this life only).
        link: LinkStats,
        /// What the work cost (this life only).
        budget: Budget,
    },
    /// The session failed.
    Failed {
        /// Where.
        stage: &'a str,
        /// The error's portable kind.
        kind: WireKind,
    },
}

/// What the firmware keeps beside the learner's checkpoint to resume a session bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Resume {
    /// The session's seed.
    pub seed: u64,
    /// The learner's generator's state ([`causal_probe_core::rng::Xoshiro::to_bytes`]).
    pub rng: [u8; 32],
    /// Batches started (the noise of the next).
    pub batches: u64,
    /// Trials run.
    pub rollouts: u64,
    /// Requests served.
    pub requests: u64,
    /// The plant's object draws so far, to replay (count, times).
    pub draws: [(u16, u32); DRAW_RUNS],
    /// Entries of `draws` in use.
    pub draw_runs: u8,
}
