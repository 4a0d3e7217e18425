//! The simulated test bench: the core's batch interface on top of rapier worlds.
//!
//! [`SimBench::draw`] samples the causal factor from the scenario's bimodal distribution,
//! stratified (half the environments from each peak); [`SimBench::run`] rolls one action out
//! in every environment in parallel (rayon). Each rollout builds its own world and owns its
//! own noise generator, seeded from the environment and the rollout count, so results do not
//! depend on thread scheduling: the same seed gives the same bits.

mod branch;
mod kinds;
mod shortcuts;

pub use kinds::{SecondDraw, class_of};

use crate::inject::{FaultyRig, Injected};
use crate::scenario::FaultsConfig;
use crate::scenario::RunConfig;
use crate::world::{ArmAsset, EnvParams, SimError, World, WorldSpec};
use crate::{SAMPLES, WAYPOINTS};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{self, ErrorKind};
use causal_probe_core::rng;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{Executor, TrialError, TrialReport};
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::fmt;
use std::sync::Arc;
use std::sync::Mutex;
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
    /// The second factor's draw, in a two-factor case.
    pub second: Option<SecondDraw>,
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

/// A bad request to a bench (learning stops).
pub(crate) fn request(msg: String) -> BenchError {
    BenchError {
        env: None,
        error: TrialError::Hal(SimError::Request(msg)),
    }
}

/// One rollout's result, whether the arm touched the cube, and the faults counted.
type Rolled = (Result<TrialReport, TrialError<SimError>>, bool, FaultCounts);

/// The simulated bench.
pub struct SimBench {
    spec: WorldSpec,
    exec: Executor,
    faults: FaultsConfig,
    rng: Xoshiro256PlusPlus,
    envs: Vec<Environment>,
    runs: u64,
    rollouts: Arc<AtomicU64>,
    /// True positions of each current environment's cube when nothing touches it.
    resting: Vec<Option<Vec<[f32; 3]>>>,
    /// Rollouts answered from `resting` instead of a full simulation.
    shared: Arc<AtomicU64>,
    /// Rollouts branched from the first environment's at its first touch ([`branch`]).
    branched: Arc<AtomicU64>,
    /// The latest failed trial, with its reason (for reports).
    last_failure: Option<BenchError>,
    /// Faults injected so far (the ground truth of injection; zero when it is off).
    injected: Arc<Mutex<Injected>>,
    /// In a two-factor case, the factor whose classes batches report (the labelled oracle);
    /// `None`: no classes, the label-free reward.
    labels: Option<usize>,
}

impl SimBench {
    /// A bench for `scenario`, drawing environments from `seed`.
    ///
    /// # Errors
    /// [`SimError::Asset`] when the arm asset cannot be loaded, [`SimError::Request`] for a
    /// trial configuration the core refuses.
    pub fn new(scenario: &RunConfig, seed: u64) -> Result<Self, SimError> {
        let asset = Arc::new(scenario.scenario().arm_asset()?);
        Self::with_asset(scenario, asset, seed)
    }

    /// A bench sharing an already loaded asset.
    ///
    /// # Errors
    /// [`SimError::Request`] for a trial configuration the core refuses (arm, plan, sensor,
    /// monitor limits, fault policy, an unreachable start).
    pub fn with_asset(scenario: &RunConfig, asset: Arc<ArmAsset>, seed: u64) -> Result<Self, SimError> {
        let arm = scenario.arm(asset.arm);
        let exec = Executor::new::<WAYPOINTS, SAMPLES>(arm, scenario.plan(), scenario.exec())
            .map_err(|e| SimError::Request(format!("trial configuration refused by the core: {e}")))?;
        Ok(Self {
            spec: WorldSpec {
                asset,
                scenario: Arc::new(scenario.clone()),
            },
            exec,
            faults: scenario.scenario().faults.clone(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5EED_BE4C_0000_0000),
            envs: Vec::new(),
            runs: 0,
            rollouts: Arc::new(AtomicU64::new(0)),
            resting: Vec::new(),
            shared: Arc::new(AtomicU64::new(0)),
            branched: Arc::new(AtomicU64::new(0)),
            last_failure: None,
            injected: Arc::new(Mutex::new(Injected::default())),
            labels: None,
        })
    }

    /// Batches run so far: the rollout number (`run`) of the latest batch, whose sensor noise
    /// [`SimBench::noise`] draws from.
    pub fn batches(&self) -> u64 {
        self.runs
    }

    /// The arm model the core uses (from the URDF, with the scenario's speed limit).
    pub fn arm(&self) -> ArmModel {
        *self.exec.arm()
    }

    /// The trial plan.
    pub fn plan(&self) -> TrialPlan {
        *self.exec.plan()
    }

    /// The validated trial configuration.
    pub fn executor(&self) -> &Executor {
        &self.exec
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

    /// Faults injected so far (all zero when injection is off).
    pub fn injected(&self) -> Injected {
        self.injected.lock().map(|i| *i).unwrap_or_default()
    }

    /// The latest failed trial and its reason, if any.
    pub fn last_failure(&self) -> Option<&BenchError> {
        self.last_failure.as_ref()
    }

    /// Rollouts answered by the untouched-cube shortcut so far.
    pub fn shared_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.shared)
    }

    /// Rollouts branched from another environment's at the arm's first touch so far.
    pub fn branched_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.branched)
    }

    /// Rollouts run so far (shared counter, for progress and throughput).
    pub fn rollout_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.rollouts)
    }

    /// Draws one factor value from peak `class`, clipped to the physical minimum.
    pub fn draw_factor(&mut self, class: u8) -> f64 {
        let z = f64::from(rng::standard_normal(&mut self.rng));
        self.spec.scenario.scenario().case.value(class, z)
    }

    /// An environment of the given class with a freshly drawn factor.
    pub fn draw_environment(&mut self, class: u8) -> Environment {
        let factor = self.draw_factor(class);
        Environment {
            params: EnvParams::with_factor(self.spec.scenario.scenario(), factor),
            class,
            factor,
            seed: self.rng.next_u64(),
            second: None,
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

    /// The sensor-noise generator of one environment's rollout number `run` (the flight side
    /// of a HIL link seeds its trials the same way, from the plant's truth).
    pub fn noise(env: &Environment, run: u64) -> Xoshiro256PlusPlus {
        causal_probe_link::trial_noise(env.seed, run)
    }

    /// A full rollout (retried after faults, with injected faults when configured), whether
    /// the arm ever touched the cube, and the faults counted (not counted as a rollout: the
    /// caller counts the rollouts it uses).
    fn rollout_tracked<const W: usize, const T: usize>(
        &self,
        env: &Environment,
        action: &Action<W>,
        run: u64,
        out: &mut Series<T>,
    ) -> Rolled {
        self.rollout_recorded(env, action, run, out, None)
    }

    /// [`Self::rollout_tracked`], recording into `lead` what [`branch::Branch`]es replay
    /// (without fault injection only).
    fn rollout_recorded<const W: usize, const T: usize>(
        &self,
        env: &Environment,
        action: &Action<W>,
        run: u64,
        out: &mut Series<T>,
        lead: Option<&mut branch::Lead>,
    ) -> Rolled {
        let world = World::new(self.spec.clone(), env.params);
        let noise = Self::noise(env, run);
        let mut faults = FaultCounts::ZERO;
        if !self.faults.enabled() {
            if let Some(lead) = lead {
                let mut rec = branch::Recorder::new(world, lead);
                let r = self.exec.run_trial(&mut rec, action, &noise, out, &mut faults);
                return (r, rec.world.touched, faults);
            }
            let mut world = world;
            let r = self.exec.run_trial(&mut world, action, &noise, out, &mut faults);
            return (r, world.touched, faults);
        }
        let (ticks, dt) = (self.exec.ticks(), self.plan().dt);
        let mut rig = FaultyRig::new(world, &self.faults, env.seed ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15), ticks, dt);
        let r = self.exec.run_trial(&mut rig, action, &noise, out, &mut faults);
        if let Ok(mut total) = self.injected.lock() {
            total.add(&rig.injected);
        }
        (r, rig.inner.touched, faults)
    }
}

impl hal::ErrorType for SimBench {
    type Error = BenchError;
}

/// The batch's slices have one entry per environment.
pub(crate) fn check_batch(n: usize, series: usize, classes: usize, outcomes: usize) -> Result<(), BenchError> {
    if series != n || classes != n || outcomes != n {
        return Err(request(format!("{series} series for {n} environments")));
    }
    Ok(())
}

/// A trial's status from its result: a configuration error ends the batch (`Err`); any other
/// failure is the trial's, kept as the bench's last failure.
pub(crate) fn trial_status(
    env: usize,
    result: Result<(), TrialError<SimError>>,
    last_failure: &mut Option<BenchError>,
) -> Result<TrialStatus, BenchError> {
    match result {
        Ok(()) => Ok(TrialStatus::Ok),
        Err(e) if hal::Error::kind(&e).is_config() => Err(BenchError { env: Some(env), error: e }),
        Err(e) => {
            let kind = hal::Error::kind(&e);
            *last_failure = Some(BenchError { env: Some(env), error: e });
            Ok(TrialStatus::Failed(kind))
        }
    }
}

/// A draw has at least two environments (one per class).
pub(crate) fn check_draw(count: usize) -> Result<(), BenchError> {
    if count < 2 {
        return Err(request(format!("{count} environments: at least 2 are needed")));
    }
    Ok(())
}

impl Environments for SimBench {
    fn draw(&mut self, count: usize) -> Result<(), BenchError> {
        check_draw(count)?;
        let envs = if self.two_factors() {
            // Stratified over the four kinds: a quarter of the environments each.
            (0..count).map(|i| self.draw_kind(kinds::kind_of(i, count))).collect()
        } else {
            let k = self.spec.scenario.scenario().case.kinds();
            (0..count).map(|i| self.draw_environment(kinds::class_of(i, count, k))).collect()
        };
        self.set_environments(envs);
        Ok(())
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), BenchError> {
        check_batch(self.envs.len(), series.len(), classes.len(), outcomes.len())?;
        self.runs += 1;
        let run = self.runs;
        for (c, env) in classes.iter_mut().zip(self.envs.iter()) {
            *c = self.reported_class(env);
        }
        let results = self.run_all(action, series, run);
        for (i, ((r, _, faults), o)) in results.into_iter().zip(outcomes.iter_mut()).enumerate() {
            o.faults = faults;
            o.status = trial_status(i, r.map(|_| ()), &mut self.last_failure)?;
        }
        Ok(())
    }
}
