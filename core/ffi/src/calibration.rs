//! The factor's value of a new object: a calibration (the learned action's response curve,
//! fitted in simulation by `causal-probe calibrate` and uplinked as its stored form) loaded
//! into caller memory and read on the object's series.

use crate::api::{out, series_of, status};
use crate::handle::{self, Marked};
use crate::types::{CP_CALIBRATION_SIZE, CP_CALIBRATION_STORED_SIZE, CP_SAMPLES, CpStatus};
use causal_probe_core::calibrate::{CalibrationError, ResponseCurve};
use core::mem::{align_of, size_of};

/// A loaded calibration, in memory the caller provides.
#[repr(C)]
pub struct CpCalibration {
    marker: u64,
    curve: ResponseCurve<CP_SAMPLES>,
}

impl Marked for CpCalibration {
    const MAGIC: u64 = u64::from_le_bytes(*b"CPCALIB1");
}

const _: () =
    assert!(size_of::<CpCalibration>() <= CP_CALIBRATION_SIZE && align_of::<CpCalibration>() <= crate::types::CP_CALIBRATION_ALIGN);
const _: () = assert!(ResponseCurve::<CP_SAMPLES>::STORED_SIZE == CP_CALIBRATION_STORED_SIZE);

/// The blank curve, copied into the caller's memory from here (read-only data), so that no
/// copy of it is ever made on the caller's stack.
static BLANK: ResponseCurve<CP_SAMPLES> = ResponseCurve::BLANK;

/// Bytes of memory a loaded calibration needs on this target (at most `CP_CALIBRATION_SIZE`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_calibration_size() -> usize {
    size_of::<CpCalibration>()
}

/// Alignment a loaded calibration's memory needs (at most `CP_CALIBRATION_ALIGN`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_calibration_align() -> usize {
    align_of::<CpCalibration>()
}

/// `mem` as a place for a calibration, holding the blank curve (its marker cleared): the curve
/// to decode a stored one into, in place.
pub(crate) fn place_blank<'a>(
    mem: *mut core::ffi::c_void,
    size: usize,
) -> Result<(*mut CpCalibration, &'a mut ResponseCurve<CP_SAMPLES>), CpStatus> {
    let place = handle::place::<CpCalibration>(mem, size)?;
    // SAFETY: `place` is non-null, aligned, large enough and writable (`handle::place`), its
    // marker cleared; `BLANK` does not overlap the caller's memory. After the copy the curve
    // field is a valid curve, exclusively ours until the marker is written.
    let curve = unsafe {
        core::ptr::copy_nonoverlapping(&raw const BLANK, &raw mut (*place).curve, 1);
        &mut (*place).curve
    };
    Ok((place, curve))
}

impl CpCalibration {
    /// The loaded curve.
    pub(crate) fn curve(&self) -> &ResponseCurve<CP_SAMPLES> {
        &self.curve
    }
}

/// Loads the stored calibration at `bytes` (required, `len` bytes, at least
/// `CP_CALIBRATION_STORED_SIZE`: what `causal-probe calibrate` writes as `calibration-seed-N.bin`)
/// into `mem` (required; `size` bytes, at least `cp_calibration_size()`, aligned to
/// `cp_calibration_align()`). `CP_BAD_CALIBRATION` for bytes that are truncated, corrupted
/// (CRC), of another layout version or samples capacity, or whose knots do not hold (none,
/// mixed lengths, non-finite); then `mem` holds no live calibration.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_calibration_load(mem: *mut core::ffi::c_void, size: usize, bytes: *const u8, len: usize) -> CpStatus {
    status((|| {
        if bytes.is_null() {
            return Err(CpStatus::CpNullPointer);
        }
        handle::disjoint(bytes.cast(), len, mem.cast_const(), size_of::<CpCalibration>())?;
        // SAFETY: `bytes` is non-null and readable for `len` bytes (caller's contract).
        let stored = unsafe { core::slice::from_raw_parts(bytes, len) };
        // Decoded in place; the marker is written only when it loaded.
        let (place, curve) = place_blank(mem, size)?;
        curve.load_into(stored).map_err(|_| CpStatus::CpBadCalibration)?;
        handle::seal(place);
        Ok(())
    })())
}

/// The factor's value (in its unit: kg, the friction coefficient, m/s^2) of the object whose
/// series after the learned action is `samples` samples of (x, y, z) at `series` (required, as
/// many as the calibration's knots have), read on calibration `c` (required, from
/// `cp_calibration_load`), into `value_out` (required). `CP_INVALID_ARGUMENT` for a series of
/// another length or with a non-finite sample; nothing is written then.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_calibration_value(c: *const CpCalibration, series: *const f32, samples: u32, value_out: *mut f32) -> CpStatus {
    status((|| {
        let c = handle::get(c)?;
        let s = series_of(series, samples)?;
        let out = out(value_out)?;
        *out = c.curve.value(&s).map_err(|e| match e {
            CalibrationError::Length { .. } | CalibrationError::NonFinite { .. } => CpStatus::CpInvalidArgument,
            _ => CpStatus::CpBadCalibration,
        })?;
        Ok(())
    })())
}
