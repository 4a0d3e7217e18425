//! Criterion benchmarks of the core's hot paths: IK per call (reachable and projected
//! targets), one control tick of trajectory execution, and one scored action (k-means with 4
//! restarts + F1 + silhouette on 16 series of 50 x 3).
use causal_probe_core::Vec3;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::hal::Environments;
use causal_probe_core::ik::{self, IkOptions};
use causal_probe_core::kmeans::{self, Clustering, KMeansOptions};
use causal_probe_core::score;
use causal_probe_core::series::Series;
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::trajectory::{self, Action, ExecOptions, KinematicRig, TrialPlan};
use criterion::{Criterion, criterion_group, criterion_main};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

fn bench_ik(c: &mut Criterion) {
    let arm = ArmModel::default();
    let o = IkOptions::default();
    let reachable = Vec3::new(1.1, 0.2, 0.4);
    let below_ground = Vec3::new(1.2, 0.1, -0.4);
    let behind = Vec3::new(-0.4, 0.3, 1.9);
    c.bench_function("ik/reachable", |b| b.iter(|| ik::solve(&arm, black_box(&reachable), &o)));
    c.bench_function("ik/projected_below_ground", |b| {
        b.iter(|| ik::solve(&arm, black_box(&below_ground), &o))
    });
    c.bench_function("ik/projected_behind_and_high", |b| {
        b.iter(|| ik::solve(&arm, black_box(&behind), &o))
    });
}

fn bench_trial(c: &mut Criterion) {
    let arm = ArmModel::default();
    let plan = TrialPlan::default();
    let action = Action {
        steps: [[0.3, 0.1, -0.2], [0.2, -0.1, 0.1], [-0.2, 0.2, -0.3]],
    };
    let mut rig = KinematicRig {
        object: [1.4, 0.0, 0.125],
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut series = Series::<50>::new();
    c.bench_function("trial/600_ticks_kinematic", |b| {
        b.iter(|| {
            trajectory::execute(
                &mut rig,
                &arm,
                &plan,
                &ExecOptions::default(),
                black_box(&action),
                &mut rng,
                &mut series,
            )
        })
    });
}

fn bench_score(c: &mut Criterion) {
    let mut batch = SyntheticBatch::<16>::new(1);
    batch.draw(16).unwrap();
    let action = Action {
        steps: [[0.4, 0.0, -0.4], [0.0, 0.3, 0.0], [0.0; 3]],
    };
    let mut series = [Series::<50>::new(); 16];
    let mut classes = [None; 16];
    batch.run(&action, &mut series, &mut classes).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut cl = Clustering::<16, 2, 50>::default();
    c.bench_function("score/kmeans4_f1_silhouette_16x50x3", |b| {
        b.iter(|| {
            kmeans::fit(black_box(&series), &KMeansOptions::default(), &mut rng, &mut cl).unwrap();
            score::score::<16, 50>(&series, cl.labels(), &classes, 0.3)
        })
    });
}

criterion_group!(benches, bench_ik, bench_trial, bench_score);
criterion_main!(benches);
