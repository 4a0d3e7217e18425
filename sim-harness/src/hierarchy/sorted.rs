//! A bench that sorts its objects by one learned action: each candidate object gets one trial
//! of that action and goes to the cluster whose centroid its series is nearer (the rover's own
//! sorting, no labels). It offers the learner either only the objects of one cluster, or every
//! object with its cluster reported as its group (the learner's `reward_within_groups`).

use crate::bench::{BenchError, Environment, SimBench, request};
use crate::inject::Injected;
use crate::runner::Bench;
use crate::{SimLearned, SimSeries};
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::classify::classify;
use causal_probe_core::hal::ErrorType;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;

/// Most rounds of candidates one draw sorts before it gives up.
pub const MAX_SORT_ROUNDS: usize = 16;

/// [`SimBench`] restricted to the objects `by` sorts into one cluster, or reporting each
/// object's cluster under `by` as its group.
pub struct Sorted {
    inner: SimBench,
    by: SimLearned,
    cluster: Option<usize>,
    /// Every object kept, its cluster under `by` reported in place of its class; the groups of
    /// the current draw (`None`: its sorting trial failed).
    groups: Option<Vec<Option<u8>>>,
}

impl Sorted {
    /// Objects of `inner` sorted by `by`. The cluster kept is the one that takes more of the
    /// first draw's candidates (the first cluster on a tie).
    pub fn new(inner: SimBench, by: SimLearned) -> Self {
        Self {
            inner,
            by,
            cluster: None,
            groups: None,
        }
    }

    /// Every object of `inner`, each reported with its cluster under `by` as its class: the
    /// groups of a learner whose reward is within them.
    pub fn grouped(inner: SimBench, by: SimLearned) -> Self {
        Self {
            groups: Some(Vec::new()),
            ..Self::new(inner, by)
        }
    }

    /// The cluster kept, once the first draw has chosen it.
    pub fn cluster(&self) -> Option<usize> {
        self.cluster
    }

    /// One round: `count` fresh candidates, each run once with the sorting action; returns
    /// them with the cluster each went to (`None` for a failed trial or a series that cannot be
    /// classified).
    fn round(&mut self, count: usize) -> Result<Vec<(Environment, Option<usize>)>, BenchError> {
        self.inner.draw(count)?;
        let mut series = vec![SimSeries::new(); count];
        let mut classes = vec![None; count];
        let mut outcomes = vec![TrialOutcome::default(); count];
        self.inner.run(&self.by.action, &mut series, &mut classes, &mut outcomes)?;
        let envs = self.inner.environments().to_vec();
        Ok(envs
            .into_iter()
            .zip(series.iter().zip(&outcomes))
            .map(|(e, (s, o))| {
                let cluster = (o.status == TrialStatus::Ok)
                    .then(|| classify(&self.by, s).ok().map(|c| c.cluster))
                    .flatten();
                (e, cluster)
            })
            .collect())
    }
}

impl ErrorType for Sorted {
    type Error = BenchError;
}

impl Environments for Sorted {
    /// Draws candidates in rounds of `count` until `count` of them fall in the kept cluster;
    /// grouped, one round, every candidate kept.
    ///
    /// # Errors
    /// The inner bench's errors; a request error when [`MAX_SORT_ROUNDS`] rounds keep fewer
    /// than `count`.
    fn draw(&mut self, count: usize) -> Result<(), BenchError> {
        if self.groups.is_some() {
            let round = self.round(count)?;
            self.groups = Some(round.iter().map(|(_, c)| c.and_then(|c| u8::try_from(c).ok())).collect());
            self.inner.set_environments(round.into_iter().map(|(e, _)| e).collect());
            return Ok(());
        }
        let mut kept = Vec::with_capacity(count);
        for _ in 0..MAX_SORT_ROUNDS {
            let round = self.round(count)?;
            let cluster = *self.cluster.get_or_insert_with(|| {
                let ones = round.iter().filter(|(_, c)| *c == Some(1)).count();
                let zeros = round.iter().filter(|(_, c)| *c == Some(0)).count();
                usize::from(ones > zeros)
            });
            kept.extend(round.into_iter().filter(|(_, c)| *c == Some(cluster)).map(|(e, _)| e));
            if kept.len() >= count {
                kept.truncate(count);
                self.inner.set_environments(kept);
                return Ok(());
            }
        }
        Err(request(format!(
            "sorting by the first action kept {} of the {count} objects wanted in {MAX_SORT_ROUNDS} rounds of {count}",
            kept.len()
        )))
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), BenchError> {
        self.inner.run(action, series, classes, outcomes)?;
        if let Some(groups) = &self.groups {
            for (c, g) in classes.iter_mut().zip(groups) {
                *c = *g;
            }
        }
        Ok(())
    }
}

impl Bench for Sorted {
    fn environments(&self) -> &[Environment] {
        self.inner.environments()
    }
    fn last_failure(&self) -> Option<&BenchError> {
        self.inner.last_failure()
    }
    fn injected(&self) -> Injected {
        self.inner.injected()
    }
    fn rollouts(&self) -> u64 {
        Bench::rollouts(&self.inner)
    }
}
