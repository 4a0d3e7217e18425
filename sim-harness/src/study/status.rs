//! Whether a set of seeds is a result: every seed finished learning and has a held-out score.

use crate::runner::SeedResult;

/// The seeds that are not results, named with why, or `None` when every seed is one.
pub fn not_results(results: &[SeedResult]) -> Option<String> {
    let bad: Vec<String> = results
        .iter()
        .filter_map(|r| {
            if !r.stop.finished() {
                Some(format!("seed {} {}", r.seed, r.stop))
            } else if r.heldout.score.is_none() && r.heldout.count > 0 {
                Some(format!(
                    "seed {} has no held-out score ({} of {} held-out trials did not fail)",
                    r.seed, r.heldout.scored, r.heldout.count
                ))
            } else {
                None
            }
        })
        .collect();
    (!bad.is_empty()).then(|| bad.join("; "))
}
