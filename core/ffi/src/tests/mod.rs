//! The C API called as C calls it, through raw pointers: the regression tests of the
//! integrator's review, each named after the defect it pins down. Here the helpers: a host
//! with a kinematic arm and a fixed object, caller memory, every call on a handle.
extern crate std;

use crate::*;
use core::ffi::c_void;
use std::boxed::Box;
use std::vec::Vec;

mod calibrated;
mod calibration;
mod calls;
mod handles;
mod propose;

/// Caller memory, 16-byte aligned, as a C host declares it.
#[repr(C, align(16))]
struct Mem<const B: usize>([u8; B]);

type LearnerMem = Mem<CP_LEARNER_SIZE>;
type TrialMem = Mem<CP_TRIAL_SIZE>;

fn mem<const B: usize>(fill: u8) -> Box<Mem<B>> {
    Box::new(Mem([fill; B]))
}

fn small_options() -> CpLearnerOptions {
    let mut o = CpLearnerOptions {
        iterations: 0,
        actions: 0,
        environments: 0,
        first_actions: 0,
        rescore: 0,
        alpha: 0.0,
        keep_best: 0,
        hold_when_uninformative: 0,
        search_lead: 0,
        lead_low: 0.0,
        lead_high: 0.0,
        reward_within_groups: 0,
    };
    // SAFETY: `o` is writable.
    assert_eq!(unsafe { cp_learner_options_default(&mut o) }, CpStatus::CpOk);
    o.iterations = 2;
    o.actions = 3;
    o.environments = 4;
    o
}

fn learner(m: &mut LearnerMem, o: &CpLearnerOptions) -> *mut CpLearner {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let p: *mut c_void = m.0.as_mut_ptr().cast();
        assert_eq!(cp_learner_init(p, CP_LEARNER_SIZE, o, 7), CpStatus::CpOk);
        p.cast()
    }
}

/// A kinematic host: the arm is where it was commanded; the object stays put. Passes the
/// object only when the API asks for it. Returns the tick status that ended the trial.
fn run_trial(t: *mut CpTrial, object: [f32; 3]) -> CpStatus {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut cmd = [0.0f32; 3];
        let s = cp_trial_begin(t, object.as_ptr(), 0, cmd.as_mut_ptr());
        if s != CpStatus::CpOk {
            return s;
        }
        for _ in 0..10_000 {
            let mut wants = false;
            assert_eq!(cp_trial_wants_object(t, &mut wants), CpStatus::CpOk);
            let input = CpTickInput {
                object_status: if wants { 0 } else { 0xDEAD },
                ..tick_input(cmd, if wants { object } else { [f32::NAN; 3] })
            };
            let mut out = tick_output();
            let s = cp_trial_tick(t, &input, &mut out);
            if s != CpStatus::CpOk || out.done {
                return s;
            }
            cmd = out.command;
        }
        panic!("the trial did not end");
    }
}

const ACTION: [f32; 9] = [0.1, 0.0, -0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.1];

/// A measured 1/240 s period at `angles`, with the object at `object`.
fn tick_input(angles: [f32; 3], object: [f32; 3]) -> CpTickInput {
    CpTickInput {
        period: 1.0 / 240.0,
        period_measured: 1,
        angles,
        rates: [0.0; 3],
        object,
        object_status: 0,
    }
}

/// An output to be written.
fn tick_output() -> CpTickOutput {
    CpTickOutput {
        done: false,
        command: [0.0; 3],
    }
}
const OBJECT: [f32; 3] = [1.4, 0.0, 0.125];

fn trial(m: &mut TrialMem) -> *mut CpTrial {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut start = [0.0f32; 3];
        let p: *mut c_void = m.0.as_mut_ptr().cast();
        assert_eq!(
            cp_trial_start(p, CP_TRIAL_SIZE, ACTION.as_ptr(), f32::INFINITY, 1, start.as_mut_ptr()),
            CpStatus::CpOk
        );
        p.cast()
    }
}

fn series(t: *const CpTrial) -> (Vec<f32>, u32, u32, CpFaultCounts) {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut buf = std::vec![0.0f32; 3 * CP_SAMPLES];
        let (mut n, mut outcome, mut faults) = (0u32, 99u32, CpFaultCounts::default());
        let s = cp_trial_series(t, buf.as_mut_ptr(), CP_SAMPLES as u32, &mut n, &mut outcome, &mut faults);
        assert_eq!(s, CpStatus::CpOk);
        (buf, n, outcome, faults)
    }
}

/// Every call that takes a handle, on `l` and `t`: each status.
fn every_handle_call(l: *mut CpLearner, t: *mut CpTrial) -> [CpStatus; 17] {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut request = CpRequest {
            kind: CpRequestKind::CpRequestDraw,
            count: 0,
            environment: 0,
            action: [0.0; 9],
            lead: 0.0,
        };
        let mut o = small_options();
        let mut progress = CpProgress {
            stopped: false,
            iterations: 0,
            faults: CpFaultCounts::default(),
        };
        let mut best = core::mem::MaybeUninit::<CpLearned>::zeroed();
        let mut buf = std::vec![0u8; CP_CHECKPOINT_SIZE];
        let (mut written, s3, mut f3, mut wants) = (0usize, [0.0f32; 150], [0.0f32; 3], false);
        let (mut n, mut outcome, mut faults) = (0u32, 0u32, CpFaultCounts::default());
        let input = tick_input([0.0; 3], OBJECT);
        let mut out = tick_output();
        let mut s150 = [0.0f32; 150];
        [
            cp_learner_next_request(l, &mut request),
            cp_learner_options(l, &mut o),
            cp_learner_progress(l, &mut progress),
            cp_learner_best(l, best.as_mut_ptr()),
            cp_learner_checkpoint(l, buf.as_mut_ptr(), buf.len(), &mut written),
            cp_learner_submit_draw(l, 0),
            cp_learner_submit_trial(l, 0, s3.as_ptr(), 50, 0, 0, core::ptr::null()),
            cp_trial_wants_object(t, &mut wants),
            cp_trial_hold(t, f3.as_mut_ptr()),
            cp_trial_series(t, s150.as_mut_ptr(), 50, &mut n, &mut outcome, &mut faults),
            cp_trial_begin(t, OBJECT.as_ptr(), 0, f3.as_mut_ptr()),
            cp_trial_tick(t, &input, &mut out),
            cp_trial_retry(t, f3.as_mut_ptr()),
            cp_learner_next_request(l, &mut request),
            cp_trial_wants_object(t, &mut wants),
            cp_learner_progress(l, &mut progress),
            cp_learner_work(l, 1, &mut wants),
        ]
    }
}

/// Answers `l`'s requests with a kinematic host for `steps` requests (or to the end).
fn learn(l: *mut CpLearner, tm: &mut TrialMem, steps: usize) -> usize {
    learn_sliced(l, tm, steps, 1)
}

/// As [`learn`], with `slices` slices per `cp_learner_work`.
fn learn_sliced(l: *mut CpLearner, tm: &mut TrialMem, steps: usize, slices: u32) -> usize {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        for done in 0..steps {
            let mut q = core::mem::MaybeUninit::<CpRequest>::uninit();
            match cp_learner_next_request(l, q.as_mut_ptr()) {
                CpStatus::CpOk => {}
                CpStatus::CpFinished => return done,
                s => panic!("{s:?}"),
            }
            // SAFETY: written by the call above on CP_OK.
            let q = q.assume_init();
            match q.kind {
                CpRequestKind::CpRequestDraw => {
                    assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOk);
                    continue;
                }
                CpRequestKind::CpRequestWork => {
                    let mut done = false;
                    let mut buf = [0u8; CP_CHECKPOINT_SIZE];
                    let s = cp_learner_checkpoint(l, buf.as_mut_ptr(), buf.len(), core::ptr::null_mut());
                    assert_eq!(s, CpStatus::CpOutOfOrder, "no checkpoint mid-scoring");
                    assert_eq!(cp_learner_work(l, slices, &mut done), CpStatus::CpOk);
                    continue;
                }
                CpRequestKind::CpRequestTrial => {}
            }
            let mut start = [0.0f32; 3];
            let p: *mut c_void = tm.0.as_mut_ptr().cast();
            assert_eq!(
                cp_trial_start(
                    p,
                    CP_TRIAL_SIZE,
                    q.action.as_ptr(),
                    q.lead,
                    u64::from(q.environment),
                    start.as_mut_ptr()
                ),
                CpStatus::CpOk
            );
            let x = 1.4 + 0.01 * (q.environment % 2) as f32;
            assert_eq!(run_trial(p.cast(), [x, 0.0, 0.125]), CpStatus::CpOk);
            let (buf, n, outcome, faults) = series(p.cast());
            let class = (q.environment % 2) as i32;
            assert_eq!(
                cp_learner_submit_trial(l, q.environment, buf.as_ptr(), n, class, outcome, &faults),
                CpStatus::CpOk
            );
        }
        steps
    }
}

/// Finishes the scoring in progress, if any.
fn settle(l: *mut CpLearner) {
    let mut done = false;
    // SAFETY: `l` is a live learner; `done` is writable.
    while !done && unsafe { cp_learner_work(l, 1, &mut done) } == CpStatus::CpOk {}
}

fn checkpoint(l: *const CpLearner) -> Vec<u8> {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut buf = std::vec![0u8; CP_CHECKPOINT_SIZE];
        let mut written = 0;
        assert_eq!(cp_learner_checkpoint(l, buf.as_mut_ptr(), buf.len(), &mut written), CpStatus::CpOk);
        assert_eq!(written, CP_CHECKPOINT_SIZE);
        buf
    }
}

/// The rest of a begun trial with a kinematic host.
fn run_after_begin(t: *mut CpTrial, mut cmd: [f32; 3]) -> CpStatus {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        loop {
            let mut wants = false;
            assert_eq!(cp_trial_wants_object(t, &mut wants), CpStatus::CpOk);
            let input = tick_input(cmd, OBJECT);
            let mut out = tick_output();
            let s = cp_trial_tick(t, &input, &mut out);
            if s != CpStatus::CpOk || out.done {
                return s;
            }
            cmd = out.command;
        }
    }
}
