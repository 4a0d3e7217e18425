//! A learner and its calibration in one checkpoint through the C API: the round trip, the
//! pairs it refuses, and a damaged record that leaves the live handles as they were.
use super::calibration::fixture_curve;
use super::*;
use causal_probe_core::calibrate::ResponseCurve;
use causal_probe_core::series::Series;

type CalMem = Mem<CP_CALIBRATION_SIZE>;

/// `curve` loaded into `m` through the C API.
fn loaded(m: &mut CalMem, curve: &ResponseCurve<CP_SAMPLES>) -> *mut CpCalibration {
    let mut stored = std::vec![0u8; CP_CALIBRATION_STORED_SIZE];
    assert_eq!(curve.store(&mut stored), Ok(CP_CALIBRATION_STORED_SIZE));
    let p: *mut c_void = m.0.as_mut_ptr().cast();
    // SAFETY: `p` is writable for CP_CALIBRATION_SIZE bytes, `stored` readable.
    assert_eq!(
        unsafe { cp_calibration_load(p, CP_CALIBRATION_SIZE, stored.as_ptr(), stored.len()) },
        CpStatus::CpOk
    );
    p.cast()
}

/// `l`'s calibrated checkpoint with `c`, or the status that refused it.
fn calibrated(l: *const CpLearner, c: *const CpCalibration) -> Result<Vec<u8>, CpStatus> {
    let mut buf = std::vec![0u8; CP_CALIBRATED_CHECKPOINT_SIZE];
    let mut written = 0;
    // SAFETY: `buf` is writable for its length, `written` writable; the handles are checked.
    match unsafe { cp_learner_checkpoint_calibrated(l, c, buf.as_mut_ptr(), buf.len(), &mut written) } {
        CpStatus::CpOk => {
            assert_eq!(written, CP_CALIBRATED_CHECKPOINT_SIZE);
            Ok(buf)
        }
        s => Err(s),
    }
}

/// Restores `buf` into the two memories.
fn restore(lm: &mut LearnerMem, cm: &mut CalMem, buf: &[u8]) -> CpStatus {
    let (p, q): (*mut c_void, *mut c_void) = (lm.0.as_mut_ptr().cast(), cm.0.as_mut_ptr().cast());
    // SAFETY: both memories are writable for their sizes, `buf` readable.
    unsafe {
        cp_learner_restore_calibrated(
            p,
            CP_LEARNER_SIZE,
            q,
            CP_CALIBRATION_SIZE,
            buf.as_ptr(),
            buf.len(),
            core::ptr::null(),
        )
    }
}

/// The calibration's value of a series of `v` (see `calibration::series_at`), through the C API.
fn value(c: *const CpCalibration, v: f32) -> Result<f32, CpStatus> {
    let flat: Vec<f32> = super::calibration::series_at(v).samples().iter().flatten().copied().collect();
    let mut out = f32::NAN;
    // SAFETY: `flat` is readable for 50 samples, `out` writable.
    match unsafe { cp_calibration_value(c, flat.as_ptr(), CP_SAMPLES as u32, &mut out) } {
        CpStatus::CpOk => Ok(out),
        s => Err(s),
    }
}

#[test]
fn a_learner_and_its_calibration_come_back_together_from_one_checkpoint() {
    let (mut lm, mut tm, mut cm) = (mem::<CP_LEARNER_SIZE>(0), mem::<CP_TRIAL_SIZE>(0), mem::<CP_CALIBRATION_SIZE>(0));
    let l = learner(&mut lm, &small_options());
    let c = loaded(&mut cm, &fixture_curve());
    assert_eq!(calibrated(l, c), Err(CpStatus::CpOutOfOrder), "not finished yet");
    learn(l, &mut tm, usize::MAX);
    let buf = calibrated(l, c).unwrap();
    let (mut lm2, mut cm2) = (mem::<CP_LEARNER_SIZE>(0xA5), mem::<CP_CALIBRATION_SIZE>(0xA5));
    assert_eq!(restore(&mut lm2, &mut cm2, &buf), CpStatus::CpOk);
    let (l2, c2): (*const CpLearner, *const CpCalibration) = (lm2.0.as_ptr().cast(), cm2.0.as_ptr().cast());
    assert_eq!(checkpoint(l2), checkpoint(l), "the same learner");
    assert_eq!(value(c2, 31.0), value(c, 31.0), "the same calibration");
    assert_eq!(CP_CALIBRATED_CHECKPOINT_SIZE, cp_calibrated_checkpoint_size());
    // A curve over series of another length than the learned action's is refused.
    let mut short = Series::<CP_SAMPLES>::new();
    short.push([0.3, 0.0, 0.025]).unwrap();
    let other = ResponseCurve::from_knots([(&short, 1.0)].into_iter()).unwrap();
    let mut cm3 = mem::<CP_CALIBRATION_SIZE>(0);
    assert_eq!(calibrated(l, loaded(&mut cm3, &other)), Err(CpStatus::CpBadCalibration));
    // Damaged records: the live learner and calibration in the memories stay as they were.
    for (at, want) in [
        (0, CpStatus::CpBadCheckpoint),
        (9000, CpStatus::CpBadCheckpoint),
        (CP_CALIBRATED_CHECKPOINT_SIZE - 1, CpStatus::CpBadCheckpoint),
    ] {
        let mut bad = buf.clone();
        bad[at] ^= 4;
        assert_eq!(restore(&mut lm2, &mut cm2, &bad), want, "byte {at}");
        assert_eq!(checkpoint(l2), checkpoint(l), "byte {at}: the learner untouched");
        assert_eq!(value(c2, 31.0), value(c, 31.0), "byte {at}: the calibration untouched");
    }
    assert_eq!(restore(&mut lm2, &mut cm2, &buf[..buf.len() - 1]), CpStatus::CpBadCheckpoint);
    // Memory too small or misaligned for either handle.
    let (p, q): (*mut c_void, *mut c_void) = (lm2.0.as_mut_ptr().cast(), cm2.0.as_mut_ptr().cast());
    // SAFETY: both memories are writable for the sizes given, `buf` readable.
    unsafe {
        let s = cp_learner_restore_calibrated(p, CP_LEARNER_SIZE, q, 64, buf.as_ptr(), buf.len(), core::ptr::null());
        assert_eq!(s, CpStatus::CpBadMemory);
        let s = cp_learner_restore_calibrated(
            p,
            CP_LEARNER_SIZE,
            q.byte_add(4),
            CP_CALIBRATION_SIZE - 4,
            buf.as_ptr(),
            buf.len(),
            core::ptr::null(),
        );
        assert_eq!(s, CpStatus::CpBadMemory);
        let s = cp_learner_restore_calibrated(p, CP_LEARNER_SIZE, q, CP_CALIBRATION_SIZE, core::ptr::null(), 0, core::ptr::null());
        assert_eq!(s, CpStatus::CpNullPointer);
    }
}

#[test]
fn regression_overlapping_memories_are_bad_memory_not_undefined_behaviour() {
    let (mut lm, mut tm, mut cm) = (mem::<CP_LEARNER_SIZE>(0), mem::<CP_TRIAL_SIZE>(0), mem::<CP_CALIBRATION_SIZE>(0));
    let l = learner(&mut lm, &small_options());
    let c = loaded(&mut cm, &fixture_curve());
    learn(l, &mut tm, usize::MAX);
    let buf = calibrated(l, c).unwrap();
    let plain = checkpoint(l);
    let (p, q): (*mut c_void, *mut c_void) = (lm.0.as_mut_ptr().cast(), cm.0.as_mut_ptr().cast());
    // SAFETY: every range passed lies inside memory this test owns; the calls must refuse it.
    unsafe {
        // A checkpoint written over the handle it is made from.
        let inside: *mut u8 = p.cast::<u8>().byte_add(64);
        assert_eq!(cp_learner_checkpoint(l, inside, 1024, core::ptr::null_mut()), CpStatus::CpBadMemory);
        assert_eq!(
            cp_learner_checkpoint_calibrated(l, c, q.cast(), 4096, core::ptr::null_mut()),
            CpStatus::CpBadMemory
        );
        // The two handles of a calibrated restore in one place, and a record read from inside
        // the memory it is decoded into.
        let s = cp_learner_restore_calibrated(
            p,
            CP_LEARNER_SIZE,
            p.byte_add(64),
            CP_CALIBRATION_SIZE,
            buf.as_ptr(),
            buf.len(),
            core::ptr::null(),
        );
        assert_eq!(s, CpStatus::CpBadMemory);
        let s = cp_learner_restore_calibrated(p, CP_LEARNER_SIZE, q, CP_CALIBRATION_SIZE, q.cast(), 1024, core::ptr::null());
        assert_eq!(s, CpStatus::CpBadMemory);
        assert_eq!(
            cp_learner_restore(p, CP_LEARNER_SIZE, p.cast(), 1024, core::ptr::null()),
            CpStatus::CpBadMemory
        );
        assert_eq!(cp_calibration_load(q, CP_CALIBRATION_SIZE, q.cast(), 1024), CpStatus::CpBadMemory);
    }
    // Nothing was changed by the refusals.
    assert_eq!(checkpoint(l), plain);
    assert_eq!(
        value(c, 31.0),
        value(loaded(&mut mem::<CP_CALIBRATION_SIZE>(0), &fixture_curve()), 31.0)
    );
}
