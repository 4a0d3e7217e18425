//! Unit tests of the calibrated checkpoint: an exact round trip, the pairs it refuses, and a
//! typed error for every damaged record.

use super::*;
use crate::synthetic::SyntheticBatch;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

type L = Learner<3, 50, 8, 12, 5>;
type C = CalibratedCheckpoint<3, 50, 8, 12, 5>;

fn finished() -> L {
    let options = LearnerOptions {
        iterations: 3,
        actions: 6,
        environments: 8,
        ..LearnerOptions::default()
    };
    let mut l = L::new(options).unwrap();
    l.run(&mut SyntheticBatch::<8>::new(5), &mut Xoshiro256PlusPlus::seed_from_u64(5))
        .unwrap();
    l
}

/// A curve over series of `samples` samples that move with the value.
fn curve(samples: usize) -> ResponseCurve<50> {
    let (mut ss, mut vs) = ([Series::<50>::new(); 32], [0.0f32; 32]);
    for (i, (s, v)) in ss.iter_mut().zip(vs.iter_mut()).enumerate() {
        *v = 10.0 + i as f32;
        for t in 0..samples {
            s.push([1.0 + 0.001 * *v * t as f32, 0.0, 0.125]).unwrap();
        }
    }
    ResponseCurve::fit(&ss, &vs).unwrap()
}

fn record(l: &L, c: &ResponseCurve<50>) -> [u8; C::SIZE] {
    let mut buf = [0u8; C::SIZE];
    assert_eq!(C::write(l, c, &mut buf), Ok(C::SIZE));
    buf
}

#[test]
fn a_calibrated_checkpoint_restores_the_learner_and_its_curve_exactly() {
    let (l, c) = (finished(), curve(50));
    let buf = record(&l, &c);
    let (mut back, mut curve_back) = (L::BLANK, ResponseCurve::BLANK);
    C::restore_into(&mut back, &mut curve_back, &buf).unwrap();
    assert_eq!(curve_back, c);
    let (mut a, mut b) = ([0u8; L::CHECKPOINT_SIZE], [0u8; L::CHECKPOINT_SIZE]);
    l.checkpoint(&mut a).unwrap();
    back.checkpoint(&mut b).unwrap();
    assert!(a == b, "the restored learner checkpoints to the same bytes");
    assert_eq!(C::verify(&buf), Ok(*l.options()));
    // Its learner part is a learner checkpoint as it is.
    assert!(L::restore(&buf[8..8 + L::CHECKPOINT_SIZE]).is_ok());
}

#[test]
fn a_calibration_needs_a_finished_learner_and_series_of_its_length() {
    let unfinished = L::new(LearnerOptions {
        iterations: 3,
        actions: 6,
        environments: 8,
        ..LearnerOptions::default()
    })
    .unwrap();
    let mut buf = [0u8; C::SIZE];
    assert_eq!(C::write(&unfinished, &curve(50), &mut buf), Err(CalibratedError::NotLearned));
    assert_eq!(
        C::write(&finished(), &curve(40), &mut buf),
        Err(CalibratedError::Mismatch {
            calibration: 40,
            learned: 50
        })
    );
    assert_eq!(
        C::write(&finished(), &ResponseCurve::BLANK, &mut buf),
        Err(CalibratedError::Calibration(CalibrationError::Empty))
    );
    assert_eq!(
        C::write(&finished(), &curve(50), &mut buf[..C::SIZE - 1]),
        Err(CalibratedError::Buffer {
            needed: C::SIZE,
            given: C::SIZE - 1
        })
    );
}

#[test]
fn a_damaged_calibrated_checkpoint_is_refused_and_leaves_no_curve() {
    let good = record(&finished(), &curve(50));
    let (mut l, mut c) = (L::BLANK, curve(50));
    assert!(matches!(
        C::restore_into(&mut l, &mut c, &good[..C::SIZE - 1]),
        Err(CalibratedError::Buffer { .. })
    ));
    assert_eq!(c.value(&Series::new()), Err(CalibrationError::Empty));
    for at in (0..C::SIZE).step_by(509).chain([4, C::SIZE - 1]) {
        let mut bad = good;
        bad[at] ^= 0x10;
        let mut c = curve(50);
        let e = C::restore_into(&mut l, &mut c, &bad).unwrap_err();
        let want = if at < 4 {
            "not a calibrated checkpoint (magic)"
        } else if at < 8 {
            "layout version"
        } else {
            "CRC mismatch (corrupted)"
        };
        assert_eq!(e, CalibratedError::Record { what: want }, "byte {at}");
        assert_eq!(C::verify(&bad), Err(e));
        assert_eq!(c.knots().count(), 0, "byte {at}: no curve");
    }
}

#[test]
fn a_resealed_record_is_checked_part_by_part() {
    let good = record(&finished(), &curve(50));
    // A damaged calibration under a CRC made again over the whole record.
    let mut bad = good;
    bad[8 + L::CHECKPOINT_SIZE + 20] ^= 1;
    wire::seal(&mut bad, C::SIZE - 4).unwrap();
    let (mut l, mut c) = (L::BLANK, ResponseCurve::BLANK);
    let want = CalibratedError::Calibration(CalibrationError::Stored {
        what: "CRC mismatch (corrupted)",
    });
    assert_eq!(C::restore_into(&mut l, &mut c, &bad), Err(want));
    assert_eq!(C::verify(&bad), Err(want));
    // A damaged learner checkpoint the same way.
    let mut bad = good;
    bad[8 + 40] ^= 1;
    wire::seal(&mut bad, C::SIZE - 4).unwrap();
    assert!(matches!(
        C::restore_into(&mut l, &mut c, &bad),
        Err(CalibratedError::Checkpoint(CheckpointError::Crc { .. }))
    ));
    assert_eq!(c.knots().count(), 0);
}
