//! Checks that a physics blow-up or an escaping object becomes a failed trial with its reason
//! (a failed trial the learner scores as a failed action, never retried), not a crash.
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{Evaluator, FAILED_REWARD, Learner, Scored};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::scenario;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn escaping_object_is_a_failed_trial_not_a_crash() {
    let mut s = scenario(Factor::Mass);
    s.world.escape_distance = 0.05; // any push "escapes"
    let mut bench = SimBench::new(&causal_probe_tests::config(&s), 1).unwrap();
    bench.draw(4).unwrap();
    let strike = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]);
    let mut series = [Series::<50>::new(); 4];
    let mut classes = [None; 4];
    let mut outcomes = [TrialOutcome::default(); 4];
    bench.run(&strike, &mut series, &mut classes, &mut outcomes).unwrap();
    assert!(
        outcomes.iter().all(|o| o.status == TrialStatus::Failed(ErrorKind::OutOfRange)),
        "{outcomes:?}"
    );
    assert!(outcomes.iter().all(|o| o.faults.retries == 0), "an escape is not retried");
    let err = bench.last_failure().unwrap();
    assert!(err.to_string().contains("escaped"), "{err}");
    // The learner scores it as a failed action and goes on.
    let mut eval: Box<Evaluator<50, 4>> = Box::default();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let scored = eval
        .score(&mut bench, &strike, 4, &causal_probe_tests::config(&s).learner(), &mut rng)
        .unwrap();
    assert_eq!(scored, Scored::Failed(ErrorKind::OutOfRange));
    let mut opts = causal_probe_tests::config(&s).learner();
    opts.iterations = 1;
    opts.actions = 4;
    opts.first_actions = 0;
    opts.environments = 4;
    let mut learner = Box::new(Learner::<3, 50, 4, 4, 1>::new(opts).unwrap());
    // Every action of the first iteration strikes, so every one fails.
    struct Striker(SimBench);
    impl causal_probe_core::hal::ErrorType for Striker {
        type Error = causal_probe_sim::bench::BenchError;
    }
    impl Environments for Striker {
        fn draw(&mut self, n: usize) -> Result<(), Self::Error> {
            self.0.draw(n)
        }
        fn run<const W: usize, const T: usize>(
            &mut self,
            _: &Action<W>,
            s: &mut [Series<T>],
            c: &mut [Option<u8>],
            o: &mut [TrialOutcome],
        ) -> Result<(), Self::Error> {
            let strike = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]);
            self.0.run(&strike, s, c, o)
        }
    }
    let mut striker = Striker(bench);
    learner.step(&mut striker, &mut rng).unwrap();
    let h = learner.history()[0];
    assert_eq!(h.failed, 4);
    assert_eq!(h.mean_reward, FAILED_REWARD);
}
