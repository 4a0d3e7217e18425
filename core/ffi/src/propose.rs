//! Proposed actions for the first iteration: any the host chooses, or the face pushes of an
//! object where the rover sees it (docs/integration.md, "Proposed first actions").

use crate::api::{CpLearner, action_of, aligned, optional_out, status};
use crate::handle;
use crate::types::*;
use causal_probe_core::face::{FaceGeometry, MAX_FACE_PUSHES};
use causal_probe_core::learner::ProposeError;
use causal_probe_core::trajectory::Action;
use core::mem::size_of;

/// Most actions one `cp_learner_propose` call takes (the first iteration's capacity).
pub const CP_MAX_PROPOSED: usize = CP_ACTIONS;

/// The status of a proposal `learner` refused: `CP_FINISHED` after learning stopped,
/// `CP_OUT_OF_ORDER` once the first iteration's actions are drawn, `CP_INVALID_ARGUMENT` for too
/// many, an entry outside its box or a bad face geometry.
fn refusal(learner: &CoreLearner, e: ProposeError) -> CpStatus {
    match e {
        ProposeError::Started if learner.stopped().is_some() => CpStatus::CpFinished,
        ProposeError::Started => CpStatus::CpOutOfOrder,
        ProposeError::TooMany { .. } | ProposeError::OutOfBox { .. } | ProposeError::Face(_) => CpStatus::CpInvalidArgument,
    }
}

/// Proposes `count` actions for the first iteration of learner `l` (required): action `i` is
/// the 9 displacements at `actions + 9 i` (m) and the contact lead `leads[i]` (rad; `INFINITY`
/// stiff). Both arrays are required unless `count` is 0 (which withdraws a proposal). They
/// are scored as the first iteration's first actions; the rest are drawn as usual.
/// `CP_OUT_OF_ORDER` once the first iteration's actions are drawn, `CP_FINISHED` after
/// learning stopped; `CP_INVALID_ARGUMENT` for more actions than the first iteration has or
/// an entry outside its box (every displacement in the action box, the lead in the lead box
/// when it is searched, stiff when not). Nothing is changed on an error.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_propose(l: *mut CpLearner, actions: *const f32, leads: *const f32, count: u32) -> CpStatus {
    status((|| {
        let n = usize::try_from(count).unwrap_or(usize::MAX);
        if n > CP_MAX_PROPOSED {
            handle::get_mut(l)?;
            return Err(CpStatus::CpInvalidArgument);
        }
        // Copied before the handle is taken: the arrays may lie anywhere, even over it.
        let mut proposal = [Action::<CP_WAYPOINTS>::default(); CP_MAX_PROPOSED];
        if n > 0 {
            aligned(actions)?;
            aligned(leads)?;
            // SAFETY: both are non-null and aligned, and point to `9 count` and `count` floats
            // (caller's contract), with `count <= CP_MAX_PROPOSED`.
            let (steps, leads) = unsafe {
                (
                    core::slice::from_raw_parts(actions, n.saturating_mul(9)),
                    core::slice::from_raw_parts(leads, n),
                )
            };
            for ((slot, v), lead) in proposal.iter_mut().zip(steps.chunks_exact(9)).zip(leads) {
                let v: &[f32; 9] = v.try_into().map_err(|_| CpStatus::CpInvalidArgument)?;
                *slot = action_of(v, *lead);
            }
        }
        let l = handle::get_mut(l)?;
        l.learner
            .propose(proposal.get(..n).unwrap_or(&[]))
            .map(drop)
            .map_err(|e| refusal(&l.learner, e))
    })())
}

/// Proposes the face pushes (`causal_probe_core::face`) of an object for the first iteration
/// of learner `l` (required): the end effector's start `start` (3 floats, m, required), the
/// object's centre `object` (3 floats, m, required), half its extent along the push
/// `half_extent` (m, finite and positive); as many as the first iteration holds, at most
/// `CP_MAX_FACE_PUSHES`. Writes how many into `proposed_out` (optional). Status as
/// `cp_learner_propose`, and `CP_INVALID_ARGUMENT` for a non-finite coordinate or extent, or
/// an object under the start. Nothing is changed on an error.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_learner_propose_face(
    l: *mut CpLearner,
    start: *const f32,
    object: *const f32,
    half_extent: f32,
    proposed_out: *mut u32,
) -> CpStatus {
    status((|| {
        let point = |p: *const f32| -> Result<[f32; 3], CpStatus> {
            aligned(p)?;
            // SAFETY: non-null and aligned, pointing to 3 floats (caller's contract).
            let v = unsafe { core::slice::from_raw_parts(p, 3) };
            Ok([v[0], v[1], v[2]])
        };
        let geometry = FaceGeometry {
            start: point(start)?,
            object: point(object)?,
            half_extent,
        };
        handle::disjoint(proposed_out.cast(), size_of::<u32>(), l.cast_const().cast(), size_of::<CpLearner>())?;
        let l = handle::get_mut(l)?;
        let n = l.learner.propose_face(&geometry).map_err(|e| refusal(&l.learner, e))?;
        if let Some(o) = optional_out(proposed_out)? {
            *o = u32::try_from(n).unwrap_or(u32::MAX);
        }
        Ok(())
    })())
}

/// Most face pushes `cp_learner_propose_face` proposes.
pub const CP_MAX_FACE_PUSHES: usize = 20;

const _: () = assert!(CP_MAX_FACE_PUSHES == MAX_FACE_PUSHES);
