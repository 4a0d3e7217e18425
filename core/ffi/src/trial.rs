//! The host-driven trial on the reference arm, plan and execution options, advanced once per
//! control period by the host, with the retries of the core's `Executor::run_trial`.

use crate::api::{action_of, input, optional_out, out, status};
use crate::handle::{self, Marked};
use crate::rng::HostRng;
use crate::types::{CP_SAMPLES, CP_TRIAL_ALIGN, CP_TRIAL_SIZE, CP_WAYPOINTS, CpFaultCounts, CpStatus, flag};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::fault::{FaultCounts, FaultPolicy};
use causal_probe_core::hal::{self, JointState};
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{ExecOptions, Executor, Step, TickInput, TrialError, TrialMachine};
use core::convert::Infallible;
use core::mem::{align_of, size_of};

/// Times a trial that failed by a fault may be started again (`cp_trial_retry`), as the
/// core's executor does.
pub const CP_TRIAL_RETRIES: u32 = 2;

/// One host-driven trial, its sensor-noise generator and its fault counts, in memory the
/// caller provides.
#[repr(C)]
pub struct CpTrial {
    marker: u64,
    machine: TrialMachine<CP_WAYPOINTS, CP_SAMPLES>,
    action: Action<CP_WAYPOINTS>,
    noise_seed: u64,
    noise: HostRng,
    faults: FaultCounts,
    retries: u32,
    last: CpStatus,
}

impl Marked for CpTrial {
    const MAGIC: u64 = u64::from_le_bytes(*b"CPTRIAL1");
}

const _: () = assert!(size_of::<CpTrial>() <= CP_TRIAL_SIZE && align_of::<CpTrial>() <= CP_TRIAL_ALIGN);
const _: () = assert!(FaultPolicy::DEFAULT.retries as u32 == CP_TRIAL_RETRIES);

/// What the host measured in one control period.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpTickInput {
    /// The measured length of the period (s), when `period_measured` is 1: a value that is
    /// not finite, not positive, or longer than 1.5 times the nominal 1/240 s (6.25 ms) is a
    /// `CP_TIMEOUT` fault.
    pub period: f32,
    /// 1: `period` holds a measurement; 0: the host does not measure it (not checked).
    pub period_measured: u8,
    /// Joint angles (azimuth, shoulder, elbow), rad.
    pub angles: [f32; 3],
    /// Joint rates, rad/s.
    pub rates: [f32; 3],
    /// The object's centre (m): read only when `cp_trial_wants_object` said so, else ignored.
    pub object: [f32; 3],
    /// `CP_OK`, or the fault code (1-6) that prevented reading the object; read only when
    /// `cp_trial_wants_object` said so, else ignored.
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

/// A trial's status code for a core error.
fn trial_error(e: &TrialError<Infallible>) -> CpStatus {
    CpStatus::of_kind(hal::Error::kind(e))
}

/// Three floats.
fn in3<'a>(p: *const f32) -> Result<&'a [f32; 3], CpStatus> {
    input(p.cast::<[f32; 3]>())
}

fn out3<'a>(p: *mut f32) -> Result<&'a mut [f32; 3], CpStatus> {
    out(p.cast::<[f32; 3]>())
}

/// Where the reference arm puts the end-effector centre (3 floats into `out`, required, m)
/// at `angles` (3 floats, required, rad): forward kinematics, for hosts and simulations.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_forward_kinematics(angles: *const f32, out: *mut f32) -> CpStatus {
    status((|| {
        let p = ArmModel::default().forward(in3(angles)?);
        *out3(out)? = [p.x, p.y, p.z];
        Ok(())
    })())
}

/// Bytes of memory a trial needs on this target (at most `CP_TRIAL_SIZE`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_trial_size() -> usize {
    size_of::<CpTrial>()
}

/// Alignment a trial's memory needs (at most `CP_TRIAL_ALIGN`).
#[unsafe(no_mangle)]
pub extern "C" fn cp_trial_align() -> usize {
    align_of::<CpTrial>()
}

/// The machine of a new attempt of `action`.
fn machine(action: &Action<CP_WAYPOINTS>) -> Result<TrialMachine<CP_WAYPOINTS, CP_SAMPLES>, CpStatus> {
    let exec = Executor::new::<CP_WAYPOINTS, CP_SAMPLES>(ArmModel::default(), TrialPlan::default(), ExecOptions::default())
        .map_err(|_| CpStatus::CpInvalidConfig)?;
    exec.trial::<CP_WAYPOINTS, CP_SAMPLES>(action)
        .map_err(|_| CpStatus::CpInvalidArgument)
}

/// Starts a trial of `action` (9 floats, required: 3 displacement vectors, m, finite) with
/// contact `lead` (rad, positive; `INFINITY`: stiff, the paper's arm) on the
/// reference arm and plan in `mem` (required; `size` bytes, at least `cp_trial_size()`,
/// aligned to `cp_trial_align()`). The arm must be put at rest at the angles written to
/// `start_angles_out` (3 floats, required, rad) and the object presented before
/// `cp_trial_begin`. `noise_seed` seeds the sensor noise (every attempt starts from it).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_start(
    mem: *mut core::ffi::c_void,
    size: usize,
    action: *const f32,
    lead: f32,
    noise_seed: u64,
    start_angles_out: *mut f32,
) -> CpStatus {
    status((|| {
        let action = action_of(input(action.cast::<[f32; 9]>())?, lead);
        let start = out3(start_angles_out)?;
        let machine = machine(&action)?;
        let place = handle::place::<CpTrial>(mem, size)?;
        *start = machine.start_angles();
        let value = CpTrial {
            marker: 0,
            machine,
            action,
            noise_seed,
            noise: HostRng::from_u64(noise_seed),
            faults: FaultCounts::ZERO,
            retries: 0,
            last: CpStatus::CpOk,
        };
        // SAFETY: `place` is non-null, aligned, large enough and writable (`handle::place`).
        unsafe { place.write(value) };
        handle::seal(place);
        Ok(())
    })())
}

/// Starts trial `t` (required) again after a fault ended it, with the same action and noise
/// seed, counting a retry: the host puts the arm at rest at `start_angles_out` (3 floats,
/// required), presents the same object and calls `cp_trial_begin`. `CP_FINISHED` once
/// `CP_TRIAL_RETRIES` retries are spent (the trial has failed: submit it); `CP_OUT_OF_ORDER`
/// unless the trial was ended by a fault.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_retry(t: *mut CpTrial, start_angles_out: *mut f32) -> CpStatus {
    status((|| {
        let t = handle::get_mut(t)?;
        let start = out3(start_angles_out)?;
        if !t.machine.is_over() || !t.faulted() {
            return Err(CpStatus::CpOutOfOrder);
        }
        if t.retries >= CP_TRIAL_RETRIES {
            return Err(CpStatus::CpFinished);
        }
        t.machine = machine(&t.action)?;
        t.noise = HostRng::from_u64(t.noise_seed);
        t.retries = t.retries.saturating_add(1);
        t.faults.retries = t.faults.retries.saturating_add(1);
        t.last = CpStatus::CpOk;
        *start = t.machine.start_angles();
        Ok(())
    })())
}

impl CpTrial {
    /// Whether the last attempt was ended by a fault of the hardware (codes 1-6).
    fn faulted(&self) -> bool {
        matches!(CpStatus::result_of_code(self.last as u32), Ok(Err(_)))
    }
}

/// Ends trial `t` on `e`: its kind is counted and kept as the outcome.
fn fail(t: &mut CpTrial, e: &TrialError<Infallible>) -> CpStatus {
    let s = trial_error(e);
    t.faults.record(hal::Error::kind(e));
    t.last = s;
    s
}

/// Begins trial `t` (required) with the object's reading at the start: `object_status`
/// `CP_OK` with the reading at `object` (3 floats, required then), or the fault code (1-6)
/// that prevented it (`object` optional then). A non-finite or out-of-workspace reading is
/// counted as that fault and the trial goes on. The first command goes to `command_out` (3
/// floats, required). `CP_OUT_OF_ORDER` if already begun, `CP_FINISHED` if over.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_begin(t: *mut CpTrial, object: *const f32, object_status: u32, command_out: *mut f32) -> CpStatus {
    status((|| {
        let t = handle::get_mut(t)?;
        let reading = match CpStatus::result_of_code(object_status)? {
            Ok(()) => Ok(*in3(object)?),
            Err(kind) => Err(kind),
        };
        let command = out3(command_out)?;
        if t.machine.is_over() {
            return Err(CpStatus::CpFinished);
        }
        if t.machine.tick_number() != 0 {
            return Err(CpStatus::CpOutOfOrder);
        }
        *command = t.machine.begin(reading, &mut t.faults).map_err(|e| fail(t, &e))?;
        Ok(())
    })())
}

/// Whether the coming control period of trial `t` (required) is a sample tick, into
/// `wants_out` (required): the host reads the object and passes it in `cp_trial_tick`'s
/// input only then. Known from `cp_trial_begin` on, before the tick.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_wants_object(t: *const CpTrial, wants_out: *mut bool) -> CpStatus {
    status((|| {
        let due = handle::get(t)?.machine.object_due();
        *out(wants_out)? = due;
        Ok(())
    })())
}

/// One control period of trial `t` (required): what the host measured (`input`, required) in,
/// the next command or the end (`out`, required) out. A fault returns its code (1-6) and ends
/// the attempt: command `cp_trial_hold` (the safe hold), then retry or read the series.
/// `CP_OUT_OF_ORDER` before `cp_trial_begin`, `CP_FINISHED` once over, `CP_INVALID_ARGUMENT`
/// for a flag or (on a sample tick) a status code outside its set; nothing changes then.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_tick(t: *mut CpTrial, input: *const CpTickInput, out: *mut CpTickOutput) -> CpStatus {
    status((|| {
        let t = handle::get_mut(t)?;
        let i = self::input(input)?;
        let out = self::out(out)?;
        if t.machine.is_over() {
            return Err(CpStatus::CpFinished);
        }
        if t.machine.tick_number() == 0 {
            return Err(CpStatus::CpOutOfOrder);
        }
        let object = match t.machine.object_due() {
            true => CpStatus::result_of_code(i.object_status)?.map(|()| i.object),
            false => Err(hal::ErrorKind::SensorLost),
        };
        let input = TickInput {
            period: flag(i.period_measured)?.then_some(i.period),
            joints: JointState {
                angles: i.angles,
                rates: i.rates,
            },
            object,
        };
        let step = t.machine.tick(&input, &mut t.noise, &mut t.faults).map_err(|e| fail(t, &e))?;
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

/// The safe hold of trial `t` (required): the last measured angles that passed the monitor
/// (3 floats into `out`, required, rad).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_hold(t: *const CpTrial, out: *mut f32) -> CpStatus {
    status((|| {
        let hold = handle::get(t)?.machine.hold_angles();
        *out3(out)? = hold;
        Ok(())
    })())
}

/// The series of trial `t` (required), once it is over: its samples of (x, y, z) into `out`
/// (required, room for `capacity` samples), their number into `samples_out` (required); the
/// outcome (`CP_OK` or the fault code that ended the last attempt) into `outcome_out` and the
/// fault counts of every attempt (`failed_trials` 1 when the outcome is a fault) into
/// `faults_out` (both optional): what `cp_learner_submit_trial` takes. `CP_OUT_OF_ORDER`
/// while the trial runs; `CP_BUFFER_TOO_SMALL` (the number needed into `samples_out`, nothing
/// else written) when `capacity` is smaller than the series.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cp_trial_series(
    t: *const CpTrial,
    out: *mut f32,
    capacity: u32,
    samples_out: *mut u32,
    outcome_out: *mut u32,
    faults_out: *mut CpFaultCounts,
) -> CpStatus {
    status((|| {
        let t = handle::get(t)?;
        let n = self::out(samples_out)?;
        crate::api::aligned(out.cast_const())?;
        let (outcome_out, faults_out) = (optional_out(outcome_out)?, optional_out(faults_out)?);
        if !t.machine.is_over() {
            return Err(CpStatus::CpOutOfOrder);
        }
        let samples = t.machine.series().samples();
        *n = u32::try_from(samples.len()).unwrap_or(u32::MAX);
        if usize::try_from(capacity).unwrap_or(usize::MAX) < samples.len() {
            return Err(CpStatus::CpBufferTooSmall);
        }
        // SAFETY: `out` is non-null and writable for `3 * capacity` floats (caller's
        // contract), and the series holds at most `capacity` samples (checked).
        let dst = unsafe { core::slice::from_raw_parts_mut(out, samples.len().saturating_mul(3)) };
        for (d, s) in dst.chunks_exact_mut(3).zip(samples) {
            d.copy_from_slice(s);
        }
        let mut faults = t.faults;
        if t.faulted() {
            faults.failed_trials = faults.failed_trials.saturating_add(1);
        }
        if let Some(o) = outcome_out {
            *o = t.last as u32;
        }
        if let Some(f) = faults_out {
            *f = faults.into();
        }
        Ok(())
    })())
}
