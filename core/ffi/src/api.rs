//! The learner (trial at a time), classification and checkpoints.

use crate::rng::HostRng;
use crate::types::*;
use causal_probe_core::classify::classify;
use causal_probe_core::hal::{ErrorKind, TrialOutcome, TrialStatus};
use causal_probe_core::learner::{CheckpointError, Learned, LearnerError, LearnerOptions, Request};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use core::mem::{align_of, size_of};

/// The learner and its random generator, in memory the caller provides.
pub struct CpLearner {
    learner: CoreLearner,
    rng: HostRng,
}

pub(crate) fn flat<const W: usize>(a: &Action<W>) -> [f32; 9] {
    let mut out = [0.0; 9];
    for (d, s) in out.iter_mut().zip(a.steps.iter().flatten()) {
        *d = *s;
    }
    out
}

pub(crate) fn action_of(v: &[f32; 9]) -> Action<CP_WAYPOINTS> {
    let mut a = Action::<CP_WAYPOINTS>::default();
    for (d, s) in a.steps.iter_mut().flatten().zip(v) {
        *d = *s;
    }
    a
}

/// `mem` as a place for a `T`, if it is non-null, large enough and aligned.
pub(crate) fn place<T>(mem: *mut core::ffi::c_void, size: usize) -> Result<*mut T, CpStatus> {
    if mem.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    if size < size_of::<T>() || (mem as usize) % align_of::<T>() != 0 {
        return Err(CpStatus::CpBadMemory);
    }
    Ok(mem.cast())
}

fn status(r: Result<(), CpStatus>) -> CpStatus {
    r.err().unwrap_or(CpStatus::CpOk)
}

/// The blank learner, copied into the caller's memory from here (read-only data), so that no
/// copy of the learner is ever made on the caller's stack.
static BLANK: CoreLearner = CoreLearner::BLANK;

/// Puts a blank learner and `rng` at `place` (checked by [`place`]) and returns it.
fn place_blank<'a>(place: *mut CpLearner, rng: HostRng) -> &'a mut CpLearner {
    // SAFETY: `place` is non-null, aligned and large enough for a `CpLearner` and writable
    // (checked by `place`); `BLANK` is a valid learner that does not overlap the caller's
    // memory; after both fields are written the `CpLearner` is valid and exclusively ours.
    unsafe {
        core::ptr::copy_nonoverlapping(&raw const BLANK, &raw mut (*place).learner, 1);
        (&raw mut (*place).rng).write(rng);
        &mut *place
    }
}

/// Bytes of memory a learner needs.
#[unsafe(no_mangle)]
pub extern "C" fn cp_learner_size() -> usize {
    size_of::<CpLearner>()
}

/// Alignment a learner's memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn cp_learner_align() -> usize {
    align_of::<CpLearner>()
}

/// Fills `out` with the paper's method (20 iterations, 20 actions, 16 environments, alpha 0.3).
///
/// # Safety
/// `out` is null or points to a writable `CpLearnerOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_options_default(out: *mut CpLearnerOptions) -> CpStatus {
    let d = LearnerOptions::default();
    let n = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
    let o = CpLearnerOptions {
        iterations: n(d.iterations),
        actions: n(d.actions),
        environments: n(d.environments),
        first_actions: n(d.first_actions),
        rescore: n(d.rescore),
        alpha: d.alpha,
        keep_best: d.keep_best,
        hold_when_uninformative: d.cem.hold_when_uninformative,
    };
    // SAFETY: `out` is null (refused) or valid for writes, by the caller's contract.
    match unsafe { out.as_mut() } {
        Some(out) => {
            *out = o;
            CpStatus::CpOk
        }
        None => CpStatus::CpNullPointer,
    }
}

/// Builds a learner in `mem` (`size` bytes, aligned to `cp_learner_align()`), its random
/// generator seeded from `seed`.
///
/// # Safety
/// `mem` is null or valid for writes of `size` bytes; `options` is null or points to a
/// `CpLearnerOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_init(
    mem: *mut core::ffi::c_void,
    size: usize,
    options: *const CpLearnerOptions,
    seed: u64,
) -> CpStatus {
    // SAFETY: `options` is null (refused) or a valid `CpLearnerOptions`.
    let Some(options) = (unsafe { options.as_ref() }) else {
        return CpStatus::CpNullPointer;
    };
    let place = match place::<CpLearner>(mem, size) {
        Ok(p) => p,
        Err(s) => return s,
    };
    let placed = place_blank(place, HostRng::from_u64(seed));
    match placed.learner.reset(options.core()) {
        Ok(()) => CpStatus::CpOk,
        Err(e) => CpStatus::of_learner(&e),
    }
}

/// A shared reference to the learner at `l`.
fn learner<'a>(l: *const CpLearner) -> Result<&'a CpLearner, CpStatus> {
    // SAFETY: `l` is null (refused) or was initialised by `cp_learner_init`/`_restore`.
    unsafe { l.as_ref() }.ok_or(CpStatus::CpNullPointer)
}

fn learner_mut<'a>(l: *mut CpLearner) -> Result<&'a mut CpLearner, CpStatus> {
    // SAFETY: as `learner`, and the caller does not use it from two threads at once.
    unsafe { l.as_mut() }.ok_or(CpStatus::CpNullPointer)
}

/// What the learner needs next (`CpFinished` once learning has stopped).
///
/// # Safety
/// `l` comes from `cp_learner_init` or `cp_learner_restore`; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_next_request(l: *const CpLearner, out: *mut CpRequest) -> CpStatus {
    status((|| {
        let request = learner(l)?
            .learner
            .next_request::<ErrorKind>()
            .map_err(|e| CpStatus::of_learner(&e))?;
        // SAFETY: `out` is null (refused) or writable.
        let out = unsafe { out.as_mut() }.ok_or(CpStatus::CpNullPointer)?;
        *out = match request {
            Request::Draw { count } => CpRequest {
                draw: true,
                count: u32::try_from(count).unwrap_or(u32::MAX),
                environment: 0,
                action: [0.0; 9],
            },
            Request::Trial { environment, action } => CpRequest {
                draw: false,
                count: 0,
                environment: u32::try_from(environment).unwrap_or(u32::MAX),
                action: flat(&action),
            },
        };
        Ok(())
    })())
}

/// The result of the requested draw: `CP_OK`, or the `CpStatus` code of the fault that
/// prevented it.
///
/// # Safety
/// `l` comes from `cp_learner_init` or `cp_learner_restore`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_submit_draw(l: *mut CpLearner, result: u32) -> CpStatus {
    status((|| {
        let l = learner_mut(l)?;
        let r = CpStatus::kind_of_code(result).map_or(Ok(()), Err);
        l.learner
            .submit_draw(r, &mut l.rng)
            .map(|_| ())
            .map_err(|e| CpStatus::of_learner(&e))
    })())
}

/// One requested trial's result: `samples` samples of (x, y, z) at `series` (m), the object's
/// class (0, 1, or -1 when unknown), and its outcome (`CP_OK` or the `CpStatus` code of the
/// fault that failed it, and its fault counts; `faults` may be null).
///
/// # Safety
/// `l` comes from `cp_learner_init` or `cp_learner_restore`; `series` is null or points to
/// `3 * samples` floats; `faults` is null or points to a `CpFaultCounts`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_submit_trial(
    l: *mut CpLearner,
    environment: u32,
    series: *const f32,
    samples: u32,
    class: i32,
    outcome: u32,
    faults: *const CpFaultCounts,
) -> CpStatus {
    status((|| {
        let l = learner_mut(l)?;
        let s = series_of(series, samples)?;
        // SAFETY: `faults` is null (no faults) or a valid `CpFaultCounts`.
        let counts = unsafe { faults.as_ref() }.copied().unwrap_or_default();
        let status = match CpStatus::kind_of_code(outcome) {
            None => TrialStatus::Ok,
            Some(k) => TrialStatus::Failed(k),
        };
        let outcome = TrialOutcome {
            status,
            faults: counts.into(),
        };
        let class = u8::try_from(class).ok().filter(|c| *c <= 1);
        let env = usize::try_from(environment).unwrap_or(usize::MAX);
        l.learner
            .submit_trial(env, &s, class, outcome, &mut l.rng)
            .map(|_| ())
            .map_err(|e| match e {
                LearnerError::Option { field: "environment", .. } => CpStatus::CpOutOfOrder,
                e => CpStatus::of_learner(&e),
            })
    })())
}

/// A series from `3 * samples` floats.
pub(crate) fn series_of(p: *const f32, samples: u32) -> Result<Series<CP_SAMPLES>, CpStatus> {
    if p.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    let n = usize::try_from(samples).unwrap_or(usize::MAX);
    if n > CP_SAMPLES {
        return Err(CpStatus::CpInvalidConfig);
    }
    // SAFETY: `p` is non-null and points to `3 * samples` floats (caller's contract), and
    // `samples <= CP_SAMPLES`.
    let values = unsafe { core::slice::from_raw_parts(p, n.saturating_mul(3)) };
    let mut s = Series::new();
    for v in values.chunks_exact(3) {
        s.push([v[0], v[1], v[2]]).map_err(|_| CpStatus::CpInvalidConfig)?;
    }
    Ok(s)
}

/// Whether learning has stopped (true also for a null learner).
///
/// # Safety
/// `l` is null or comes from `cp_learner_init` or `cp_learner_restore`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_stopped(l: *const CpLearner) -> bool {
    learner(l).map_or(true, |l| l.learner.stopped().is_some())
}

/// Iterations finished so far.
///
/// # Safety
/// `l` is null or comes from `cp_learner_init` or `cp_learner_restore`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_iterations(l: *const CpLearner) -> u32 {
    learner(l).map_or(0, |l| u32::try_from(l.learner.history().len()).unwrap_or(u32::MAX))
}

/// The best action of the last iteration (`CpFinished` before the first iteration ended).
///
/// # Safety
/// `l` comes from `cp_learner_init` or `cp_learner_restore`; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_best(l: *const CpLearner, out: *mut CpLearned) -> CpStatus {
    status((|| {
        let best = learner(l)?.learner.last_best().ok_or(CpStatus::CpFinished)?;
        // SAFETY: `out` is null (refused) or writable.
        let out = unsafe { out.as_mut() }.ok_or(CpStatus::CpNullPointer)?;
        *out = learned_c(best);
        Ok(())
    })())
}

fn learned_c(b: &Learned<CP_WAYPOINTS, CP_SAMPLES>) -> CpLearned {
    let mut centroids = [[[0.0f32; 3]; CP_SAMPLES]; 2];
    for (dst, src) in centroids.iter_mut().zip(&b.centroids) {
        for (d, s) in dst.iter_mut().zip(src.samples()) {
            *d = *s;
        }
    }
    CpLearned {
        action: flat(&b.action),
        reward: b.score.reward,
        f1: b.score.f1.unwrap_or(f32::NAN),
        silhouette: b.score.silhouette,
        swapped: b.score.swapped,
        iteration: b.iteration,
        samples: u32::try_from(b.centroids[0].len()).unwrap_or(0),
        centroids,
    }
}

/// Which class a new object's series (`samples` samples of x, y, z after running the learned
/// action on it) belongs to: 0 or 1 into `class_out` (or -1 when the classes were unknown
/// while learning).
///
/// # Safety
/// `learned` is null or a `CpLearned` from `cp_learner_best`; `series` is null or points to
/// `3 * samples` floats; `class_out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_classify(learned: *const CpLearned, series: *const f32, samples: u32, class_out: *mut i32) -> CpStatus {
    status((|| {
        // SAFETY: null (refused) or a valid `CpLearned`.
        let c = unsafe { learned.as_ref() }.ok_or(CpStatus::CpNullPointer)?;
        let s = series_of(series, samples)?;
        let mut centroids = [Series::<CP_SAMPLES>::new(); 2];
        let n = usize::try_from(c.samples).unwrap_or(usize::MAX).min(CP_SAMPLES);
        for (dst, src) in centroids.iter_mut().zip(&c.centroids) {
            for v in src.iter().take(n) {
                dst.push(*v).map_err(|_| CpStatus::CpInvalidConfig)?;
            }
        }
        let l = Learned {
            action: action_of(&c.action),
            score: causal_probe_core::score::Score {
                reward: c.reward,
                f1: (!c.f1.is_nan()).then_some(c.f1),
                silhouette: c.silhouette,
                swapped: c.swapped,
            },
            centroids,
            iteration: c.iteration,
        };
        let r = classify(&l, &s).map_err(|_| CpStatus::CpInvalidConfig)?;
        // SAFETY: null (refused) or writable.
        let out = unsafe { class_out.as_mut() }.ok_or(CpStatus::CpNullPointer)?;
        *out = r.class.map_or(-1, i32::from);
        Ok(())
    })())
}

/// Bytes of a learner checkpoint (the core's checkpoint, then the generator's 32-byte state
/// and its CRC-32).
#[unsafe(no_mangle)]
pub extern "C" fn cp_checkpoint_size() -> usize {
    CoreLearner::CHECKPOINT_SIZE.saturating_add(36)
}

/// CRC-32 of the generator's state, as the core's checkpoint uses.
const RNG_CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Writes the learner's whole state into `buf` (`len` bytes, at least `cp_checkpoint_size()`);
/// the bytes written go to `written` (may be null).
///
/// # Safety
/// `l` comes from `cp_learner_init` or `cp_learner_restore`; `buf` is null or writable for
/// `len` bytes; `written` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_checkpoint(l: *const CpLearner, buf: *mut u8, len: usize, written: *mut usize) -> CpStatus {
    status((|| {
        let l = learner(l)?;
        if buf.is_null() {
            return Err(CpStatus::CpNullPointer);
        }
        // SAFETY: `buf` is non-null and writable for `len` bytes (caller's contract).
        let bytes = unsafe { core::slice::from_raw_parts_mut(buf, len) };
        let (core_part, rest) = bytes
            .split_at_mut_checked(CoreLearner::CHECKPOINT_SIZE)
            .ok_or(CpStatus::CpBadMemory)?;
        l.learner.checkpoint(core_part).map_err(|_| CpStatus::CpBadMemory)?;
        let state = l.rng.to_bytes();
        let tail = rest.get_mut(..36).ok_or(CpStatus::CpBadMemory)?;
        for (d, s) in tail
            .iter_mut()
            .zip(state.iter().chain(RNG_CRC.checksum(&state).to_le_bytes().iter()))
        {
            *d = *s;
        }
        // SAFETY: null (skipped) or writable.
        if let Some(w) = unsafe { written.as_mut() } {
            *w = cp_checkpoint_size();
        }
        Ok(())
    })())
}

/// Restores a learner from a checkpoint into `mem` (as `cp_learner_init`).
///
/// # Safety
/// `mem` is null or valid for writes of `size` bytes; `buf` is null or readable for `len`
/// bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_restore(mem: *mut core::ffi::c_void, size: usize, buf: *const u8, len: usize) -> CpStatus {
    status((|| {
        let place = place::<CpLearner>(mem, size)?;
        if buf.is_null() {
            return Err(CpStatus::CpNullPointer);
        }
        // SAFETY: `buf` is non-null and readable for `len` bytes (caller's contract).
        let bytes = unsafe { core::slice::from_raw_parts(buf, len) };
        let (core_part, rest) = bytes
            .split_at_checked(CoreLearner::CHECKPOINT_SIZE)
            .ok_or(CpStatus::CpBadCheckpoint)?;
        let bad = |_: CheckpointError| CpStatus::CpBadCheckpoint;
        let tail = rest.get(..36).ok_or(CpStatus::CpBadCheckpoint)?;
        let mut state = [0u8; 32];
        for (d, s) in state.iter_mut().zip(tail) {
            *d = *s;
        }
        let mut crc = [0u8; 4];
        for (d, s) in crc.iter_mut().zip(tail.iter().skip(32)) {
            *d = *s;
        }
        if u32::from_le_bytes(crc) != RNG_CRC.checksum(&state) {
            return Err(CpStatus::CpBadCheckpoint);
        }
        let placed = place_blank(place, HostRng::from_bytes(&state));
        // Decoded in place over the blank learner: no copy of it on the caller's stack.
        placed.learner.restore_into(core_part).map_err(bad)
    })())
}
