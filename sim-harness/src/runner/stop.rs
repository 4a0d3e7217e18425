//! Why a run failed or a seed's learning ended, and what a learning run needs of its bench.

use crate::bench::{BenchError, Environment, SimBench};
use crate::inject::Injected;
use crate::world::SimError;
use causal_probe_core::batch::Environments;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{LearnerError, ProposeError, StopReason};
use std::fmt;

/// Why a run failed.
#[derive(Debug)]
pub enum RunError {
    /// The arm asset could not be loaded.
    Sim(SimError),
    /// The learner failed (bad options, a fatal bench error, or too many faults).
    Learner(LearnerError<BenchError>),
    /// The learner refused the scenario's proposed actions.
    Propose(ProposeError),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim(e) => write!(f, "{e}"),
            Self::Learner(LearnerError::Batch(e)) => write!(f, "bench failed: {e}"),
            Self::Learner(e) => write!(f, "{e}"),
            Self::Propose(e) => write!(f, "learning.face_pushes: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<LearnerError<BenchError>> for RunError {
    fn from(e: LearnerError<BenchError>) -> Self {
        Self::Learner(e)
    }
}

/// Why a seed's learning ended: it finished, or it stopped early and keeps what it learned.
#[derive(Clone, Debug, PartialEq)]
pub enum SeedStop {
    /// Learning finished (every iteration ran, or the target was reached).
    Finished(StopReason),
    /// The learner stopped on faults (too many failed trials in a row): the iterations before
    /// are kept, the held-out evaluation is not run.
    Faults {
        /// The kind of the last failure.
        kind: ErrorKind,
        /// Failed trials in a row.
        consecutive: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
    /// Learning ended without a single scored action.
    NothingScored {
        /// Failed actions.
        failed: u32,
        /// The latest failed trial's reason.
        last: Option<String>,
    },
}

impl SeedStop {
    /// True when learning finished; a seed that stopped early is not a result (a `--resume`
    /// runs it again).
    pub fn finished(&self) -> bool {
        matches!(self, Self::Finished(_))
    }
}

impl fmt::Display for SeedStop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let last = |l: &Option<String>| l.clone().unwrap_or_else(|| "none".into());
        match self {
            Self::Finished(StopReason::Iterations) => f.write_str("every iteration ran"),
            Self::Finished(StopReason::TargetReached) => f.write_str("the target reward was reached"),
            Self::Faults {
                kind,
                consecutive,
                last: l,
            } => {
                write!(
                    f,
                    "stopped on faults: {consecutive} failed trials in a row ({kind}); last failure: {}",
                    last(l)
                )
            }
            Self::NothingScored { failed, last: l } => {
                write!(
                    f,
                    "stopped: no action could be scored ({failed} actions failed); last failure: {}",
                    last(l)
                )
            }
        }
    }
}

/// What a learning run needs of a bench beyond the batch interface: the simulated bench in
/// this process, or a plant over a HIL link.
pub trait Bench: Environments<Error = BenchError> {
    /// The current environments (after a draw and a batch).
    fn environments(&self) -> &[Environment];
    /// The latest failed trial and its reason.
    fn last_failure(&self) -> Option<&BenchError>;
    /// Faults the harness injected (zero when none).
    fn injected(&self) -> Injected;
    /// Rollouts run so far.
    fn rollouts(&self) -> u64;
}

impl Bench for SimBench {
    fn environments(&self) -> &[Environment] {
        SimBench::environments(self)
    }
    fn last_failure(&self) -> Option<&BenchError> {
        SimBench::last_failure(self)
    }
    fn injected(&self) -> Injected {
        SimBench::injected(self)
    }
    fn rollouts(&self) -> u64 {
        self.rollout_counter().load(std::sync::atomic::Ordering::Relaxed)
    }
}
