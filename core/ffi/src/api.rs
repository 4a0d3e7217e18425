//! The learner (trial at a time), its progress and options, and classification.

use crate::handle::{self, Marked};
use crate::rng::HostRng;
use crate::types::*;
use causal_probe_core::batch::{TrialOutcome, TrialStatus};
use causal_probe_core::classify::classify;
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::{Learned, LearnerOptions, Request, Worked};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, NO_LEAD};
use core::mem::{align_of, size_of};

/// The learner and its random generator, in memory the caller provides.
#[repr(C)]
pub struct CpLearner {
    marker: u64,
    pub(crate) learner: CoreLearner,
    pub(crate) rng: HostRng,
}

impl Marked for CpLearner {
    const MAGIC: u64 = u64::from_le_bytes(*b"CPLEARN1");
}

const _: () = assert!(size_of::<CpLearner>() <= CP_LEARNER_SIZE && align_of::<CpLearner>() <= CP_LEARNER_ALIGN);

pub(crate) fn flat<const W: usize>(a: &Action<W>) -> [f32; 9] {
    let mut out = [0.0; 9];
    for (d, s) in out.iter_mut().zip(a.steps.iter().flatten()) {
        *d = *s;
    }
    out
}

/// The core's action of 9 displacement floats and a contact lead, unchecked.
pub(crate) fn action_of(v: &[f32; 9], lead: f32) -> Action<CP_WAYPOINTS> {
    let mut a = Action::<CP_WAYPOINTS>::default();
    for (d, s) in a.steps.iter_mut().flatten().zip(v) {
        *d = *s;
    }
    a.lead = lead;
    a
}

pub(crate) fn status(r: Result<(), CpStatus>) -> CpStatus {
    r.err().unwrap_or(CpStatus::CpOk)
}

/// `p` checked to be non-null (`CP_NULL_POINTER`) and aligned for a `T` (`CP_BAD_MEMORY`).
pub(crate) fn aligned<T>(p: *const T) -> Result<(), CpStatus> {
    match (p.is_null(), p.addr() % core::mem::align_of::<T>()) {
        (true, _) => Err(CpStatus::CpNullPointer),
        (false, 0) => Ok(()),
        (false, _) => Err(CpStatus::CpBadMemory),
    }
}

/// A required output: `CP_NULL_POINTER` when null, `CP_BAD_MEMORY` when misaligned.
pub(crate) fn out<'a, T>(p: *mut T) -> Result<&'a mut T, CpStatus> {
    aligned(p.cast_const())?;
    // SAFETY: `p` is non-null and aligned (checked) and writable for a `T` (the caller's
    // contract).
    unsafe { p.as_mut() }.ok_or(CpStatus::CpNullPointer)
}

/// A required input: `CP_NULL_POINTER` when null, `CP_BAD_MEMORY` when misaligned.
pub(crate) fn input<'a, T>(p: *const T) -> Result<&'a T, CpStatus> {
    aligned(p)?;
    // SAFETY: `p` is non-null and aligned (checked) and readable for a `T` (the caller's
    // contract); the types passed this way (floats, integers, `uint8_t` flags) have no
    // invalid bit patterns.
    unsafe { p.as_ref() }.ok_or(CpStatus::CpNullPointer)
}

/// An optional output: `None` when null, `CP_BAD_MEMORY` when misaligned.
pub(crate) fn optional_out<'a, T>(p: *mut T) -> Result<Option<&'a mut T>, CpStatus> {
    if p.is_null() { Ok(None) } else { out(p).map(Some) }
}

/// An optional input: `None` when null, `CP_BAD_MEMORY` when misaligned.
pub(crate) fn optional_input<'a, T>(p: *const T) -> Result<Option<&'a T>, CpStatus> {
    if p.is_null() { Ok(None) } else { input(p).map(Some) }
}

/// The blank learner, copied into the caller's memory from here (read-only data), so that no
/// copy of the learner is ever made on the caller's stack.
static BLANK: CoreLearner = CoreLearner::BLANK;

/// Puts a blank learner and `rng` at `place` (from `handle::place`), not yet sealed.
pub(crate) fn place_blank<'a>(place: *mut CpLearner, rng: HostRng) -> &'a mut CpLearner {
    // SAFETY: `place` is non-null, aligned, large enough and writable (`handle::place`), its
    // marker cleared; `BLANK` is a valid learner that does not overlap the caller's memory;
    // after both fields are written the `CpLearner` is valid and exclusively ours.
    unsafe {
        core::ptr::copy_nonoverlapping(&raw const BLANK, &raw mut (*place).learner, 1);
        (&raw mut (*place).rng).write(rng);
        &mut *place
    }
}

/// Version of the library linked: `(major << 16) | (minor << 8) | patch`; compare its major
/// with `CP_VERSION_MAJOR` of the header built against.
#[unsafe(no_mangle)]
pub extern "C" fn cp_version() -> u32 {
    CP_VERSION
}

/// What a status code means, as a static NUL-terminated string (any value: an unknown code
/// gives "unknown status code"). Never null.
#[unsafe(no_mangle)]
pub extern "C" fn cp_status_str(code: u32) -> *const core::ffi::c_char {
    usize::try_from(code)
        .ok()
        .and_then(|i| CpStatus::ALL.get(i))
        .map_or(c"unknown status code", |s| s.text())
        .as_ptr()
}

/// Bytes of memory a learner needs on this target (at most `CP_LEARNER_SIZE`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_learner_size() -> usize {
    size_of::<CpLearner>()
}

/// Alignment a learner's memory needs (at most `CP_LEARNER_ALIGN`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_learner_align() -> usize {
    align_of::<CpLearner>()
}

/// Fills `out` (required) with the paper's method: 20 iterations, 20 actions, 16
/// environments, alpha 0.3, the options beyond the paper off.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_options_default(out: *mut CpLearnerOptions) -> CpStatus {
    status(self::out(out).map(|o| *o = CpLearnerOptions::of(&LearnerOptions::default())))
}

/// Builds a learner in `mem` (required; `size` bytes, at least `cp_learner_size()`, aligned to
/// `cp_learner_align()`) with `options` (required), its random generator seeded from `seed`.
/// On any error `mem` holds no learner (later calls on it are `CP_BAD_MEMORY`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_init(
    mem: *mut core::ffi::c_void,
    size: usize,
    options: *const CpLearnerOptions,
    seed: u64,
) -> CpStatus {
    status((|| {
        let options = input(options)?.core()?;
        let place = handle::place::<CpLearner>(mem, size)?;
        let placed = place_blank(place, HostRng::from_u64(seed));
        placed.learner.reset(options).map_err(|e| CpStatus::of_learner(&e))?;
        handle::seal(place);
        Ok(())
    })())
}

/// Copies the options `l` (required) learns with into `out` (required): those it was built
/// with, or those of the checkpoint it was restored from.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_options(l: *const CpLearner, out: *mut CpLearnerOptions) -> CpStatus {
    status((|| {
        let o = CpLearnerOptions::of(handle::get(l)?.learner.options());
        *self::out(out)? = o;
        Ok(())
    })())
}

/// What learner `l` (required) needs next, into `out` (required); `CP_FINISHED` once
/// learning has stopped.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_next_request(l: *const CpLearner, out: *mut CpRequest) -> CpStatus {
    status((|| {
        let request = handle::get(l)?
            .learner
            .next_request::<ErrorKind>()
            .map_err(|e| CpStatus::of_learner(&e))?;
        let n = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
        let none = CpRequest {
            kind: CpRequestKind::CpRequestWork,
            count: 0,
            environment: 0,
            action: [0.0; 9],
            lead: NO_LEAD,
        };
        *self::out(out)? = match request {
            Request::Draw { count } => CpRequest {
                kind: CpRequestKind::CpRequestDraw,
                count: n(count),
                ..none
            },
            Request::Trial { environment, action } => CpRequest {
                kind: CpRequestKind::CpRequestTrial,
                environment: n(environment),
                action: flat(&action),
                lead: action.lead,
                ..none
            },
            Request::Work => none,
        };
        Ok(())
    })())
}

/// The result of the requested draw for learner `l` (required): `CP_OK`, or the fault code
/// (1-6) that prevented it (the learner asks again, up to its retries, then `CP_FAULT_STOP`).
/// `CP_INVALID_ARGUMENT` for any other code; `CP_OUT_OF_ORDER` while a trial is requested;
/// `CP_FINISHED` after learning stopped.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_submit_draw(l: *mut CpLearner, result: u32) -> CpStatus {
    status((|| {
        let l = handle::get_mut(l)?;
        let r = CpStatus::result_of_code(result)?;
        l.learner.submit_draw(r, &mut l.rng).map(drop).map_err(|e| CpStatus::of_learner(&e))
    })())
}

/// The requested trial's result for learner `l` (required): its series, `samples`
/// (0 to `CP_SAMPLES`; at least 1, all finite, when the outcome is `CP_OK`) samples of
/// (x, y, z) at `series` (required, m); the object's class (0, 1, or -1 when unknown); its outcome (`CP_OK`
/// or the fault code 1-6 that failed it); its fault counts (`faults`, optional: none).
/// Returns `CP_OUT_OF_ORDER` for another environment than the requested one or while a draw
/// or work is requested, `CP_INVALID_ARGUMENT` for a value outside its set (nothing changed),
/// `CP_FINISHED` after learning stopped. Bounded: after an action's last trial the next
/// request is `CP_REQUEST_WORK` (`cp_learner_work`).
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
        let l = handle::get_mut(l)?;
        let s = series_of(series, samples)?;
        let counts = optional_input(faults)?.copied().unwrap_or_default();
        let status = match CpStatus::result_of_code(outcome)? {
            Ok(()) if s.is_empty() || !s.is_finite() => return Err(CpStatus::CpInvalidArgument),
            Ok(()) => TrialStatus::Ok,
            Err(k) => TrialStatus::Failed(k),
        };
        let class = match class {
            -1 => None,
            0 | 1 => u8::try_from(class).ok(),
            _ => return Err(CpStatus::CpInvalidArgument),
        };
        let outcome = TrialOutcome {
            status,
            faults: counts.into(),
        };
        let env = usize::try_from(environment).unwrap_or(usize::MAX);
        l.learner
            .receive_trial(env, &s, class, outcome)
            .map(drop)
            .map_err(|e| CpStatus::of_learner(&e))
    })())
}

/// Scores the action whose trials are all in (the request `CP_REQUEST_WORK`) for learner `l`
/// (required), at most `slices` bounded slices in this call (0 does nothing; docs/budget.md
/// gives the worst case of one slice); whether the scoring is complete into `done_out`
/// (required). Returns `CP_OUT_OF_ORDER` when no action awaits scoring, and at the last slice
/// whatever the scoring gave (`CP_FAULT_STOP` after too many failed trials in a row,
/// `CP_LEARNER_ERROR`: the iteration starts again). The same bits whatever the slicing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_work(l: *mut CpLearner, slices: u32, done_out: *mut bool) -> CpStatus {
    status((|| {
        let l = handle::get_mut(l)?;
        let done = self::out(done_out)?;
        *done = false;
        let worked = l
            .learner
            .work::<ErrorKind, _>(slices, &mut l.rng)
            .map_err(|e| CpStatus::of_learner(&e));
        // The scoring is over when it completed, or ended in an error of its own.
        *done = match worked {
            Ok(w) => w != Worked::More,
            Err(s) => !matches!(s, CpStatus::CpOutOfOrder | CpStatus::CpFinished),
        };
        worked.map(drop)
    })())
}

/// A series from `3 * samples` floats at `p` (required); more than `CP_SAMPLES` samples is
/// `CP_INVALID_ARGUMENT`.
pub(crate) fn series_of(p: *const f32, samples: u32) -> Result<Series<CP_SAMPLES>, CpStatus> {
    aligned(p)?;
    let n = usize::try_from(samples).unwrap_or(usize::MAX);
    if n > CP_SAMPLES {
        return Err(CpStatus::CpInvalidArgument);
    }
    // SAFETY: `p` is non-null and points to `3 * samples` floats (caller's contract), and
    // `samples <= CP_SAMPLES`.
    let values = unsafe { core::slice::from_raw_parts(p, n.saturating_mul(3)) };
    let mut s = Series::new();
    for v in values.chunks_exact(3) {
        s.push([v[0], v[1], v[2]]).map_err(|_| CpStatus::CpInvalidArgument)?;
    }
    Ok(s)
}

/// How far learner `l` (required) is, into `out` (required).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_progress(l: *const CpLearner, out: *mut CpProgress) -> CpStatus {
    status((|| {
        let l = &handle::get(l)?.learner;
        *self::out(out)? = CpProgress {
            stopped: l.stopped().is_some(),
            iterations: u32::try_from(l.history().len()).unwrap_or(u32::MAX),
            faults: (*l.faults()).into(),
        };
        Ok(())
    })())
}

/// The best action of the last finished iteration of learner `l` (required) into `out`
/// (required); `CP_OUT_OF_ORDER` before the first iteration has finished.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_best(l: *const CpLearner, out: *mut CpLearned) -> CpStatus {
    status((|| {
        let best = handle::get(l)?.learner.last_best().ok_or(CpStatus::CpOutOfOrder)?;
        *self::out(out)? = learned_c(best);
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
        lead: b.action.lead,
        reward: b.score.reward,
        f1: b.score.f1.unwrap_or(f32::NAN),
        silhouette: b.score.silhouette,
        swapped: u8::from(b.score.swapped),
        iteration: b.iteration,
        samples: u32::try_from(b.centroids[0].len()).unwrap_or(0),
        centroids,
    }
}

/// A `CpLearned` from C as the core's, every field checked.
fn learned_of(c: &CpLearned) -> Result<Learned<CP_WAYPOINTS, CP_SAMPLES>, CpStatus> {
    let bad = CpStatus::CpInvalidArgument;
    let n = usize::try_from(c.samples).map_err(|_| bad)?;
    let f1_ok = c.f1.is_nan() || (0.0..=1.0).contains(&c.f1);
    if !(1..=CP_SAMPLES).contains(&n) || !f1_ok || !(-1.0..=1.0).contains(&c.silhouette) {
        return Err(bad);
    }
    let mut centroids = [Series::<CP_SAMPLES>::new(); 2];
    for (dst, src) in centroids.iter_mut().zip(&c.centroids) {
        for v in src.iter().take(n) {
            dst.push(*v).map_err(|_| bad)?;
        }
        if !dst.is_finite() {
            return Err(bad);
        }
    }
    Ok(Learned {
        action: action_of(&c.action, c.lead), // not read by classification
        score: causal_probe_core::score::Score {
            reward: c.reward,
            f1: (!c.f1.is_nan()).then_some(c.f1),
            silhouette: c.silhouette,
            swapped: flag(c.swapped)?,
        },
        centroids,
        clusters: 2,
        iteration: c.iteration,
    })
}

/// Which class a new object belongs to, from its series after the learned action ran on it:
/// `learned` (required, from `cp_learner_best`), `samples` samples of (x, y, z) at `series`
/// (required, as many as the centroids have), the class (0 or 1, or -1 when the classes were
/// unknown while learning) into `class_out` (required). `CP_INVALID_ARGUMENT` for a
/// `CpLearned` whose fields are out of their ranges or a series of another length.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_classify(learned: *const CpLearned, series: *const f32, samples: u32, class_out: *mut i32) -> CpStatus {
    status((|| {
        let l = learned_of(input(learned)?)?;
        let s = series_of(series, samples)?;
        let r = classify(&l, &s).map_err(|_| CpStatus::CpInvalidArgument)?;
        *out(class_out)? = r.class.map_or(-1, i32::from);
        Ok(())
    })())
}

/// `cp_classify` with all of its verdict: the class, the nearer centroid, the confidence and
/// the distance to each centroid into `out` (required). The same arguments and errors as
/// `cp_classify`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_classify_detail(
    learned: *const CpLearned,
    series: *const f32,
    samples: u32,
    out_: *mut CpClassification,
) -> CpStatus {
    status((|| {
        let l = learned_of(input(learned)?)?;
        let s = series_of(series, samples)?;
        let r = classify(&l, &s).map_err(|_| CpStatus::CpInvalidArgument)?;
        *out(out_)? = CpClassification {
            class_id: r.class.map_or(-1, i32::from),
            cluster: u32::from(r.cluster != 0),
            confidence: r.confidence,
            distances: r.distances,
        };
        Ok(())
    })())
}
