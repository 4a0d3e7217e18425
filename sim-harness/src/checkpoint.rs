//! Runs that never lose work: `results.json` is rewritten atomically after every seed, and
//! `--resume` reads the seeds back, refusing a file of another version or scenario, or one
//! whose content no longer matches its checksum or its own summary (edited by hand).

use crate::report::{self, ResultsJson};
use crate::runner::SeedResult;
use crate::scenario::Scenario;
use std::path::Path;

/// Writes `dir/results.json` for the seeds finished so far (atomically).
///
/// # Errors
/// The file and what failed.
pub fn write(dir: &Path, scenario: &Scenario, results: &[SeedResult]) -> Result<(), String> {
    let json = serde_json::to_string_pretty(&report::results_json(scenario, results)).map_err(|e| format!("results.json: {e}"))?;
    report::write(&dir.join("results.json"), &json)
}

/// The seeds below `seeds` that `file` (an earlier `results.json` of the same run) holds; none
/// when the file does not exist.
///
/// # Errors
/// The file is unreadable, not a results file, of another version or scenario, or edited.
pub fn earlier_seeds(file: &Path, s: &Scenario, seeds: u64) -> Result<Vec<SeedResult>, String> {
    if !file.exists() {
        return Ok(Vec::new());
    }
    let runs = stored_seeds(file, s).map_err(|e| format!("{e}: cannot resume (remove it or run without --resume)"))?;
    // A seed that stopped early is not a result: it runs again.
    Ok(runs.into_iter().filter(|r| r.seed < seeds && r.stop.finished()).collect())
}

/// Every seed `file` (a `results.json` of scenario `s`) holds, checked: this version, this
/// scenario, its checksum, its summary.
///
/// # Errors
/// The file (named) is unreadable, not a results file, of another version or scenario, or edited.
pub fn stored_seeds(file: &Path, s: &Scenario) -> Result<Vec<SeedResult>, String> {
    let refuse = |why: String| format!("{}: {why}", file.display());
    let stored = report::read_results(file)?;
    if stored.version != env!("CARGO_PKG_VERSION") {
        return Err(refuse(format!(
            "written by version {}, this is {}",
            stored.version,
            env!("CARGO_PKG_VERSION")
        )));
    }
    let mut stored_scenario = stored.scenario.clone();
    stored_scenario.source.clone_from(&s.source); // the file it came from is not stored
    if &stored_scenario != s {
        let differs = first_difference(&stored_scenario, s)
            .map_or_else(String::new, |(field, old, new)| format!(": `{field}` is {old} there, {new} here"));
        return Err(refuse(format!("made with a different scenario than this run's{differs}")));
    }
    let runs: Vec<SeedResult> = stored
        .runs
        .iter()
        .map(|r| report::seed_from_json(r).map_err(|e| format!("{}: {e}", file.display())))
        .collect::<Result<_, _>>()?;
    verify(&stored, &runs).map_err(refuse)?;
    Ok(runs)
}

/// The first field (a dotted path), in document order, where two scenarios differ, with both
/// values as JSON.
fn first_difference(stored: &Scenario, now: &Scenario) -> Option<(String, String, String)> {
    fn walk(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<(String, String, String)> {
        use serde_json::Value::{Array, Object};
        let child = |key: &str| {
            if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            }
        };
        match (a, b) {
            (Object(x), Object(y)) => {
                let keys = x.keys().chain(y.keys().filter(|k| !x.contains_key(*k)));
                keys.map(|k| {
                    let none = serde_json::Value::Null;
                    walk(x.get(k).unwrap_or(&none), y.get(k).unwrap_or(&none), &child(k))
                })
                .find_map(|d| d)
            }
            (Array(x), Array(y)) if x.len() == y.len() => x
                .iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (u, v))| walk(u, v, &child(&i.to_string()))),
            _ => (a != b).then(|| (path.to_string(), a.to_string(), b.to_string())),
        }
    }
    let (a, b) = (serde_json::to_value(stored).ok()?, serde_json::to_value(now).ok()?);
    walk(&a, &b, "")
}

/// Checks a stored file against its checksum and its summary against its runs.
fn verify(stored: &ResultsJson, runs: &[SeedResult]) -> Result<(), String> {
    if stored.checksum.is_empty() {
        return Err("it has no checksum, and every results.json this program writes has one (edited after it was written?)".into());
    }
    if report::results_checksum(stored)? != stored.checksum {
        return Err("its content does not match its checksum (edited after it was written?)".into());
    }
    let again = report::results_json(&stored.scenario, runs).summary;
    let (a, b) = (&stored.summary, &again);
    let ci = |c: Option<f64>| c.map(f64::to_bits);
    let fields: [(&str, bool); 6] = [
        ("summary.seeds", a.seeds == b.seeds),
        ("summary.final", a.final_score.bits() == b.final_score.bits()),
        (
            "summary.last_iteration_mean",
            a.last_iteration_mean.bits() == b.last_iteration_mean.bits(),
        ),
        ("summary.heldout", a.heldout.bits() == b.heldout.bits()),
        (
            "summary.heldout_reward_ci95",
            ci(a.heldout_reward_ci95) == ci(b.heldout_reward_ci95),
        ),
        ("summary.rollouts", a.rollouts == b.rollouts),
    ];
    match fields.iter().find(|(_, same)| !same) {
        Some((field, _)) => Err(format!("`{field}` does not follow from its runs (edited after it was written?)")),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_refused_resume_names_the_scenario_field_that_differs() {
        let a = crate::scenario::Scenario::reference(crate::scenario::Factor::Mass);
        let mut b = a.clone();
        b.learning.actions += 1;
        let (field, old, new) = first_difference(&a, &b).unwrap();
        assert_eq!(field, "learning.actions");
        assert_eq!((old, new), (a.learning.actions.to_string(), b.learning.actions.to_string()));
        assert_eq!(first_difference(&a, &a), None);
    }
}
