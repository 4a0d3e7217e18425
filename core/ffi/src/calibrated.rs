//! A learner's checkpoint with the calibration of its final action in one record, so that a
//! power cycle gives both back together or neither: the core's calibrated checkpoint (magic
//! `CPLC`, the learner's checkpoint, the stored calibration, a CRC-32 over them), then the
//! learner's generator state and its CRC-32, as `cp_learner_checkpoint` appends them.

use crate::api::{CpLearner, optional_input, status};
use crate::calibration::{self, CpCalibration};
use crate::checkpoint::{RNG_PART, live, verified_record, write_record};
use crate::handle;
use crate::types::{
    CP_ACTIONS, CP_CALIBRATED_CHECKPOINT_SIZE, CP_ENVIRONMENTS, CP_ITERATIONS, CP_SAMPLES, CP_WAYPOINTS, CpLearnerOptions, CpStatus,
};
use causal_probe_core::calibrate::{CalibratedCheckpoint, CalibratedError};
use causal_probe_core::learner::CheckpointError;
use core::mem::size_of;

type CoreCalibrated = CalibratedCheckpoint<CP_WAYPOINTS, CP_SAMPLES, CP_ENVIRONMENTS, CP_ACTIONS, CP_ITERATIONS>;

const _: () = assert!(CoreCalibrated::SIZE + RNG_PART == CP_CALIBRATED_CHECKPOINT_SIZE);

/// A core error as the status a C host sees.
fn code(e: CalibratedError) -> CpStatus {
    match e {
        CalibratedError::Buffer { .. } => CpStatus::CpBufferTooSmall,
        CalibratedError::NotLearned | CalibratedError::Checkpoint(CheckpointError::WorkPending) => CpStatus::CpOutOfOrder,
        CalibratedError::Mismatch { .. } | CalibratedError::Calibration(_) => CpStatus::CpBadCalibration,
        CalibratedError::Record { .. } | CalibratedError::Checkpoint(_) => CpStatus::CpBadCheckpoint,
    }
}

/// A core error met while restoring: the calibration's, or the checkpoint's.
fn restore_code(e: CalibratedError) -> CpStatus {
    match code(e) {
        CpStatus::CpBadCalibration => CpStatus::CpBadCalibration,
        _ => CpStatus::CpBadCheckpoint,
    }
}

/// Bytes of a calibrated checkpoint (`CP_CALIBRATED_CHECKPOINT_SIZE`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_calibrated_checkpoint_size() -> usize {
    CP_CALIBRATED_CHECKPOINT_SIZE
}

/// Writes learner `l` (required; it has finished learning) and calibration `c` (required, from
/// `cp_calibration_load`: the calibration of `l`'s final action) into `buf` (required, `len`
/// bytes); `CP_CALIBRATED_CHECKPOINT_SIZE` bytes go to `written` (optional).
/// `CP_BUFFER_TOO_SMALL` when `len` is smaller, `CP_OUT_OF_ORDER` for a learner that has not
/// finished, `CP_BAD_CALIBRATION` for a calibration whose series have another number of samples
/// than the learned action's; nothing is written then.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_checkpoint_calibrated(
    l: *const CpLearner,
    c: *const CpCalibration,
    buf: *mut u8,
    len: usize,
    written: *mut usize,
) -> CpStatus {
    status((|| {
        let (l, c) = (handle::get(l)?, handle::get(c)?);
        write_record(
            buf,
            len,
            written,
            CP_CALIBRATED_CHECKPOINT_SIZE,
            &[live(l), live(c)],
            &l.rng,
            |core_part| CoreCalibrated::write(&l.learner, c.curve(), core_part).map(|_| ()).map_err(code),
        )
    })())
}

/// Restores a learner into `mem` (required; as `cp_learner_init`) and its calibration into
/// `cal_mem` (required; as `cp_calibration_load`) from the calibrated checkpoint at `buf`
/// (required, `len` bytes). With `expected` (optional) a checkpoint made with other options is
/// `CP_OPTIONS_MISMATCH`. The record's envelope, the learner's checkpoint, the generator and
/// the calibration's CRC are checked before either memory is touched (`CP_BAD_CHECKPOINT`,
/// `CP_BAD_CALIBRATION`): on those errors whatever lived there is left as it was. Knots that do
/// not hold or series of another length than the learned action's are found while decoding:
/// `CP_BAD_CALIBRATION`, and then neither memory holds a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_restore_calibrated(
    mem: *mut core::ffi::c_void,
    size: usize,
    cal_mem: *mut core::ffi::c_void,
    cal_size: usize,
    buf: *const u8,
    len: usize,
    expected: *const CpLearnerOptions,
) -> CpStatus {
    status((|| {
        handle::fits::<CpLearner>(mem, size)?;
        handle::fits::<CpCalibration>(cal_mem, cal_size)?;
        let places = [
            (mem.cast_const(), size_of::<CpLearner>()),
            (cal_mem.cast_const(), size_of::<CpCalibration>()),
        ];
        handle::disjoint(places[0].0, places[0].1, places[1].0, places[1].1)?;
        let expected = optional_input(expected)?.map(CpLearnerOptions::core).transpose()?;
        let (core_part, rng, options) = verified_record(buf, len, &places, CoreCalibrated::SIZE, |core_part| {
            CoreCalibrated::verify(core_part).map_err(restore_code)
        })?;
        if expected.is_some_and(|e| e != options) {
            return Err(CpStatus::CpOptionsMismatch);
        }
        // Everything the record's bytes can say is checked: only now are the memories rebuilt.
        let place = handle::place::<CpLearner>(mem, size)?;
        let placed = crate::api::place_blank(place, rng);
        let (cal_place, curve) = calibration::place_blank(cal_mem, cal_size)?;
        CoreCalibrated::restore_into(&mut placed.learner, curve, core_part).map_err(restore_code)?;
        handle::seal(place);
        handle::seal(cal_place);
        Ok(())
    })())
}
