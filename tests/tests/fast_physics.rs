//! S-14: the fast physics of the shipped scenario files (one solver iteration per tick,
//! speculative joint limits) moves the cube as the accurate physics (`--physics accurate`:
//! rapier's 4 iterations, its released limits) does. Over random actions that touch the cube
//! (25 and 50 kg, mu 0.5), the cube's final displacement under the two correlates and agrees in
//! the mean; S-1 to S-5 themselves run on both physics in their own files.
use causal_probe_core::trajectory::Action;
use causal_probe_sim::scenario::{Factor, Scenario};
use causal_probe_sim::world::EnvParams;
use causal_probe_tests::{accurate_scenario, scenario, spec};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The cube's final horizontal displacement (m) after each of `actions`, alternating masses.
fn displacements(s: &Scenario, actions: &[Action<3>]) -> Vec<f32> {
    let config = causal_probe_tests::config(s);
    let spec = spec(&config);
    let start = s.world.cube_start;
    let mut out = Vec::new();
    for (k, action) in actions.iter().enumerate() {
        let mass = if k % 2 == 0 { 25.0 } else { 50.0 };
        let env = EnvParams {
            mass,
            friction: 0.5,
            gravity: 3.721,
        };
        let end = causal_probe_tests::last_sample(&config, &spec, env, action);
        out.push(((end[0] as f64 - start[0]).hypot(end[1] as f64 - start[1])) as f32);
    }
    out
}

fn correlation(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f32>() as f64 / n, b.iter().sum::<f32>() as f64 / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64 - ma) * (*y as f64 - mb)).sum();
    let va: f64 = a.iter().map(|x| (*x as f64 - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (*y as f64 - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn fast_physics_moves_the_cube_as_the_accurate_does() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(14);
    let actions: Vec<Action<3>> = (0..192).map(|_| Action::<3>::uniform(&mut rng, -0.5, 0.5)).collect();
    let fast = displacements(&scenario(Factor::Mass), &actions);
    let reference = displacements(&accurate_scenario(Factor::Mass), &actions);
    // Trials where either physics moved the cube by more than 1 cm.
    let moved: Vec<usize> = (0..actions.len()).filter(|&k| reference[k] > 0.01 || fast[k] > 0.01).collect();
    let (r, f): (Vec<f32>, Vec<f32>) = moved.iter().map(|&k| (reference[k], fast[k])).unzip();
    let corr = correlation(&r, &f);
    let (mr, mf) = (r.iter().sum::<f32>() / r.len() as f32, f.iter().sum::<f32>() / f.len() as f32);
    let both = moved.iter().filter(|&&k| reference[k] > 0.01 && fast[k] > 0.01).count();
    println!(
        "{} of {} trials moved the cube ({both} under both); correlation {corr:.3}; mean {mr:.3} m accurate, {mf:.3} m fast",
        moved.len(),
        actions.len()
    );
    assert!(moved.len() >= 12, "too few touching trials to compare: {}", moved.len());
    assert!(corr >= 0.9, "final displacements correlate {corr:.3} (< 0.9)");
    assert!(
        (mf - mr).abs() <= 0.1 * mr,
        "mean displacement {mf:.3} m fast vs {mr:.3} m accurate (> 10% apart)"
    );
}
