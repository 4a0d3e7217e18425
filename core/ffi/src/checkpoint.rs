//! Checkpoint and restore over caller memory. A checkpoint is the core's (little endian, with
//! its CRC-32), then the learner's 32-byte generator state (little endian) and its CRC-32:
//! the same bytes on every target, whatever its byte order or pointer width.

use crate::api::{CpLearner, optional_input, optional_out, out, status};
use crate::handle;
use crate::rng::HostRng;
use crate::types::{CP_CHECKPOINT_SIZE, CoreLearner, CpLearnerOptions, CpStatus};
use causal_probe_core::learner::{CheckpointError, LearnerOptions};

/// The generator's state and its CRC-32.
pub(crate) const RNG_PART: usize = 36;

const _: () = assert!(CoreLearner::CHECKPOINT_SIZE + RNG_PART == CP_CHECKPOINT_SIZE);

/// CRC-32 of the generator's state, as the core's checkpoint uses.
const RNG_CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Bytes of a learner checkpoint (`CP_CHECKPOINT_SIZE`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_checkpoint_size() -> usize {
    CP_CHECKPOINT_SIZE
}

/// Writes the whole state of learner `l` (required) into `buf` (required, `len` bytes);
/// `CP_CHECKPOINT_SIZE` bytes go to `written` (optional). `CP_BUFFER_TOO_SMALL` (nothing
/// written) when `len` is smaller; `CP_OUT_OF_ORDER` while an action is being scored
/// (`CP_REQUEST_WORK`: checkpoint once its work is done).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_checkpoint(l: *const CpLearner, buf: *mut u8, len: usize, written: *mut usize) -> CpStatus {
    status((|| {
        let l = handle::get(l)?;
        write_record(buf, len, written, CP_CHECKPOINT_SIZE, &[live(l)], &l.rng, |core_part| {
            l.learner.checkpoint(core_part).map(|_| ()).map_err(|e| match e {
                CheckpointError::WorkPending => CpStatus::CpOutOfOrder,
                _ => CpStatus::CpBufferTooSmall,
            })
        })
    })())
}

/// The bytes of a live handle, for [`handle::disjoint`].
pub(crate) fn live<T>(h: &T) -> (*const core::ffi::c_void, usize) {
    (core::ptr::from_ref(h).cast(), core::mem::size_of::<T>())
}

/// Writes a record of `size` bytes into `buf` (required, `len` bytes, apart from the `handles`
/// it is made from): `core` writes all but its last `RNG_PART` bytes, the generator `rng`
/// those; `size` goes to `written` (optional). `CP_BUFFER_TOO_SMALL` (nothing written) when
/// `len` is smaller.
pub(crate) fn write_record(
    buf: *mut u8,
    len: usize,
    written: *mut usize,
    size: usize,
    handles: &[(*const core::ffi::c_void, usize)],
    rng: &HostRng,
    core: impl FnOnce(&mut [u8]) -> Result<(), CpStatus>,
) -> Result<(), CpStatus> {
    if buf.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    for &(h, n) in handles {
        handle::disjoint(buf.cast_const().cast(), len, h, n)?;
    }
    let written = optional_out(written)?;
    if len < size {
        return Err(CpStatus::CpBufferTooSmall);
    }
    // SAFETY: `buf` is non-null and writable for `len` bytes (caller's contract).
    let bytes = unsafe { core::slice::from_raw_parts_mut(buf, len) };
    let (core_part, rest) = bytes
        .split_at_mut_checked(size.saturating_sub(RNG_PART))
        .ok_or(CpStatus::CpBufferTooSmall)?;
    core(core_part)?;
    put_rng(rng, rest)?;
    if let Some(w) = written {
        *w = size;
    }
    Ok(())
}

/// Writes the generator's state and its CRC-32 at the start of `tail`.
fn put_rng(rng: &HostRng, tail: &mut [u8]) -> Result<(), CpStatus> {
    let state = rng.to_bytes();
    let tail = tail.get_mut(..RNG_PART).ok_or(CpStatus::CpBufferTooSmall)?;
    for (d, s) in tail
        .iter_mut()
        .zip(state.iter().chain(RNG_CRC.checksum(&state).to_le_bytes().iter()))
    {
        *d = *s;
    }
    Ok(())
}

/// The generator of a checkpoint's tail, if its CRC is right.
fn rng_of(tail: &[u8]) -> Option<HostRng> {
    let (state, crc) = tail.split_at_checked(32)?;
    let state: [u8; 32] = state.try_into().ok()?;
    let crc: [u8; 4] = crc.get(..4)?.try_into().ok()?;
    (u32::from_le_bytes(crc) == RNG_CRC.checksum(&state)).then(|| HostRng::from_bytes(&state))
}

/// The checkpoint at `buf` (required, `len` bytes) checked whole: its core part, its
/// generator and the options it was made with.
fn verified<'a>(
    buf: *const u8,
    len: usize,
    places: &[(*const core::ffi::c_void, usize)],
) -> Result<(&'a [u8], HostRng, LearnerOptions), CpStatus> {
    verified_record(buf, len, places, CoreLearner::CHECKPOINT_SIZE, |core_part| {
        CoreLearner::verify_checkpoint(core_part).map_err(|_| CpStatus::CpBadCheckpoint)
    })
}

/// A record at `buf` (required, `len` bytes, apart from the memories in `places` that it will
/// be decoded into) of a core part of `core_size` bytes, which `verify` checks whole and reads
/// the options of, then the generator: the core part, the generator and the options, or why
/// not (`CP_BAD_CHECKPOINT` for a truncated record).
pub(crate) fn verified_record<'a>(
    buf: *const u8,
    len: usize,
    places: &[(*const core::ffi::c_void, usize)],
    core_size: usize,
    verify: impl FnOnce(&[u8]) -> Result<LearnerOptions, CpStatus>,
) -> Result<(&'a [u8], HostRng, LearnerOptions), CpStatus> {
    if buf.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    for &(p, n) in places {
        handle::disjoint(buf.cast(), len, p, n)?;
    }
    // SAFETY: `buf` is non-null and readable for `len` bytes (caller's contract).
    let bytes = unsafe { core::slice::from_raw_parts(buf, len) };
    let (core_part, rest) = bytes.split_at_checked(core_size).ok_or(CpStatus::CpBadCheckpoint)?;
    let rng = rng_of(rest).ok_or(CpStatus::CpBadCheckpoint)?;
    let options = verify(core_part)?;
    Ok((core_part, rng, options))
}

/// Restores a learner from the checkpoint at `buf` (required, `len` bytes) into `mem`
/// (required; as `cp_learner_init`). With `expected` (optional) a checkpoint made with other
/// options is `CP_OPTIONS_MISMATCH`; `cp_learner_options` reads them back either way. The
/// whole checkpoint is checked before `mem` is touched: on any error a learner that lived in
/// `mem` is left exactly as it was.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_restore(
    mem: *mut core::ffi::c_void,
    size: usize,
    buf: *const u8,
    len: usize,
    expected: *const CpLearnerOptions,
) -> CpStatus {
    status((|| {
        handle::fits::<CpLearner>(mem, size)?;
        let expected: Option<LearnerOptions> = optional_input(expected)?.map(CpLearnerOptions::core).transpose()?;
        let (core_part, rng, options) = verified(buf, len, &[(mem.cast_const(), core::mem::size_of::<CpLearner>())])?;
        if expected.is_some_and(|e| e != options) {
            return Err(CpStatus::CpOptionsMismatch);
        }
        // Everything is checked: only now is `mem` rebuilt.
        let place = handle::place::<CpLearner>(mem, size)?;
        let placed = crate::api::place_blank(place, rng);
        // Decoded in place over the blank learner: no copy of it on the caller's stack.
        placed.learner.restore_into(core_part).map_err(|_| CpStatus::CpBadCheckpoint)?;
        handle::seal(place);
        Ok(())
    })())
}

/// Copies the options a checkpoint was made with into `out` (required), after checking the
/// whole checkpoint at `buf` (required, `len` bytes) as `cp_learner_restore` does.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_checkpoint_options(buf: *const u8, len: usize, out: *mut CpLearnerOptions) -> CpStatus {
    status((|| {
        let (_, _, options) = verified(buf, len, &[])?;
        *self::out(out)? = CpLearnerOptions::of(&options);
        Ok(())
    })())
}
