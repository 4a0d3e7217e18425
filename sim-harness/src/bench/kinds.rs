//! Environments of a two-factor case: both factors drawn, four kinds stratified a quarter each,
//! learned without labels (docs/scenario.md, "Two factors at once").

use super::{Environment, SimBench};
use crate::world::EnvParams;
use causal_probe_core::rng;
use rand_core::Rng;

/// The second factor of an environment of a two-factor case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SecondDraw {
    /// Peak it was drawn from (0 or 1).
    pub class: u8,
    /// The drawn value.
    pub value: f64,
}

impl SimBench {
    /// An environment of a two-factor case of kind `kind` (0..4: the first factor's class
    /// `kind / 2`, the second's `kind % 2`), both factors freshly drawn; a one-factor case's
    /// environment of class `kind / 2` otherwise.
    pub fn draw_kind(&mut self, kind: u8) -> Environment {
        let class = u8::from(kind >= 2);
        let Some(second) = self.spec.scenario.scenario().case.second_case() else {
            return self.draw_environment(class);
        };
        let factor = self.draw_factor(class);
        let draw = SecondDraw {
            class: kind & 1,
            value: second.value(kind & 1, f64::from(rng::standard_normal(&mut self.rng))),
        };
        let mut params = EnvParams::with_factor(self.spec.scenario.scenario(), factor);
        params.set(second.factor, draw.value);
        Environment {
            params,
            class,
            factor,
            seed: self.rng.next_u64(),
            second: Some(draw),
        }
    }

    /// True in a two-factor case (four kinds drawn, a quarter each).
    pub(super) fn two_factors(&self) -> bool {
        self.spec.scenario.scenario().case.second.is_some()
    }

    /// Makes a two-factor case's batches report `factor`'s classes (0: `case.factor`, 1: the
    /// second), so the learner's reward is the labelled one: the oracle a label-free learner is
    /// measured against. Without it a two-factor batch reports no classes.
    pub fn label_by(&mut self, factor: usize) {
        self.labels = Some(factor.min(1));
    }

    /// The class a batch reports for `env`: its class in a one-factor case; in a two-factor
    /// case none (the label-free reward: the silhouette weighted by the clusters' balance),
    /// or the labelled factor's.
    pub(super) fn reported_class(&self, env: &Environment) -> Option<u8> {
        match (self.two_factors(), self.labels) {
            (false, _) | (true, Some(0)) => Some(env.class),
            (true, Some(_)) => env.second.map(|d| d.class),
            (true, None) => None,
        }
    }
}

/// The class of environment `i` of `count` in a stratified draw of `k` classes: class `c`
/// from environment `c * count / k` on (k = 2: the first half class 0, the rest class 1).
pub fn class_of(i: usize, count: usize, k: usize) -> u8 {
    let k = k.max(1);
    u8::try_from((1..k).filter(|c| i >= c * count / k).count()).unwrap_or(u8::MAX)
}

/// The kind of environment `i` of `count` in a stratified two-factor draw: a quarter each.
pub(super) fn kind_of(i: usize, count: usize) -> u8 {
    u8::try_from((i * 4 / count.max(1)).min(3)).unwrap_or(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_classes_split_at_the_half_and_three_into_near_thirds() {
        for count in 2..=64 {
            for i in 0..count {
                assert_eq!(class_of(i, count, 2), u8::from(i >= count / 2), "{i} of {count}");
            }
        }
        let sizes = |count, k| {
            (0..k)
                .map(|c| (0..count).filter(|&i| class_of(i, count, k) == c as u8).count())
                .collect::<Vec<_>>()
        };
        assert_eq!(sizes(16, 3), [5, 5, 6]);
        assert_eq!(sizes(64, 3), [21, 21, 22]);
        assert_eq!(sizes(16, 4), [4, 4, 4, 4]);
    }
}
