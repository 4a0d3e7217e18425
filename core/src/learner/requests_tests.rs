//! The trial-at-a-time protocol: requests, submissions out of order, scoring in slices.

use super::*;
use crate::batch::TrialOutcome;
use crate::learner::requests::{Request, Submitted};
use crate::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
type L = Learner<3, 50, 16, 20, 20>;

// Trial-at-a-time learning (requests.rs).
/// Every option beyond the paper on, re-scoring included, and a few iterations.
pub(super) fn rich_options() -> LearnerOptions {
    let mut o = LearnerOptions {
        iterations: 6,
        actions: 8,
        first_actions: 12,
        keep_best: true,
        rescore: 2,
        ..LearnerOptions::default()
    };
    o.cem.hold_when_uninformative = true;
    o
}

/// A host that answers one request per call: draws, and single trials (the synthetic
/// batch runs an action in all environments at once, so the host runs it at trial 0 and
/// hands the results in one by one). `fail(run, environment)` fails a trial.
fn host(
    l: &mut L,
    batch: &mut SyntheticBatch<16>,
    rng: &mut Xoshiro256PlusPlus,
    fail: impl Fn(u32, usize) -> bool,
) -> Result<(), LearnerError<ErrorKind>> {
    let (mut series, mut classes, mut outcomes) = ([Series::<50>::new(); 16], [None; 16], [TrialOutcome::default(); 16]);
    let mut runs = 0;
    for _ in 0..100_000 {
        match l.next_request()? {
            Request::Draw { count } => {
                l.submit_draw(batch.draw(count), rng)?;
            }
            Request::Trial { environment, action } => {
                let n = l.options().environments;
                if environment == 0 {
                    runs += 1;
                    outcomes.fill(TrialOutcome::default());
                    batch
                        .run(&action, &mut series[..n], &mut classes[..n], &mut outcomes[..n])
                        .map_err(LearnerError::Batch)?;
                }
                let mut outcome = outcomes[environment];
                if fail(runs, environment) {
                    outcome.status = TrialStatus::Failed(ErrorKind::ActuatorFault);
                    outcome.faults.record(ErrorKind::ActuatorFault);
                    outcome.faults.failed_trials = 1;
                }
                l.submit_trial(environment, &series[environment], classes[environment], outcome, rng)?;
            }
            Request::Work => unreachable!("submit_trial scores at once"),
        }
        if l.stopped().is_some() {
            return Ok(());
        }
    }
    panic!("the host loop did not end");
}

#[test]
fn trial_at_a_time_learning_equals_step_bit_for_bit() {
    for seed in 0..3 {
        let mut a = L::new(rich_options()).unwrap();
        a.run(
            &mut SyntheticBatch::<16>::new(seed + 7),
            &mut Xoshiro256PlusPlus::seed_from_u64(seed),
        )
        .unwrap();
        let mut b = L::new(rich_options()).unwrap();
        host(
            &mut b,
            &mut SyntheticBatch::<16>::new(seed + 7),
            &mut Xoshiro256PlusPlus::seed_from_u64(seed),
            |_, _| false,
        )
        .unwrap();
        assert_eq!(a.history(), b.history(), "seed {seed}");
        assert_eq!(a.history().len(), 6);
        assert_eq!(
            (a.last_best(), a.best_ever(), a.cem(), a.faults()),
            (b.last_best(), b.best_ever(), b.cem(), b.faults())
        );
        assert!(matches!(b.next_request::<ErrorKind>(), Err(LearnerError::Finished)));
    }
}

#[test]
fn regression_a_draw_submitted_after_learning_finished_is_refused_and_changes_nothing() {
    let mut l = L::new(rich_options()).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    l.run(&mut SyntheticBatch::<16>::new(9), &mut rng).unwrap();
    let before = l.clone();
    assert!(matches!(l.submit_draw(Ok(()), &mut rng), Err(LearnerError::Finished)));
    let s = Series::<50>::new();
    assert!(matches!(
        l.submit_trial(0, &s, None, TrialOutcome::default(), &mut rng),
        Err(LearnerError::Finished)
    ));
    assert_eq!(
        (l.history(), l.cem(), l.last_best(), l.stopped(), l.faults()),
        (
            before.history(),
            before.cem(),
            before.last_best(),
            before.stopped(),
            before.faults()
        )
    );
}

#[test]
fn a_trial_other_than_the_requested_one_is_refused() {
    let (mut l, mut rng) = (L::new(rich_options()).unwrap(), Xoshiro256PlusPlus::seed_from_u64(1));
    let s = Series::<50>::new();
    assert!(
        matches!(
            l.submit_trial(0, &s, None, TrialOutcome::default(), &mut rng),
            Err(LearnerError::OutOfOrder { expected: Expected::Draw })
        ),
        "a trial before the draw"
    );
    l.submit_draw(Ok(()), &mut rng).unwrap();
    assert!(matches!(l.next_request::<ErrorKind>(), Ok(Request::Trial { environment: 0, .. })));
    assert!(matches!(
        l.submit_trial(3, &s, None, TrialOutcome::default(), &mut rng),
        Err(LearnerError::OutOfOrder {
            expected: Expected::Trial { environment: 0 }
        })
    ));
    assert!(
        matches!(
            l.submit_draw(Ok(()), &mut rng),
            Err(LearnerError::OutOfOrder {
                expected: Expected::Trial { environment: 0 }
            })
        ),
        "a draw while a trial is requested: the same kind of misuse, the same error"
    );
    assert!(matches!(
        l.submit_draw(Err(ErrorKind::InvalidConfig), &mut rng),
        Err(LearnerError::Batch(ErrorKind::InvalidConfig))
    ));
}

#[test]
fn draw_faults_are_retried_then_stop_and_the_iteration_starts_again() {
    let (mut l, mut rng) = (L::new(rich_options()).unwrap(), Xoshiro256PlusPlus::seed_from_u64(1));
    for _ in 0..2 {
        assert_eq!(l.submit_draw(Err(ErrorKind::Timeout), &mut rng), Ok(Submitted::Pending));
        assert!(matches!(l.next_request::<ErrorKind>(), Ok(Request::Draw { count: 16 })));
    }
    let Err(LearnerError::Faults(stop)) = l.submit_draw(Err(ErrorKind::Timeout), &mut rng) else {
        panic!("no stop")
    };
    assert_eq!((stop.kind, stop.consecutive, stop.counts.retries), (ErrorKind::Timeout, 3, 2));
    assert!(matches!(l.next_request::<ErrorKind>(), Ok(Request::Draw { count: 16 })));
    let mut batch = SyntheticBatch::<16>::new(3);
    host(&mut l, &mut batch, &mut rng, |_, _| false).unwrap();
    assert_eq!(l.history().len(), 6, "learning finished after the stop");
}

#[test]
fn consecutive_failed_trials_stop_and_learning_resumes_with_nothing_lost() {
    let (mut l, mut rng) = (L::new(rich_options()).unwrap(), Xoshiro256PlusPlus::seed_from_u64(4));
    let mut batch = SyntheticBatch::<16>::new(4);
    // Runs 30..=31 fail every trial: the first trial of the second action (the 17th failure in
    // a row, past the action they began in) stops learning mid-iteration.
    let e = host(&mut l, &mut batch, &mut rng, |r, _| r == 30 || r == 31).unwrap_err();
    let LearnerError::Faults(stop) = e else { panic!("{e:?}") };
    assert_eq!((stop.kind, stop.consecutive), (ErrorKind::ActuatorFault, 17));
    let done = l.history().len();
    assert!((1..6).contains(&done), "{done} iterations before the stop");
    host(&mut l, &mut batch, &mut rng, |_, _| false).unwrap();
    assert_eq!(l.history().len(), 6);
    assert!(l.faults().failed_trials >= 17);
}

/// The host of [`host`] answering with [`Learner::receive_trial`] and at most `slices` slices
/// of [`Learner::work`] per request.
fn sliced_host(l: &mut L, batch: &mut SyntheticBatch<16>, rng: &mut Xoshiro256PlusPlus, slices: u32) -> u32 {
    let (mut series, mut classes, mut outcomes) = ([Series::<50>::new(); 16], [None; 16], [TrialOutcome::default(); 16]);
    let mut works = 0;
    for _ in 0..1_000_000 {
        match l.next_request::<ErrorKind>().unwrap() {
            Request::Draw { count } => {
                l.submit_draw(batch.draw(count), rng).unwrap();
            }
            Request::Trial { environment, action } => {
                let n = l.options().environments;
                if environment == 0 {
                    outcomes.fill(TrialOutcome::default());
                    batch.run(&action, &mut series[..n], &mut classes[..n], &mut outcomes[..n]).unwrap();
                }
                let (s, c, o) = (series[environment], classes[environment], outcomes[environment]);
                l.receive_trial(environment, &s, c, o).unwrap();
            }
            Request::Work => {
                works += 1;
                let mut buf = [0u8; L::CHECKPOINT_SIZE];
                assert_eq!(l.checkpoint(&mut buf), Err(CheckpointError::WorkPending));
                let s = Series::<50>::new();
                assert!(matches!(
                    l.receive_trial(0, &s, None, TrialOutcome::default()),
                    Err(LearnerError::OutOfOrder { expected: Expected::Work })
                ));
                assert!(matches!(
                    l.submit_draw(Ok(()), rng),
                    Err(LearnerError::OutOfOrder { expected: Expected::Work })
                ));
                l.work::<ErrorKind, _>(slices, rng).unwrap();
            }
        }
        if l.stopped().is_some() {
            return works;
        }
    }
    panic!("the host loop did not end");
}

#[test]
fn scoring_in_slices_gives_the_same_bits_whatever_the_slice_count() {
    let mut a = L::new(rich_options()).unwrap();
    a.run(&mut SyntheticBatch::<16>::new(4), &mut Xoshiro256PlusPlus::seed_from_u64(4))
        .unwrap();
    let mut calls = [0; 3];
    for (k, slices) in [1, 3, super::evaluator::MAX_SLICES].into_iter().enumerate() {
        let mut b = L::new(rich_options()).unwrap();
        calls[k] = sliced_host(
            &mut b,
            &mut SyntheticBatch::<16>::new(4),
            &mut Xoshiro256PlusPlus::seed_from_u64(4),
            slices,
        );
        assert_eq!(a.history(), b.history(), "{slices} slices per call");
        assert_eq!(
            (a.last_best(), a.best_ever(), a.cem(), a.faults()),
            (b.last_best(), b.best_ever(), b.cem(), b.faults())
        );
    }
    assert!(calls[0] > calls[1] && calls[1] > calls[2], "{calls:?}");
    let mut l = L::new(rich_options()).unwrap();
    assert!(matches!(
        l.work::<ErrorKind, _>(1, &mut Xoshiro256PlusPlus::seed_from_u64(1)),
        Err(LearnerError::OutOfOrder { expected: Expected::Draw })
    ));
}
