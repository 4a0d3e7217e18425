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

    /// True in a two-factor case, which is learned without labels: the batch reports no
    /// classes, so the reward is the core's label-free one (the silhouette weighted by the
    /// clusters' balance).
    pub(super) fn label_free(&self) -> bool {
        self.spec.scenario.scenario().case.second.is_some()
    }
}

/// The kind of environment `i` of `count` in a stratified two-factor draw: a quarter each.
pub(super) fn kind_of(i: usize, count: usize) -> u8 {
    u8::try_from((i * 4 / count.max(1)).min(3)).unwrap_or(3)
}
