//! Property tests of trial execution against requirement F-7 (docs/requirements.md): `execute`
//! and `run_trial` on a rig that answers anything return in bounded time, Ok or a typed error.

mod common;

use causal_probe_core::arm::{ArmModel, JointAngles};
use causal_probe_core::fault::{FaultCounts, FaultPolicy, MAX_BRIDGE, MAX_RETRIES};
use causal_probe_core::hal::{self, ControlClock, ErrorKind, ErrorType, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::{Action, ActionError, MAX_DISPLACEMENT, TrialPlan};
use causal_probe_core::trial::{ExecOptions, TrialError, TrialReport};
use common::strategies::{action, kind, wild, wild3};
use common::{Exec, TAME, bounded, finite3, kind_known, new_exec};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

// ---------------------------------------------------------------------------------------------
// 2. Trial execution on a rig that returns anything
// ---------------------------------------------------------------------------------------------

/// Which rig method an event is for (indexes `ScriptRig::calls`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    Start = 0,
    Command,
    Tick,
    State,
    Object,
}

/// What the rig does differently at one call of one method.
#[derive(Clone, Copy, Debug)]
enum Event {
    /// `start_trial` fails.
    StartErr(ErrorKind),
    /// `command_angles` fails (the command is not applied).
    CommandErr(ErrorKind),
    /// `wait_tick` fails.
    TickErr(ErrorKind),
    /// `last_period` after this tick returns this.
    Period(f32),
    /// `joint_state` fails.
    StateErr(ErrorKind),
    /// `joint_state` reads these angles.
    Angles([f32; 3]),
    /// `joint_state` reads the true angles plus this.
    Offset([f32; 3]),
    /// `joint_state` reads these rates.
    Rates([f32; 3]),
    /// `object_position` fails.
    ObjectErr(ErrorKind),
    /// `object_position` reads this.
    Object([f32; 3]),
}

impl Event {
    fn method(&self) -> Method {
        match self {
            Self::StartErr(_) => Method::Start,
            Self::CommandErr(_) => Method::Command,
            Self::TickErr(_) | Self::Period(_) => Method::Tick,
            Self::StateErr(_) | Self::Angles(_) | Self::Offset(_) | Self::Rates(_) => Method::State,
            Self::ObjectErr(_) | Self::Object(_) => Method::Object,
        }
    }
}

/// A rig whose servos follow commands perfectly and whose object moves at constant velocity,
/// except at the calls named by its script; it records everything the core did to it.
#[derive(Clone, Debug)]
struct ScriptRig {
    script: Vec<(u32, Event)>,
    calls: [u32; 5],
    dt: f32,
    angles: JointAngles,
    command: JointAngles,
    period: Option<f32>,
    object: [f32; 3],
    velocity: [f32; 3],
    ticks: u32,
    /// Every command received, in order.
    commands: Vec<JointAngles>,
    /// Every angle vector `joint_state` returned.
    measured: Vec<JointAngles>,
    /// Every error returned.
    errors: Vec<ErrorKind>,
    /// A non-finite angle or rate was returned.
    non_finite_telemetry: bool,
    starts: u32,
}

impl ScriptRig {
    fn new(script: Vec<(u32, Event)>, object: [f32; 3], velocity: [f32; 3], dt: f32) -> Self {
        Self {
            script,
            calls: [0; 5],
            dt,
            angles: [0.0; 3],
            command: [0.0; 3],
            period: None,
            object,
            velocity,
            ticks: 0,
            commands: Vec::new(),
            measured: Vec::new(),
            errors: Vec::new(),
            non_finite_telemetry: false,
            starts: 0,
        }
    }

    /// The events of this call of `m` (and counts the call).
    fn events(&mut self, m: Method) -> Vec<Event> {
        let slot = &mut self.calls[m as usize];
        let n = *slot;
        *slot += 1;
        self.script
            .iter()
            .filter(|(i, e)| *i == n && e.method() == m)
            .map(|(_, e)| *e)
            .collect()
    }

    fn fail(&mut self, k: ErrorKind) -> Result<(), ErrorKind> {
        self.errors.push(k);
        Err(k)
    }
}

impl ErrorType for ScriptRig {
    type Error = ErrorKind;
}

impl TrialSetup for ScriptRig {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), ErrorKind> {
        self.starts += 1;
        for e in self.events(Method::Start) {
            if let Event::StartErr(k) = e {
                return self.fail(k);
            }
        }
        self.angles = *arm_angles;
        self.command = *arm_angles;
        self.ticks = 0;
        Ok(())
    }
}

impl JointServos for ScriptRig {
    fn joint_state(&mut self) -> Result<JointState, ErrorKind> {
        let mut s = JointState {
            angles: self.angles,
            rates: [0.0; 3],
        };
        for e in self.events(Method::State) {
            match e {
                Event::StateErr(k) => {
                    self.fail(k)?;
                }
                Event::Angles(a) => s.angles = a,
                Event::Offset(d) => s.angles.iter_mut().zip(d).for_each(|(a, d)| *a += d),
                Event::Rates(r) => s.rates = r,
                _ => {}
            }
        }
        self.non_finite_telemetry |= !finite3(&s.angles) || !finite3(&s.rates);
        self.measured.push(s.angles);
        Ok(s)
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), ErrorKind> {
        self.commands.push(*angles);
        for e in self.events(Method::Command) {
            if let Event::CommandErr(k) = e {
                return self.fail(k);
            }
        }
        self.command = *angles;
        Ok(())
    }
}

impl ControlClock for ScriptRig {
    fn wait_tick(&mut self) -> Result<(), ErrorKind> {
        self.period = None;
        for e in self.events(Method::Tick) {
            match e {
                Event::TickErr(k) => self.fail(k)?,
                Event::Period(p) => self.period = Some(p),
                _ => {}
            }
        }
        self.angles = self.command;
        self.ticks += 1;
        Ok(())
    }

    fn last_period(&mut self) -> Option<f32> {
        self.period
    }
}

impl ObjectSensor for ScriptRig {
    fn object_position(&mut self) -> Result<[f32; 3], ErrorKind> {
        let t = self.ticks as f32 * self.dt;
        let mut p = [0.0; 3];
        for ((p, o), v) in p.iter_mut().zip(self.object).zip(self.velocity) {
            *p = o + v * t;
        }
        for e in self.events(Method::Object) {
            match e {
                Event::ObjectErr(k) => {
                    self.errors.push(k);
                    return Err(k);
                }
                Event::Object(q) => p = q,
                _ => {}
            }
        }
        Ok(p)
    }
}

/// Call index: mostly early in the first attempt, else anywhere in up to three attempts.
fn call_index() -> impl Strategy<Value = u32> {
    prop_oneof![2 => 0u32..64, 2 => 0u32..1_900]
}

fn rig_event() -> impl Strategy<Value = (u32, Event)> {
    let angle = prop_oneof![6 => -4.0f32..4.0, 1 => wild()];
    let small = prop_oneof![6 => -0.2f32..0.2, 1 => wild()];
    let rate = prop_oneof![6 => -30.0f32..30.0, 1 => wild()];
    let period = prop_oneof![6 => 0.0f32..0.01, 1 => wild()];
    let object = prop_oneof![
        4 => [1.0f32..2.0, -0.5f32..0.5, 0.0f32..0.5],
        1 => [-25.0f32..25.0, -25.0f32..25.0, -2.0f32..25.0],
        2 => wild3(),
    ];
    prop_oneof![
        1 => (0u32..4, kind()).prop_map(|(i, k)| (i, Event::StartErr(k))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::CommandErr(k))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::TickErr(k))),
        2 => (call_index(), period).prop_map(|(i, p)| (i, Event::Period(p))),
        2 => (call_index(), kind()).prop_map(|(i, k)| (i, Event::StateErr(k))),
        2 => (call_index(), [angle.clone(), angle.clone(), angle]).prop_map(|(i, a)| (i, Event::Angles(a))),
        3 => (call_index(), [small.clone(), small.clone(), small]).prop_map(|(i, d)| (i, Event::Offset(d))),
        2 => (call_index(), [rate.clone(), rate.clone(), rate]).prop_map(|(i, r)| (i, Event::Rates(r))),
        3 => (0u32..160, kind()).prop_map(|(i, k)| (i, Event::ObjectErr(k))),
        4 => (0u32..160, object).prop_map(|(i, p)| (i, Event::Object(p))),
    ]
}

/// A script: often empty or short (so many trials succeed), up to 40 events.
fn script() -> impl Strategy<Value = Vec<(u32, Event)>> {
    prop_oneof![
        1 => Just(Vec::new()),
        3 => prop::collection::vec(rig_event(), 1..6),
        2 => prop::collection::vec(rig_event(), 6..40),
    ]
}

/// Checks one trial's outcome against the rig's record (shared by `execute` and `run_trial`).
fn check_trial(
    exec: &Exec,
    action: &Action<3>,
    rig: &ScriptRig,
    result: &Result<TrialReport, TrialError<ErrorKind>>,
    series: &Series<50>,
) -> Result<(), TestCaseError> {
    let margin = exec.options().monitor.joint_margin;
    let arm = exec.arm();
    // Every command is finite and inside the joint ranges (a safe hold may sit within the
    // monitor's margin of them).
    for c in &rig.commands {
        prop_assert!(
            finite3(c) && arm.within_limits(c, margin + 1e-4),
            "command {c:?} outside the arm's ranges"
        );
    }
    match result {
        Ok(rep) => {
            prop_assert_eq!(series.len(), exec.plan().samples);
            prop_assert!(series.is_finite(), "non-finite value in the series {:?}", series.samples());
            prop_assert_eq!(rep.ticks, exec.ticks());
            prop_assert!(rep.max_tracking_error.is_finite() && rep.max_joint_rate.is_finite(), "{rep:?}");
            // (For targets beyond ~1.8e19 m the projection distance overflows to +inf: see
            // `ik_distance_overflows_for_huge_finite_targets`.)
            if action.flat().iter().all(|v| v.abs() <= TAME) {
                prop_assert!(rep.max_projection.is_finite(), "{rep:?}");
            }
        }
        Err(e) => {
            let k = hal::Error::kind(e);
            prop_assert!(kind_known(k), "unknown kind {k:?}");
            match e {
                TrialError::Hal(h) => prop_assert!(rig.errors.contains(h), "Hal({h:?}) was never returned by the rig"),
                TrialError::Action(a) => {
                    let refused = match *a {
                        ActionError::Entry { value, .. } => !value.is_finite() || value.abs() > MAX_DISPLACEMENT,
                        ActionError::Lead { value } => value.is_nan() || value <= 0.0,
                    };
                    prop_assert!(refused && action.validate().is_err(), "{a:?}");
                    prop_assert_eq!(k, ErrorKind::InvalidConfig);
                }
                TrialError::Ik(_) => {
                    // Only a target that overflowed: a finite action with huge steps.
                    prop_assert!(action.flat().iter().any(|v| v.abs() > 1e30), "IK error on action {action:?}");
                    prop_assert_eq!(k, ErrorKind::InvalidConfig);
                }
                TrialError::NonFiniteTelemetry { value, .. } => {
                    prop_assert!(!value.is_finite() && rig.non_finite_telemetry, "{e:?}");
                    prop_assert_eq!(k, ErrorKind::NonFinite);
                }
                TrialError::Monitor(m) => prop_assert_eq!(k, m.check.kind()),
                TrialError::Sizes { .. } | TrialError::OutOfOrder => {
                    return Err(TestCaseError::fail(format!("execute's own loop refused: {e:?}")));
                }
            }
            if rig.starts > 0 {
                // Safe hold: the last command is the start or angles the rig measured, and
                // finite.
                let last = rig.commands.last().copied();
                prop_assert!(last.is_some(), "no command after a started trial failed with {e:?}");
                let last = last.unwrap_or_default();
                prop_assert!(finite3(&last), "last command {last:?} after {e:?}");
                prop_assert!(
                    last == exec.start_angles() || rig.measured.contains(&last),
                    "last command {last:?} after {e:?} is neither the start nor a measured angle"
                );
            } else {
                prop_assert!(rig.commands.is_empty(), "commands sent without a trial started");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// One attempt (`execute`) or a trial with retries (`run_trial`) on a rig that answers
    /// anything: returns in bounded time without panicking; on Ok the series has exactly
    /// `plan.samples` finite samples; on Err the error is typed, explained by what the rig
    /// did, and the rig was last commanded to hold at finite, measured angles.
    #[test]
    fn trial_on_a_rig_that_answers_anything(
        script in script(),
        action in action(),
        policy in (0u8..=MAX_BRIDGE, 0u8..=MAX_RETRIES).prop_map(|(bridge, retries)| FaultPolicy { bridge, retries }),
        velocity in prop_oneof![3 => Just([0.0f32; 3]), 2 => [-4.0f32..4.0, -4.0f32..4.0, -1.0f32..1.0]],
        retry in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let options = ExecOptions { policy, ..ExecOptions::default() };
        let exec = new_exec(ArmModel::default(), TrialPlan::default(), options);
        let exec = exec.map_err(|e| TestCaseError::fail(format!("reference configuration refused: {e:?}")))?;
        let rig = ScriptRig::new(script, [1.4, 0.0, 0.125], velocity, exec.plan().dt);
        let ((rig, result, series, faults), _) = bounded("trial", move || {
            let (mut rig, mut series, mut faults) = (rig, Series::<50>::new(), FaultCounts::ZERO);
            let noise = Xoshiro256PlusPlus::seed_from_u64(seed);
            let result = if retry {
                exec.run_trial(&mut rig, &action, &noise, &mut series, &mut faults)
            } else {
                exec.execute(&mut rig, &action, &mut noise.clone(), &mut series, &mut faults)
            };
            (rig, result, series, faults)
        })?;
        check_trial(&exec, &action, &rig, &result, &series)?;
        let attempts = 1 + u32::from(if retry { policy.retries } else { 0 });
        prop_assert!(rig.starts <= attempts, "{} starts for {attempts} attempts", rig.starts);
        prop_assert!(faults.retries < attempts);
        if retry {
            let expected_failed = match &result {
                Ok(_) => 0,
                Err(e) => u32::from(!hal::Error::kind(e).is_config()),
            };
            prop_assert_eq!(faults.failed_trials, expected_failed, "{:?}", result);
        } else {
            prop_assert_eq!(faults.failed_trials, 0);
        }
    }
}
