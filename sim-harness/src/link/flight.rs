//! The flight side of a HIL run on the bench: [`LinkBench`] runs the learner's batches over a
//! link through the no_std [`LinkBatch`] (the one the flight firmware runs on), the
//! environments one after the other on the single plant, so the same seed gives the same bits
//! as `run`; it adds what the harness reports: the environments, the latest failure, the
//! link faults logged where they happened.

use super::transport::Connector;
use crate::HELDOUT_BATCH;
use crate::bench::{BenchError, Environment, check_batch, check_draw};
use crate::inject::Injected;
use crate::runner::Bench;
use crate::scenario::RunConfig;
use crate::world::{EnvParams, SimError};
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::hal;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::TrialError;
use causal_probe_link::batch::BatchError;
use causal_probe_link::{LinkBatch, LinkError, LinkRig, LinkStats};
use std::time::Instant;

/// The flight side's rig: the link over a reconnecting socket.
pub type FlightRig = LinkRig<Connector>;
/// The flight side's batch over that rig, with room for the held-out draw.
pub type FlightBatch = LinkBatch<Connector, HELDOUT_BATCH>;

/// A link error as the bench's error.
fn sim(e: &LinkError<super::transport::IoError>) -> SimError {
    let what = match e {
        LinkError::Io(io) => format!("I/O: {io}"),
        LinkError::Plant(k) => format!("the plant refused: {k}"),
        other => format!("{other:?}"),
    };
    SimError::Link {
        kind: hal::Error::kind(e),
        what,
    }
}

/// A batch error as the bench's error for environment `env`.
fn bench_error(env: Option<usize>, e: BatchError<super::transport::IoError>) -> BenchError {
    BenchError {
        env,
        error: e.map_hal(|l| sim(&l)),
    }
}

/// The learner's batch interface over a link to one plant.
pub struct LinkBench<'a> {
    batch: &'a mut FlightBatch,
    scenario: RunConfig,
    envs: Vec<Environment>,
    last_failure: Option<BenchError>,
    logged: LinkStats,
    started: Instant,
}

impl<'a> LinkBench<'a> {
    /// A bench for one seed of `scenario` over `batch` (the plant reseeds its objects from `seed`).
    ///
    /// # Errors
    /// The link's error.
    pub fn new(batch: &'a mut FlightBatch, scenario: &RunConfig, seed: u64) -> Result<Self, SimError> {
        batch.begin(seed).map_err(|e| sim(&e))?;
        let logged = *batch.rig_ref().stats();
        Ok(Self {
            batch,
            scenario: scenario.clone(),
            envs: Vec::new(),
            last_failure: None,
            logged,
            started: Instant::now(),
        })
    }

    /// Logs the link faults seen since the last log line, with where they happened.
    fn log_faults(&mut self, env: usize) {
        let now = *self.batch.rig_ref().stats();
        let was = self.logged;
        let d = |a: u64, b: u64| a.saturating_sub(b);
        let parts = [
            ("timeouts", d(now.timeouts, was.timeouts)),
            ("corrupt frames", d(now.corrupt, was.corrupt)),
            ("late replies dropped", d(now.stale, was.stale)),
            ("sequence gaps", d(now.gaps, was.gaps)),
            ("disconnects", d(now.disconnects, was.disconnects)),
            ("handshakes", d(now.resyncs, was.resyncs)),
        ];
        if parts.iter().any(|(_, n)| *n > 0) {
            eprintln!(
                "flight: [{:.3} s] link faults in batch {}, environment {env}: {}",
                self.started.elapsed().as_secs_f64(),
                self.batch.batches(),
                crate::counts::nonzero(parts.iter())
            );
        }
        self.logged = now;
    }
}

impl hal::ErrorType for LinkBench<'_> {
    type Error = BenchError;
}

impl Environments for LinkBench<'_> {
    fn draw(&mut self, count: usize) -> Result<(), BenchError> {
        check_draw(count)?;
        self.batch.select(count).map_err(|e| bench_error(None, TrialError::Hal(e)))?;
        let blank = Environment {
            params: EnvParams::with_factor(self.scenario.scenario(), 0.0),
            class: 0,
            factor: 0.0,
            seed: 0,
            second: None,
        };
        self.envs = vec![blank; count];
        Ok(())
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), BenchError> {
        check_batch(self.envs.len(), series.len(), classes.len(), outcomes.len())?;
        for (i, ((s, c), o)) in series.iter_mut().zip(classes.iter_mut()).zip(outcomes.iter_mut()).enumerate() {
            let trial = self.batch.trial(i, action, s).map_err(|e| bench_error(Some(i), e))?;
            self.log_faults(i);
            if let (Some(truth), Some(slot)) = (trial.truth, self.envs.get_mut(i)) {
                *slot = Environment {
                    params: EnvParams::with_factor(self.scenario.scenario(), truth.factor),
                    class: trial.class,
                    factor: truth.factor,
                    seed: truth.noise_seed,
                    second: None,
                };
            }
            if let (TrialStatus::Failed(_), Some(e)) = (trial.outcome.status, trial.error) {
                self.last_failure = Some(bench_error(Some(i), e));
            }
            *c = Some(trial.class);
            *o = trial.outcome;
        }
        Ok(())
    }
}

impl Bench for LinkBench<'_> {
    fn environments(&self) -> &[Environment] {
        &self.envs
    }
    fn last_failure(&self) -> Option<&BenchError> {
        self.last_failure.as_ref()
    }
    fn injected(&self) -> Injected {
        Injected::default()
    }
    fn rollouts(&self) -> u64 {
        self.batch.rollouts()
    }
}
