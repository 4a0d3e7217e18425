//! Checks that after a trial starts the end effector is within 5 mm of (1.00, 0, 0.30), that
//! it follows a commanded straight segment within 2 cm (distance from the segment, physics
//! with torque-limited servos), and that it settles within 5 mm of the segment's end.
use causal_probe_core::rng;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::{EnvParams, World};
use causal_probe_tests::{Recorder, accurate_scenario, scenario, spec};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    a.iter().zip(b.iter()).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
}

#[test]
fn starts_at_the_start_and_follows_straight_segments() {
    starts_at_the_start_and_follows_straight_segments_on(scenario(Factor::Mass));
}

/// The same check on the accurate physics (`--physics accurate`).
#[test]
fn starts_at_the_start_and_follows_straight_segments_accurate_physics() {
    starts_at_the_start_and_follows_straight_segments_on(accurate_scenario(Factor::Mass));
}

fn starts_at_the_start_and_follows_straight_segments_on(s: Scenario) {
    let spec = spec(&causal_probe_tests::config(&s));
    let config = causal_probe_tests::config(&s);
    let (arm, exec) = (config.arm(spec.asset.arm), config.exec());
    let plan = TrialPlan::default();
    // One reachable straight segment each, clear of the cube (it sits at x >= 1.275), then the hold.
    let actions = [
        Action::stiff([[0.0, 0.3, 0.2], [0.0; 3], [0.0; 3]]),
        Action::stiff([[-0.3, 0.0, 0.4], [0.0; 3], [0.0; 3]]),
        Action::stiff([[0.1, -0.45, 0.0], [0.0; 3], [0.0; 3]]),
        Action::stiff([[0.0; 3], [-0.4, 0.2, 0.3], [0.0; 3]]),
    ];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    for action in actions {
        let mut rec = Recorder::new(World::new(
            spec.clone(),
            EnvParams {
                mass: 50.0,
                friction: 0.5,
                gravity: 3.721,
            },
        ));
        let mut series = Series::<50>::new();
        let report = causal_probe_tests::execute(&mut rec, &arm, &plan, &exec, &action, &mut rng, &mut series).unwrap();
        assert_eq!(report.projected_ticks, 0, "{action:?} should stay reachable");
        let start = rec.frames()[0].effector;
        assert!(dist(start, [1.0, 0.0, 0.3]) < 0.005, "start {start:?}");
        let a = plan.target(&action, 0);
        let b = plan.target(&action, 3 * plan.segment_ticks);
        let ab = b - a;
        let mut worst = 0.0f32;
        for t in rec.frames() {
            let p = causal_probe_core::Vec3::from(t.effector);
            let along = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            worst = worst.max((a + ab * along - p).norm());
        }
        assert!(worst < 0.02, "{action:?}: farthest {worst:.4} m from the commanded segment");
        let end = rec.frames().last().unwrap().effector;
        assert!(dist(end, [b.x, b.y, b.z]) < 0.005, "{action:?}: settles at {end:?}, target {b:?}");
    }
    let _ = rng::unit(&mut rng);
}
