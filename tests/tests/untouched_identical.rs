//! Checks that an action that never touches the cube gives 16 identical series through the
//! 1 mm sensor without noise, in every test case (the settling of the first ticks never
//! reaches the sensor; with the default sensor's noise each environment reads its own noise).
use causal_probe_core::batch::Environments;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::noiseless;

#[test]
fn untouched_cubes_read_the_same_in_all_environments() {
    // Moves up, sideways and back: never near the cube (x >= 1.275, z <= 0.25).
    let action = Action::stiff([[-0.2, 0.0, 0.3], [0.0, 0.4, 0.0], [0.0, -0.4, -0.2]]);
    for factor in [Factor::Mass, Factor::Friction, Factor::Gravity] {
        let s = noiseless(factor);
        let mut bench = SimBench::new(&causal_probe_tests::config(&s), 3).unwrap();
        bench.draw(16).unwrap();
        let mut series = [Series::<50>::new(); 16];
        let mut classes = [None; 16];
        let mut outcomes = vec![causal_probe_core::batch::TrialOutcome::default(); classes.len()];
        bench.run(&action, &mut series, &mut classes, &mut outcomes).unwrap();
        assert_eq!(classes.iter().filter(|c| **c == Some(1)).count(), 8);
        for (i, x) in series.iter().enumerate() {
            assert_eq!(x.len(), 50);
            assert_eq!(x, &series[0], "{}: environment {i} differs from environment 0", factor.name());
        }
        assert_eq!(series[0].samples()[49], [1.4, 0.0, 0.125], "{}: the cube moved", factor.name());
    }
}
