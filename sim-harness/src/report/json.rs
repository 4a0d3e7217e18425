//! The stored form of results: `results.json`'s types, its summary, checksum and provenance
//! (each seed's own types in `seed.rs`; docs/results-format.md).

use super::seed::{IterationJson, LearnedJson, ScoreJson, SeedJson};
use crate::ceiling::{Ceiling, heldout_ceiling};
use crate::output::ReadError;
use crate::runner::SeedResult;
use crate::scenario::Scenario;
use crate::stats::{Rfs, ci95_half_width, heldout_scores, mean_final, mean_heldout, mean_heldout_accuracy, mean_last_iteration};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Means over seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryJson {
    /// Seeds.
    pub seeds: usize,
    /// Mean final score (best action of the last iteration).
    #[serde(rename = "final")]
    pub final_score: Rfs,
    /// Mean of the last iteration's mean scores.
    pub last_iteration_mean: Rfs,
    /// Mean held-out score of the final action, over the seeds that have one.
    pub heldout: Rfs,
    /// Seeds with a held-out score (a seed that stopped early, or whose held-out trials
    /// nearly all failed, has none and is left out of the mean, never counted as 0).
    #[serde(default)]
    pub heldout_seeds: Option<usize>,
    /// Half-width of the 95% confidence interval of the mean held-out reward over seeds
    /// (null for one seed).
    pub heldout_reward_ci95: Option<f64>,
    /// Mean held-out class accuracy over the seeds that have one (null for none; absent in
    /// files written before it).
    #[serde(default)]
    pub heldout_accuracy: Option<f64>,
    /// The Bayes ceilings on the held-out batch (absent in files written before them).
    #[serde(default)]
    pub heldout_ceiling: Option<CeilingJson>,
    /// Total rollouts.
    pub rollouts: u64,
    /// Total wall time (s).
    pub seconds: f64,
}

/// The Bayes ceilings of the case on a batch ([`crate::ceiling`], docs/ceiling.md).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CeilingJson {
    /// Objects per batch.
    pub environments: usize,
    /// The Bayes accuracy: 1 - the Bayes error of classifying one object from its factor.
    pub accuracy: f64,
    /// The oracle's expected F1.
    pub f1: f64,
    /// The best expected reward (the oracle's F1 with S = 1).
    pub reward: f64,
}

impl From<Ceiling> for CeilingJson {
    fn from(c: Ceiling) -> Self {
        Self {
            environments: c.environments,
            accuracy: 1.0 - c.bayes_error,
            f1: c.f1,
            reward: c.reward,
        }
    }
}

/// The whole `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultsJson {
    /// Program version.
    pub version: String,
    /// How and when the file was written (not covered by `checksum`).
    #[serde(default)]
    pub provenance: Provenance,
    /// FNV-1a 64 of `version`, `scenario`, `summary` and `runs` as compact JSON, in hex: a
    /// file edited by hand no longer matches; `--resume` refuses a file without one.
    #[serde(default)]
    pub checksum: String,
    /// The scenario the runs used (every number).
    pub scenario: Scenario,
    /// Means.
    pub summary: SummaryJson,
    /// Per seed.
    pub runs: Vec<SeedJson>,
}

/// Where a results file came from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Provenance {
    /// The command line, program name first.
    pub command: Vec<String>,
    /// The git commit the program was built from, when it was built in a git checkout.
    pub commit: Option<String>,
    /// When the file was written (seconds since 1970-01-01 UTC).
    pub written_unix: u64,
}

impl Provenance {
    /// This process's command line, build commit and the current time.
    pub fn now() -> Self {
        Self {
            command: std::env::args().collect(),
            commit: option_env!("CAUSAL_PROBE_COMMIT").map(str::to_string),
            written_unix: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }
}

/// The checksum of a results file's content (see [`ResultsJson::checksum`]).
///
/// # Errors
/// The content cannot be serialised (never for data this program made).
pub fn results_checksum(r: &ResultsJson) -> Result<String, serde_json::Error> {
    let bytes = serde_json::to_vec(&(&r.version, &r.scenario, &r.summary, &r.runs))?;
    Ok(fnv1a_hex(&bytes))
}

/// FNV-1a 64 of `bytes`, in hex (16 digits): the checksum of the files this program writes.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Builds the stored form of a set of seed results.
pub fn results_json(scenario: &Scenario, results: &[SeedResult]) -> ResultsJson {
    let runs = results
        .iter()
        .map(|r| SeedJson {
            seed: r.seed,
            history: r.history.iter().map(IterationJson::from).collect(),
            final_best: r.final_best.as_ref().map(LearnedJson::from),
            best_ever: r.best_ever.as_ref().map(LearnedJson::from),
            heldout: r.heldout.score.map(ScoreJson::from),
            heldout_environments: r.heldout.count,
            heldout_scored: Some(r.heldout.scored),
            heldout_accuracy: r.heldout.accuracy,
            heldout_kinds: r.heldout.kinds.clone(),
            heldout_gap_kinds: r.heldout.gap_kinds.clone(),
            stop: (&r.stop).into(),
            rollouts: r.rollouts,
            seconds: r.seconds,
            faults: r.faults,
            injected: r.injected,
        })
        .collect();
    let mut r = ResultsJson {
        version: env!("CARGO_PKG_VERSION").into(),
        provenance: Provenance::now(),
        checksum: String::new(),
        scenario: scenario.clone(),
        summary: SummaryJson {
            seeds: results.len(),
            final_score: mean_final(results),
            last_iteration_mean: mean_last_iteration(results),
            heldout: mean_heldout(results),
            heldout_seeds: Some(heldout_scores(results).len()),
            heldout_reward_ci95: Some(ci95_half_width(
                &heldout_scores(results).iter().map(|s| s.reward).collect::<Vec<_>>(),
            ))
            .filter(|h| h.is_finite()),
            heldout_accuracy: mean_heldout_accuracy(results),
            heldout_ceiling: Some(heldout_ceiling(&scenario.case, scenario.learning.heldout_environments, scenario.learning.alpha).into()),
            rollouts: results.iter().map(|r| r.rollouts).sum(),
            seconds: results.iter().map(|r| r.seconds).sum(),
        },
        runs,
    };
    r.checksum = results_checksum(&r).unwrap_or_default();
    r
}

/// Reads a `results.json`, naming the file in the error.
///
/// # Errors
/// [`ReadError`]: the file cannot be read or is not a results file.
pub fn read_results(path: &Path) -> Result<ResultsJson, ReadError> {
    crate::output::read_json(path, "results.json")
}

/// The resolved scenario a results file's runs used (its case file as the base).
///
/// # Errors
/// A message naming the file when its scenario no longer resolves.
pub fn scenario_of(results: &ResultsJson, path: &Path) -> Result<crate::scenario::RunConfig, String> {
    let mut s = results.scenario.clone();
    s.source = Some(crate::scenario::case_file(s.case.factor));
    s.resolve().map_err(|e| format!("{}: scenario inside: {e}", path.display()))
}
