//! The batch interface over a link to one simulated plant: [`LinkBatch`] runs an action's
//! trials in the drawn environments one after the other, each with the sensor noise the
//! plant's truth seeds ([`trial_noise`]), so a run over the link gives the bits of the same
//! run in process. The flight firmware and the host's `flight` command both run on it.

use crate::rig::{DRAW_RUNS, LinkError, LinkRig};
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{self, ErrorKind};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::{Executor, TrialError};
use embedded_io::{Read, Write};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::protocol::Truth;
use causal_probe_core::hal::ObjectSelect;

/// The sensor-noise generator of one trial: the object's noise seed mixed with the batch
/// number (from 1), so every action sees fresh noise and a retried trial the same noise.
pub fn trial_noise(noise_seed: u64, batch: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(noise_seed ^ batch.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// The error of a batch over a link: a trial's configuration error or the link's.
pub type BatchError<E> = TrialError<LinkError<E>>;

/// What one trial over the link gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTrial<E> {
    /// The object's true class (0 until an object of this draw was presented).
    pub class: u8,
    /// The object's truth (`None` until an object of this draw was presented).
    pub truth: Option<Truth>,
    /// The trial's status and faults.
    pub outcome: TrialOutcome,
    /// Why it failed, when it did (the last attempt's error).
    pub error: Option<BatchError<E>>,
}

/// An action's trials over a link, up to `N` environments per draw.
#[derive(Clone, Debug)]
pub struct LinkBatch<L, const N: usize> {
    rig: LinkRig<L>,
    exec: Executor,
    batches: u64,
    rollouts: u64,
    count: usize,
    seen: [(u8, Option<Truth>); N],
}

impl<L: Read + Write, const N: usize> LinkBatch<L, N> {
    /// The batch over `rig`, running trials as `exec` validated them.
    pub fn new(rig: LinkRig<L>, exec: Executor) -> Self {
        Self {
            rig,
            exec,
            batches: 0,
            rollouts: 0,
            count: 0,
            seen: [(0, None); N],
        }
    }

    /// The rig.
    pub fn rig(&mut self) -> &mut LinkRig<L> {
        &mut self.rig
    }

    /// The rig, to read.
    pub fn rig_ref(&self) -> &LinkRig<L> {
        &self.rig
    }

    /// The executor trials run with.
    pub fn executor(&self) -> &Executor {
        &self.exec
    }

    /// Batches started (the batch number of the latest).
    pub fn batches(&self) -> u64 {
        self.batches
    }

    /// Trials run (retries inside a trial not counted).
    pub fn rollouts(&self) -> u64 {
        self.rollouts
    }

    /// Starts the run of `seed`: the plant reseeds its objects, the batch and trial counts
    /// start from zero.
    ///
    /// # Errors
    /// The link's error.
    pub fn begin(&mut self, seed: u64) -> Result<(), LinkError<L::Error>> {
        self.rig.begin(seed)?;
        (self.batches, self.rollouts, self.count) = (0, 0, 0);
        self.seen = [(0, None); N];
        Ok(())
    }

    /// Continues the run of `seed` after a restart from a checkpoint: the plant's draws to
    /// replay (from [`LinkRig::draw_log`]), the batches started and the trials run; the
    /// current draw is the last one logged.
    ///
    /// # Errors
    /// [`LinkError::Capacity`] for a log beyond [`crate::rig::DRAW_RUNS`] or a draw beyond `N`.
    pub fn resume(
        &mut self,
        seed: u64,
        draws: [(u16, u32); DRAW_RUNS],
        runs: usize,
        batches: u64,
        rollouts: u64,
    ) -> Result<(), LinkError<L::Error>> {
        let count = runs.checked_sub(1).and_then(|i| draws.get(i)).map_or(0, |d| usize::from(d.0));
        if count > N {
            return Err(LinkError::Capacity);
        }
        self.rig.resume(seed, draws, runs)?;
        (self.batches, self.rollouts, self.count) = (batches, rollouts, count);
        self.seen = [(0, None); N];
        Ok(())
    }

    /// The class and truth of environment `i` of the current draw.
    pub fn environment(&self, i: usize) -> Option<(u8, Option<Truth>)> {
        self.seen.get(i).copied().filter(|_| i < self.count)
    }

    /// Chooses `count` fresh objects at the plant.
    ///
    /// # Errors
    /// [`ErrorKind::OutOfRange`] (as [`LinkError::Plant`]) beyond `N`; the link's error.
    pub fn select(&mut self, count: usize) -> Result<(), LinkError<L::Error>> {
        if count > N {
            return Err(LinkError::Plant(ErrorKind::OutOfRange));
        }
        self.rig.select(count)?;
        self.count = count;
        self.seen = [(0, None); N];
        Ok(())
    }

    /// Runs `action` on environment `i` of the current draw into `out`; environment 0
    /// starts a new batch (a fresh noise draw for every environment).
    ///
    /// # Errors
    /// A configuration error of the trial (the learning must stop); a fault is the trial's
    /// outcome, not an error.
    pub fn trial<const W: usize, const T: usize>(
        &mut self,
        i: usize,
        action: &Action<W>,
        out: &mut Series<T>,
    ) -> Result<LinkTrial<L::Error>, BatchError<L::Error>> {
        if i >= self.count {
            return Err(TrialError::Hal(LinkError::Capacity));
        }
        if i == 0 {
            self.batches = self.batches.saturating_add(1);
        }
        let mut faults = FaultCounts::ZERO;
        let result = match self.present(i) {
            Ok(truth) => {
                let noise = trial_noise(truth.noise_seed, self.batches);
                self.exec.run_trial(&mut self.rig, action, &noise, out, &mut faults).map(|_| ())
            }
            Err(e) => {
                // The trial never ran: count its failure here (the executor counts its own).
                let kind = hal::Error::kind(&e);
                if !kind.is_config() {
                    faults.record_failed(kind);
                }
                Err(TrialError::Hal(e))
            }
        };
        self.rollouts = self.rollouts.saturating_add(1);
        let (status, error) = match result {
            Ok(()) => (TrialStatus::Ok, None),
            Err(e) if hal::Error::kind(&e).is_config() => return Err(e),
            Err(e) => (TrialStatus::Failed(hal::Error::kind(&e)), Some(e)),
        };
        let (class, truth) = self.seen.get(i).copied().unwrap_or((0, None));
        Ok(LinkTrial {
            class,
            truth,
            outcome: TrialOutcome { status, faults },
            error,
        })
    }

    /// Presents object `i` (the link repeats a lost presentation itself) and records it.
    fn present(&mut self, i: usize) -> Result<Truth, LinkError<L::Error>> {
        let class = self.rig.present(i)?;
        // A plant without truth (hardware) cannot reproduce a simulated run's noise.
        let truth = self.rig.truth().ok_or(LinkError::Plant(ErrorKind::InvalidConfig))?;
        if let Some(slot) = self.seen.get_mut(i) {
            *slot = (class.unwrap_or(0), Some(truth));
        }
        Ok(truth)
    }
}

impl<L: Read + Write, const N: usize> hal::ErrorType for LinkBatch<L, N> {
    type Error = BatchError<L::Error>;
}

impl<L: Read + Write, const N: usize> Environments for LinkBatch<L, N> {
    fn draw(&mut self, count: usize) -> Result<(), Self::Error> {
        self.select(count).map_err(TrialError::Hal)
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), Self::Error> {
        if series.len() != self.count || classes.len() != self.count || outcomes.len() != self.count {
            return Err(TrialError::Sizes {
                waypoints: W,
                capacity: series.len(),
            });
        }
        for (i, ((s, c), o)) in series.iter_mut().zip(classes.iter_mut()).zip(outcomes.iter_mut()).enumerate() {
            let trial = self.trial(i, action, s)?;
            *c = Some(trial.class);
            *o = trial.outcome;
        }
        Ok(())
    }
}
