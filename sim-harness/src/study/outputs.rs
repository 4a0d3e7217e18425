//! A run's outputs in its folder: results.json, history.csv, the reward curve and the
//! clustered series of the seed with the best held-out reward.

use super::best_plot::BestPlot;
use crate::runner::SeedResult;
use crate::scenario::Scenario;
use crate::{checkpoint, output, plot, report};
use std::path::Path;

/// Seconds between two samples of a series.
pub fn dt_sample(s: &Scenario) -> f64 {
    1.0 / s.trial.sample_hz
}

/// Writes a run's outputs to `out`: results.json, history.csv, the reward curve, and the
/// clustered series of the seed with the best held-out reward.
pub fn write_run_outputs(s: &Scenario, results: &[SeedResult], out: &Path, title: &str) -> Result<(), String> {
    write_row_outputs(s, results, out, title, BestPlot::best_of(results).as_ref())
}

/// [`write_run_outputs`] with the clustered-series figure drawn from `plot` (none: no figure),
/// for results read back from files, which keep no held-out series.
pub fn write_row_outputs(s: &Scenario, results: &[SeedResult], out: &Path, title: &str, plot: Option<&BestPlot>) -> Result<(), String> {
    output::prepare_dir(out)?;
    checkpoint::write(out, s, results)?;
    report::write(
        &out.join("history.csv"),
        &report::history_csv(s, results).map_err(|e| format!("history.csv: {e}"))?,
    )?;
    let curve = crate::stats::mean_curve(results, s.learning.iterations);
    plot::reward_curves(
        &out.join("reward_curve"),
        title,
        &[(format!("{} actions", s.learning.actions), curve)],
    )?;
    if let Some(best) = plot {
        let t = format!("{title}: seed {} best action on {} held-out objects", best.seed, best.series.len());
        plot::clustered_series(&out.join("clustered_series"), &t, &best.series, dt_sample(s))?;
    }
    Ok(())
}
