//! Criterion benchmarks of the core's hot paths: IK per call (reachable and projected
//! targets), one control tick of trajectory execution, and one scored action (k-means with 4
//! restarts + F1 + silhouette on 16 series of 50 x 3).
use causal_probe_core::Vec3;
use causal_probe_core::arm::ArmModel;
use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::ik::{self, IkOptions};
use causal_probe_core::kmeans::{self, Clustering, KMeansOptions};
use causal_probe_core::score;
use causal_probe_core::series::Series;
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{ExecOptions, Executor};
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
    let action = Action::stiff([[0.3, 0.1, -0.2], [0.2, -0.1, 0.1], [-0.2, 0.2, -0.3]]);
    let mut rig = KinematicRig {
        object: [1.4, 0.0, 0.125],
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut series = Series::<50>::new();
    let exec = Executor::new::<3, 50>(arm, plan, ExecOptions::default()).unwrap();
    let mut faults = FaultCounts::ZERO;
    c.bench_function("trial/600_ticks_kinematic", |b| {
        b.iter(|| exec.execute(&mut rig, black_box(&action), &mut rng, &mut series, &mut faults))
    });
}

fn bench_score(c: &mut Criterion) {
    let mut batch = SyntheticBatch::<16>::new(1);
    batch.draw(16).unwrap();
    let action = Action::stiff([[0.4, 0.0, -0.4], [0.0, 0.3, 0.0], [0.0; 3]]);
    let mut series = [Series::<50>::new(); 16];
    let mut classes = [None; 16];
    batch
        .run(&action, &mut series, &mut classes, &mut [TrialOutcome::default(); 16])
        .unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut cl = Clustering::<16, 2, 50>::default();
    c.bench_function("score/kmeans4_f1_silhouette_16x50x3", |b| {
        b.iter(|| {
            kmeans::fit(black_box(&series), &KMeansOptions::default(), &mut rng, &mut cl).unwrap();
            score::score::<16, 50>(&series, cl.labels(), &classes, 0.3)
        })
    });
}

/// The worst case the k-means work cap allows (`kmeans::MAX_LLOYD_WORK`): 256 Lloyd iterations
/// (4 restarts x 64, tolerance 0 so none stops early) on 64 series of 50 x 3.
fn bench_kmeans_cap(c: &mut Criterion) {
    let mut batch = SyntheticBatch::<64>::new(1);
    batch.draw(64).unwrap();
    let action = Action::stiff([[0.4, 0.0, -0.4], [0.0, 0.3, 0.0], [0.0; 3]]);
    let mut series = [Series::<50>::new(); 64];
    batch
        .run(&action, &mut series, &mut [None; 64], &mut [TrialOutcome::default(); 64])
        .unwrap();
    let options = KMeansOptions {
        clusters: 2,
        restarts: 4,
        max_iterations: 64,
        tolerance: 0.0,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut cl = Clustering::<64, 2, 50>::default();
    c.bench_function("kmeans/worst_case_cap_256_lloyd_64x50x3", |b| {
        b.iter(|| kmeans::fit(black_box(&series), &options, &mut rng, &mut cl).unwrap())
    });
}

criterion_group!(benches, bench_ik, bench_trial, bench_score, bench_kmeans_cap);
criterion_main!(benches);
