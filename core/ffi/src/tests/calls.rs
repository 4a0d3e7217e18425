//! The values and the order of calls: what is refused, and with which code.
use super::*;
use core::ffi::c_void;

#[test]
fn regression_wants_object_is_answered_before_the_tick_and_a_literal_host_learns() {
    let mut m = mem::<CP_TRIAL_SIZE>(0);
    let t = trial(&mut m);
    assert_eq!(run_trial(t, OBJECT), CpStatus::CpOk);
    let (_, n, outcome, faults) = series(t);
    assert_eq!((n, outcome, faults), (50, 0, CpFaultCounts::default()));
}

#[test]
fn regression_codes_flags_and_classes_outside_their_sets_are_refused() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let (mut lm, mut tm) = (mem::<CP_LEARNER_SIZE>(0), mem::<CP_TRIAL_SIZE>(0));
        let o = small_options();
        let mut bad_flag = o;
        bad_flag.keep_best = 2;
        let p: *mut c_void = lm.0.as_mut_ptr().cast();
        assert_eq!(cp_learner_init(p, CP_LEARNER_SIZE, &bad_flag, 1), CpStatus::CpInvalidConfig);
        let l = learner(&mut lm, &o);
        assert_eq!(cp_learner_submit_draw(l, 99), CpStatus::CpInvalidArgument);
        assert_eq!(cp_learner_submit_draw(l, 7), CpStatus::CpInvalidArgument, "not a fault code");
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOk);
        let s = [1.4f32, 0.0, 0.125].repeat(50);
        let before = checkpoint(l);
        for (class, outcome) in [(7, 0), (-5, 0), (0, 99), (0, 7)] {
            assert_eq!(
                cp_learner_submit_trial(l, 0, s.as_ptr(), 50, class, outcome, core::ptr::null()),
                CpStatus::CpInvalidArgument,
                "class {class} outcome {outcome}"
            );
        }
        let mut nan = s.clone();
        nan[4] = f32::NAN;
        assert_eq!(
            cp_learner_submit_trial(l, 0, nan.as_ptr(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpInvalidArgument
        );
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 51, 0, 0, core::ptr::null()),
            CpStatus::CpInvalidArgument
        );
        assert_eq!(checkpoint(l), before, "a refused argument changes nothing");
        // The trial: a bad flag or (on a sample tick) a bad status code changes nothing either.
        let t = trial(&mut tm);
        let mut cmd = [0.0f32; 3];
        assert_eq!(
            cp_trial_begin(t, OBJECT.as_ptr(), 42, cmd.as_mut_ptr()),
            CpStatus::CpInvalidArgument
        );
        assert_eq!(cp_trial_begin(t, OBJECT.as_ptr(), 0, cmd.as_mut_ptr()), CpStatus::CpOk);
        let mut input = CpTickInput {
            period_measured: 2,
            ..tick_input(cmd, OBJECT)
        };
        let mut out = tick_output();
        assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpInvalidArgument);
        input.period_measured = 1;
        assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpOk, "the trial went on");
        // A learned action with a flag of 2 is refused by classification.
        let mut learned = core::mem::MaybeUninit::<CpLearned>::zeroed();
        // SAFETY: all-zero bytes are a valid `CpLearned` (floats, integers, a u8 flag).
        let mut learned = *learned.as_mut_ptr();
        learned.samples = 50;
        learned.swapped = 2;
        let mut class = 5;
        assert_eq!(cp_classify(&learned, s.as_ptr(), 50, &mut class), CpStatus::CpInvalidArgument);
        learned.swapped = 1;
        assert_eq!(cp_classify(&learned, s.as_ptr(), 50, &mut class), CpStatus::CpOk);
    }
}

#[test]
fn the_detailed_verdict_names_the_cluster_its_class_and_the_confidence() {
    let s: Vec<f32> = (0..150).map(|i| 0.01 * i as f32).collect();
    let mut learned = core::mem::MaybeUninit::<CpLearned>::zeroed();
    // SAFETY: all-zero bytes are a valid `CpLearned` (floats, integers, a u8 flag).
    let mut learned = unsafe { *learned.as_mut_ptr() };
    (learned.samples, learned.swapped) = (50, 1);
    for (dst, src) in learned.centroids[1].iter_mut().zip(s.chunks(3)) {
        dst.copy_from_slice(src);
    }
    let mut got = CpClassification::default();
    // SAFETY: every pointer is valid for what the call reads or writes, or null where tested.
    unsafe {
        assert_eq!(cp_classify_detail(&learned, s.as_ptr(), 50, &mut got), CpStatus::CpOk);
        assert_eq!((got.cluster, got.class_id, got.confidence, got.distances[1]), (1, 0, 1.0, 0.0));
        let mut class = 7;
        assert_eq!(cp_classify(&learned, s.as_ptr(), 50, &mut class), CpStatus::CpOk);
        assert_eq!(class, got.class_id, "the same verdict as cp_classify");
        assert_eq!(
            cp_classify_detail(&learned, s.as_ptr(), 50, core::ptr::null_mut()),
            CpStatus::CpNullPointer
        );
        learned.f1 = f32::NAN;
        assert_eq!(cp_classify_detail(&learned, s.as_ptr(), 50, &mut got), CpStatus::CpOk);
        assert_eq!(got.class_id, -1, "no classes while learning");
    }
}

#[test]
fn regression_one_misuse_one_code() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let (mut lm, mut tm) = (mem::<CP_LEARNER_SIZE>(0), mem::<CP_TRIAL_SIZE>(0));
        let l = learner(&mut lm, &small_options());
        let s = [1.4f32, 0.0, 0.125].repeat(50);
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpOutOfOrder
        );
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOk);
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOutOfOrder, "a draw twice");
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpOk
        );
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpOutOfOrder,
            "a trial twice"
        );
        // Learning to the end: every submission after it is CP_FINISHED.
        learn(l, &mut tm, 10_000);
        let mut progress = core::mem::MaybeUninit::<CpProgress>::uninit();
        assert_eq!(cp_learner_progress(l, progress.as_mut_ptr()), CpStatus::CpOk);
        // SAFETY: written on CP_OK.
        assert!(progress.assume_init().stopped);
        let before = checkpoint(l);
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpFinished);
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpFinished
        );
        assert_eq!(checkpoint(l), before);
        // The trial: a tick before begin is out of order and leaves the trial usable; a tick
        // after the end is CP_FINISHED.
        let t = trial(&mut tm);
        let input = tick_input([0.0; 3], OBJECT);
        let mut out = tick_output();
        assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpOutOfOrder);
        assert_eq!(run_trial(t, OBJECT), CpStatus::CpOk);
        assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpFinished);
        let mut cmd = [0.0f32; 3];
        assert_eq!(cp_trial_begin(t, OBJECT.as_ptr(), 0, cmd.as_mut_ptr()), CpStatus::CpFinished);
    }
}

#[test]
fn regression_series_mid_trial_or_into_a_short_buffer_is_refused_and_says_so() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        let mut tm = mem::<CP_TRIAL_SIZE>(0);
        let t = trial(&mut tm);
        let mut buf = [0.0f32; 3 * CP_SAMPLES];
        let (mut n, mut outcome) = (0u32, 0u32);
        let series = |t, buf: &mut [f32; 150], cap, n: &mut u32, outcome: &mut u32| {
            cp_trial_series(t, buf.as_mut_ptr(), cap, n, outcome, core::ptr::null_mut())
        };
        assert_eq!(series(t, &mut buf, 50, &mut n, &mut outcome), CpStatus::CpOutOfOrder);
        assert_eq!(run_trial(t, OBJECT), CpStatus::CpOk);
        assert_eq!(series(t, &mut buf, 49, &mut n, &mut outcome), CpStatus::CpBufferTooSmall);
        assert_eq!(n, 50, "the number needed");
        assert!(buf.iter().all(|v| *v == 0.0), "nothing written");
        assert_eq!(series(t, &mut buf, 50, &mut n, &mut outcome), CpStatus::CpOk);
        let mut ck = [0u8; 16];
        let (mut lm, mut w) = (mem::<CP_LEARNER_SIZE>(0), 0usize);
        let l = learner(&mut lm, &small_options());
        assert_eq!(
            cp_learner_checkpoint(l, ck.as_mut_ptr(), ck.len(), &mut w),
            CpStatus::CpBufferTooSmall
        );
    }
}

#[test]
fn regression_a_period_of_zero_negative_or_nan_is_a_timeout_fault_and_retries_are_counted() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        for period in [0.0, -0.004, f32::NAN] {
            let mut tm = mem::<CP_TRIAL_SIZE>(0);
            let t = trial(&mut tm);
            let mut cmd = [0.0f32; 3];
            assert_eq!(cp_trial_begin(t, OBJECT.as_ptr(), 0, cmd.as_mut_ptr()), CpStatus::CpOk);
            let input = CpTickInput {
                period,
                ..tick_input(cmd, OBJECT)
            };
            let mut out = tick_output();
            assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpTimeout, "period {period}");
            let mut start = [0.0f32; 3];
            for _ in 0..CP_TRIAL_RETRIES {
                assert_eq!(cp_trial_retry(t, start.as_mut_ptr()), CpStatus::CpOk);
                assert_eq!(cp_trial_begin(t, OBJECT.as_ptr(), 0, cmd.as_mut_ptr()), CpStatus::CpOk);
                let input = CpTickInput { angles: cmd, ..input };
                assert_eq!(cp_trial_tick(t, &input, &mut out), CpStatus::CpTimeout);
            }
            assert_eq!(cp_trial_retry(t, start.as_mut_ptr()), CpStatus::CpFinished, "retries spent");
            let (_, _, outcome, faults) = series(t);
            assert_eq!(outcome, CpStatus::CpTimeout as u32);
            assert_eq!((faults.timeout, faults.retries, faults.failed_trials), (3, 2, 1));
        }
    }
}

#[test]
fn regression_a_non_finite_or_far_start_reading_is_counted() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // for what its documentation says the call reads or writes.
    unsafe {
        for (object, count) in [([f32::NAN, 0.0, 0.125], (1, 0)), ([1e30, 0.0, 0.125], (0, 1))] {
            let mut tm = mem::<CP_TRIAL_SIZE>(0);
            let t = trial(&mut tm);
            let mut cmd = [0.0f32; 3];
            assert_eq!(cp_trial_begin(t, object.as_ptr(), 0, cmd.as_mut_ptr()), CpStatus::CpOk);
            let mut start = [0.0f32; 3];
            assert_eq!(
                cp_trial_retry(t, start.as_mut_ptr()),
                CpStatus::CpOutOfOrder,
                "not ended by a fault"
            );
            assert_eq!(run_after_begin(t, cmd), CpStatus::CpOk, "the trial goes on without a reference");
            let (_, n, outcome, faults) = series(t);
            assert_eq!(
                (n, outcome, faults.non_finite, faults.out_of_range, faults.failed_trials),
                (50, 0, count.0, count.1, 0)
            );
        }
    }
}

#[test]
fn fault_codes_are_the_core_kinds_in_order_both_ways() {
    use causal_probe_core::hal::ErrorKind;
    for (i, kind) in ErrorKind::ALL.iter().enumerate() {
        let status = CpStatus::of_kind(*kind);
        assert_eq!(status as usize, i + 1, "{kind:?}");
        let back = CpStatus::result_of_code(status as u32);
        if kind.is_config() {
            assert_eq!(back, Err(CpStatus::CpInvalidArgument), "a host never passes a configuration kind");
        } else {
            assert_eq!(back, Ok(Err(*kind)));
        }
    }
    assert_eq!(CpStatus::result_of_code(0), Ok(Ok(())));
}

#[test]
fn regression_a_misaligned_argument_pointer_is_bad_memory_not_undefined_behaviour() {
    // SAFETY: every pointer passed below is null where the call allows it, or valid
    // (if misaligned on purpose) for what its documentation says the call reads or writes.
    unsafe {
        let mut raw = [0u64; 64];
        let odd = raw.as_mut_ptr().cast::<u8>().wrapping_add(1);
        let (mut lm, mut tm) = (mem::<CP_LEARNER_SIZE>(0), mem::<CP_TRIAL_SIZE>(0));
        let p: *mut c_void = lm.0.as_mut_ptr().cast();
        assert_eq!(cp_learner_init(p, CP_LEARNER_SIZE, odd.cast(), 1), CpStatus::CpBadMemory);
        let l = learner(&mut lm, &small_options());
        assert_eq!(cp_learner_next_request(l, odd.cast()), CpStatus::CpBadMemory);
        assert_eq!(cp_learner_progress(l, odd.cast()), CpStatus::CpBadMemory);
        assert_eq!(cp_learner_submit_draw(l, 0), CpStatus::CpOk);
        let s = [1.4f32, 0.0, 0.125].repeat(50);
        assert_eq!(
            cp_learner_submit_trial(l, 0, odd.cast(), 50, 0, 0, core::ptr::null()),
            CpStatus::CpBadMemory
        );
        assert_eq!(
            cp_learner_submit_trial(l, 0, s.as_ptr(), 50, 0, 0, odd.cast()),
            CpStatus::CpBadMemory
        );
        let t = trial(&mut tm);
        assert_eq!(cp_trial_hold(t, odd.cast()), CpStatus::CpBadMemory);
        assert_eq!(cp_trial_tick(t, odd.cast(), tick_output_ptr()), CpStatus::CpBadMemory);
        let mut ck = std::vec![0u8; CP_CHECKPOINT_SIZE];
        assert_eq!(
            cp_learner_checkpoint(l, ck.as_mut_ptr(), ck.len(), odd.cast()),
            CpStatus::CpBadMemory
        );
        assert_eq!(cp_forward_kinematics(odd.cast(), odd.cast()), CpStatus::CpBadMemory);
    }
}

/// A writable tick output that outlives the call.
fn tick_output_ptr() -> *mut CpTickOutput {
    std::boxed::Box::leak(std::boxed::Box::new(tick_output()))
}
