//! The learning run's flight recorder (`run --record FILE`, `flight --record FILE`): every trial
//! the learner asked for, with its seed, batch, environment (class and factor, where the bench
//! knows them), how it ended, its faults and the series the learner read, as MCAP. It wraps any
//! [`Bench`] ([`recorded`], an [`Observed`] bench), so a run without `--record` runs the bare
//! bench: nothing to pay.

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

/// The topic of the trial messages.
pub const TOPIC: &str = "/trials";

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
        let channel = file.json_channel(TOPIC, "causal_probe.Trial", TRIAL_SCHEMA).map_err(err)?;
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

/// One batch as the bench ran it: what an [`Observed`] bench's hook is shown.
pub struct Seen<'s> {
    /// The seed's batches so far, this one included (one per scored action): on a fresh
    /// bench, the batch's rollout number (its trials' noise).
    pub batch: u64,
    /// The action's displacement vectors.
    pub steps: &'s [[f32; 3]],
    /// The action's contact lead (rad; infinite: stiff).
    pub lead: f32,
    /// The batch's environments, as the bench knows them.
    pub environments: &'s [Environment],
    /// Each trial's samples (meaningful where its outcome is `Ok`).
    pub series: &'s [&'s [[f32; 3]]],
    /// Each trial's true class, where known.
    pub classes: &'s [Option<u8>],
    /// Each trial's outcome.
    pub outcomes: &'s [TrialOutcome],
}

/// A bench that shows every batch it runs to a hook, after running it (the flight recorder's
/// and the replay's view of a learning run); without one the bare bench runs.
pub struct Observed<'a, B, F> {
    inner: &'a mut B,
    hook: F,
    batch: u64,
}

impl<'a, B: Bench, F: FnMut(&Seen<'_>)> Observed<'a, B, F> {
    /// Shows `hook` the batches `inner` runs.
    pub fn new(inner: &'a mut B, hook: F) -> Self {
        Self { inner, hook, batch: 0 }
    }
}

/// `inner`, every trial of which goes to `log` as well, for `seed`.
pub fn recorded<'a, B: Bench>(inner: &'a mut B, log: &'a TrialLog, seed: u64) -> Observed<'a, B, impl FnMut(&Seen<'_>) + 'a> {
    Observed::new(inner, move |seen: &Seen<'_>| {
        let parts = seen.series.iter().zip(seen.classes).zip(seen.outcomes).enumerate();
        for (i, ((s, c), o)) in parts {
            let good = o.status == TrialStatus::Ok;
            let v = serde_json::json!({
                "seed": seed,
                "batch": seen.batch,
                "environment": i,
                "class": c,
                "factor": seen.environments.get(i).map(|e| e.factor),
                "status": status(o.status),
                "faults": o.faults,
                "action": seen.steps,
                "lead": seen.lead.is_finite().then_some(seen.lead),
                "series": if good { s } else { &[][..] },
            });
            log.write(&v);
        }
    })
}

fn status(s: TrialStatus) -> String {
    match s {
        TrialStatus::Ok => "ok".into(),
        TrialStatus::NotRun => "not run".into(),
        TrialStatus::Failed(kind) => kind.to_string(),
    }
}

impl<B: ErrorType, F> ErrorType for Observed<'_, B, F> {
    type Error = B::Error;
}

impl<B: Bench, F: FnMut(&Seen<'_>)> Environments for Observed<'_, B, F> {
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
        let samples: Vec<&[[f32; 3]]> = series.iter().map(Series::samples).collect();
        let seen = Seen {
            batch: self.batch,
            steps: action.steps.as_slice(),
            lead: action.lead,
            environments: self.inner.environments(),
            series: &samples,
            classes,
            outcomes,
        };
        (self.hook)(&seen);
        r
    }
}

impl<B: Bench, F: FnMut(&Seen<'_>)> Bench for Observed<'_, B, F> {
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
