//! Proposed first actions through the C API: they are the first actions requested, and every
//! refused call changes nothing.
use super::*;
use causal_probe_core::face::{FaceGeometry, face_pushes};
use causal_probe_core::trajectory::Action;

const START: [f32; 3] = [1.0, 0.0, 0.3];

/// The first trial `l` requests after its first draw.
fn first_trial(l: *mut CpLearner) -> CpRequest {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut q = core::mem::MaybeUninit::<CpRequest>::uninit();
        assert_eq!(cp_learner_next_request(l, q.as_mut_ptr()), CpStatus::CpOk);
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOk);
        assert_eq!(cp_learner_next_request(l, q.as_mut_ptr()), CpStatus::CpOk);
        q.assume_init()
    }
}

fn searched() -> CpLearnerOptions {
    CpLearnerOptions {
        search_lead: 1,
        ..small_options()
    }
}

#[test]
fn face_pushes_are_the_first_actions_requested() {
    let mut lm = mem::<CP_LEARNER_SIZE>(0);
    let o = searched();
    let l = learner(&mut lm, &o);
    let mut proposed = 0u32;
    // SAFETY: every pointer is valid for what the call reads or writes.
    let s = unsafe { cp_learner_propose_face(l, START.as_ptr(), OBJECT.as_ptr(), 0.125, &mut proposed) };
    assert_eq!(s, CpStatus::CpOk);
    let first = o.first_actions.max(o.actions) as usize;
    assert_eq!(proposed as usize, first.min(CP_MAX_FACE_PUSHES));
    let mut want = [Action::<3>::default(); 1];
    // SAFETY: `l` is a live learner built above.
    let cem = unsafe { &(*l).learner }.options().cem;
    let g = FaceGeometry {
        start: START,
        object: OBJECT,
        half_extent: 0.125,
    };
    face_pushes(&g, &cem, &mut want).unwrap();
    let q = first_trial(l);
    assert_eq!(
        (q.kind, q.action, q.lead),
        (CpRequestKind::CpRequestTrial, crate::api::flat(&want[0]), want[0].lead)
    );
    // SAFETY: as above.
    let late = unsafe { cp_learner_propose_face(l, START.as_ptr(), OBJECT.as_ptr(), 0.125, &mut proposed) };
    assert_eq!(late, CpStatus::CpOutOfOrder, "after the first draw");
}

#[test]
fn any_proposed_action_is_requested_first() {
    let mut lm = mem::<CP_LEARNER_SIZE>(0);
    let l = learner(&mut lm, &searched());
    let lead = [0.005f32];
    // SAFETY: `ACTION` holds 9 floats, `lead` 1.
    assert_eq!(unsafe { cp_learner_propose(l, ACTION.as_ptr(), lead.as_ptr(), 1) }, CpStatus::CpOk);
    let q = first_trial(l);
    assert_eq!((q.action, q.lead), (ACTION, 0.005));
}

#[test]
fn refused_proposals_change_nothing() {
    let mut lm = mem::<CP_LEARNER_SIZE>(0);
    let l = learner(&mut lm, &searched());
    let before = checkpoint(l);
    let (nan, wide) = ([f32::NAN, 0.0, 0.1], [0.6f32; 9]);
    let leads = [0.005f32; 2];
    let mut n = 0u32;
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let face = |start: *const f32, object: *const f32, half: f32, out: *mut u32| cp_learner_propose_face(l, start, object, half, out);
        assert_eq!(face(core::ptr::null(), OBJECT.as_ptr(), 0.125, &mut n), CpStatus::CpNullPointer);
        assert_eq!(face(START.as_ptr(), nan.as_ptr(), 0.125, &mut n), CpStatus::CpInvalidArgument);
        assert_eq!(face(START.as_ptr(), OBJECT.as_ptr(), -1.0, &mut n), CpStatus::CpInvalidArgument);
        assert_eq!(
            face(START.as_ptr(), START.as_ptr(), 0.125, &mut n),
            CpStatus::CpInvalidArgument,
            "under the start"
        );
        let inside: *mut u32 = l.cast::<u8>().add(64).cast();
        assert_eq!(
            face(START.as_ptr(), OBJECT.as_ptr(), 0.125, inside),
            CpStatus::CpBadMemory,
            "an output over the handle"
        );
        assert_eq!(
            cp_learner_propose(l, wide.as_ptr(), leads.as_ptr(), 1),
            CpStatus::CpInvalidArgument,
            "outside the box"
        );
        let big = 1 + CP_MAX_PROPOSED as u32;
        assert_eq!(
            cp_learner_propose(l, ACTION.as_ptr(), leads.as_ptr(), big),
            CpStatus::CpInvalidArgument
        );
        assert_eq!(cp_learner_propose(l, core::ptr::null(), leads.as_ptr(), 1), CpStatus::CpNullPointer);
        assert_eq!(
            cp_learner_propose(core::ptr::null_mut(), ACTION.as_ptr(), leads.as_ptr(), 1),
            CpStatus::CpNullPointer
        );
    }
    assert_eq!(n, 0);
    assert_eq!(checkpoint(l), before, "nothing changed");
}
