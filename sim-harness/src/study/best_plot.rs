//! The data of a row's clustered-series figure: the held-out series of the seed with the best
//! held-out reward. `results.json` does not keep series, so a shard stores its own best seed's
//! beside it (`heldout_plot.json`), and `--merge` draws the figure of the best of all seeds.

use crate::plot::LabelledSeries;
use crate::report::{self, fnv1a_hex};
use crate::runner::SeedResult;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::path::Path;

/// The file a shard keeps its best seed's figure data in, in each row folder.
pub const FILE: &str = "heldout_plot.json";

/// The figure's data: which seed, its held-out reward, its labelled series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestPlot {
    /// The seed shown.
    pub seed: u64,
    /// Its held-out reward (the figure shows the best seed's).
    pub reward: f32,
    /// Positions over time, cluster label and class of each held-out object.
    pub series: Vec<LabelledSeries>,
}

/// `heldout_plot.json`: the data and its checksum.
#[derive(Serialize, Deserialize)]
struct Stored {
    /// FNV-1a 64 of `plot` as compact JSON.
    checksum: String,
    plot: BestPlot,
}

/// The seed with the best held-out reward among `results` (the last of equals, in the order
/// given: seeds ascending gives the highest seed of equals).
fn best<'a>(results: impl Iterator<Item = &'a SeedResult>) -> Option<&'a SeedResult> {
    results
        .filter(|r| r.heldout.score.is_some())
        .max_by(|a, b| reward(a).total_cmp(&reward(b)))
}

fn reward(r: &SeedResult) -> f32 {
    r.heldout.score.map_or(f32::MIN, |x| x.reward)
}

/// The seed and held-out reward the figure of `results` (seeds ascending) shows, whether or
/// not their series are at hand.
pub fn best_seed(results: &[SeedResult]) -> Option<(u64, f32)> {
    best(results.iter()).map(|r| (r.seed, reward(r)))
}

impl BestPlot {
    /// The figure of `results` (seeds ascending) from the seeds that hold their held-out
    /// series (seeds read back from results.json, as by `--resume`, do not).
    pub fn best_of(results: &[SeedResult]) -> Option<Self> {
        best(results.iter().filter(|r| !r.heldout.series.is_empty())).map(Self::of)
    }

    /// The figure of one seed (its held-out series).
    pub fn of(r: &SeedResult) -> Self {
        let classes: Vec<u8> = r.heldout.environments.iter().map(|e| e.class).collect();
        Self {
            seed: r.seed,
            reward: reward(r),
            series: report::series_for_plot(&r.heldout.series, &r.heldout.labels, &classes),
        }
    }

    /// Whether this figure wins over `other` among the seeds of a row: the higher held-out
    /// reward, then the higher seed (as [`best_seed`] picks, seeds ascending).
    pub fn beats(&self, other: &Self) -> bool {
        self.reward.total_cmp(&other.reward).then(self.seed.cmp(&other.seed)) == Ordering::Greater
    }

    /// Writes `dir/heldout_plot.json` (atomically).
    ///
    /// # Errors
    /// The file and what failed.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        let compact = serde_json::to_vec(self).map_err(|e| format!("{FILE}: {e}"))?;
        let stored = Stored {
            checksum: fnv1a_hex(&compact),
            plot: self.clone(),
        };
        let text = serde_json::to_string(&stored).map_err(|e| format!("{FILE}: {e}"))?;
        Ok(report::write(&dir.join(FILE), &text)?)
    }

    /// Removes `dir/heldout_plot.json`, if there is one (a fresh run starts without).
    ///
    /// # Errors
    /// The file and what failed.
    pub fn remove(dir: &Path) -> Result<(), String> {
        let path = dir.join(FILE);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(format!("{}: cannot remove: {e}", path.display())),
            _ => Ok(()),
        }
    }

    /// Reads `dir/heldout_plot.json` (none when there is no such file).
    ///
    /// # Errors
    /// The file is unreadable, not such a file, or no longer matches its checksum.
    pub fn read(dir: &Path) -> Result<Option<Self>, String> {
        let path = dir.join(FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let stored: Stored = serde_json::from_str(&text).map_err(|e| format!("{}: not a {FILE}: {e}", path.display()))?;
        let compact = serde_json::to_vec(&stored.plot).map_err(|e| format!("{}: {e}", path.display()))?;
        if fnv1a_hex(&compact) != stored.checksum {
            return Err(format!(
                "{}: its content does not match its checksum (edited after it was written?)",
                path.display()
            ));
        }
        Ok(Some(stored.plot))
    }
}
