//! The batch interface the learner runs against: "run this action in each of the N environments
//! and fill N series (and, where the truth is known, N classes)". A simulator runs the N
//! environments in parallel; a rover runs them one after the other ([`crate::sequential`]).

use crate::fault::FaultCounts;
use crate::hal::{ErrorKind, ErrorType};
use crate::series::Series;
use crate::trajectory::Action;

/// How one trial of a batch ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TrialStatus {
    /// Not run (a batch may stop an action at its first failed trial).
    #[default]
    NotRun,
    /// Its series is good.
    Ok,
    /// It failed (after every retry) with this kind; its series must not be used.
    Failed(ErrorKind),
}

/// One trial's status and the faults counted while running it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TrialOutcome {
    /// How it ended.
    pub status: TrialStatus,
    /// Faults detected and responses made (bridged samples, retries).
    pub faults: FaultCounts,
}

impl TrialOutcome {
    /// Not run, no faults (the default).
    pub const NONE: Self = Self {
        status: TrialStatus::NotRun,
        faults: FaultCounts::ZERO,
    };
}

/// The batch interface the learner runs against.
pub trait Environments: ErrorType {
    /// Draws `count` fresh environments (new causal factors); the learner calls it once per
    /// iteration, and every action of that iteration then runs in the same environments.
    ///
    /// # Errors
    /// [`ErrorKind::OutOfRange`] when `count` is more than the bench can hold.
    fn draw(&mut self, count: usize) -> Result<(), Self::Error>;

    /// Runs `action` once in each current environment `i`, filling `series[i]`, `outcomes[i]`
    /// and, where the true class is known, `classes[i]` (else `None`). The slices have the
    /// length given to the last [`Environments::draw`]. A failed trial is reported in its
    /// outcome, in environment order, so that the learner can count failures in a row.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidConfig`] for a bad request (learning stops). A batch may also
    /// report a fault as an error of its kind: the learner then counts one failed trial.
    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), Self::Error>;
}

impl<E: Environments + ?Sized> Environments for &mut E {
    fn draw(&mut self, count: usize) -> Result<(), Self::Error> {
        E::draw(self, count)
    }
    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), Self::Error> {
        E::run(self, action, series, classes, outcomes)
    }
}
