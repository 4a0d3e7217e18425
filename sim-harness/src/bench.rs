//! The simulated test bench: the core's batch interface on top of rapier worlds.
//!
//! [`SimBench::draw`] samples the causal factor from the scenario's bimodal distribution,
//! stratified (half the environments from each peak); [`SimBench::run`] rolls one action out
//! in every environment in parallel (rayon). Each rollout builds its own world and owns its
//! own noise generator, seeded from the environment and the rollout count, so results do not
//! depend on thread scheduling: the same seed gives the same bits.

use crate::scenario::{Factor, Scenario};
use crate::world::{ArmAsset, EnvParams, SimError, World, WorldSpec};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::hal::{self, ControlClock, Environments, ErrorKind, ObjectSensor, TrialSetup};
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
    /// True positions of each current environment's cube when nothing touches it.
    resting: Vec<Option<Vec<[f32; 3]>>>,
    /// Rollouts answered from `resting` instead of a full simulation.
    shared: Arc<AtomicU64>,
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
            resting: Vec::new(),
            shared: Arc::new(AtomicU64::new(0)),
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
        self.resting = vec![None; envs.len()];
        self.envs = envs;
    }

    /// Rollouts answered by the untouched-cube shortcut so far.
    pub fn shared_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.shared)
    }

    /// True when one environment's arm motion stands for all: the environments differ only in
    /// the cube (mass or friction), and the shortcut is on.
    fn can_share(&self) -> bool {
        let s = &self.spec.scenario;
        s.world.share_untouched && s.case.factor != Factor::Gravity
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
        let r = self.rollout_tracked(env, action, run, out).0;
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        r
    }

    /// The sensor-noise generator of one environment's rollout number `run`.
    fn noise(env: &Environment, run: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(env.seed ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// A full rollout, and whether the arm ever touched the cube (not counted: the caller counts
    /// the rollouts it uses).
    fn rollout_tracked<const W: usize, const T: usize>(
        &self,
        env: &Environment,
        action: &Action<W>,
        run: u64,
        out: &mut Series<T>,
    ) -> (Result<TrialReport, TrialError<SimError>>, bool) {
        let mut world = World::new(self.spec.clone(), env.params);
        let mut noise = Self::noise(env, run);
        let r = trajectory::execute(&mut world, &self.arm, &self.plan, &self.exec, action, &mut noise, out);
        (r, world.touched)
    }

    /// True positions of an untouched cube at every sample tick, simulated without the arm.
    fn resting_positions(&self, env: &Environment) -> Result<Vec<[f32; 3]>, TrialError<SimError>> {
        let mut world = World::without_arm(self.spec.clone(), env.params);
        world.start_trial(&[0.0; 3]).map_err(TrialError::Hal)?;
        let ticks = self.plan.total_ticks(crate::WAYPOINTS) as u32;
        let mut out = Vec::with_capacity(self.plan.samples);
        for tick in 1..=ticks {
            world.wait_tick().map_err(TrialError::Hal)?;
            if tick % self.plan.sample_every == 0 && out.len() < self.plan.samples {
                out.push(world.object_position().map_err(TrialError::Hal)?);
            }
        }
        Ok(out)
    }

    /// The series an untouched cube gives in `env`, through the sensor with this rollout's noise
    /// (the same readings `execute` would make).
    fn untouched_series<const T: usize>(
        &self,
        env: &Environment,
        resting: &[[f32; 3]],
        run: u64,
        out: &mut Series<T>,
    ) -> Result<(), TrialError<SimError>> {
        let mut noise = Self::noise(env, run);
        out.clear();
        for &p in resting {
            out.push(self.exec.sensor.measure(p, &mut noise))
                .map_err(|_| TrialError::Hal(SimError::Request("series capacity".into())))?;
        }
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        self.shared.fetch_add(1, Ordering::Relaxed);
        Ok(())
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
        let envs = (0..count).map(|i| self.draw_environment(u8::from(i >= half))).collect();
        self.set_environments(envs);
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
        for (c, env) in classes.iter_mut().zip(self.envs.iter()) {
            *c = Some(env.class);
        }
        let fail = |i: usize| move |error| BenchError { env: Some(i), error };
        // Shortcut: run the first environment in full; if its arm never touched the cube, the
        // arm moved identically in every environment (they differ only in the cube), so every
        // other cube simply rests: its series comes from a cube-only world (exact, tested).
        // The first environments run together, one per thread, so that no core idles while
        // the first one decides; when the shortcut applies, the others' full series are
        // replaced by the shortcut's (the same bits, tested), so the answer never depends on
        // the number of threads.
        let mut start = 0;
        if self.can_share() && !series.is_empty() {
            let lead = rayon::current_num_threads().clamp(1, series.len());
            let (first, rest) = series.split_at_mut(lead);
            let this = &*self;
            let led: Vec<(Result<TrialReport, TrialError<SimError>>, bool)> = first
                .par_iter_mut()
                .zip(this.envs[..lead].par_iter())
                .map(|(s, env)| this.rollout_tracked(env, action, run, s))
                .collect();
            let mut touched = false;
            for (i, (r, t)) in led.into_iter().enumerate() {
                if i == 0 {
                    r.map_err(fail(0))?;
                    touched = t;
                } else if touched {
                    r.map_err(fail(i))?;
                    self.rollouts.fetch_add(1, Ordering::Relaxed);
                }
            }
            self.rollouts.fetch_add(1, Ordering::Relaxed);
            start = lead;
            if !touched {
                for i in 1..self.envs.len() {
                    if self.resting[i].is_none() {
                        self.resting[i] = Some(self.resting_positions(&self.envs[i]).map_err(fail(i))?);
                    }
                }
                let this = &*self;
                let (_, others) = first.split_at_mut(1); // lead >= 1
                let results: Vec<Result<(), BenchError>> = others
                    .par_iter_mut()
                    .chain(rest.par_iter_mut())
                    .enumerate()
                    .map(|(k, s)| {
                        let i = k + 1;
                        let resting = this.resting[i].as_deref().unwrap_or(&[]);
                        this.untouched_series(&this.envs[i], resting, run, s).map_err(fail(i))
                    })
                    .collect();
                return results.into_iter().collect();
            }
        }
        let this = &*self;
        let results: Vec<Result<(), BenchError>> = series[start..]
            .par_iter_mut()
            .zip(this.envs[start..].par_iter())
            .enumerate()
            .map(|(k, (s, env))| this.rollout(env, action, run, s).map(|_| ()).map_err(fail(k + start)))
            .collect();
        results.into_iter().collect()
    }
}
