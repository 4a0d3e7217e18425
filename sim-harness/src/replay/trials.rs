//! The learning run's flight recorder (`run --record FILE`, `flight --record FILE`): every trial
//! the learner asked for, with its seed, batch, environment (class and factor, where the bench
//! knows them), how it ended, its faults and the series the learner read, as MCAP. It wraps any
//! [`Bench`] ([`Recorded`]), so a run without `--record` runs the bare bench: nothing to pay.

use super::mcap::FileOut;
use crate::bench::Environment;
use crate::inject::Injected;
use crate::runner::Bench;
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::hal::ErrorType;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

const TRIAL_SCHEMA: &str = r#"{"title":"causal_probe.Trial","type":"object","properties":{"seed":{"type":"integer"},"batch":{"type":"integer","description":"the seed's batches so far: one per scored action"},"environment":{"type":"integer"},"class":{"type":["integer","null"]},"factor":{"type":["number","null"]},"status":{"type":"string","description":"ok, not run, or the failure's kind"},"faults":{"type":"object"},"action":{"type":"array"},"series":{"type":"array","description":"the samples the learner read, m"}}}"#;

/// Why the trial log could not write.
#[derive(Debug, thiserror::Error)]
#[error("{}: the trial recorder cannot write: {why}", path.display())]
pub struct TrialLogError {
    /// The file.
    pub path: PathBuf,
    /// What failed.
    pub why: String,
}

/// An MCAP file of trials, shared by the seeds of a run (they run one after another).
pub struct TrialLog {
    file: Mutex<FileOut>,
    channel: u16,
    path: PathBuf,
}

impl TrialLog {
    /// A new log at `path`.
    ///
    /// # Errors
    /// [`TrialLogError`] when the file cannot be created.
    pub fn create(path: &Path) -> Result<Self, TrialLogError> {
        let err = |why: String| TrialLogError {
            path: path.to_path_buf(),
            why,
        };
        let mut file = FileOut::create(path, mcap::WriteOptions::default(), Instant::now()).map_err(err)?;
        let channel = file.json_channel("/trials", "causal_probe.Trial", TRIAL_SCHEMA).map_err(err)?;
        Ok(Self {
            file: Mutex::new(file),
            channel,
            path: path.to_path_buf(),
        })
    }

    fn write(&self, value: &serde_json::Value) {
        if let Ok(mut file) = self.file.lock() {
            file.json(self.channel, value);
        }
    }

    /// Finishes the file (its summary and footer).
    ///
    /// # Errors
    /// [`TrialLogError`]: the first write that failed, or the finish.
    pub fn finish(self) -> Result<(), TrialLogError> {
        let path = self.path;
        let file = match self.file.into_inner() {
            Ok(f) => f,
            Err(_) => {
                return Err(TrialLogError {
                    path,
                    why: "a seed panicked while writing".into(),
                });
            }
        };
        file.finish().map_err(|why| TrialLogError { path, why })
    }
}

/// A bench whose every trial goes to a [`TrialLog`] as well.
pub struct Recorded<'a, B> {
    inner: &'a mut B,
    log: &'a TrialLog,
    seed: u64,
    batch: u64,
}

impl<'a, B> Recorded<'a, B> {
    /// Records the trials `inner` runs for `seed`.
    pub fn new(inner: &'a mut B, log: &'a TrialLog, seed: u64) -> Self {
        Self {
            inner,
            log,
            seed,
            batch: 0,
        }
    }
}

fn status(s: TrialStatus) -> String {
    match s {
        TrialStatus::Ok => "ok".into(),
        TrialStatus::NotRun => "not run".into(),
        TrialStatus::Failed(kind) => kind.to_string(),
    }
}

impl<B: ErrorType> ErrorType for Recorded<'_, B> {
    type Error = B::Error;
}

impl<B: Bench> Environments for Recorded<'_, B> {
    fn draw(&mut self, count: usize) -> Result<(), Self::Error> {
        self.inner.draw(count)
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), Self::Error> {
        let r = self.inner.run(action, series, classes, outcomes);
        self.batch += 1;
        let envs: &[Environment] = self.inner.environments();
        for (i, ((s, c), o)) in series.iter().zip(classes.iter()).zip(outcomes.iter()).enumerate() {
            let good = o.status == TrialStatus::Ok;
            let v = serde_json::json!({
                "seed": self.seed,
                "batch": self.batch,
                "environment": i,
                "class": c,
                "factor": envs.get(i).map(|e| e.factor),
                "status": status(o.status),
                "faults": o.faults,
                "action": action.steps.as_slice(),
                "series": if good { s.samples() } else { &[] },
            });
            self.log.write(&v);
        }
        r
    }
}

impl<B: Bench> Bench for Recorded<'_, B> {
    fn environments(&self) -> &[Environment] {
        self.inner.environments()
    }
    fn last_failure(&self) -> Option<&crate::bench::BenchError> {
        self.inner.last_failure()
    }
    fn injected(&self) -> Injected {
        self.inner.injected()
    }
    fn rollouts(&self) -> u64 {
        self.inner.rollouts()
    }
}
