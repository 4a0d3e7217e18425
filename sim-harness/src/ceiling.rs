//! The Bayes ceilings of the score for a case: the best expected F1 and R any action can
//! reach, set by the overlap of the two classes' factor distributions alone (docs/ceiling.md,
//! where `scripts/ceiling.py` checks these figures by Monte Carlo).
//!
//! The two classes are the scenario's two peaks with one sigma, drawn N/2 and N/2. The best
//! per-object rule thresholds the factor at the midpoint, so its error is Phi(-d/2) with
//! d = |peak1 - peak0| / sigma. An oracle with that error has TP ~ Bin(N/2, 1 - e) and
//! FP ~ Bin(N/2, e); its expected F1 (the core's: class 1 under the better mapping) is an
//! exact finite sum, and a step response (S = 1) gives R = (1 - alpha) F1 + alpha.
//!
//! With k > 2 peaks (a case of more kinds) the best rule reads the factor as its nearest
//! peak; its expected macro F1 (under the best of the k! mappings, as the core scores it) on
//! stratified batches is a Monte Carlo mean of [`KINDS_BATCHES`] batches from a fixed seed.

use crate::bench::class_of;
use crate::scenario::CaseConfig;
use causal_probe_core::rng;
use causal_probe_core::score::macro_f1_best_mapping;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Batches of the Monte Carlo ceiling of a case of more than two kinds.
pub const KINDS_BATCHES: usize = 4000;

/// The ceilings of one case on batches of `environments` objects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ceiling {
    /// Objects per batch.
    pub environments: usize,
    /// The Bayes error of classifying one object from its factor.
    pub bayes_error: f64,
    /// The oracle's expected F1 on a batch.
    pub f1: f64,
    /// The best expected reward: the oracle's F1 with S = 1.
    pub reward: f64,
}

/// The ceilings of `case` on batches of `environments` objects (even, at least 2) with the
/// reward's weight `alpha` on the silhouette.
pub fn ceiling(case: &CaseConfig, environments: usize, alpha: f64) -> Ceiling {
    if case.kinds() > 2 {
        return kinds_ceiling(case, environments, alpha);
    }
    let d = (case.peaks[1] - case.peaks[0]).abs() / case.sigma;
    let e = normal_cdf(-d / 2.0);
    let f1 = oracle_f1(environments / 2, e);
    Ceiling {
        environments,
        bayes_error: e,
        f1,
        reward: (1.0 - alpha) * f1 + alpha,
    }
}

/// The ceilings of the held-out score of `environments` objects, which is the trials-weighted
/// mean of the scores of batches of at most [`crate::HELDOUT_BATCH`] (`runner::evaluate_heldout`):
/// the batches' ceilings weighted alike; `environments` in the result is the largest batch.
pub fn heldout_ceiling(case: &CaseConfig, environments: usize, alpha: f64) -> Ceiling {
    let batch = environments.clamp(2, crate::HELDOUT_BATCH);
    let (full, rest) = (environments / batch, environments % batch);
    let whole = ceiling(case, batch, alpha);
    if rest == 0 {
        return whole;
    }
    let part = ceiling(case, rest, alpha);
    let w = |a: f64, b: f64| (a * (full * batch) as f64 + b * rest as f64) / environments as f64;
    Ceiling {
        f1: w(whole.f1, part.f1),
        reward: w(whole.reward, part.reward),
        ..whole
    }
}

/// The ceilings of a case of k > 2 peaks: the Bayes error of the nearest-peak rule (exact, each
/// class weighted alike), its expected macro F1 by Monte Carlo.
fn kinds_ceiling(case: &CaseConfig, environments: usize, alpha: f64) -> Ceiling {
    let k = case.kinds();
    let nearest = |v: f64| {
        let d = |p: &f64| (v - p).abs();
        (0..k).min_by(|&a, &b| d(&case.peaks[a]).total_cmp(&d(&case.peaks[b]))).unwrap_or(0) as u8
    };
    // A class is misread when its value crosses the midpoint to a neighbouring peak.
    let mut sorted = case.peaks.clone();
    sorted.sort_by(f64::total_cmp);
    let cross = |a: f64, b: f64| normal_cdf(-(b - a).abs() / (2.0 * case.sigma));
    let bayes_error = (0..k)
        .map(|i| {
            let below = i.checked_sub(1).map_or(0.0, |j| cross(sorted[j], sorted[i]));
            let above = sorted.get(i + 1).map_or(0.0, |&q| cross(sorted[i], q));
            below + above
        })
        .sum::<f64>()
        / k as f64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let classes: Vec<u8> = (0..environments).map(|i| class_of(i, environments, k)).collect();
    let mut sum = 0.0;
    for _ in 0..KINDS_BATCHES {
        let read: Vec<u8> = classes
            .iter()
            .map(|&c| nearest(case.peaks[usize::from(c)] + case.sigma * f64::from(rng::standard_normal(&mut rng))))
            .collect();
        sum += macro_f1_best_mapping(&read, &classes, k).map_or(0.0, |(f, _)| f64::from(f));
    }
    let f1 = sum / KINDS_BATCHES as f64;
    Ceiling {
        environments,
        bayes_error,
        f1,
        reward: (1.0 - alpha) * f1 + alpha,
    }
}

/// Phi(x), the standard normal distribution function.
fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// E[max(F1, F1 swapped)] of an oracle with error `e` on `half` + `half` objects.
fn oracle_f1(half: usize, e: f64) -> f64 {
    let tp = binomial(half, 1.0 - e);
    let fp = binomial(half, e);
    let n1 = half as f64;
    let f1 = |tp: f64, fp: f64| {
        let denom = n1 + tp + fp;
        if denom > 0.0 { 2.0 * tp / denom } else { 0.0 }
    };
    let mut sum = 0.0;
    for (t, pt) in tp.iter().enumerate() {
        for (f, pf) in fp.iter().enumerate() {
            let (t, f) = (t as f64, f as f64);
            sum += pt * pf * f1(t, f).max(f1(n1 - t, n1 - f));
        }
    }
    sum
}

/// The probabilities of 0..=n successes of Bin(n, p).
fn binomial(n: usize, p: f64) -> Vec<f64> {
    let mut probs = vec![0.0; n + 1];
    let mut log_choose = 0.0f64; // ln C(n, k)
    for (k, slot) in probs.iter_mut().enumerate() {
        if k > 0 {
            log_choose += ((n + 1 - k) as f64).ln() - (k as f64).ln();
        }
        let (kf, rest) = (k as f64, (n - k) as f64);
        let log_p = log_choose + if kf > 0.0 { kf * p.ln() } else { 0.0 } + if rest > 0.0 { rest * (1.0 - p).ln() } else { 0.0 };
        *slot = log_p.exp();
    }
    probs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Factor, Scenario};

    #[test]
    fn the_shipped_cases_ceilings_are_the_derived_ones() {
        let mass = Scenario::reference(Factor::Mass).case;
        let c = ceiling(&mass, 16, 0.3);
        assert!((c.bayes_error - 0.066_807).abs() < 1e-5, "{c:?}"); // Phi(-1.5)
        assert!((c.f1 - 0.9327).abs() < 5e-4, "{c:?}"); // scripts/ceiling.py, exact sum
        assert!((c.reward - 0.9529).abs() < 5e-4, "{c:?}");
        let c = ceiling(&mass, 64, 0.3);
        assert!((c.f1 - 0.9331).abs() < 5e-4 && (c.reward - 0.9532).abs() < 5e-4, "{c:?}");
        assert_eq!(heldout_ceiling(&mass, 256, 0.3), ceiling(&mass, 64, 0.3), "four batches of 64");
        let mixed = heldout_ceiling(&mass, 80, 0.3);
        assert!(mixed.reward < ceiling(&mass, 64, 0.3).reward && mixed.reward > ceiling(&mass, 16, 0.3).reward);
        let gravity = Scenario::reference(Factor::Gravity).case;
        assert!((ceiling(&gravity, 256, 0.3).reward - 1.0).abs() < 1e-12);
    }

    #[test]
    fn three_kinds_ceiling_is_below_the_two_kinds_one_at_the_same_spacing() {
        let mut three = Scenario::reference(Factor::Mass).case;
        three.peaks = vec![20.0, 40.0, 60.0];
        three.sigma = 20.0 / 3.0;
        let c = ceiling(&three, 64, 0.3);
        // Outer classes cross one midpoint, the middle one two: (1 + 2 + 1) / 3 x Phi(-1.5).
        assert!((c.bayes_error - 4.0 / 3.0 * 0.066_807).abs() < 1e-5, "{c:?}");
        let two = ceiling(&Scenario::reference(Factor::Mass).case, 64, 0.3);
        assert!(c.f1 < two.f1 && c.f1 > 1.0 - 2.0 * c.bayes_error, "{c:?} against {two:?}");
        assert_eq!(ceiling(&three, 64, 0.3), c, "a fixed seed");
    }

    #[test]
    fn binomial_probabilities_sum_to_one() {
        for (n, p) in [(8, 0.1), (128, 0.933), (1, 0.5), (32, 0.0)] {
            let s: f64 = binomial(n, p).iter().sum();
            assert!((s - 1.0).abs() < 1e-9, "{n} {p}: {s}");
        }
    }
}
