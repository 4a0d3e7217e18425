//! Measures how far fault-free trials come to the fault monitor's limits (docs/faults.md):
//! the largest tracking error and the longest run of ticks above candidate limits, the largest
//! joint rate and object speed, for random actions of the CEM box in every reference case.
//!
//! `cargo run --release -p causal-probe-sim --example monitor_margins -- [ACTIONS]`
use causal_probe_core::arm::JointAngles;
use causal_probe_core::batch::Environments;
use causal_probe_core::fault::{FaultCounts, MonitorLimits};
use causal_probe_core::hal::{self, ControlClock, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::trial::{ExecOptions, Executor};
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::{Factor, Scenario, case_file};
use causal_probe_sim::world::{SimError, World};
use causal_probe_sim::{SAMPLES, SimAction, SimSeries, WAYPOINTS};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

const LIMITS: [f32; 4] = [0.05, 0.1, 0.15, 0.25];

/// Records what the monitor would see.
struct Probe<R> {
    world: R,
    cmd: JointAngles,
    max_err: f32,
    run: [u32; 4],
    longest: [u32; 4],
    max_rate: f32,
    last: Option<[f32; 3]>,
    max_speed: f32,
    prev: JointAngles,
    prev_cmd: JointAngles,
    frozen: [u32; 3],
    longest_frozen: u32,
}

impl<R: hal::ErrorType<Error = SimError> + TrialSetup + JointServos + ControlClock + ObjectSensor> hal::ErrorType for Probe<R> {
    type Error = SimError;
}
impl<R: hal::ErrorType<Error = SimError> + TrialSetup + JointServos + ControlClock + ObjectSensor> TrialSetup for Probe<R> {
    fn start_trial(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.cmd = *a;
        self.prev = *a;
        self.prev_cmd = *a;
        self.world.start_trial(a)
    }
}
impl<R: hal::ErrorType<Error = SimError> + TrialSetup + JointServos + ControlClock + ObjectSensor> JointServos for Probe<R> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        let s = self.world.joint_state()?;
        let e = s
            .angles
            .iter()
            .zip(self.cmd.iter())
            .map(|(a, c)| (a - c).abs())
            .fold(0.0f32, f32::max);
        self.max_err = self.max_err.max(e);
        for (k, lim) in LIMITS.iter().enumerate() {
            self.run[k] = if e > *lim { self.run[k] + 1 } else { 0 };
            self.longest[k] = self.longest[k].max(self.run[k]);
        }
        self.max_rate = s.rates.iter().fold(self.max_rate, |m, r| m.max(r.abs()));
        for j in 0..3 {
            let still = (s.angles[j] - self.prev[j]).abs() < 2e-4
                && (self.cmd[j] - self.prev_cmd[j]).abs() > 2e-4
                && (s.angles[j] - self.cmd[j]).abs() > 0.05;
            self.frozen[j] = if still { self.frozen[j] + 1 } else { 0 };
            self.longest_frozen = self.longest_frozen.max(self.frozen[j]);
        }
        self.prev = s.angles;
        self.prev_cmd = self.cmd;
        Ok(s)
    }
    fn command_angles(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.cmd = *a;
        self.world.command_angles(a)
    }
}
impl<R: hal::ErrorType<Error = SimError> + TrialSetup + JointServos + ControlClock + ObjectSensor> ControlClock for Probe<R> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        self.world.wait_tick()
    }
}
impl<R: hal::ErrorType<Error = SimError> + TrialSetup + JointServos + ControlClock + ObjectSensor> ObjectSensor for Probe<R> {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        let p = self.world.object_position()?;
        if let Some(q) = self.last {
            let d = p.iter().zip(q.iter()).map(|(a, b)| (a - b) * (a - b)).sum::<f32>().sqrt();
            self.max_speed = self.max_speed.max(d / 0.05);
        }
        self.last = Some(p);
        Ok(p)
    }
}

fn main() {
    let actions: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let stuck = std::env::args().nth(2).is_some_and(|a| a == "stuck");
    let mut cfg = causal_probe_sim::scenario::FaultsConfig::default();
    if stuck {
        cfg.stuck_joint = 1.0;
    }
    println!(
        "| case | rollouts | failed | max tracking error (rad) | longest run > 0.05 / 0.1 / 0.15 / 0.25 rad (ticks) | max joint rate (rad/s) | max object speed (m/s) | longest frozen run (ticks) | min frozen run |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for factor in [Factor::Mass, Factor::Friction, Factor::Gravity] {
        let s = Scenario::load(&case_file(factor)).and_then(Scenario::resolve).expect("scenario");
        let mut bench = SimBench::new(&s, 3).expect("bench");
        bench.draw(16).expect("draw");
        let envs = bench.environments().to_vec();
        let loose = MonitorLimits {
            max_tracking_error: 10.0,
            stall_ticks: 1000,
            frozen_error: 10.0,
            frozen_motion: 0.0,
            frozen_ticks: 1000,
            contact_clearance: 0.0,
            joint_margin: 1.0,
            max_joint_rate: 1e3,
            workspace_min: [-1e4; 3],
            workspace_max: [1e4; 3],
            max_object_speed: 1e4,
            max_period_ratio: 100.0,
        };
        let options = ExecOptions {
            monitor: loose,
            ..*bench.executor().options()
        };
        let exec = Executor::new::<WAYPOINTS, SAMPLES>(bench.arm(), bench.plan(), options).expect("executor");
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
        let acts: Vec<SimAction> = (0..actions).map(|_| SimAction::uniform(&mut rng, -0.5, 0.5)).collect();
        let probes: Vec<(Probe<_>, bool)> = acts
            .par_iter()
            .flat_map_iter(|a| envs.iter().map(move |e| (a, e)))
            .map(|(a, e)| {
                let world = World::new(bench.spec().clone(), e.params);
                let mut p = Probe {
                    world: causal_probe_sim::inject::FaultyRig::new(world, &cfg, e.seed, exec.ticks(), 1.0 / 240.0),
                    cmd: [0.0; 3],
                    max_err: 0.0,
                    run: [0; 4],
                    longest: [0; 4],
                    max_rate: 0.0,
                    last: None,
                    max_speed: 0.0,
                    prev: [0.0; 3],
                    prev_cmd: [0.0; 3],
                    frozen: [0; 3],
                    longest_frozen: 0,
                };
                let mut noise = Xoshiro256PlusPlus::seed_from_u64(e.seed);
                let mut out = SimSeries::new();
                let ok = exec.execute(&mut p, a, &mut noise, &mut out, &mut FaultCounts::default()).is_ok();
                (p, ok)
            })
            .collect();
        let failed = probes.iter().filter(|(_, ok)| !ok).count();
        let max = |f: &dyn Fn(&Probe<_>) -> f32| probes.iter().map(|(p, _)| f(p)).fold(0.0f32, f32::max);
        let longest: Vec<String> = (0..4).map(|k| max(&|p| p.longest[k] as f32).to_string()).collect();
        let min_frozen = probes.iter().map(|(p, _)| p.longest_frozen).min().unwrap_or(0);
        println!(
            "| {} | {} | {failed} | {:.4} | {} | {:.2} | {:.2} | {} | {min_frozen} |",
            factor.name(),
            probes.len(),
            max(&|p| p.max_err),
            longest.join(" / "),
            max(&|p| p.max_rate),
            max(&|p| p.max_speed),
            max(&|p| p.longest_frozen as f32)
        );
    }
}
