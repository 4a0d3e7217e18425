//! The flight side of a HIL run on the bench: [`LinkBench`] runs the learner's batches over a
//! link, the environments one after the other on the single plant, each trial through the
//! core's executor exactly as the in-process bench runs it (same sensor-noise seeds, from the
//! plant's truth), so the same seed gives the same bits as `run`.

use super::transport::Connector;
use crate::bench::{BenchError, Environment, SimBench, check_batch, check_draw, trial_status};
use crate::inject::Injected;
use crate::runner::Bench;
use crate::scenario::RunConfig;
use crate::world::{EnvParams, SimError};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{self, Environments, ObjectSelect, TrialOutcome};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::{Executor, TrialError};
use causal_probe_link::{LinkError, LinkRig, LinkStats};
use std::time::Instant;

/// The flight side's rig: the link over a reconnecting socket.
pub type FlightRig = LinkRig<Connector>;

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

/// The learner's batch interface over a link to one plant.
pub struct LinkBench<'a> {
    rig: &'a mut FlightRig,
    exec: Executor,
    scenario: RunConfig,
    envs: Vec<Environment>,
    runs: u64,
    rollouts: u64,
    last_failure: Option<BenchError>,
    logged: LinkStats,
    started: Instant,
}

impl<'a> LinkBench<'a> {
    /// A bench for one seed of `scenario` over `rig` (the plant reseeds its objects from `seed`).
    ///
    /// # Errors
    /// The link's error, or the core refusing the trial configuration.
    pub fn new(rig: &'a mut FlightRig, scenario: &RunConfig, exec: Executor, seed: u64) -> Result<Self, SimError> {
        rig.begin(seed).map_err(|e| sim(&e))?;
        let logged = *rig.stats();
        Ok(Self {
            rig,
            exec,
            scenario: scenario.clone(),
            envs: Vec::new(),
            runs: 0,
            rollouts: 0,
            last_failure: None,
            logged,
            started: Instant::now(),
        })
    }

    /// Logs the link faults seen since the last log line, with where they happened.
    fn log_faults(&mut self, env: usize) {
        let now = *self.rig.stats();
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
        let seen: Vec<String> = parts.iter().filter(|(_, n)| *n > 0).map(|(w, n)| format!("{n} {w}")).collect();
        if !seen.is_empty() {
            eprintln!(
                "flight: [{:.3} s] link faults in batch {}, environment {env}: {}",
                self.started.elapsed().as_secs_f64(),
                self.runs,
                seen.join(", ")
            );
        }
        self.logged = now;
    }

    /// Presents object `i` (the link repeats a lost presentation itself) and records it.
    fn present(&mut self, i: usize) -> Result<Environment, TrialError<SimError>> {
        let class = self.rig.present(i).map_err(|e| TrialError::Hal(sim(&e)))?;
        let truth = self.rig.truth().ok_or_else(|| {
            TrialError::Hal(SimError::Request(
                "the plant sent no truth for its object: `flight` needs a simulated plant".into(),
            ))
        })?;
        let env = Environment {
            params: EnvParams::with_factor(&self.scenario, truth.factor),
            class: class.unwrap_or(0),
            factor: truth.factor,
            seed: truth.noise_seed,
        };
        if let Some(slot) = self.envs.get_mut(i) {
            *slot = env;
        }
        Ok(env)
    }

    /// One trial of `action` in presented environment `env` (retried after faults by the core).
    fn trial<const W: usize, const T: usize>(
        &mut self,
        env: &Environment,
        action: &Action<W>,
        out: &mut Series<T>,
        faults: &mut FaultCounts,
    ) -> Result<(), TrialError<SimError>> {
        let noise = SimBench::noise(env, self.runs);
        let result = self.exec.run_trial(&mut *self.rig, action, &noise, out, faults);
        result.map(|_| ()).map_err(|e| e.map_hal(|l| sim(&l)))
    }
}

impl hal::ErrorType for LinkBench<'_> {
    type Error = BenchError;
}

impl Environments for LinkBench<'_> {
    fn draw(&mut self, count: usize) -> Result<(), BenchError> {
        check_draw(count)?;
        self.rig.select(count).map_err(|e| BenchError {
            env: None,
            error: TrialError::Hal(sim(&e)),
        })?;
        let blank = Environment {
            params: EnvParams::with_factor(&self.scenario, 0.0),
            class: 0,
            factor: 0.0,
            seed: 0,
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
        self.runs += 1;
        for (i, ((s, c), o)) in series.iter_mut().zip(classes.iter_mut()).zip(outcomes.iter_mut()).enumerate() {
            let mut faults = FaultCounts::ZERO;
            let result = match self.present(i) {
                Ok(env) => self.trial(&env, action, s, &mut faults),
                Err(e) => {
                    // The trial never ran: count its failure here (the core counts its own).
                    let kind = hal::Error::kind(&e);
                    if !kind.is_config() {
                        faults.record(kind);
                        faults.failed_trials += 1;
                    }
                    Err(e)
                }
            };
            self.rollouts += 1;
            self.log_faults(i);
            *c = self.envs.get(i).map(|e| e.class);
            o.faults = faults;
            o.status = trial_status(i, result, &mut self.last_failure)?;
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
        self.rollouts
    }
}
