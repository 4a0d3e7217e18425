//! The factor's value after learning (`causal-probe calibrate`): for a seed's learned action,
//! the core's [`ResponseCurve`] fitted on simulated objects of known value, then read on fresh
//! objects and scored (Spearman's rank correlation, the error in the factor's unit) beside a
//! regressor that keeps every fit object's series (k nearest neighbours, k chosen by
//! leave-one-out): what the same series allow without the curve's 16 knots.

use crate::bench::{Environment, SimBench};
use crate::output::{self, OutputError};
use crate::report::Provenance;
use crate::scenario::RunConfig;
use crate::stats::MeanCi;
use crate::world::SimError;
use crate::{SimLearned, SimSeries};
use causal_probe_core::calibrate::{CalibrationError, ResponseCurve};
use causal_probe_core::rng;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The neighbour counts the regressor chooses among.
const NEIGHBOURS: [usize; 5] = [1, 3, 5, 9, 17];

/// Why a seed could not be calibrated.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// A simulated trial failed.
    #[error("calibration object {index}: {why}")]
    Trial {
        /// The object.
        index: usize,
        /// The failure.
        why: String,
    },
    /// The core refused the fit.
    #[error("the fit: {0}")]
    Fit(#[from] CalibrationError),
    /// The bench could not be built.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// How well values are read on the test objects.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueScore {
    /// Spearman's rank correlation of the read values with the true ones.
    pub spearman: f64,
    /// Mean absolute error, in the factor's unit.
    pub mae: f64,
    /// Root-mean-square error, in the factor's unit.
    pub rmse: f64,
}

impl ValueScore {
    /// Of `read` against `truth`.
    pub fn of(read: &[f64], truth: &[f64]) -> Self {
        let n = read.len().max(1) as f64;
        let err = read.iter().zip(truth).map(|(r, t)| r - t);
        Self {
            spearman: spearman(read, truth),
            mae: err.clone().map(f64::abs).sum::<f64>() / n,
            rmse: (err.map(|e| e * e).sum::<f64>() / n).sqrt(),
        }
    }
}

/// One seed's calibration and its scores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedValue {
    /// The learner's seed.
    pub seed: u64,
    /// The shipped map: the response curve.
    pub calibration: CalibrationJson,
    /// The response curve's score on the test objects.
    pub curve: ValueScore,
    /// The whole-series regressor's score.
    pub neighbours: ValueScore,
    /// The neighbour count it chose.
    pub k: usize,
}

/// A [`ResponseCurve`] as JSON: its knots, in order of value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationJson {
    /// Each knot's value (the factor's unit) and mean series (samples of x, y, z, m).
    pub knots: Vec<KnotJson>,
}

/// One knot of a response curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KnotJson {
    /// The mean value of its objects.
    pub value: f32,
    /// Their mean series.
    pub series: Vec<[f32; 3]>,
}

impl CalibrationJson {
    fn of(c: &ResponseCurve<{ crate::SAMPLES }>) -> Self {
        Self {
            knots: c
                .knots()
                .map(|(s, value)| KnotJson {
                    value,
                    series: s.samples().to_vec(),
                })
                .collect(),
        }
    }

    /// The curve again, checked by the core.
    ///
    /// # Errors
    /// [`CalibrationError`] for knots the core refuses (too many, too long, mixed lengths,
    /// non-finite).
    pub fn curve(&self) -> Result<ResponseCurve<{ crate::SAMPLES }>, CalibrationError> {
        let mut series = Vec::with_capacity(self.knots.len());
        for (index, k) in self.knots.iter().enumerate() {
            let mut s = SimSeries::new();
            for &p in &k.series {
                s.push(p).map_err(|_| CalibrationError::Length {
                    index,
                    len: k.series.len(),
                })?;
            }
            series.push(s);
        }
        ResponseCurve::from_knots(series.iter().zip(self.knots.iter().map(|k| k.value)))
    }

    /// The curve in the core's stored form ([`ResponseCurve::store`]).
    ///
    /// # Errors
    /// As [`CalibrationJson::curve`].
    pub fn stored(&self) -> Result<Vec<u8>, CalibrationError> {
        let mut bytes = vec![0u8; ResponseCurve::<{ crate::SAMPLES }>::STORED_SIZE];
        self.curve()?.store(&mut bytes)?;
        Ok(bytes)
    }
}

/// Objects, their series and their values.
struct Drawn {
    series: Vec<SimSeries>,
    values: Vec<f64>,
}

/// `n` objects of the case drawn from `draw_seed` (a class each, at random), each tried once
/// with the learned action.
fn draw(s: &RunConfig, learned: &SimLearned, n: usize, draw_seed: u64) -> Result<Drawn, CalibrateError> {
    let mut bench = SimBench::new(s, draw_seed)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(draw_seed);
    let envs: Vec<Environment> = (0..n).map(|_| bench.draw_environment(rng::index(&mut rng, 2) as u8)).collect();
    let mut series = Vec::with_capacity(n);
    for (index, env) in envs.iter().enumerate() {
        let mut out = SimSeries::new();
        bench
            .rollout(env, &learned.action, index as u64 + 1, &mut out)
            .map_err(|e| CalibrateError::Trial { index, why: e.to_string() })?;
        series.push(out);
    }
    Ok(Drawn {
        series,
        values: envs.iter().map(|e| e.factor).collect(),
    })
}

/// Fits the calibration of `learned` on `objects` objects and scores it on `tests` others.
///
/// # Errors
/// [`CalibrateError`]: a failed trial, a refused fit.
pub fn calibrate_seed(
    s: &RunConfig,
    learned: &SimLearned,
    seed: u64,
    objects: usize,
    tests: usize,
    draw_seed: u64,
) -> Result<SeedValue, CalibrateError> {
    let base = draw_seed ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let fit = draw(s, learned, objects, base)?;
    let test = draw(s, learned, tests, base ^ 0x5EED_7E57)?;
    let values: Vec<f32> = fit.values.iter().map(|&v| v as f32).collect();
    let curve = ResponseCurve::fit(&fit.series, &values)?;
    let on_curve = test
        .series
        .iter()
        .map(|x| curve.value(x).map(f64::from))
        .collect::<Result<Vec<_>, _>>()?;
    let k = best_k(&fit);
    let knn: Vec<f64> = test.series.iter().map(|x| neighbours(&fit, x, k, None)).collect();
    Ok(SeedValue {
        seed,
        calibration: CalibrationJson::of(&curve),
        curve: ValueScore::of(&on_curve, &test.values),
        neighbours: ValueScore::of(&knn, &test.values),
        k,
    })
}

/// The mean value of the `k` fit objects nearest to `x` (leaving out object `skip`).
fn neighbours(fit: &Drawn, x: &SimSeries, k: usize, skip: Option<usize>) -> f64 {
    let mut d: Vec<(f32, f64)> = fit
        .series
        .iter()
        .zip(&fit.values)
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, (s, &v))| (s.distance_sq(x), v))
        .collect();
    d.sort_by(|a, b| a.0.total_cmp(&b.0));
    let k = k.min(d.len()).max(1);
    d.iter().take(k).map(|p| p.1).sum::<f64>() / k as f64
}

/// The neighbour count with the least leave-one-out squared error on the fit objects.
fn best_k(fit: &Drawn) -> usize {
    let loo = |k: usize| -> f64 {
        fit.series
            .iter()
            .zip(&fit.values)
            .enumerate()
            .map(|(i, (s, v))| (neighbours(fit, s, k, Some(i)) - v).powi(2))
            .sum()
    };
    NEIGHBOURS.into_iter().min_by(|&a, &b| loo(a).total_cmp(&loo(b))).unwrap_or(5)
}

/// Ranks from 1, ties given their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        for &o in &order[i..=j] {
            r[o] = (i + j) as f64 / 2.0 + 1.0;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation (Pearson's of the ranks); 0 when either side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len().max(1) as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let (va, vb) = (
        ra.iter().map(|x| (x - ma).powi(2)).sum::<f64>(),
        rb.iter().map(|y| (y - mb).powi(2)).sum::<f64>(),
    );
    if va > 0.0 && vb > 0.0 { cov / (va * vb).sqrt() } else { 0.0 }
}

/// Means over seeds of one score.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueSummary {
    /// Spearman.
    pub spearman: MeanCi,
    /// Mean absolute error.
    pub mae: MeanCi,
}

impl ValueSummary {
    fn of(scores: &[ValueScore]) -> Self {
        let col = |f: fn(&ValueScore) -> f64| MeanCi::of(&scores.iter().map(f).collect::<Vec<_>>());
        Self {
            spearman: col(|s| s.spearman),
            mae: col(|s| s.mae),
        }
    }
}

/// `calibration.json` (docs/results-format.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFile {
    /// Program version.
    pub version: String,
    /// Command, commit, time.
    pub provenance: Provenance,
    /// The case.
    pub case: String,
    /// The factor's unit.
    pub unit: String,
    /// Objects each seed's curve was fitted on.
    pub objects: usize,
    /// Test objects per seed.
    pub test_objects: usize,
    /// Over the seeds: the response curve, then the whole-series regressor.
    pub summary: [ValueSummary; 2],
    /// Every seed.
    pub seeds: Vec<SeedValue>,
}

impl CalibrationFile {
    /// The file's content.
    pub fn new(s: &RunConfig, objects: usize, test_objects: usize, seeds: Vec<SeedValue>) -> Self {
        let col = |f: fn(&SeedValue) -> ValueScore| ValueSummary::of(&seeds.iter().map(f).collect::<Vec<_>>());
        Self {
            version: env!("CARGO_PKG_VERSION").into(),
            provenance: Provenance::now(),
            case: s.scenario().case.name.clone(),
            unit: s.scenario().case.factor.unit().trim().to_string(),
            objects,
            test_objects,
            summary: [col(|v| v.curve), col(|v| v.neighbours)],
            seeds,
        }
    }

    /// Writes it atomically to `path`, and beside it each seed's curve in the core's stored
    /// form ([`stored_path`]: what a flight computer loads, `cp_calibration_load` in the C
    /// API); returns the stored files' paths.
    ///
    /// # Errors
    /// [`OutputError`].
    pub fn write(&self, path: &Path) -> Result<Vec<PathBuf>, OutputError> {
        let mut stored = Vec::with_capacity(self.seeds.len());
        for v in &self.seeds {
            let at = stored_path(path, v.seed);
            let bytes = v.calibration.stored().map_err(|e| OutputError {
                path: at.clone(),
                op: output::Op::Write,
                source: std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()),
            })?;
            output::write_atomic(&at, &bytes)?;
            stored.push(at);
        }
        output::write_atomic(path, output::to_json(path, self)?.as_bytes())?;
        Ok(stored)
    }
}

/// Where [`CalibrationFile::write`] puts seed `seed`'s stored curve, beside the JSON file at
/// `json`: `calibration-seed-N.bin`.
pub fn stored_path(json: &Path, seed: u64) -> PathBuf {
    json.with_file_name(format!("calibration-seed-{seed}.bin"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_ranks() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 25.0, 100.0]), 1.0);
        assert_eq!(spearman(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]), -1.0);
        assert_eq!(spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), 0.0);
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        // scipy.stats.spearmanr([1, 2, 3, 4, 5], [2, 1, 4, 3, 5]) = 0.8
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]) - 0.8).abs() < 1e-12);
        let s = ValueScore::of(&[1.0, 3.0], &[2.0, 2.0]);
        assert_eq!((s.mae, s.rmse), (1.0, 1.0));
    }
}
