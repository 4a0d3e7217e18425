//! The cross-entropy method with smoothing (docs/scenario.md, "Learning"; the paper's eq. 3).
//!
//! Iteration 1 draws actions uniformly in the box; later ones from a diagonal Gaussian,
//! clipped to the box. After each iteration the best `max(min_elites, elite_fraction * M)`
//! actions give `mu_e` and `sigma_e` (population standard deviation), and
//! `mu <- (1 - beta) mu + beta mu_e`, `sigma <- max((1 - beta) sigma + beta sigma_e, floor)`.
//! With `search_lead` the action's contact lead is one more entry, in its own box
//! `[lead_low, lead_high]` (rad) with the floor scaled to that box; without, every action is
//! stiff (the paper's).

use crate::rng;
use crate::trajectory::Action;
use libm::sqrtf;
use rand_core::Rng;

/// Options of the cross-entropy method.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CemOptions {
    /// Lower bound of every action entry (m).
    pub low: f32,
    /// Upper bound of every action entry (m).
    pub high: f32,
    /// Share of an iteration's actions kept as elites.
    pub elite_fraction: f32,
    /// Fewest elites.
    pub min_elites: usize,
    /// Smoothing `beta`: weight of the elites' statistics in the update.
    pub smoothing: f32,
    /// Smallest standard deviation of any entry.
    pub sigma_floor: f32,
    /// Leave the distribution as it is when the elites score no better than the worst action
    /// (every action tied: nothing was learned, so do not shrink sigma around arbitrary
    /// actions). Off in the paper's method.
    pub hold_when_uninformative: bool,
    /// Search the contact lead as well (else every action is stiff). Off in the paper's method.
    pub search_lead: bool,
    /// Lower bound of the contact lead (rad), when searched.
    pub lead_low: f32,
    /// Upper bound of the contact lead (rad), when searched.
    pub lead_high: f32,
}

impl CemOptions {
    /// docs/scenario.md: box [-0.5, 0.5] m, 20% elites (at least 2), beta 0.7, floor 1e-3,
    /// stiff actions (a lead box of [0.003, 0.008] rad when searched).
    pub const DEFAULT: Self = Self {
        low: -0.5,
        high: 0.5,
        elite_fraction: 0.2,
        min_elites: 2,
        smoothing: 0.7,
        sigma_floor: 1e-3,
        hold_when_uninformative: false,
        search_lead: false,
        lead_low: 0.003,
        lead_high: 0.008,
    };

    /// Most contact lead (rad) the search may use: beyond it no servo's command is held back.
    pub const MAX_LEAD: f32 = 1.0;
}

impl Default for CemOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What is wrong with the CEM options or an update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CemError {
    /// An option is out of range.
    Option {
        /// The option's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// Rewards and actions differ in number, or there are fewer actions than elites.
    Count {
        /// Actions given.
        actions: usize,
        /// Rewards given.
        rewards: usize,
        /// Elites needed.
        elites: usize,
    },
    /// A reward is NaN.
    NanReward {
        /// Index of the action.
        index: usize,
    },
}

impl core::fmt::Display for CemError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Option { field, value } => write!(f, "CEM option `{field}` is out of range ({value})"),
            Self::Count { actions, rewards, elites } => {
                write!(
                    f,
                    "CEM update with {actions} actions and {rewards} rewards ({elites} elites needed)"
                )
            }
            Self::NanReward { index } => write!(f, "reward of action {index} is NaN"),
        }
    }
}

impl CemOptions {
    /// Checks every option: `low` and `high` within [-10, 10] m, `low < high` (else `high`),
    /// `elite_fraction` and `smoothing` in (0, 1], `min_elites` at least 1, `sigma_floor` in
    /// [0, high - low], `0 < lead_low < lead_high <= 1` rad (checked even when not searched).
    ///
    /// # Errors
    /// [`CemError::Option`] naming the bad option.
    pub fn validate(&self) -> Result<(), CemError> {
        let bad = |field, value| Err(CemError::Option { field, value });
        let m = crate::trajectory::MAX_DISPLACEMENT;
        if !(self.low >= -m && self.low <= m) {
            return bad("low", self.low);
        }
        if !(self.high >= -m && self.high <= m && self.low < self.high) {
            return bad("high", self.high);
        }
        if !(self.elite_fraction > 0.0 && self.elite_fraction <= 1.0) {
            return bad("elite_fraction", self.elite_fraction);
        }
        if self.min_elites == 0 {
            return bad("min_elites", 0.0);
        }
        if !(self.smoothing > 0.0 && self.smoothing <= 1.0) {
            return bad("smoothing", self.smoothing);
        }
        // A floor wider than the box would hold every entry's spread beyond the box itself.
        if !(self.sigma_floor >= 0.0 && self.sigma_floor <= self.high - self.low) {
            return bad("sigma_floor", self.sigma_floor);
        }
        if !(self.lead_low > 0.0 && self.lead_low <= Self::MAX_LEAD) {
            return bad("lead_low", self.lead_low);
        }
        if !(self.lead_high <= Self::MAX_LEAD && self.lead_low < self.lead_high) {
            return bad("lead_high", self.lead_high);
        }
        Ok(())
    }

    /// The first entry of `a` (displacements first, `3 W` the lead) that this CEM could not
    /// draw, with its value: a displacement outside `[low, high]`, a lead outside
    /// `[lead_low, lead_high]` when it is searched, or not stiff when it is not.
    pub fn outside<const W: usize>(&self, a: &Action<W>) -> Option<(usize, f32)> {
        if let Some((entry, &v)) = a
            .steps
            .iter()
            .flatten()
            .enumerate()
            .find(|(_, v)| !(**v >= self.low && **v <= self.high))
        {
            return Some((entry, v));
        }
        let lead_ok = if self.search_lead {
            a.lead >= self.lead_low && a.lead <= self.lead_high
        } else {
            a.lead == crate::trajectory::NO_LEAD
        };
        (!lead_ok).then_some((W.saturating_mul(3), a.lead))
    }

    /// The lead's sigma floor: `sigma_floor` scaled from the displacement box to the lead's.
    fn lead_floor(&self) -> f32 {
        self.sigma_floor * (self.lead_high - self.lead_low) / (self.high - self.low)
    }

    /// Elites among `m` actions.
    pub fn elites(&self, m: usize) -> usize {
        crate::num::floor_count(self.elite_fraction * crate::num::count_f32(m))
            .max(self.min_elites)
            .min(m)
    }
}

/// Rank of action `i` by reward, 0 = best; ties rank the earlier action first.
pub fn rank(rewards: &[f32], i: usize) -> usize {
    let ri = rewards.get(i).copied().unwrap_or(f32::NEG_INFINITY);
    rewards
        .iter()
        .enumerate()
        .filter(|&(j, &rj)| rj > ri || (rj == ri && j < i))
        .count()
}

/// The sampling distribution of the cross-entropy method over actions of `W` vectors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cem<const W: usize> {
    options: CemOptions,
    /// Mean of each entry.
    pub mean: Action<W>,
    /// Standard deviation of each entry.
    pub sigma: Action<W>,
    /// Updates done so far (0 = the uniform first iteration comes next).
    pub updates: u32,
}

impl<const W: usize> Cem<W> {
    /// A fresh distribution: mean at the box centre, sigma of the uniform box (`width / sqrt 12`).
    ///
    /// # Errors
    /// [`CemError::Option`] for bad options.
    pub fn new(options: CemOptions) -> Result<Self, CemError> {
        options.validate()?;
        let (centre, sigma) = uniform_moments(options.low, options.high);
        let (lead, lead_sigma) = if options.search_lead {
            uniform_moments(options.lead_low, options.lead_high)
        } else {
            (crate::trajectory::NO_LEAD, 0.0)
        };
        Ok(Self {
            options,
            mean: Action {
                steps: [[centre; 3]; W],
                lead,
            },
            sigma: Action {
                steps: [[sigma; 3]; W],
                lead: lead_sigma,
            },
            updates: 0,
        })
    }

    /// A distribution of zeros with these options, unchecked: a placeholder that
    /// [`Cem::new`] replaces before use (for building a learner in place).
    pub(crate) const fn placeholder(options: CemOptions) -> Self {
        Self {
            options,
            mean: Action::stiff([[0.0; 3]; W]),
            sigma: Action::stiff([[0.0; 3]; W]),
            updates: 0,
        }
    }

    /// The options.
    pub fn options(&self) -> &CemOptions {
        &self.options
    }

    /// Mean standard deviation over the displacement entries (a convergence indicator).
    pub fn mean_sigma(&self) -> f32 {
        let s = self.sigma.flat();
        s.iter().sum::<f32>() / crate::num::count_f32(s.len().max(1))
    }

    /// Fills `out` with new actions: uniform in the box before the first update, Gaussian after.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [Action<W>]) {
        let o = &self.options;
        for a in out.iter_mut() {
            for ((v, &m), &s) in a.flat_mut().iter_mut().zip(self.mean.flat()).zip(self.sigma.flat()) {
                *v = self.draw(rng, m, s, o.low, o.high);
            }
            a.lead = if o.search_lead {
                self.draw(rng, self.mean.lead, self.sigma.lead, o.lead_low, o.lead_high)
            } else {
                crate::trajectory::NO_LEAD
            };
        }
    }

    /// One entry: uniform in `[low, high)` before the first update, else a normal clipped to it.
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, mean: f32, sigma: f32, low: f32, high: f32) -> f32 {
        if self.updates == 0 {
            rng::uniform(rng, low, high)
        } else {
            crate::num::clip(rng::normal(rng, mean, sigma), low, high)
        }
    }

    /// Refits the distribution to the elites of `actions` scored by `rewards` (higher is better;
    /// ties keep the earlier action).
    ///
    /// # Errors
    /// [`CemError::Count`] when the counts disagree; [`CemError::NanReward`] for a NaN reward.
    pub fn update(&mut self, actions: &[Action<W>], rewards: &[f32]) -> Result<(), CemError> {
        let n = actions.len();
        let e = self.options.elites(n);
        if n != rewards.len() || n == 0 {
            return Err(CemError::Count {
                actions: n,
                rewards: rewards.len(),
                elites: e,
            });
        }
        if let Some(index) = rewards.iter().position(|r| r.is_nan()) {
            return Err(CemError::NanReward { index });
        }
        let is_elite = |i: usize| rank(rewards, i) < e;
        if self.options.hold_when_uninformative {
            let worst = rewards.iter().copied().fold(f32::INFINITY, f32::min);
            let best_elite_gain = (0..n).filter(|&i| is_elite(i)).any(|i| rewards.get(i).is_some_and(|&r| r > worst));
            if !best_elite_gain {
                return Ok(()); // uninformative: keep mean, sigma and the uniform first draw
            }
        }
        let elites = || (0..n).filter(|&i| is_elite(i));
        let inv = 1.0 / crate::num::count_f32(e);
        let (beta, floor) = (self.options.smoothing, self.options.sigma_floor);
        for (d, (m, s)) in self.mean.flat_mut().iter_mut().zip(self.sigma.flat_mut().iter_mut()).enumerate() {
            let value = |i: usize| actions.get(i).and_then(|a| a.flat().get(d)).copied().unwrap_or(0.0);
            refit(m, s, elites().map(value), inv, beta, floor);
        }
        if self.options.search_lead {
            let value = |i: usize| actions.get(i).map_or(self.options.lead_low, |a| a.lead);
            let floor = self.options.lead_floor();
            refit(&mut self.mean.lead, &mut self.sigma.lead, elites().map(value), inv, beta, floor);
        }
        self.updates = self.updates.saturating_add(1);
        Ok(())
    }

    /// Index of the best reward (the first on ties), if any.
    pub fn best_index(rewards: &[f32]) -> Option<usize> {
        let mut best: Option<(usize, f32)> = None;
        for (i, &r) in rewards.iter().enumerate() {
            if best.is_none_or(|(_, b)| r > b) {
                best = Some((i, r));
            }
        }
        best.map(|(i, _)| i)
    }
}

/// Mean and standard deviation of the uniform distribution on `[low, high]`.
fn uniform_moments(low: f32, high: f32) -> (f32, f32) {
    (0.5 * (low + high), (high - low) / sqrtf(12.0))
}

/// Smooths one entry's mean `m` and deviation `s` towards the elites' (`values`, `inv` = one
/// over their count): `m <- (1 - beta) m + beta mu_e`, `s <- max((1 - beta) s + beta sigma_e, floor)`.
fn refit<I: Iterator<Item = f32> + Clone>(m: &mut f32, s: &mut f32, values: I, inv: f32, beta: f32, floor: f32) {
    let mu_e = values.clone().sum::<f32>() * inv;
    let var_e = values.map(|v| (v - mu_e) * (v - mu_e)).sum::<f32>() * inv;
    *m = (1.0 - beta) * *m + beta * mu_e;
    *s = ((1.0 - beta) * *s + beta * sqrtf(var_e)).max(floor);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Regression: a bad `high` was named `low/high (...)` (which a loader read as `low`), and
    /// a floor of 1e30 passed.
    #[test]
    fn regression_low_high_and_sigma_floor_are_named_and_bounded() {
        let o = CemOptions::DEFAULT;
        let field = |o: CemOptions| match o.validate() {
            Err(CemError::Option { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(CemOptions { low: -11.0, ..o }), "low");
        assert_eq!(field(CemOptions { high: 11.0, ..o }), "high");
        assert_eq!(field(CemOptions { high: -0.6, ..o }), "high");
        assert_eq!(field(CemOptions { sigma_floor: 1e30, ..o }), "sigma_floor");
        assert!(CemOptions { sigma_floor: 1.0, ..o }.validate().is_ok());
        assert_eq!(field(CemOptions { sigma_floor: 1.01, ..o }), "sigma_floor");
    }

    #[test]
    fn converges_on_a_9d_quadratic() {
        let goal: [f32; 9] = [0.3, -0.2, 0.1, 0.0, 0.35, -0.3, 0.25, -0.1, 0.05];
        for seed in 0..5 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut cem = Cem::<3>::new(CemOptions::default()).unwrap();
            let mut actions = [Action::<3>::default(); 60];
            let mut rewards = [0.0f32; 60];
            for _ in 0..20 {
                cem.sample(&mut rng, &mut actions);
                for (r, a) in rewards.iter_mut().zip(actions.iter()) {
                    *r = -a.flat().iter().zip(goal.iter()).map(|(x, g)| (x - g) * (x - g)).sum::<f32>();
                    assert!(a.flat().iter().all(|v| (-0.5..=0.5).contains(v)));
                }
                cem.update(&actions, &rewards).unwrap();
            }
            let err: f32 = cem
                .mean
                .flat()
                .iter()
                .zip(goal.iter())
                .map(|(x, g)| (x - g).abs())
                .fold(0.0, f32::max);
            assert!(err < 0.05, "seed {seed}: mean {:?} err {err}", cem.mean);
            assert!(cem.mean_sigma() < 0.05, "sigma {}", cem.mean_sigma());
        }
    }

    #[test]
    fn searches_the_lead_in_its_box_and_converges_on_it() {
        let searched = CemOptions {
            search_lead: true,
            ..CemOptions::default()
        };
        let goal = 0.007;
        for seed in 0..5 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut cem = Cem::<3>::new(searched).unwrap();
            let mut actions = [Action::<3>::default(); 40];
            let mut rewards = [0.0f32; 40];
            for _ in 0..20 {
                cem.sample(&mut rng, &mut actions);
                for (r, a) in rewards.iter_mut().zip(actions.iter()) {
                    assert!((0.003..=0.008).contains(&a.lead), "lead {} outside its box", a.lead);
                    let d = (a.lead - goal) / 0.005;
                    *r = -a.flat().iter().map(|x| x * x).sum::<f32>() - d * d;
                }
                cem.update(&actions, &rewards).unwrap();
            }
            assert!((cem.mean.lead - goal).abs() < 0.001, "seed {seed}: lead {}", cem.mean.lead);
        }
        // Not searched: every action is stiff and the lead's deviation stays 0.
        let mut cem = Cem::<3>::new(CemOptions::default()).unwrap();
        let mut actions = [Action::<3>::default(); 8];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        cem.sample(&mut rng, &mut actions);
        cem.update(&actions, &[1.0, 0.0, 0.5, 0.2, 0.1, 0.9, 0.3, 0.4]).unwrap();
        cem.sample(&mut rng, &mut actions);
        assert!(actions.iter().all(|a| !a.is_compliant()) && cem.sigma.lead == 0.0);
    }

    #[test]
    fn uninformative_iterations_leave_the_distribution_alone() {
        let o = CemOptions {
            hold_when_uninformative: true,
            ..CemOptions::default()
        };
        let mut cem = Cem::<3>::new(o).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut a = [Action::<3>::default(); 10];
        cem.sample(&mut rng, &mut a);
        let before = cem;
        cem.update(&a, &[0.4667; 10]).unwrap();
        assert_eq!(cem, before, "a tie everywhere must not move the distribution");
        let mut r = [0.4667; 10];
        r[3] = 0.9;
        cem.update(&a, &r).unwrap();
        assert_eq!(cem.updates, 1);
        assert!(cem.mean_sigma() < before.mean_sigma());
        // The paper's CEM shrinks sigma around arbitrary actions on a tie.
        let mut paper = Cem::<3>::new(CemOptions::default()).unwrap();
        paper.update(&a, &[0.4667; 10]).unwrap();
        assert!(paper.mean_sigma() < before.mean_sigma());
    }

    #[test]
    fn elites_and_errors() {
        let o = CemOptions::default();
        assert_eq!([10, 20, 40, 60].map(|m| o.elites(m)), [2, 4, 8, 12]);
        assert_eq!(o.elites(3), 2);
        assert!(Cem::<3>::new(CemOptions { smoothing: 0.0, ..o }).is_err());
        let mut cem = Cem::<3>::new(o).unwrap();
        let a = [Action::<3>::default(); 4];
        assert!(matches!(cem.update(&a, &[0.0; 3]), Err(CemError::Count { .. })));
        assert!(matches!(
            cem.update(&a, &[0.0, f32::NAN, 0.0, 0.0]),
            Err(CemError::NanReward { index: 1 })
        ));
        let first = Cem::<3>::new(o).unwrap();
        assert!((first.sigma.steps[0][0] - 1.0 / 12f32.sqrt()).abs() < 1e-6);
        assert_eq!(Cem::<3>::best_index(&[0.1, 0.5, 0.5, 0.2]), Some(1));
    }
}
