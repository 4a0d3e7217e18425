//! Hardware-abstraction traits, in the embedded-hal shape: small traits sharing an associated
//! [`ErrorType::Error`] whose [`Error::kind`] is portable, blanket impls for `&mut T`, and
//! [`core::convert::Infallible`] where a simulator cannot fail.
//!
//! The per-trial traits ([`JointServos`], [`ControlClock`], [`ObjectSensor`], [`TrialSetup`]) are
//! what the arm control loop of [`crate::trial::Executor::execute`] runs against, on a rover or a
//! simulator. The HAL is a leaf: it imports only the data types it carries; the batch interface
//! the learner runs against is [`crate::batch`], one layer up.

use crate::arm::JointAngles;
use crate::series::Sample;

/// Portable classification of a HAL error, so the learner can tell a bad trial from a dead arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The object sensor lost the object or stopped answering.
    SensorLost,
    /// A joint servo reported a fault or did not follow its command.
    ActuatorFault,
    /// The control period or a trial overran its deadline.
    Timeout,
    /// A value is outside its allowed range (a trial that escaped its workspace, a bad request).
    OutOfRange,
    /// A NaN or infinite number came in from outside.
    NonFinite,
    /// Anything else.
    Other,
    /// A configuration or request is invalid (a bad plan, an unreachable start, a bad option):
    /// a mistake of the caller, never a hardware fault. Nothing is retried; learning stops.
    InvalidConfig,
}

impl ErrorKind {
    /// Every kind, in a fixed order (the checkpoint layout stores a kind as its index here).
    pub const ALL: [ErrorKind; 7] = [
        ErrorKind::SensorLost,
        ErrorKind::ActuatorFault,
        ErrorKind::Timeout,
        ErrorKind::OutOfRange,
        ErrorKind::NonFinite,
        ErrorKind::Other,
        ErrorKind::InvalidConfig,
    ];

    /// True for kinds that may be transient hardware faults: such a trial is retried after a
    /// safe hold, and counts towards the learner's consecutive-failure limit.
    pub const fn is_fault(self) -> bool {
        !matches!(self, Self::OutOfRange | Self::InvalidConfig)
    }

    /// True for a configuration error (never a failed trial).
    pub const fn is_config(self) -> bool {
        matches!(self, Self::InvalidConfig)
    }
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            Self::SensorLost => "sensor lost",
            Self::ActuatorFault => "actuator fault",
            Self::Timeout => "timeout",
            Self::OutOfRange => "out of range",
            Self::NonFinite => "non-finite value",
            Self::Other => "other error",
            Self::InvalidConfig => "invalid configuration",
        };
        f.write_str(s)
    }
}

/// A HAL error: anything with a portable kind.
pub trait Error: core::fmt::Debug {
    /// The portable kind of this error.
    fn kind(&self) -> ErrorKind;
}

impl Error for ErrorKind {
    fn kind(&self) -> ErrorKind {
        *self
    }
}

impl Error for core::convert::Infallible {
    fn kind(&self) -> ErrorKind {
        match *self {}
    }
}

/// The error type shared by a device's traits.
pub trait ErrorType {
    /// Error of every operation.
    type Error: Error;
}

impl<T: ErrorType + ?Sized> ErrorType for &mut T {
    type Error = T::Error;
}

/// Joint angles and rates read back from the servos.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointState {
    /// Angles `[azimuth, shoulder, elbow]` (rad).
    pub angles: JointAngles,
    /// Rates (rad/s).
    pub rates: JointAngles,
}

/// The arm's position servos.
pub trait JointServos: ErrorType {
    /// Reads joint angles and rates.
    ///
    /// # Errors
    /// A device error, e.g. [`ErrorKind::SensorLost`] for a dead encoder.
    fn joint_state(&mut self) -> Result<JointState, Self::Error>;
    /// Commands target angles; each servo drives towards its angle with saturated torque.
    ///
    /// # Errors
    /// A device error, e.g. [`ErrorKind::ActuatorFault`].
    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), Self::Error>;
}

/// The control-loop clock.
pub trait ControlClock: ErrorType {
    /// Advances one control period: steps the physics, or waits for the next control cycle.
    ///
    /// # Errors
    /// [`ErrorKind::Timeout`] when a cycle is missed; a simulator reports a blow-up here.
    fn wait_tick(&mut self) -> Result<(), Self::Error>;

    /// The measured length (s) of the last control period, when this clock measures it (a
    /// lock-stepped simulator does not: `None`). The fault monitor checks it.
    fn last_period(&mut self) -> Option<f32> {
        None
    }
}

/// The object's position sensor (true position; the core applies the sensor model).
pub trait ObjectSensor: ErrorType {
    /// The object's centre `(x, y, z)` in metres.
    ///
    /// # Errors
    /// [`ErrorKind::SensorLost`] when the object is not seen.
    fn object_position(&mut self) -> Result<Sample, Self::Error>;
}

/// Putting arm and object at the start of a trial.
pub trait TrialSetup: ErrorType {
    /// Places the arm at rest at `arm_angles` and the object at its start, at rest.
    ///
    /// # Errors
    /// A device error when the start cannot be reached.
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), Self::Error>;
}

/// Choosing and presenting the objects of a run, one at a time (a rover: the next rocks in
/// reach; a test bench: its environments). [`crate::sequential::Sequential`] asks for them.
pub trait ObjectSelect: ErrorType {
    /// Chooses `count` objects for the coming trials (fresh causal factors).
    ///
    /// # Errors
    /// [`ErrorKind::OutOfRange`] when fewer objects are available; a device error.
    fn select(&mut self, count: usize) -> Result<(), Self::Error>;

    /// Presents chosen object `index` at the trial's start; returns its true class where
    /// known (from 0), else `None`.
    ///
    /// # Errors
    /// A device error (the object cannot be placed).
    fn present(&mut self, index: usize) -> Result<Option<u8>, Self::Error>;
}

impl<T: ObjectSelect + ?Sized> ObjectSelect for &mut T {
    fn select(&mut self, count: usize) -> Result<(), Self::Error> {
        T::select(self, count)
    }
    fn present(&mut self, index: usize) -> Result<Option<u8>, Self::Error> {
        T::present(self, index)
    }
}

/// Everything [`crate::trial::Executor::execute`] needs from one rig.
pub trait TrialRig: JointServos + ControlClock + ObjectSensor + TrialSetup {}
impl<T: JointServos + ControlClock + ObjectSensor + TrialSetup + ?Sized> TrialRig for T {}

impl<T: JointServos + ?Sized> JointServos for &mut T {
    fn joint_state(&mut self) -> Result<JointState, Self::Error> {
        T::joint_state(self)
    }
    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), Self::Error> {
        T::command_angles(self, angles)
    }
}

impl<T: ControlClock + ?Sized> ControlClock for &mut T {
    fn wait_tick(&mut self) -> Result<(), Self::Error> {
        T::wait_tick(self)
    }
    fn last_period(&mut self) -> Option<f32> {
        T::last_period(self)
    }
}

impl<T: ObjectSensor + ?Sized> ObjectSensor for &mut T {
    fn object_position(&mut self) -> Result<Sample, Self::Error> {
        T::object_position(self)
    }
}

impl<T: TrialSetup + ?Sized> TrialSetup for &mut T {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), Self::Error> {
        T::start_trial(self, arm_angles)
    }
}
