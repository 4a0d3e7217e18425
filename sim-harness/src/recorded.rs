//! Series recorded outside a learning run, read back for `classify`: a CSV of time and the
//! object's position (docs/classify.md), resampled onto the learner's sample times, or the
//! trials of one action in a flight recorder's MCAP (`run --record`, `flight --record`).

use crate::output::{self, OutputError};
use crate::replay::trials::TOPIC as TRIALS_TOPIC;
use crate::{SimAction, SimSeries};
use causal_probe_core::trajectory::TrialPlan;
use std::path::{Path, PathBuf};

/// How far (s) a recording may stop short of a sample time and still be read there: the
/// rounding of times printed with microseconds.
const TIME_SLACK: f64 = 1e-6;

/// One recorded series and what the recording says about its object.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedSeries {
    /// Where it came from: the file, and for a trial of an MCAP its seed, batch and environment.
    pub name: String,
    /// The positions at the learner's sample times, m.
    pub series: SimSeries,
    /// The true class, where the recording knows it.
    pub class: Option<u8>,
    /// The factor's true value, where the recording knows it.
    pub factor: Option<f32>,
}

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordedError {
    /// The file cannot be opened or read.
    #[error("{}: cannot read: {why}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        why: String,
    },
    /// A CSV line or field is malformed, missing or out of order.
    #[error("{}: line {line}: {why}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// The line (from 1; the header is line 1).
        line: u64,
        /// What is wrong, naming the column and its value.
        why: String,
    },
    /// The recording does not give a position at every sample time of the trial.
    #[error("{}: {why}", path.display())]
    Coverage {
        /// The file.
        path: PathBuf,
        /// What is missing.
        why: String,
    },
    /// The MCAP is not a flight recorder's, or holds no trial of the action.
    #[error("{}: {why}", path.display())]
    Trials {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// The times (s since the trial began) of a trial's samples: after every `sample_every` ticks.
pub fn sample_times(plan: &TrialPlan) -> Vec<f64> {
    let step = f64::from(plan.sample_every) * f64::from(plan.dt);
    (1..=plan.samples).map(|i| i as f64 * step).collect()
}

/// Reads a recording: the trials of `action` from a flight recorder's MCAP (`.mcap`), or one
/// series from a CSV (any other name) resampled onto `plan`'s sample times.
///
/// # Errors
/// [`RecordedError`], naming the file and what is wrong.
pub fn read(path: &Path, plan: &TrialPlan, action: &SimAction) -> Result<Vec<RecordedSeries>, RecordedError> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap")) {
        read_trials(path, action, plan.samples)
    } else {
        read_csv(path, plan).map(|r| vec![r])
    }
}

/// Reads a CSV with a header naming the columns `t` (s since the action began), `x`, `y`, `z`
/// (the object's position as the sensor read it, m, the arm's frame; other columns are
/// ignored), its times increasing, and resamples it linearly onto `plan`'s sample times.
///
/// # Errors
/// [`RecordedError`]: an unreadable file, a missing column, a field that is not a finite
/// number, times that do not increase, a recording that does not cover every sample time.
pub fn read_csv(path: &Path, plan: &TrialPlan) -> Result<RecordedSeries, RecordedError> {
    let rows = csv_rows(path)?;
    let times = sample_times(plan);
    let (first, last) = (times.first().copied().unwrap_or(0.0), times.last().copied().unwrap_or(0.0));
    let (t0, t1) = match (rows.first(), rows.last()) {
        (Some(a), Some(b)) => (a.0, b.0),
        _ => return Err(coverage(path, "no rows under the header".into())),
    };
    if t0 > first + TIME_SLACK || t1 < last - TIME_SLACK {
        return Err(coverage(
            path,
            format!(
                "its times run from {t0} s to {t1} s; the learner samples from {first} s to {last} s (t is seconds since the action began)"
            ),
        ));
    }
    let mut series = SimSeries::new();
    let mut k = 0;
    for t in times {
        while k + 2 < rows.len() && rows[k + 1].0 <= t {
            k += 1;
        }
        let (a, b) = (rows[k], rows.get(k + 1).copied().unwrap_or(rows[k]));
        let w = if b.0 > a.0 {
            ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let p = [0, 1, 2].map(|i| {
            if w == 0.0 {
                a.1[i]
            } else {
                (f64::from(a.1[i]) * (1.0 - w) + f64::from(b.1[i]) * w) as f32
            }
        });
        series
            .push(p)
            .map_err(|_| coverage(path, format!("more than {} samples", crate::SAMPLES)))?;
    }
    Ok(RecordedSeries {
        name: path.display().to_string(),
        series,
        class: None,
        factor: None,
    })
}

fn coverage(path: &Path, why: String) -> RecordedError {
    RecordedError::Coverage {
        path: path.to_path_buf(),
        why,
    }
}

/// The CSV's rows as (t, position), checked: named columns, finite numbers, increasing times.
fn csv_rows(path: &Path) -> Result<Vec<(f64, [f32; 3])>, RecordedError> {
    let line_err = |line: u64, why: String| RecordedError::Line {
        path: path.to_path_buf(),
        line,
        why,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| RecordedError::Read {
            path: path.to_path_buf(),
            why: e.to_string(),
        })?;
    let header = reader.headers().map_err(|e| line_err(1, e.to_string()))?.clone();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| line_err(1, format!("no column `{name}` in the header (the columns are t, x, y, z)")))
    };
    let cols = [column("t")?, column("x")?, column("y")?, column("z")?];
    let mut rows: Vec<(f64, [f32; 3])> = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i as u64 + 2;
        let record = record.map_err(|e| line_err(line, e.to_string()))?;
        let mut v = [0.0f64; 4];
        for (slot, (&c, name)) in v.iter_mut().zip(cols.iter().zip(["t", "x", "y", "z"])) {
            let text = record.get(c).unwrap_or("");
            *slot = text
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| line_err(line, format!("column `{name}`: `{text}` is not a finite number")))?;
        }
        if let Some(&(prev, _)) = rows.last()
            && v[0] <= prev
        {
            return Err(line_err(line, format!("column `t`: {} s does not come after {prev} s", v[0])));
        }
        rows.push((v[0], [v[1] as f32, v[2] as f32, v[3] as f32]));
    }
    Ok(rows)
}

/// Writes `series` as a CSV that [`read_csv`] reads back to the same bits: `t,x,y,z`, one row
/// per sample at `plan`'s sample times.
///
/// # Errors
/// [`OutputError`] when the file cannot be written.
pub fn write_csv(path: &Path, series: &SimSeries, plan: &TrialPlan) -> Result<(), OutputError> {
    let mut text = String::from("t,x,y,z\n");
    for (t, p) in sample_times(plan).iter().zip(series.samples()) {
        text.push_str(&format!("{t},{},{},{}\n", p[0], p[1], p[2]));
    }
    output::write_atomic(path, text.as_bytes())
}

/// The trials of `action` in a flight recorder's MCAP that did not fail, in the file's order.
fn read_trials(path: &Path, action: &SimAction, samples: usize) -> Result<Vec<RecordedSeries>, RecordedError> {
    let trials_err = |why: String| RecordedError::Trials {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| RecordedError::Read {
        path: path.to_path_buf(),
        why: e.to_string(),
    })?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| trials_err(format!("not an MCAP file: {e}")))?;
    let (mut out, mut seen) = (Vec::new(), 0usize);
    for message in stream {
        let m = message.map_err(|e| trials_err(format!("a damaged MCAP record: {e}")))?;
        if m.channel.topic != TRIALS_TOPIC {
            continue;
        }
        seen += 1;
        let v: serde_json::Value =
            serde_json::from_slice(&m.data).map_err(|e| trials_err(format!("trial message {seen} is not JSON: {e}")))?;
        if let Some(r) = trial_of(path, &v, action, samples).map_err(|why| trials_err(format!("trial message {seen}: {why}")))? {
            out.push(r);
        }
    }
    if seen == 0 {
        return Err(trials_err(format!(
            "no `{TRIALS_TOPIC}` messages: not a flight recorder's file (run --record, flight --record)"
        )));
    }
    if out.is_empty() {
        return Err(trials_err(format!(
            "none of its {seen} trials ran the learned action without failing"
        )));
    }
    Ok(out)
}

/// A trial message as a series, when it ran `action` and did not fail.
fn trial_of(path: &Path, v: &serde_json::Value, action: &SimAction, samples: usize) -> Result<Option<RecordedSeries>, String> {
    let floats = |v: &serde_json::Value| -> Option<Vec<f32>> { v.as_array()?.iter().map(|x| x.as_f64().map(|x| x as f32)).collect() };
    let steps: Vec<f32> = v["action"]
        .as_array()
        .ok_or("no `action`")?
        .iter()
        .filter_map(floats)
        .flatten()
        .collect();
    let ours: Vec<f32> = action.steps.iter().flatten().copied().collect();
    let lead = v["lead"].as_f64().map_or(f32::INFINITY, |x| x as f32);
    if steps != ours || lead != action.lead || v["status"].as_str() != Some("ok") {
        return Ok(None);
    }
    let mut series = SimSeries::new();
    for (i, p) in v["series"].as_array().ok_or("no `series`")?.iter().enumerate() {
        let p = floats(p)
            .and_then(|p| <[f32; 3]>::try_from(p).ok())
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .ok_or_else(|| format!("`series[{i}]` is not three finite numbers"))?;
        series
            .push(p)
            .map_err(|_| format!("`series` has more than {} samples", crate::SAMPLES))?;
    }
    if series.len() != samples {
        return Err(format!("`series` has {} samples, the scenario's trial {samples}", series.len()));
    }
    let class = v["class"].as_u64().and_then(|c| u8::try_from(c).ok());
    let (seed, batch, env) = (&v["seed"], &v["batch"], &v["environment"]);
    Ok(Some(RecordedSeries {
        name: format!("{} seed {seed} batch {batch} environment {env}", path.display()),
        series,
        class,
        factor: v["factor"].as_f64().map(|x| x as f32),
    }))
}

#[cfg(test)]
mod tests;
