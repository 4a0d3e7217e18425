//! The simulated test bench: the core's batch interface on top of rapier worlds.
//!
//! [`SimBench::draw`] samples the causal factor from the scenario's bimodal distribution,
//! stratified (half the environments from each peak); [`SimBench::run`] rolls one action out
//! in every environment in parallel (rayon). Each rollout builds its own world and owns its
//! own noise generator, seeded from the environment and the rollout count, so results do not
//! depend on thread scheduling: the same seed gives the same bits.

use crate::scenario::Scenario;
use crate::world::{ArmAsset, EnvParams, SimError, World, WorldSpec};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::hal::{self, Environments, ErrorKind};
use causal_probe_core::rng;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{self, Action, ExecOptions, TrialError, TrialPlan, TrialReport};
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// One environment: its parameters, its true class and its factor value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    /// Physical parameters.
    pub params: EnvParams,
    /// Peak it was drawn from (0 or 1).
    pub class: u8,
    /// The drawn factor value.
    pub factor: f64,
    /// Seed of its sensor noise.
    pub seed: u64,
}

/// A failed rollout: which environment, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchError {
    /// Environment index (`None` for errors outside a rollout).
    pub env: Option<usize>,
    /// The core's trial error, with the bench's error inside.
    pub error: TrialError<SimError>,
}

impl fmt::Display for BenchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.env, &self.error) {
            (Some(i), TrialError::Hal(e)) => write!(f, "environment {i}: {e}"),
            (Some(i), e) => write!(f, "environment {i}: {e}"),
            (None, TrialError::Hal(e)) => write!(f, "{e}"),
            (None, e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for BenchError {}

impl hal::Error for BenchError {
    fn kind(&self) -> ErrorKind {
        hal::Error::kind(&self.error)
    }
}

fn request(msg: String) -> BenchError {
    BenchError {
        env: None,
        error: TrialError::Hal(SimError::Request(msg)),
    }
}

/// The simulated bench.
pub struct SimBench {
    spec: WorldSpec,
    arm: ArmModel,
    plan: TrialPlan,
    exec: ExecOptions,
    rng: Xoshiro256PlusPlus,
    envs: Vec<Environment>,
    runs: u64,
    rollouts: Arc<AtomicU64>,
}

impl SimBench {
    /// A bench for `scenario`, drawing environments from `seed`.
    ///
    /// # Errors
    /// [`SimError::Asset`] when the arm asset cannot be loaded.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        let asset = Arc::new(ArmAsset::load(&scenario.urdf_path(), scenario.world.arm_friction as f32)?);
        Ok(Self::with_asset(scenario, asset, seed))
    }

    /// A bench sharing an already loaded asset.
    pub fn with_asset(scenario: &Scenario, asset: Arc<ArmAsset>, seed: u64) -> Self {
        let arm = scenario.with_speed(asset.arm);
        Self {
            spec: WorldSpec {
                asset,
                scenario: Arc::new(scenario.clone()),
            },
            arm,
            plan: scenario.plan(),
            exec: scenario.exec_options(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5EED_BE4C_0000_0000),
            envs: Vec::new(),
            runs: 0,
            rollouts: Arc::new(AtomicU64::new(0)),
        }
    }

    /// The arm model the core uses (from the URDF, with the scenario's speed limit).
    pub fn arm(&self) -> ArmModel {
        self.arm
    }

    /// The trial plan.
    pub fn plan(&self) -> TrialPlan {
        self.plan
    }

    /// Execution options.
    pub fn exec(&self) -> ExecOptions {
        self.exec
    }

    /// The world spec (asset and scenario).
    pub fn spec(&self) -> &WorldSpec {
        &self.spec
    }

    /// The current environments.
    pub fn environments(&self) -> &[Environment] {
        &self.envs
    }

    /// Sets the environments directly (for tests and `classify`).
    pub fn set_environments(&mut self, envs: Vec<Environment>) {
        self.envs = envs;
    }

    /// Rollouts run so far (shared counter, for progress and throughput).
    pub fn rollout_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.rollouts)
    }

    /// Draws one factor value from peak `class`, clipped to the physical minimum.
    pub fn draw_factor(&mut self, class: u8) -> f64 {
        let c = &self.spec.scenario.case;
        let peak = c.peaks[usize::from(class != 0)];
        let z = f64::from(rng::standard_normal(&mut self.rng));
        (peak + c.sigma * z).max(c.minimum)
    }

    /// An environment of the given class with a freshly drawn factor.
    pub fn draw_environment(&mut self, class: u8) -> Environment {
        let factor = self.draw_factor(class);
        Environment {
            params: EnvParams::with_factor(&self.spec.scenario, factor),
            class,
            factor,
            seed: self.rng.next_u64(),
        }
    }

    /// Runs one trial of `action` in environment `env`, returning the series and the report.
    ///
    /// # Errors
    /// The core's [`TrialError`] around the world's [`SimError`].
    pub fn rollout<const W: usize, const T: usize>(
        &self,
        env: &Environment,
        action: &Action<W>,
        run: u64,
        out: &mut Series<T>,
    ) -> Result<TrialReport, TrialError<SimError>> {
        let mut world = World::new(self.spec.clone(), env.params);
        let mut noise = Xoshiro256PlusPlus::seed_from_u64(env.seed ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let r = trajectory::execute(&mut world, &self.arm, &self.plan, &self.exec, action, &mut noise, out);
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        r
    }
}

impl hal::ErrorType for SimBench {
    type Error = BenchError;
}

impl Environments for SimBench {
    fn draw(&mut self, count: usize) -> Result<(), BenchError> {
        if count < 2 {
            return Err(request(format!("{count} environments: at least 2 are needed")));
        }
        let half = count / 2;
        self.envs = (0..count).map(|i| self.draw_environment(u8::from(i >= half))).collect();
        Ok(())
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
    ) -> Result<(), BenchError> {
        if series.len() != self.envs.len() || classes.len() != self.envs.len() {
            return Err(request(format!("{} series for {} environments", series.len(), self.envs.len())));
        }
        self.runs += 1;
        let run = self.runs;
        let this = &*self;
        let results: Vec<Result<(), BenchError>> = series
            .par_iter_mut()
            .zip(classes.par_iter_mut())
            .zip(this.envs.par_iter())
            .enumerate()
            .map(|(i, ((s, c), env))| {
                *c = Some(env.class);
                this.rollout(env, action, run, s)
                    .map(|_| ())
                    .map_err(|error| BenchError { env: Some(i), error })
            })
            .collect();
        results.into_iter().collect()
    }
}
