//! Objects that differ in two factors at once, learned without labels, hierarchically as in
//! Causal Curiosity: action A is learned on objects of all four kinds with the silhouette as its
//! reward; the objects are then sorted by A (one trial each, nearest learned centroid) and action
//! B is learned, the same way, on the objects of one of A's clusters only. Within that cluster
//! A's factor hardly varies, so B's clusters follow the other one. Both actions are then scored
//! on fresh held-out objects of all four kinds against each factor's true classes, which no
//! learning step sees ([`metrics`]). [`Method::Within`] learns B on every kind instead,
//! rewarded for splitting within A's clusters.

pub mod metrics;
pub mod sorted;

use crate::SimLearned;
use crate::bench::SimBench;
use crate::report::{CeilingJson, Provenance};
use crate::runner::{Bench, RunError, SeedResult, heldout_batches, learn_seed, run_seed};
use crate::scenario::RunConfig;
pub use crate::stats::MeanCi;
use crate::world::{ArmAsset, SimError};
use causal_probe_core::fault::FaultCounts;
use metrics::{OnFactors, on_factors};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use sorted::Sorted;
use std::sync::Arc;
use std::time::Instant;

/// Salt of the second action's seed (its bench and its learner).
const SECOND_SALT: u64 = 0x5EC0_4D00_0000_0000;
/// Salt of the held-out evaluation's seed.
const HELDOUT_SALT: u64 = 0x4E1D_0007_0000_0000;

/// How a two-factor seed's two actions are learned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Without labels, hierarchically: A on every kind, B on the objects A sorts into one
    /// cluster; A's factor is the one its clusters carry more information about.
    Hierarchy,
    /// Without labels, conditionally: A as in [`Method::Hierarchy`]; B on objects of every kind,
    /// each reported with its cluster under A as its group, its reward the silhouette weighted
    /// by the balance of B's clusters within A's (`score::balance_within`): a B that repeats A
    /// scores 0.
    Within,
    /// The labelled oracle: A learned with the first factor's classes as its reward's labels,
    /// B with the second's, both on objects of every kind (the other factor varying as a
    /// nuisance). What the actions can reach when labels are given; not label-free.
    Labelled,
}

/// One seed of a two-factor case.
#[derive(Clone, Debug)]
pub struct TwoFactorSeed {
    /// The seed.
    pub seed: u64,
    /// How the actions were learned.
    pub method: Method,
    /// Action A's learning run (objects of all kinds).
    pub first: SeedResult,
    /// Action B's learning run; `None` when the hierarchy's A was not learned.
    pub second: Option<SeedResult>,
    /// The cluster of A whose objects B learned on (the hierarchy only).
    pub cluster: Option<usize>,
    /// A's and B's held-out clusters against both factors.
    pub on_factors: [Option<OnFactors>; 2],
    /// Rollouts of the whole seed (both learning runs, the sorting, every held-out trial).
    pub rollouts: u64,
    /// Wall time (s).
    pub seconds: f64,
}

/// A two-factor case, or a [`RunError`] naming the case.
fn check_two_factors(scenario: &RunConfig) -> Result<(), RunError> {
    if scenario.scenario().case.second.is_none() {
        return Err(RunError::Sim(SimError::Request(format!(
            "case {} has one factor: a two-factor case needs [case.second]",
            scenario.scenario().case.name
        ))));
    }
    Ok(())
}

/// The learned action of a run that finished.
fn finished(run: &SeedResult) -> Option<SimLearned> {
    run.final_best.filter(|_| run.stop.finished())
}

/// Learns and scores one seed of a two-factor case without labels, hierarchically.
///
/// # Errors
/// [`RunError`] for a case without a second factor, or when a learner cannot run or a bench
/// fails fatally.
pub fn learn_two_factors(scenario: &RunConfig, asset: &Arc<ArmAsset>, seed: u64) -> Result<TwoFactorSeed, RunError> {
    learn_without_labels(scenario, asset, seed, Method::Hierarchy)
}

/// Learns and scores one seed of a two-factor case without labels, B within A's clusters
/// ([`Method::Within`]).
///
/// # Errors
/// As [`learn_two_factors`].
pub fn learn_within(scenario: &RunConfig, asset: &Arc<ArmAsset>, seed: u64) -> Result<TwoFactorSeed, RunError> {
    learn_without_labels(scenario, asset, seed, Method::Within)
}

/// [`learn_two_factors`] or [`learn_within`]: A on every kind, then B on objects sorted by A.
fn learn_without_labels(scenario: &RunConfig, asset: &Arc<ArmAsset>, seed: u64, method: Method) -> Result<TwoFactorSeed, RunError> {
    check_two_factors(scenario)?;
    let started = Instant::now();
    let first = run_seed(scenario, asset, seed, |_| {})?;
    let mut out = TwoFactorSeed {
        seed,
        method,
        rollouts: first.rollouts,
        first,
        second: None,
        cluster: None,
        on_factors: [None, None],
        seconds: 0.0,
    };
    if let Some(a) = finished(&out.first) {
        let second = if method == Method::Within {
            learn_within_groups(scenario, asset, seed ^ SECOND_SALT, a)?
        } else {
            let inner = SimBench::with_asset(scenario, Arc::clone(asset), seed ^ SECOND_SALT).map_err(RunError::Sim)?;
            let mut sorted = Sorted::new(inner, a);
            let second = learn_seed(&mut sorted, scenario, seed ^ SECOND_SALT, |_| {}, Instant::now())?;
            out.cluster = sorted.cluster();
            second
        };
        out.rollouts += second.rollouts;
        out.second = Some(second);
        score(&mut out, scenario, asset)?;
    }
    out.seconds = started.elapsed().as_secs_f64();
    Ok(out)
}

/// Learns an action on objects of every kind, each reported with its cluster under `by` as its
/// group, rewarded for splitting within those groups (`learning.reward_within_groups`).
fn learn_within_groups(scenario: &RunConfig, asset: &Arc<ArmAsset>, seed: u64, by: SimLearned) -> Result<SeedResult, RunError> {
    let within = scenario
        .with(|p| p.learning.reward_within_groups = true)
        .map_err(|e| RunError::Sim(SimError::Request(e.to_string())))?;
    let inner = SimBench::with_asset(scenario, Arc::clone(asset), seed).map_err(RunError::Sim)?;
    learn_seed(&mut Sorted::grouped(inner, by), &within, seed, |_| {}, Instant::now())
}

/// Learns and scores one seed of a two-factor case with labels: the oracle of [`Method::Labelled`].
/// A's run draws its objects as the hierarchy's A does (the same seed), B's as its B.
///
/// # Errors
/// As [`learn_two_factors`].
pub fn learn_labelled(scenario: &RunConfig, asset: &Arc<ArmAsset>, seed: u64) -> Result<TwoFactorSeed, RunError> {
    check_two_factors(scenario)?;
    let started = Instant::now();
    let learn = |factor: usize, salt: u64| {
        let mut bench = SimBench::with_asset(scenario, Arc::clone(asset), seed ^ salt).map_err(RunError::Sim)?;
        bench.label_by(factor);
        learn_seed(&mut bench, scenario, seed ^ salt, |_| {}, Instant::now())
    };
    let first = learn(0, 0)?;
    let second = learn(1, SECOND_SALT)?;
    let mut out = TwoFactorSeed {
        seed,
        method: Method::Labelled,
        rollouts: first.rollouts + second.rollouts,
        first,
        second: Some(second),
        cluster: None,
        on_factors: [None, None],
        seconds: 0.0,
    };
    score(&mut out, scenario, asset)?;
    out.seconds = started.elapsed().as_secs_f64();
    Ok(out)
}

/// Scores a seed's learned actions on the same fresh held-out objects of all four kinds
/// against both factors' classes.
fn score(out: &mut TwoFactorSeed, scenario: &RunConfig, asset: &Arc<ArmAsset>) -> Result<(), RunError> {
    let seed = out.seed;
    let mut bench = SimBench::with_asset(scenario, Arc::clone(asset), seed ^ HELDOUT_SALT).map_err(RunError::Sim)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ HELDOUT_SALT);
    let mut faults = FaultCounts::ZERO;
    let learned = [finished(&out.first), out.second.as_ref().and_then(finished)];
    for (slot, l) in out.on_factors.iter_mut().zip(learned) {
        if let Some(l) = l {
            *slot = on_factors(&heldout_batches(&mut bench, &l, scenario, &mut rng, &mut faults)?);
        }
    }
    out.rollouts += Bench::rollouts(&bench);
    Ok(())
}

/// One seed read as factors: A's factor is the one its clusters carry more information about,
/// B's the other.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// The factor (0: `case.factor`, 1: the second) that A recovers.
    pub first_factor: usize,
    /// F1 per factor of the action that recovers it.
    pub f1: [f64; 2],
    /// Accuracy per factor of the action that recovers it.
    pub accuracy: [f64; 2],
    /// F1 per factor of the other action (disentanglement: near chance is good).
    pub cross_f1: [f64; 2],
    /// Mutual information (bits) per factor of the action that recovers it.
    pub mutual_information: [f64; 2],
    /// Mutual information (bits) per factor of the other action (near 0 is good).
    pub cross_mutual_information: [f64; 2],
}

impl TwoFactorSeed {
    /// The seed's reading, when both actions were learned and scored.
    pub fn reading(&self) -> Option<Reading> {
        let [Some(a), Some(b)] = self.on_factors else { return None };
        let fa = match self.method {
            Method::Labelled => 0,
            Method::Hierarchy | Method::Within => usize::from(a.mutual_information[1] > a.mutual_information[0]),
        };
        let by = |f: usize| if f == fa { (a, b) } else { (b, a) };
        let pick = |get: &dyn Fn(&OnFactors, usize) -> f64, own: bool| {
            [0, 1].map(|f| {
                let (mine, other) = by(f);
                get(if own { &mine } else { &other }, f)
            })
        };
        Some(Reading {
            first_factor: fa,
            f1: pick(&|o, f| o.f1[f], true),
            accuracy: pick(&|o, f| o.accuracy[f], true),
            cross_f1: pick(&|o, f| o.f1[f], false),
            mutual_information: pick(&|o, f| o.mutual_information[f], true),
            cross_mutual_information: pick(&|o, f| o.mutual_information[f], false),
        })
    }
}

/// Means over the seeds that have a reading, per factor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorSummary {
    /// The factor's name.
    pub factor: String,
    /// Seeds whose first action recovered this factor.
    pub first_in: usize,
    /// F1 of the action that recovers it.
    pub f1: MeanCi,
    /// Its accuracy.
    pub accuracy: MeanCi,
    /// The other action's F1 on this factor.
    pub cross_f1: MeanCi,
    /// Mutual information (bits) of the action that recovers it.
    pub mutual_information: MeanCi,
    /// The other action's mutual information with this factor.
    pub cross_mutual_information: MeanCi,
}

/// The per-factor summary of `seeds`, with the factors' names.
pub fn summarise(seeds: &[TwoFactorSeed], names: [&str; 2]) -> Vec<FactorSummary> {
    let readings: Vec<Reading> = seeds.iter().filter_map(TwoFactorSeed::reading).collect();
    let col = |get: &dyn Fn(&Reading) -> f64| MeanCi::of(&readings.iter().map(get).collect::<Vec<_>>());
    (0..2)
        .map(|f| FactorSummary {
            factor: names[f].to_string(),
            first_in: readings.iter().filter(|r| r.first_factor == f).count(),
            f1: col(&|r| r.f1[f]),
            accuracy: col(&|r| r.accuracy[f]),
            cross_f1: col(&|r| r.cross_f1[f]),
            mutual_information: col(&|r| r.mutual_information[f]),
            cross_mutual_information: col(&|r| r.cross_mutual_information[f]),
        })
        .collect()
}

/// One seed in `factors.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// The seed.
    pub seed: u64,
    /// Why A's learning stopped.
    pub first_stop: String,
    /// Why B's learning stopped (null when it did not run).
    pub second_stop: Option<String>,
    /// The cluster of A B learned in.
    pub cluster: Option<usize>,
    /// A's and B's held-out clusters against both factors.
    pub on_factors: [Option<OnFactors>; 2],
    /// The seed read as factors.
    pub reading: Option<Reading>,
    /// Rollouts.
    pub rollouts: u64,
    /// Wall time (s).
    pub seconds: f64,
}

/// The whole `factors.json` (docs/results-format.md, "factors.json").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorsJson {
    /// Program version.
    pub version: String,
    /// Command, commit, time.
    pub provenance: Provenance,
    /// The case's name.
    pub case: String,
    /// How the actions were learned: `hierarchy` or `within` (without labels), or `labelled`
    /// (the oracle).
    pub method: Method,
    /// Per factor: the Bayes accuracy and F1 ceiling on a held-out batch.
    pub ceilings: Vec<CeilingJson>,
    /// Per factor, over the seeds with a reading.
    pub summary: Vec<FactorSummary>,
    /// Every seed.
    pub seeds: Vec<SeedRow>,
}

impl FactorsJson {
    /// The file's content for `seeds` of `scenario`, learned by `method`.
    pub fn new(scenario: &RunConfig, method: Method, seeds: &[TwoFactorSeed]) -> Self {
        let s = scenario.scenario();
        let cases: Vec<_> = std::iter::once(s.case.clone()).chain(s.case.second_case()).collect();
        let names = [s.case.factor.name(), s.case.second.as_ref().map_or("-", |f| f.factor.name())];
        let batch = s.learning.heldout_environments;
        Self {
            version: env!("CARGO_PKG_VERSION").into(),
            provenance: Provenance::now(),
            case: s.case.name.clone(),
            method,
            ceilings: cases
                .iter()
                .map(|c| crate::ceiling::heldout_ceiling(c, batch, s.learning.alpha).into())
                .collect(),
            summary: summarise(seeds, names),
            seeds: seeds
                .iter()
                .map(|r| SeedRow {
                    seed: r.seed,
                    first_stop: r.first.stop.to_string(),
                    second_stop: r.second.as_ref().map(|s| s.stop.to_string()),
                    cluster: r.cluster,
                    on_factors: r.on_factors,
                    reading: r.reading(),
                    rollouts: r.rollouts,
                    seconds: r.seconds,
                })
                .collect(),
        }
    }
}
