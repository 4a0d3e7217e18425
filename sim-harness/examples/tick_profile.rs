//! Throwaway: where a learned action's rollout time goes, by phase.
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::Environments;
use causal_probe_core::hal::{ControlClock, ErrorType, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Scenario;
use causal_probe_sim::world::{SimError, World};
use causal_probe_sim::{SimAction, SimSeries};
use rand_core::SeedableRng;
use std::time::Instant;

struct Probe<'a> {
    w: &'a mut World,
    t: [f64; 4],
    n: [u64; 4],
    first_touch: Option<u32>,
}
impl ErrorType for Probe<'_> {
    type Error = SimError;
}
impl TrialSetup for Probe<'_> {
    fn start_trial(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.w.start_trial(a)
    }
}
impl JointServos for Probe<'_> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        self.w.joint_state()
    }
    fn command_angles(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.w.command_angles(a)
    }
}
impl ObjectSensor for Probe<'_> {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        self.w.object_position()
    }
}
impl ControlClock for Probe<'_> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        let t0 = Instant::now();
        let r = self.w.wait_tick();
        let dt = t0.elapsed().as_secs_f64();
        let tick = self.w.tick();
        let v = self.w.cube_velocity()?;
        let moving = v.iter().map(|x| x * x).sum::<f32>() > 1e-12;
        if self.w.touched && self.first_touch.is_none() {
            self.first_touch = Some(tick);
        }
        let k = if !self.w.touched {
            0
        } else if tick <= 360 {
            1
        } else if moving {
            2
        } else {
            3
        };
        self.t[k] += dt;
        self.n[k] += 1;
        r
    }
}

fn main() {
    let files: Vec<String> = std::env::args().skip(1).collect();
    let mut actions = Vec::new();
    for f in &files {
        let d: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
        for r in d["runs"].as_array().unwrap() {
            let a = &r["final_best"]["action"];
            let mut act = SimAction::default();
            let flat: Vec<f32> = a
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|v| v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32))
                .collect();
            act.flat_mut().copy_from_slice(&flat);
            actions.push(act);
        }
    }
    let s = Scenario::load(std::path::Path::new("assets/scenarios/mass.toml")).unwrap();
    let mut bench = SimBench::new(&s, 3).unwrap();
    bench.draw(16).unwrap();
    let envs = bench.environments().to_vec();
    let (arm, plan, exec) = (bench.arm(), bench.plan(), bench.exec());
    let mut t = [0.0; 4];
    let mut n = [0u64; 4];
    let mut touches = Vec::new();
    let started = Instant::now();
    for act in &actions {
        for env in &envs {
            let mut w = World::new(bench.spec().clone(), env.params);
            let mut p = Probe {
                w: &mut w,
                t: [0.0; 4],
                n: [0; 4],
                first_touch: None,
            };
            let mut noise = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
            let mut out = SimSeries::new();
            let _ = causal_probe_core::trajectory::execute(&mut p, &arm, &plan, &exec, act, &mut noise, &mut out);
            for k in 0..4 {
                t[k] += p.t[k];
                n[k] += p.n[k];
            }
            touches.push(p.first_touch.unwrap_or(601));
        }
    }
    let total = started.elapsed().as_secs_f64();
    let names = ["before first touch", "touched, tick<=360", "hold, cube moving", "hold, cube still"];
    for k in 0..4 {
        println!(
            "{:24} {:6.1}% of time, {:6.1}% of ticks, {:.1} us/tick",
            names[k],
            100.0 * t[k] / total,
            100.0 * n[k] as f64 / n.iter().sum::<u64>() as f64,
            1e6 * t[k] / n[k].max(1) as f64
        );
    }
    touches.sort();
    println!(
        "first touch tick: median {} p10 {} p90 {}; rollouts {}",
        touches[touches.len() / 2],
        touches[touches.len() / 10],
        touches[touches.len() * 9 / 10],
        touches.len()
    );
}
