//! `reproduce --shard I/N`: one shard of a reproduction's cells into its own folder, with a
//! manifest (`shard.json`: version, flags, shard, cells) that `--merge` checks, each row's
//! `results.json` rewritten after every seed (so `--resume` goes on where it stopped), and the
//! figure data of the row's best seed (`heldout_plot.json`).

use super::StudyError;
use super::best_plot::{self, BestPlot};
use super::plan::{Cell, Flags, Plan, Row, ShardSpec};
use super::seeds::{Progress, Start, run_seeds_here};
use crate::runner::SeedResult;
use crate::{checkpoint, output, report};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The manifest's name in a shard folder.
pub const MANIFEST: &str = "shard.json";

/// A cell as stored: its row's folder and its seed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CellJson {
    /// The row's folder, e.g. `mass-default-20`.
    pub row: String,
    /// The seed.
    pub seed: u64,
}

/// `shard.json`: what a shard folder holds.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The program version that wrote it.
    pub version: String,
    /// Which shard.
    pub shard: ShardSpec,
    /// The reproduction's flags.
    pub flags: Flags,
    /// Its cells, rows in table order, seeds ascending.
    pub cells: Vec<CellJson>,
}

impl Manifest {
    /// The manifest of shard `spec` of `plan`, whose cells are `mine`.
    pub fn new(plan: &Plan, spec: ShardSpec, mine: &[Cell]) -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION").into(),
            shard: spec,
            flags: plan.flags.clone(),
            cells: cells_json(plan, mine),
        }
    }

    /// Reads `dir/shard.json`.
    ///
    /// # Errors
    /// [`StudyError::Manifest`]: the file (named) is missing, unreadable or not a manifest.
    pub fn read(dir: &Path) -> Result<Self, StudyError> {
        output::read_json(&dir.join(MANIFEST), MANIFEST).map_err(StudyError::Manifest)
    }

    /// The first way `other` differs from this manifest (version, flags, shard), if any.
    pub fn difference(&self, other: &Self) -> Option<String> {
        if self.version != other.version {
            return Some(format!("version {} vs {}", self.version, other.version));
        }
        if let Some(d) = self.flags.difference(&other.flags) {
            return Some(d);
        }
        (self.shard != other.shard).then(|| format!("--shard {} vs {}", self.shard, other.shard))
    }
}

/// Cells as stored.
pub fn cells_json(plan: &Plan, cells: &[Cell]) -> Vec<CellJson> {
    cells
        .iter()
        .map(|c| CellJson {
            row: plan.rows.get(c.row).map_or_else(String::new, |r| r.name.clone()),
            seed: c.seed,
        })
        .collect()
}

/// Runs shard `spec` of `plan` into `out` (with `resume`, keeping the seeds it already wrote).
///
/// # Errors
/// [`StudyError`]: an unusable `out`, a refused `--resume` (another reproduction's or shard's
/// folder), a failed seed.
pub fn execute(plan: &Plan, spec: ShardSpec, out: &Path, resume: bool, progress: &dyn Progress) -> Result<(), StudyError> {
    output::prepare_dir(out)?;
    let mine = plan.assign(spec.count).into_iter().nth(spec.index).unwrap_or_default();
    claim(out, &Manifest::new(plan, spec, &mine), resume)?;
    let cost: u64 = mine.iter().map(|c| plan.cost(*c)).sum();
    let total: u64 = plan.cells().iter().map(|c| plan.cost(*c)).sum();
    progress.note(&format!(
        "causal-probe reproduce --shard {spec}: {} of {} cells, {cost} of {total} rollouts, into {}",
        mine.len(),
        plan.cells().len(),
        out.display()
    ));
    for (r, row) in plan.rows.iter().enumerate() {
        let seeds: Vec<u64> = mine.iter().filter(|c| c.row == r).map(|c| c.seed).collect();
        if !seeds.is_empty() {
            run_row(row, &seeds, &out.join(&row.name), resume, spec, progress)?;
        }
    }
    progress.note(&format!(
        "shard {spec} done; when every shard is: causal-probe reproduce --merge SHARD_DIR... --out OUT (the shard folders, all {} of them)",
        spec.count
    ));
    Ok(())
}

/// Writes the manifest to `out`; with `resume`, first checks that a manifest already there is
/// the same shard of the same reproduction.
fn claim(out: &Path, manifest: &Manifest, resume: bool) -> Result<(), StudyError> {
    let path = out.join(MANIFEST);
    if resume && path.exists() {
        let earlier = Manifest::read(out)?;
        if let Some(d) = earlier.difference(manifest) {
            return Err(StudyError::Resume {
                file: path,
                why: format!("written for another shard or reproduction ({d})"),
            });
        }
    }
    Ok(report::write(&path, &output::to_json(&path, manifest)?)?)
}

/// Runs the `seeds` (ascending) of one row into `sub`.
fn run_row(row: &Row, seeds: &[u64], sub: &Path, resume: bool, spec: ShardSpec, progress: &dyn Progress) -> Result<(), StudyError> {
    output::prepare_dir(sub)?;
    let start = if resume {
        resumed(row, seeds, sub, spec)?
    } else {
        BestPlot::remove(sub)?;
        Start::default()
    };
    let (results, _) = run_seeds_here(&row.scenario, seeds, &row.label, progress, start, sub, None)?;
    let list: Vec<String> = results.iter().map(|r| r.seed.to_string()).collect();
    progress.note(&format!("{}: seeds {} in {}", row.label, list.join(", "), sub.display()));
    Ok(())
}

/// With `--resume`: the seeds `sub` already holds (all of them cells of this shard) and the
/// figure data of the best of them; a seed that stopped early runs again.
fn resumed(row: &Row, seeds: &[u64], sub: &Path, spec: ShardSpec) -> Result<Start, StudyError> {
    let file = sub.join("results.json");
    let plot_file = sub.join(best_plot::FILE);
    let refuse = |file: &Path, why: String| StudyError::Resume {
        file: file.to_path_buf(),
        why,
    };
    let earlier = if file.exists() {
        checkpoint::stored_seeds(&file, row.scenario.scenario()).map_err(|e| refuse(&file, e.to_string()))?
    } else {
        Vec::new()
    };
    if let Some(r) = earlier.iter().find(|r| !seeds.contains(&r.seed)) {
        return Err(refuse(&file, format!("holds seed {}, not a cell of shard {spec}", r.seed)));
    }
    let plot = BestPlot::read(sub).map_err(|e| refuse(&plot_file, e.to_string()))?;
    if let Some(p) = plot.as_ref().filter(|p| !seeds.contains(&p.seed)) {
        return Err(refuse(&plot_file, format!("shows seed {}, not a cell of shard {spec}", p.seed)));
    }
    let earlier: Vec<SeedResult> = earlier.into_iter().filter(|r| r.stop.finished()).collect();
    let plot = plot.filter(|p| earlier.iter().any(|r| r.seed == p.seed));
    Ok(Start { earlier, plot })
}
