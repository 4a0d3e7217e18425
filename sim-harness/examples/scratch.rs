//! scratch
use causal_probe_core::hal::*;
use causal_probe_core::ik;
use causal_probe_core::trajectory::*;
use causal_probe_core::series::Series;
use causal_probe_sim::scenario::*;
use causal_probe_sim::world::*;
use causal_probe_sim::bench::*;
use std::sync::Arc;
fn main() {
    let sc = Scenario::load(&case_file(Factor::Mass)).unwrap();
    let asset = Arc::new(ArmAsset::load(&sc.urdf_path(), 0.5).unwrap());
    println!("arm {:?}", asset.arm);
    for mass in [25.0f32, 50.0] {
        let env = EnvParams { mass, friction: 0.5, gravity: 3.721 };
        let mut w = World::new(WorldSpec { asset: asset.clone(), scenario: Arc::new(sc.clone()) }, env);
        let arm = w.arm();
        let q0 = ik::solve(&arm, &causal_probe_core::Vec3::new(1.0, 0.0, 0.3), &Default::default()).unwrap();
        w.start_trial(&q0.angles).unwrap();
        println!("ee start {:?} fk {:?} q {:?}", w.effector_position().unwrap(), q0.reached, q0.angles);
        println!("cube {:?}", w.object_position().unwrap());
        let t = std::time::Instant::now();
        for i in 0..240 { w.command_angles(&q0.angles).unwrap(); w.wait_tick().unwrap(); if i % 60 == 0 { println!(" t{i} ee {:?} cube {:?} tq {:?}", w.effector_position().unwrap(), w.object_position().unwrap(), w.last_torque); } }
        println!("240 ticks {:?}", t.elapsed());
        let st = w.joint_state().unwrap();
        println!("joint {:?} cmd {:?}", st, q0.angles);
        let plan = TrialPlan::default();
        let action = Action { steps: [[0.3, 0.0, -0.25], [0.4, 0.0, 0.0], [0.0, 0.0, 0.3]] };
        let mut s = Series::<50>::new();
        let mut rng = <rand_xoshiro::Xoshiro256PlusPlus as rand_core::SeedableRng>::seed_from_u64(0);
        let t = std::time::Instant::now();
        let rep = execute(&mut w, &arm, &plan, &ExecOptions::default(), &action, &mut rng, &mut s).unwrap();
        println!("trial {:?} {:?} maxtorque {}", t.elapsed(), rep, w.max_torque_ratio);
        for (i, p) in s.samples().iter().enumerate() { if i % 5 == 4 { print!("{:?} ", p); } }
        println!();
    }
    let mut b = SimBench::new(&sc, 1).unwrap();
    b.draw(16).unwrap();
    let t = std::time::Instant::now();
    let mut series = [Series::<50>::new(); 16];
    let mut cls = [None; 16];
    b.run(&Action { steps: [[0.3, 0.0, -0.25], [0.4, 0.0, 0.0], [0.0, 0.0, 0.3]] }, &mut series, &mut cls).unwrap();
    println!("16 rollouts {:?}", t.elapsed());
    for (s, c) in series.iter().zip(cls) { println!("{c:?} {:?}", s.samples().last()); }
}
