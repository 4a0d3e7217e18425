//! Results as files: `results.json` (every iteration of every seed, the best actions, their
//! centroids, the held-out scores and the scenario itself), `history.csv`, and the markdown
//! tables of `reproduce` beside the paper's numbers.

use crate::inject::Injected;
use crate::runner::{HeldOut, SeedResult, mean_final, mean_heldout, mean_last_iteration};
use crate::scenario::{Factor, Scenario};
use crate::{SimAction, SimLearned, SimSeries};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::learner::{IterationRecord, Learned, StopReason};
use causal_probe_core::score::Score;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// A score as stored.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScoreJson {
    /// Reward R.
    pub reward: f32,
    /// F1 (null when the classes were unknown).
    pub f1: Option<f32>,
    /// Silhouette S.
    pub silhouette: f32,
    /// Cluster 0 stands for class 1.
    pub swapped: bool,
}

impl From<Score> for ScoreJson {
    fn from(s: Score) -> Self {
        Self {
            reward: s.reward,
            f1: s.f1,
            silhouette: s.silhouette,
            swapped: s.swapped,
        }
    }
}

impl From<ScoreJson> for Score {
    fn from(s: ScoreJson) -> Self {
        Self {
            reward: s.reward,
            f1: s.f1,
            silhouette: s.silhouette,
            swapped: s.swapped,
        }
    }
}

/// An iteration as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationJson {
    /// From 1.
    pub iteration: u32,
    /// Best action's score.
    pub best: ScoreJson,
    /// Mean reward of the iteration's actions.
    pub mean_reward: f32,
    /// Mean F1.
    pub mean_f1: Option<f32>,
    /// Mean silhouette.
    pub mean_silhouette: f32,
    /// Mean CEM sigma after the update.
    pub mean_sigma: f32,
    /// Failed actions.
    pub failed: u32,
    /// Faults counted in the iteration (absent in files written before fault handling).
    #[serde(default)]
    pub faults: FaultCounts,
}

/// The fault counters as `name count` pairs, the non-zero ones only ("none" when all are 0).
pub fn faults_line(f: &FaultCounts) -> String {
    let parts: Vec<String> = f.named().iter().filter(|(_, v)| *v > 0).map(|(n, v)| format!("{n} {v}")).collect();
    if parts.is_empty() { "none".into() } else { parts.join(", ") }
}

impl From<&IterationRecord> for IterationJson {
    fn from(r: &IterationRecord) -> Self {
        Self {
            iteration: r.iteration,
            best: r.best.into(),
            mean_reward: r.mean_reward,
            mean_f1: r.mean_f1,
            mean_silhouette: r.mean_silhouette,
            mean_sigma: r.mean_sigma,
            failed: r.failed,
            faults: r.faults,
        }
    }
}

/// A learned action as stored: the action, its score, its two centroids (50 x 3 each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedJson {
    /// Displacements (m).
    pub action: Vec<[f32; 3]>,
    /// Score when found.
    pub score: ScoreJson,
    /// Centroid series of cluster 0 and 1.
    pub centroids: [Vec<[f32; 3]>; 2],
    /// Iteration that found it.
    pub iteration: u32,
}

impl From<&SimLearned> for LearnedJson {
    fn from(l: &SimLearned) -> Self {
        Self {
            action: l.action.steps.to_vec(),
            score: l.score.into(),
            centroids: [l.centroids[0].samples().to_vec(), l.centroids[1].samples().to_vec()],
            iteration: l.iteration,
        }
    }
}

/// What is wrong with a stored learned action.
pub fn learned_from_json(j: &LearnedJson) -> Result<SimLearned, String> {
    let steps: [[f32; 3]; crate::WAYPOINTS] = j
        .action
        .clone()
        .try_into()
        .map_err(|v: Vec<[f32; 3]>| format!("action has {} displacement vectors, this build needs {}", v.len(), crate::WAYPOINTS))?;
    let action: SimAction = Action { steps };
    action
        .validate()
        .map_err(|e| format!("action step {} axis {} is not finite ({})", e.step, e.axis, e.value))?;
    let mut centroids = [Series::new(); 2];
    for (k, c) in j.centroids.iter().enumerate() {
        if c.len() > crate::SAMPLES {
            return Err(format!("centroid {k} has {} samples, this build holds {}", c.len(), crate::SAMPLES));
        }
        for s in c {
            if !s.iter().all(|v| v.is_finite()) {
                return Err(format!("centroid {k} holds a non-finite value"));
            }
            centroids[k].push(*s).map_err(|_| format!("centroid {k} is too long"))?;
        }
    }
    Ok(Learned {
        action,
        score: j.score.into(),
        centroids,
        iteration: j.iteration,
    })
}

/// One seed as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedJson {
    /// The seed.
    pub seed: u64,
    /// Every iteration.
    pub history: Vec<IterationJson>,
    /// Best action of the last iteration.
    pub final_best: Option<LearnedJson>,
    /// Best action of any iteration.
    pub best_ever: Option<LearnedJson>,
    /// Held-out score of `final_best` (null if a held-out trial failed).
    pub heldout: Option<ScoreJson>,
    /// Held-out environments.
    pub heldout_environments: usize,
    /// Why learning stopped.
    pub stop: String,
    /// Rollouts.
    pub rollouts: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Every fault counted in learning and the held-out evaluation (absent in files written
    /// before fault handling).
    #[serde(default)]
    pub faults: FaultCounts,
    /// Faults the harness injected: the ground truth to compare `faults` with.
    #[serde(default)]
    pub injected: Injected,
}

impl From<&IterationJson> for IterationRecord {
    fn from(j: &IterationJson) -> Self {
        Self {
            iteration: j.iteration,
            best: j.best.into(),
            mean_reward: j.mean_reward,
            mean_f1: j.mean_f1,
            mean_silhouette: j.mean_silhouette,
            mean_sigma: j.mean_sigma,
            failed: j.failed,
            faults: j.faults,
        }
    }
}

/// A stored seed read back as a result: its scores, history and actions (not the held-out
/// series, which `results.json` does not keep).
///
/// # Errors
/// What is wrong with the stored seed (its stop reason or a learned action).
pub fn seed_from_json(j: &SeedJson) -> Result<SeedResult, String> {
    let stop = match j.stop.as_str() {
        "Iterations" => StopReason::Iterations,
        "TargetReached" => StopReason::TargetReached,
        other => return Err(format!("seed {}: unknown stop reason `{other}`", j.seed)),
    };
    let learned = |l: &Option<LearnedJson>| l.as_ref().map(learned_from_json).transpose();
    Ok(SeedResult {
        seed: j.seed,
        history: j.history.iter().map(IterationRecord::from).collect(),
        final_best: learned(&j.final_best).map_err(|e| format!("seed {} final_best: {e}", j.seed))?,
        best_ever: learned(&j.best_ever).map_err(|e| format!("seed {} best_ever: {e}", j.seed))?,
        stop,
        heldout: HeldOut {
            score: j.heldout.map(Score::from),
            environments: Vec::new(),
            series: Vec::new(),
            labels: Vec::new(),
            count: j.heldout_environments,
        },
        rollouts: j.rollouts,
        seconds: j.seconds,
        faults: j.faults,
        injected: j.injected,
    })
}

/// Means over seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryJson {
    /// Seeds.
    pub seeds: usize,
    /// Mean final R, F, S (best action of the last iteration).
    pub final_rfs: [f64; 3],
    /// Mean of the last iteration's mean R, F, S.
    pub last_iteration_mean_rfs: [f64; 3],
    /// Mean held-out R, F, S.
    pub heldout_rfs: [f64; 3],
    /// Total rollouts.
    pub rollouts: u64,
    /// Total wall time (s).
    pub seconds: f64,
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
    /// file edited by hand no longer matches (empty in files written before it existed).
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
pub fn results_checksum(r: &ResultsJson) -> Result<String, String> {
    let bytes = serde_json::to_vec(&(&r.version, &r.scenario, &r.summary, &r.runs)).map_err(|e| e.to_string())?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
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
            stop: format!("{:?}", r.stop),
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
            final_rfs: mean_final(results),
            last_iteration_mean_rfs: mean_last_iteration(results),
            heldout_rfs: mean_heldout(results),
            rollouts: results.iter().map(|r| r.rollouts).sum(),
            seconds: results.iter().map(|r| r.seconds).sum(),
        },
        runs,
    };
    r.checksum = results_checksum(&r).unwrap_or_default();
    r
}

/// `history.csv`: one row per seed and iteration, tidy (every row names its case, profile and
/// actions per iteration), for `scenario`'s runs.
///
/// # Errors
/// The CSV writer's error.
pub fn history_csv(scenario: &Scenario, results: &[SeedResult]) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(
        [
            "case",
            "profile",
            "actions",
            "seed",
            "iteration",
            "best_r",
            "best_f",
            "best_s",
            "mean_r",
            "mean_f",
            "mean_s",
            "mean_sigma",
            "failed",
        ]
        .into_iter()
        .chain(FaultCounts::NAMES),
    )?;
    for r in results {
        for h in &r.history {
            let f = |v: Option<f32>| v.map_or(String::new(), |v| v.to_string());
            w.write_record(
                [
                    scenario.case.name.clone(),
                    scenario.profile.clone(),
                    scenario.learning.actions.to_string(),
                    r.seed.to_string(),
                    h.iteration.to_string(),
                    h.best.reward.to_string(),
                    f(h.best.f1),
                    h.best.silhouette.to_string(),
                    h.mean_reward.to_string(),
                    f(h.mean_f1),
                    h.mean_silhouette.to_string(),
                    h.mean_sigma.to_string(),
                    h.failed.to_string(),
                ]
                .into_iter()
                .chain(h.faults.named().iter().map(|(_, v)| v.to_string())),
            )?;
        }
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Reads a `results.json`, naming the file in the error.
///
/// # Errors
/// The file cannot be read or is not a results file.
pub fn read_results(path: &Path) -> Result<ResultsJson, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not a results.json: {e}", path.display()))
}

/// Writes a text file atomically ([`crate::output::write_atomic`]), naming it in the error.
///
/// # Errors
/// The file and what failed.
pub fn write(path: &Path, text: &str) -> Result<(), String> {
    crate::output::write_atomic(path, text.as_bytes())
}

/// The paper's Tables 2-4 (`assets/paper_tables.csv`, the one copy that scripts read too).
static PAPER_TABLES: &str = include_str!("../../assets/paper_tables.csv");

/// The paper's rows for `factor`: (actions, R, F, S), by actions.
pub fn paper_table(factor: Factor) -> Vec<(usize, f64, f64, f64)> {
    PAPER_TABLES
        .lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| f.get(i).and_then(|v| v.trim().parse::<f64>().ok());
            (f.first() == Some(&factor.name())).then_some(())?;
            Some((f.get(1)?.trim().parse().ok()?, num(2)?, num(3)?, num(4)?))
        })
        .collect()
}

/// One row of a reproduction table.
#[derive(Clone, Debug)]
pub struct TableRow {
    /// Actions per iteration.
    pub actions: usize,
    /// Mean final R, F, S.
    pub final_rfs: [f64; 3],
    /// Mean held-out R, F, S.
    pub heldout_rfs: [f64; 3],
    /// Seeds.
    pub seeds: usize,
}

/// A markdown table of a case: the paper beside causal-probe (in-sample and held-out).
pub fn markdown_table(factor: Factor, profile: &str, rows: &[TableRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| actions | paper R | paper F | paper S | {profile} R | F | S | held-out R | F | S | seeds |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for row in rows {
        let paper = paper_table(factor).into_iter().find(|p| p.0 == row.actions);
        let p = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        let [r, f, si] = row.final_rfs;
        let [hr, hf, hs] = row.heldout_rfs;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {r:.3} | {f:.3} | {si:.3} | {hr:.3} | {hf:.3} | {hs:.3} | {} |",
            row.actions,
            p(paper.map(|x| x.1)),
            p(paper.map(|x| x.2)),
            p(paper.map(|x| x.3)),
            row.seeds
        );
    }
    s
}

/// A per-seed text table for `run`.
pub fn seeds_table(results: &[SeedResult]) -> String {
    let mut s = String::new();
    // Every header cell is as wide as its column; R, F and S have no unit.
    s.push_str("     | final (own envs)  |                  | held-out           |          |\n");
    s.push_str("seed |     R     F     S | last-iter mean R |      R     F     S | rollouts | wall s\n");
    for r in results {
        let b = r.last().map(|l| l.best).unwrap_or_default();
        let m = r.last().map_or(f32::NAN, |l| l.mean_reward);
        let h = r.heldout.score;
        let hv = |f: fn(&Score) -> f32| h.as_ref().map_or("  fail".to_string(), |h| format!("{:.3}", f(h)));
        let _ = writeln!(
            s,
            "{:4} | {:.3} {:.3} {:.3} | {:16.3} | {:>6} {:>5} {:>5} | {:8} | {:.0}",
            r.seed,
            b.reward,
            b.f1.unwrap_or(f32::NAN),
            b.silhouette,
            m,
            hv(|h| h.reward),
            hv(|h| h.f1.unwrap_or(f32::NAN)),
            hv(|h| h.silhouette),
            r.rollouts,
            r.seconds
        );
    }
    let [fr, ff, fs] = mean_final(results);
    let [mr, _, _] = mean_last_iteration(results);
    let [hr, hf, hs] = mean_heldout(results);
    let _ = writeln!(s, "mean | {fr:.3} {ff:.3} {fs:.3} | {mr:16.3} | {hr:>6.3} {hf:>5.3} {hs:>5.3} |");
    for r in results {
        let _ = writeln!(s, "seed {} faults: {}", r.seed, faults_line(&r.faults));
        if r.injected != Injected::default() {
            let _ = writeln!(s, "seed {} injected: {}", r.seed, r.injected.line());
        }
    }
    s
}

/// Series of the held-out run grouped for plotting: (x-positions over time, cluster label, class).
pub fn series_for_plot(series: &[SimSeries], labels: &[u8], classes: &[u8]) -> Vec<(Vec<[f32; 3]>, u8, u8)> {
    series
        .iter()
        .zip(labels)
        .zip(classes)
        .map(|((s, l), c)| (s.samples().to_vec(), *l, *c))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_tables_have_four_rows_per_case() {
        for f in [Factor::Mass, Factor::Friction, Factor::Gravity] {
            let rows = paper_table(f);
            assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), [10, 20, 40, 60], "{f:?}");
        }
        assert_eq!(paper_table(Factor::Mass)[3], (60, 0.941, 0.973, 0.868));
    }
}
