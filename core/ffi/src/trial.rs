//! The host-driven trial: the reference arm, plan and execution options, advanced once per
//! control period by the host.

use crate::api::{action_of, place};
use crate::rng::HostRng;
use crate::types::{CP_SAMPLES, CP_WAYPOINTS, CpFaultCounts, CpStatus};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{self, JointState};
use causal_probe_core::trajectory::TrialPlan;
use causal_probe_core::trial::{ExecOptions, Executor, Step, TickInput, TrialError, TrialMachine};
use core::convert::Infallible;
use core::mem::{align_of, size_of};

/// One host-driven trial and its sensor-noise generator, in memory the caller provides.
pub struct CpTrial {
    machine: TrialMachine<CP_WAYPOINTS, CP_SAMPLES>,
    noise: HostRng,
    faults: FaultCounts,
    last: CpStatus,
}

/// What the host measured in one control period.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpTickInput {
    /// The measured length of the period (s); 0 or less when not measured.
    pub period: f32,
    /// Joint angles (azimuth, shoulder, elbow), rad.
    pub angles: [f32; 3],
    /// Joint rates, rad/s.
    pub rates: [f32; 3],
    /// The object's centre (m), read when `cp_trial_wants_object` said so.
    pub object: [f32; 3],
    /// `CP_OK`, or the `CpStatus` code of the fault that prevented reading the object.
    pub object_status: u32,
}

/// What the host does next.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpTickOutput {
    /// The trial is over: its series is complete (`cp_trial_series`).
    pub done: bool,
    /// Otherwise: command these joint angles (rad), then wait one control period.
    pub command: [f32; 3],
}

fn trial_error(e: &TrialError<Infallible>) -> CpStatus {
    match e {
        TrialError::OutOfOrder => CpStatus::CpOutOfOrder,
        e => CpStatus::of_kind(hal::Error::kind(e)),
    }
}

fn trial_mut<'a>(t: *mut CpTrial) -> Result<&'a mut CpTrial, CpStatus> {
    // SAFETY: `t` is null (refused) or was initialised by `cp_trial_start`.
    unsafe { t.as_mut() }.ok_or(CpStatus::CpNullPointer)
}

fn out3<'a>(p: *mut f32) -> Result<&'a mut [f32; 3], CpStatus> {
    // SAFETY: `p` is null (refused) or points to 3 writable floats (caller's contract).
    unsafe { p.cast::<[f32; 3]>().as_mut() }.ok_or(CpStatus::CpNullPointer)
}

fn status(r: Result<(), CpStatus>) -> CpStatus {
    r.err().unwrap_or(CpStatus::CpOk)
}

/// Where the reference arm puts the end-effector centre (3 floats, m) at `angles` (3 floats,
/// rad): forward kinematics, for hosts and simulations.
///
/// # Safety
/// `angles` is null or points to 3 floats; `out` is null or points to 3 writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_forward_kinematics(angles: *const f32, out: *mut f32) -> CpStatus {
    status((|| {
        // SAFETY: null (refused) or 3 readable floats.
        let q = unsafe { angles.cast::<[f32; 3]>().as_ref() }.ok_or(CpStatus::CpNullPointer)?;
        let p = ArmModel::default().forward(q);
        *out3(out)? = [p.x, p.y, p.z];
        Ok(())
    })())
}

/// Bytes of memory a trial needs.
#[unsafe(no_mangle)]
pub extern "C" fn cp_trial_size() -> usize {
    size_of::<CpTrial>()
}

/// Alignment a trial's memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn cp_trial_align() -> usize {
    align_of::<CpTrial>()
}

/// Starts a trial of `action` (9 floats: 3 displacement vectors, m) on the reference arm and
/// plan in `mem`; the arm must be put at rest at `start_angles_out` (3 floats, rad) and the
/// object presented before `cp_trial_begin`. `noise_seed` seeds the sensor noise.
///
/// # Safety
/// `mem` is null or writable for `size` bytes; `action` is null or points to 9 floats;
/// `start_angles_out` is null or points to 3 writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_start(
    mem: *mut core::ffi::c_void,
    size: usize,
    action: *const f32,
    noise_seed: u64,
    start_angles_out: *mut f32,
) -> CpStatus {
    status((|| {
        let place = place::<CpTrial>(mem, size)?;
        // SAFETY: null (refused) or 9 readable floats.
        let action = unsafe { action.cast::<[f32; 9]>().as_ref() }.ok_or(CpStatus::CpNullPointer)?;
        let start = out3(start_angles_out)?;
        let exec = Executor::new::<CP_WAYPOINTS, CP_SAMPLES>(ArmModel::default(), TrialPlan::default(), ExecOptions::default())
            .map_err(|_| CpStatus::CpInvalidConfig)?;
        let machine = exec
            .trial::<CP_WAYPOINTS, CP_SAMPLES>(&action_of(action))
            .map_err(|e| trial_error(&e))?;
        *start = machine.start_angles();
        let value = CpTrial {
            machine,
            noise: HostRng::from_u64(noise_seed),
            faults: FaultCounts::ZERO,
            last: CpStatus::CpOk,
        };
        // SAFETY: `place` is non-null, aligned and large enough (checked), and writable.
        unsafe { place.write(value) };
        Ok(())
    })())
}

/// Begins the trial with the object's reading at the start (`object_status`: `CP_OK` or the
/// `CpStatus` code of the fault that prevented it); the first command goes to `command_out`
/// (3 floats, rad).
///
/// # Safety
/// `t` comes from `cp_trial_start`; `object` is null or points to 3 floats; `command_out` is
/// null or points to 3 writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_begin(t: *mut CpTrial, object: *const f32, object_status: u32, command_out: *mut f32) -> CpStatus {
    status((|| {
        let t = trial_mut(t)?;
        // SAFETY: null (refused) or 3 readable floats.
        let object = unsafe { object.cast::<[f32; 3]>().as_ref() }.ok_or(CpStatus::CpNullPointer)?;
        let out = out3(command_out)?;
        let reading = CpStatus::kind_of_code(object_status).map_or(Ok(*object), Err);
        *out = t.machine.begin(reading).map_err(|e| trial_error(&e))?;
        Ok(())
    })())
}

/// Whether the coming period's input must carry an object reading.
///
/// # Safety
/// `t` is null or comes from `cp_trial_start`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_wants_object(t: *mut CpTrial) -> bool {
    trial_mut(t).is_ok_and(|t| t.machine.wants_object())
}

/// One control period: what the host measured in, the next command (or the end) out. On a
/// fault the trial is over: command `cp_trial_hold` (the safe hold).
///
/// # Safety
/// `t` comes from `cp_trial_start`; `input` is null or a `CpTickInput`; `out` is null or
/// writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_tick(t: *mut CpTrial, input: *const CpTickInput, out: *mut CpTickOutput) -> CpStatus {
    status((|| {
        let t = trial_mut(t)?;
        // SAFETY: null (refused) or a valid `CpTickInput`.
        let i = unsafe { input.as_ref() }.ok_or(CpStatus::CpNullPointer)?;
        // SAFETY: null (refused) or writable.
        let out = unsafe { out.as_mut() }.ok_or(CpStatus::CpNullPointer)?;
        let input = TickInput {
            period: (i.period > 0.0).then_some(i.period),
            joints: JointState {
                angles: i.angles,
                rates: i.rates,
            },
            object: CpStatus::kind_of_code(i.object_status).map_or(Ok(i.object), Err),
        };
        let step = t.machine.tick(&input, &mut t.noise, &mut t.faults).map_err(|e| {
            let s = trial_error(&e);
            let kind = hal::Error::kind(&e);
            t.faults.record(kind);
            // As the core's `run_trial`: a configuration error (a call out of order) is the
            // caller's mistake, never a failed trial.
            if !kind.is_config() {
                t.faults.failed_trials = t.faults.failed_trials.saturating_add(1);
            }
            t.last = s;
            s
        })?;
        *out = match step {
            Step::Command(c) => CpTickOutput { done: false, command: c },
            Step::Done(_) => CpTickOutput {
                done: true,
                command: t.machine.hold_angles(),
            },
        };
        Ok(())
    })())
}

/// The safe hold: the last measured angles that passed the monitor (3 floats, rad).
///
/// # Safety
/// `t` comes from `cp_trial_start`; `out` is null or points to 3 writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_hold(t: *mut CpTrial, out: *mut f32) -> CpStatus {
    status((|| {
        *out3(out)? = trial_mut(t)?.machine.hold_angles();
        Ok(())
    })())
}

/// The recorded series: up to `capacity` samples of (x, y, z) into `out`, their number into
/// `samples_out`; the trial's outcome (`CpOk` or the fault that ended it) and fault counts
/// into `outcome_out` and `faults_out` (each may be null): what `cp_learner_submit_trial` takes.
///
/// # Safety
/// `t` comes from `cp_trial_start`; `out` is null or writable for `3 * capacity` floats; the
/// other pointers are null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_series(
    t: *mut CpTrial,
    out: *mut f32,
    capacity: u32,
    samples_out: *mut u32,
    outcome_out: *mut CpStatus,
    faults_out: *mut CpFaultCounts,
) -> CpStatus {
    status((|| {
        let t = trial_mut(t)?;
        if out.is_null() {
            return Err(CpStatus::CpNullPointer);
        }
        let cap = usize::try_from(capacity).unwrap_or(usize::MAX).min(CP_SAMPLES);
        // SAFETY: `out` is non-null and writable for `3 * capacity` floats (caller's contract).
        let dst = unsafe { core::slice::from_raw_parts_mut(out, cap.saturating_mul(3)) };
        let samples = t.machine.series().samples();
        for (d, s) in dst.chunks_exact_mut(3).zip(samples) {
            for (x, v) in d.iter_mut().zip(s) {
                *x = *v;
            }
        }
        // SAFETY: each pointer is null (skipped) or writable.
        unsafe {
            if let Some(n) = samples_out.as_mut() {
                *n = u32::try_from(samples.len().min(cap)).unwrap_or(0);
            }
            if let Some(o) = outcome_out.as_mut() {
                *o = t.last;
            }
            if let Some(f) = faults_out.as_mut() {
                *f = t.faults.into();
            }
        }
        Ok(())
    })())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::MaybeUninit;

    fn started(mem: &mut MaybeUninit<CpTrial>) -> *mut CpTrial {
        let action = [0.1f32, 0.0, -0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.1];
        let mut angles = [0.0f32; 3];
        let p = mem.as_mut_ptr();
        // SAFETY: `mem` is aligned and large enough for a `CpTrial`; the others are valid.
        let s = unsafe { cp_trial_start(p.cast(), size_of::<CpTrial>(), action.as_ptr(), 1, angles.as_mut_ptr()) };
        assert_eq!(s, CpStatus::CpOk);
        p
    }

    #[test]
    fn regression_a_tick_out_of_order_is_not_counted_as_a_failed_trial() {
        let mut mem = MaybeUninit::<CpTrial>::uninit();
        let t = started(&mut mem);
        let input = CpTickInput {
            period: 1.0 / 240.0,
            angles: [0.0; 3],
            rates: [0.0; 3],
            object: [1.4, 0.0, 0.125],
            object_status: 0,
        };
        let mut out = CpTickOutput {
            done: false,
            command: [0.0; 3],
        };
        // SAFETY: `t` comes from `cp_trial_start`; input and out are valid.
        let s = unsafe { cp_trial_tick(t, &input, &mut out) }; // before cp_trial_begin
        assert_eq!(s, CpStatus::CpOutOfOrder);
        let mut faults = CpFaultCounts::from(FaultCounts::ZERO);
        let (mut series, mut n, mut outcome) = ([0.0f32; 3 * CP_SAMPLES], 0u32, CpStatus::CpOk);
        // SAFETY: every pointer is valid for what it is written.
        let s = unsafe { cp_trial_series(t, series.as_mut_ptr(), CP_SAMPLES as u32, &mut n, &mut outcome, &mut faults) };
        assert_eq!(s, CpStatus::CpOk);
        assert_eq!(outcome, CpStatus::CpOutOfOrder);
        assert_eq!(
            faults.failed_trials, 0,
            "a call out of order is the caller's mistake, not a failed trial"
        );
    }
}
