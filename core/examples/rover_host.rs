//! A rover host's loop around the core (docs/integration.md): one request per activation of
//! the host's scheduler (an action's scoring in bounded slices, one per activation), a
//! checkpoint after each, and a "reboot" halfway that restores it.
//! The synthetic batch stands in for the arm, the objects and the sensors.
//!
//! `cargo run -p causal-probe-core --example rover_host --features testing`
use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{CheckpointError, Learner, LearnerError, LearnerOptions, Request};
use causal_probe_core::series::Series;
use causal_probe_core::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type RoverLearner = Learner<3, 50, 16, 60, 20>;

/// The host's side: selects objects, runs a trial (here the synthetic batch, a whole action at
/// its first trial) and hands back one trial's series, class and outcome.
struct Host {
    batch: SyntheticBatch<16>,
    held: ([Series<50>; 16], [Option<u8>; 16], [TrialOutcome; 16]),
}

impl Host {
    fn select_objects(&mut self, count: usize) -> Result<(), ErrorKind> {
        self.batch.draw(count)
    }

    fn run_trial(
        &mut self,
        environment: usize,
        action: &causal_probe_core::trajectory::Action<3>,
    ) -> (Series<50>, Option<u8>, TrialOutcome) {
        if environment == 0 {
            let (s, c, o) = &mut self.held;
            o.fill(TrialOutcome::default());
            let _ = self.batch.run(action, s, c, o);
        }
        (self.held.0[environment], self.held.1[environment], self.held.2[environment])
    }
}

fn main() -> Result<(), LearnerError<ErrorKind>> {
    let mut host = Host {
        batch: SyntheticBatch::new(1),
        held: ([Series::new(); 16], [None; 16], [TrialOutcome::default(); 16]),
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut learner = Box::new(RoverLearner::new(LearnerOptions::default()).map_err(LearnerError::widen)?);
    let mut store = vec![0u8; RoverLearner::CHECKPOINT_SIZE]; // non-volatile storage on a rover
    let mut activations = 0u32;
    // --- excerpt: the host loop (README.md, "Using the core on a rover") ---
    while learner.stopped().is_none() {
        match learner.next_request()? {
            Request::Draw { count } => {
                learner.submit_draw(host.select_objects(count), &mut rng)?;
            }
            Request::Trial { environment, action } => {
                let (series, class, outcome) = host.run_trial(environment, &action);
                learner.receive_trial(environment, &series, class, outcome)?;
            }
            Request::Work => {
                learner.work(1, &mut rng)?; // one bounded slice of the action's scoring
            }
        }
        match learner.checkpoint(&mut store) {
            Ok(_) | Err(CheckpointError::WorkPending) => {} // no checkpoint mid-scoring
            Err(_) => return Err(LearnerError::Finished),
        }
        // --- end of excerpt ---
        activations += 1;
        if activations == 3000 {
            // A power cycle: the learner comes back from the stored bytes alone.
            *learner = RoverLearner::restore(&store).map_err(|_| LearnerError::Finished)?;
        }
    }
    let best = learner.last_best().map_or(f32::NAN, |b| b.score.reward);
    // The same learning without the host loop and without the reboot: `run` on a fresh batch.
    let mut plain = Box::new(RoverLearner::new(LearnerOptions::default()).map_err(LearnerError::widen)?);
    plain.run(&mut SyntheticBatch::<16>::new(1), &mut Xoshiro256PlusPlus::seed_from_u64(1))?;
    let same = plain.history() == learner.history() && plain.last_best() == learner.last_best();
    println!(
        "{activations} activations (one request each, a restore after 3000): final best reward {best:.4}; \
         identical to an uninterrupted run: {same}"
    );
    if same { Ok(()) } else { Err(LearnerError::Finished) }
}
