//! Unit tests of checkpoint and restore: exact round trips at every request boundary, and
//! typed errors for every damaged buffer.

use super::*;
use crate::batch::{Environments, TrialOutcome};
use crate::hal::ErrorKind;
use crate::learner::{LearnerError, Request};
use crate::series::Series;
use crate::synthetic::SyntheticBatch;
use crate::wire::CRC;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type L = Learner<3, 50, 8, 12, 5>;
const SIZE: usize = L::CHECKPOINT_SIZE;

fn options() -> LearnerOptions {
    let mut o = LearnerOptions {
        iterations: 5,
        actions: 6,
        environments: 8,
        first_actions: 10,
        keep_best: true,
        rescore: 2,
        ..LearnerOptions::default()
    };
    o.cem.hold_when_uninformative = true;
    o
}

/// Answers one request of `l` (the synthetic batch runs a whole action at its first trial).
fn answer(
    l: &mut L,
    batch: &mut SyntheticBatch<8>,
    rng: &mut Xoshiro256PlusPlus,
    held: &mut ([Series<50>; 8], [Option<u8>; 8], [TrialOutcome; 8]),
) -> Result<(), LearnerError<ErrorKind>> {
    match l.next_request()? {
        Request::Draw { count } => l.submit_draw(batch.draw(count), rng).map(|_| ()),
        Request::Trial { environment, action } => {
            if environment == 0 {
                batch
                    .run(&action, &mut held.0, &mut held.1, &mut held.2)
                    .map_err(LearnerError::Batch)?;
            }
            let (s, c, o) = (held.0[environment], held.1[environment], held.2[environment]);
            l.submit_trial(environment, &s, c, o, rng).map(|_| ())
        }
        Request::Work => l.work(1, rng).map(|_| ()),
    }
}

#[test]
fn restoring_at_every_request_boundary_gives_the_uninterrupted_bits() {
    let mut a = L::new(options()).unwrap();
    a.run(&mut SyntheticBatch::<8>::new(11), &mut Xoshiro256PlusPlus::seed_from_u64(11))
        .unwrap();
    let mut b = L::new(options()).unwrap();
    let (mut batch, mut rng) = (SyntheticBatch::<8>::new(11), Xoshiro256PlusPlus::seed_from_u64(11));
    let mut held = ([Series::new(); 8], [None; 8], [TrialOutcome::default(); 8]);
    let (mut buf, mut again) = ([0u8; SIZE], [0u8; SIZE]);
    let mut boundaries = 0;
    while b.stopped().is_none() {
        answer(&mut b, &mut batch, &mut rng, &mut held).unwrap();
        assert_eq!(b.checkpoint(&mut buf), Ok(SIZE));
        b = L::restore(&buf).unwrap();
        b.checkpoint(&mut again).unwrap();
        assert!(buf == again, "restored state differs at boundary {boundaries}");
        boundaries += 1;
    }
    assert!(boundaries > 5 * 8 * 6, "{boundaries} boundaries");
    assert_eq!(a.history(), b.history());
    assert_eq!(
        (a.last_best(), a.best_ever(), a.cem(), a.faults()),
        (b.last_best(), b.best_ever(), b.cem(), b.faults())
    );
}

fn midway() -> [u8; SIZE] {
    let mut l = L::new(options()).unwrap();
    let (mut batch, mut rng) = (SyntheticBatch::<8>::new(3), Xoshiro256PlusPlus::seed_from_u64(3));
    let mut held = ([Series::new(); 8], [None; 8], [TrialOutcome::default(); 8]);
    for _ in 0..100 {
        answer(&mut l, &mut batch, &mut rng, &mut held).unwrap();
    }
    let mut buf = [0u8; SIZE];
    l.checkpoint(&mut buf).unwrap();
    buf
}

/// `buf` with its CRC recomputed (to reach the checks behind it).
fn resealed(mut buf: [u8; SIZE]) -> [u8; SIZE] {
    let crc = CRC.checksum(&buf[..SIZE - 4]);
    buf[SIZE - 4..].copy_from_slice(&crc.to_le_bytes());
    buf
}

#[test]
fn a_blank_learner_reset_in_place_is_a_new_one() {
    let (mut a, mut b) = ([0u8; SIZE], [0u8; SIZE]);
    L::new(options()).unwrap().checkpoint(&mut a).unwrap();
    let mut blank = L::BLANK;
    assert!(blank.stopped().is_some(), "a blank learner reports itself finished");
    blank.reset(options()).unwrap();
    blank.checkpoint(&mut b).unwrap();
    assert!(a == b, "BLANK + reset differs from new");
    let bad = LearnerOptions {
        iterations: 0,
        ..options()
    };
    assert!(blank.reset(bad).is_err());
    assert!(blank.stopped().is_some(), "a failed reset leaves the learner finished");
}

#[test]
fn corrupted_truncated_or_foreign_buffers_are_typed_errors() {
    let good = midway();
    assert!(L::restore(&good).is_ok());
    let mut small = [0u8; 100];
    assert_eq!(
        L::new(options()).unwrap().checkpoint(&mut small),
        Err(CheckpointError::BufferTooSmall { needed: SIZE, given: 100 })
    );
    assert_eq!(
        L::restore(&good[..SIZE - 1]).unwrap_err(),
        CheckpointError::BufferTooSmall {
            needed: SIZE,
            given: SIZE - 1
        }
    );
    let mut magic = good;
    magic[0] = b'X';
    assert_eq!(L::restore(&magic).unwrap_err(), CheckpointError::NotACheckpoint);
    let mut version = good;
    let found = CHECKPOINT_VERSION + 1;
    version[4] = u8::try_from(found).unwrap();
    assert_eq!(L::restore(&version).unwrap_err(), CheckpointError::Version { found });
    let other = Learner::<3, 50, 8, 12, 6>::restore(&good);
    assert!(
        matches!(other, Err(CheckpointError::BufferTooSmall { .. } | CheckpointError::Capacities)),
        "{other:?}"
    );
    // Every single flipped bit anywhere is caught, never a panic.
    for i in 0..SIZE {
        let mut bad = good;
        bad[i] ^= 0x10;
        assert!(L::restore(&bad).is_err(), "byte {i} flipped went unnoticed");
    }
}

#[test]
fn a_sealed_buffer_with_broken_invariants_is_refused() {
    let good = midway();
    // The first series of the evaluator: its length field sits after its 50 samples.
    let series0 = HEADER
        + LearnerOptions::SIZE
        + crate::cem::Cem::<3>::SIZE
        + <[crate::trajectory::Action<3>; 12]>::SIZE
        + <[f32; 12]>::SIZE
        + <[Option<Score>; 12]>::SIZE;
    let len_at = series0 + 50 * 12;
    assert_eq!(&good[len_at + 1..len_at + 8], &[0; 7], "the length field is where the layout says");
    let mut bad = good;
    bad[len_at] = 51;
    assert_eq!(
        L::restore(&resealed(bad)).unwrap_err(),
        CheckpointError::Invalid { what: "series length" }
    );
    let mut bad = good;
    bad[HEADER] = 0; // options.iterations = 0 (low byte of a small count)
    assert_eq!(
        L::restore(&resealed(bad)).unwrap_err(),
        CheckpointError::Invalid { what: "learner options" }
    );
}

#[test]
fn verify_checkpoint_refuses_exactly_what_restore_refuses() {
    let good = midway();
    assert_eq!(L::verify_checkpoint(&good), Ok(options()));
    assert_eq!(
        L::verify_checkpoint(&good[..SIZE - 1]).map(drop),
        L::restore(&good[..SIZE - 1]).map(drop)
    );
    // Resealed after each change, so that every value and invariant behind the CRC is reached.
    for i in HEADER..SIZE - 4 {
        for flip in [0x01u8, 0x80] {
            let mut bad = good;
            bad[i] ^= flip;
            let bad = resealed(bad);
            assert_eq!(
                L::verify_checkpoint(&bad).map(drop),
                L::restore(&bad).map(drop),
                "byte {i} ^ {flip:#x}: verify and restore disagree"
            );
        }
    }
}

#[test]
fn the_table_driven_crc_is_the_plain_crc_32() {
    let plain = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
    let good = midway();
    for len in [0, 1, 15, 16, 17, 1000, SIZE] {
        assert_eq!(CRC.checksum(&good[..len]), plain.checksum(&good[..len]), "{len} bytes");
    }
}
