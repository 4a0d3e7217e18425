//! Shared helpers of the hardware-in-the-loop-style tests: the reference scenario, worlds,
//! and a recording rig that wraps a simulated world and logs what happens at every tick.

use causal_probe_sim::scenario::{Factor, RunConfig, Scenario, assets_dir, case_file};
use causal_probe_sim::world::{EnvParams, World, WorldSpec};
use std::sync::Arc;

/// The shipped scenario of a case (change it, then [`config`]).
pub fn scenario(factor: Factor) -> Scenario {
    load(&case_file(factor))
}

/// A shipped scenario by its file name in `assets/scenarios` (`mass-three.toml`, ...).
pub fn shipped(file: &str) -> Scenario {
    load(&assets_dir().join("scenarios").join(file))
}

fn load(path: &std::path::Path) -> Scenario {
    match Scenario::load(path) {
        Ok(s) => s,
        Err(e) => panic!("shipped scenario {}: {e}", path.display()),
    }
}

/// A case's shipped scenario with the accurate physics (`--physics accurate`); the shipped
/// files have the fast one. The physical validation tests (S-1 to S-5) check both.
pub fn accurate_scenario(factor: Factor) -> Scenario {
    let mut s = scenario(factor);
    s.world.accurate_physics();
    s
}

/// Shrinks a scenario's learning to a test's size: `iterations` of `actions` each (the first
/// iteration too), on `environments` objects, scored on `heldout` held-out ones.
pub fn small(s: &mut Scenario, iterations: usize, actions: usize, environments: usize, heldout: usize) {
    let l = &mut s.learning;
    (l.iterations, l.actions, l.first_actions) = (iterations, actions, actions);
    (l.environments, l.heldout_environments) = (environments, heldout);
}

/// A scenario resolved into its run configuration.
pub fn config(s: &Scenario) -> RunConfig {
    match s.clone().resolve() {
        Ok(c) => c,
        Err(e) => panic!("scenario: {e}"),
    }
}

/// A case's shipped scenario read through the 1 mm sensor without noise: for tests that compare
/// series exactly across worlds (each environment's sensor noise is its own).
pub fn noiseless(factor: Factor) -> Scenario {
    let mut s = scenario(factor);
    s.sensor.noise_sigma = 0.0;
    s
}

/// A world spec for a scenario.
pub fn spec(s: &RunConfig) -> WorldSpec {
    let asset = match s.scenario().arm_asset() {
        Ok(a) => a,
        Err(e) => panic!("arm asset: {e}"),
    };
    WorldSpec {
        asset: Arc::new(asset),
        scenario: Arc::new(s.clone()),
    }
}

/// A world that records every tick (the replay's recorder).
pub use causal_probe_sim::replay::Recorder;

/// Runs one trial attempt with a freshly validated executor (the shape of the core's former
/// free `execute`, for tests that vary the arm, the plan or the options per trial).
///
/// # Errors
/// The trial's error; a configuration the core refuses is a panic here (a broken test).
pub fn execute<R, N>(
    rig: &mut R,
    arm: &causal_probe_core::arm::ArmModel,
    plan: &causal_probe_core::trajectory::TrialPlan,
    options: &causal_probe_core::trial::ExecOptions,
    action: &causal_probe_core::trajectory::Action<3>,
    noise: &mut N,
    out: &mut causal_probe_core::series::Series<50>,
) -> Result<causal_probe_core::trial::TrialReport, causal_probe_core::trial::TrialError<R::Error>>
where
    R: causal_probe_core::hal::TrialRig,
    N: rand_core::Rng,
{
    let exec = match causal_probe_core::trial::Executor::new::<3, 50>(*arm, *plan, *options) {
        Ok(e) => e,
        Err(e) => panic!("test configuration refused: {e}"),
    };
    exec.execute(rig, action, noise, out, &mut causal_probe_core::fault::FaultCounts::default())
}

/// The last sample of `action` run once on a fresh world of `env` (sensor noise seeded 0).
pub fn last_sample(config: &RunConfig, spec: &WorldSpec, env: EnvParams, action: &causal_probe_core::trajectory::Action<3>) -> [f32; 3] {
    use rand_core::SeedableRng;
    let (arm, exec) = (config.arm(spec.asset.arm), config.exec());
    let mut w = World::new(spec.clone(), env);
    let mut series = causal_probe_core::series::Series::<50>::new();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
    let plan = causal_probe_core::trajectory::TrialPlan::default();
    if let Err(e) = execute(&mut w, &arm, &plan, &exec, action, &mut rng, &mut series) {
        panic!("trial failed: {e:?}");
    }
    series.samples().last().copied().unwrap_or_default()
}

/// How far (m, along x) the shipped mass case's cube of `mass` kg moved under `action` on
/// `bench`, and the trial's report.
pub fn pushed(
    bench: &causal_probe_sim::bench::SimBench,
    mass: f64,
    seed: u64,
    action: &causal_probe_core::trajectory::Action<3>,
) -> (f32, causal_probe_core::trial::TrialReport) {
    let s = scenario(Factor::Mass);
    let env = causal_probe_sim::bench::Environment {
        params: EnvParams::with_factor(&s, mass),
        class: u8::from(mass > 37.5),
        factor: mass,
        seed,
        second: None,
    };
    let mut series = causal_probe_core::series::Series::<50>::new();
    let report = match bench.rollout(&env, action, 1, &mut series) {
        Ok(r) => r,
        Err(e) => panic!("rollout: {e}"),
    };
    let x = |i: usize| series.samples().get(i).map_or(0.0, |p| p[0]);
    (x(series.len().saturating_sub(1)) - x(0), report)
}
