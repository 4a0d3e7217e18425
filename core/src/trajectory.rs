//! An action (W end-effector displacement vectors), the timing of a trial, and its
//! straight-line end-effector targets. [`crate::trial`] executes them.

use crate::Vec3;

/// Most control ticks one trial may have (a bound for every loop of a trial).
pub const MAX_TICKS: u32 = 1 << 20;
/// Largest displacement (m) of one action entry: far beyond any arm's reach, small enough that
/// no target can overflow.
pub const MAX_DISPLACEMENT: f32 = 10.0;

/// An action: `W` end-effector displacement vectors (m), executed one after the other, and the
/// contact lead: how far (rad) each joint's command may lead its measured angle while the arm
/// is within the monitor's contact clearance of the object, which bounds the force it pushes
/// with to about the servo stiffness times the lead (docs/scenario.md, "Compliant contact").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Action<const W: usize> {
    /// Displacements `[dx, dy, dz]`, one per segment.
    pub steps: [[f32; 3]; W],
    /// The contact lead (rad); [`NO_LEAD`] (infinite) for a stiff arm, the paper's action.
    pub lead: f32,
}

/// The contact lead of a stiff arm: commands are never held back.
pub const NO_LEAD: f32 = f32::INFINITY;

impl<const W: usize> Default for Action<W> {
    fn default() -> Self {
        Self::stiff([[0.0; 3]; W])
    }
}

/// A bad entry of an action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActionError {
    /// A displacement entry is not finite or larger than [`MAX_DISPLACEMENT`].
    Entry {
        /// Which displacement vector.
        step: usize,
        /// Which coordinate (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// The value.
        value: f32,
    },
    /// The contact lead is NaN or not positive.
    Lead {
        /// The value.
        value: f32,
    },
}

impl core::fmt::Display for ActionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Entry { step, axis, value } => {
                write!(f, "action step {step} axis {axis} = {value} is not finite or larger than 10 m")
            }
            Self::Lead { value } => write!(f, "action contact lead {value} rad is not positive"),
        }
    }
}

impl core::error::Error for ActionError {}

impl<const W: usize> Action<W> {
    /// The paper's action: these displacements, a stiff arm ([`NO_LEAD`]).
    pub const fn stiff(steps: [[f32; 3]; W]) -> Self {
        Self { steps, lead: NO_LEAD }
    }

    /// The displacements as one flat slice (`3 W` values; the lead is not among them).
    pub fn flat(&self) -> &[f32] {
        self.steps.as_flattened()
    }

    /// The displacements, mutable.
    pub fn flat_mut(&mut self) -> &mut [f32] {
        self.steps.as_flattened_mut()
    }

    /// A stiff action with every displacement entry drawn uniformly from `[low, high)`, in the
    /// order of [`Action::flat`].
    pub fn uniform<R: rand_core::Rng + ?Sized>(rng: &mut R, low: f32, high: f32) -> Self {
        let mut a = Self::default();
        for v in a.flat_mut() {
            *v = crate::rng::uniform(rng, low, high);
        }
        a
    }

    /// Whether the lead ever holds a command back (finite).
    pub fn is_compliant(&self) -> bool {
        self.lead.is_finite()
    }

    /// Checks every displacement is finite and at most [`MAX_DISPLACEMENT`] in size, and the
    /// lead is positive (infinite allowed).
    ///
    /// # Errors
    /// [`ActionError`] naming the first bad entry.
    pub fn validate(&self) -> Result<(), ActionError> {
        for (step, v) in self.steps.iter().enumerate() {
            for (axis, &value) in v.iter().enumerate() {
                if value.is_nan() || value.abs() > MAX_DISPLACEMENT {
                    return Err(ActionError::Entry { step, axis, value });
                }
            }
        }
        if self.lead.is_nan() || self.lead <= 0.0 {
            return Err(ActionError::Lead { value: self.lead });
        }
        Ok(())
    }
}

/// Timing and start of a trial (docs/scenario.md, "An action and a trial").
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TrialPlan {
    /// End-effector start (m).
    pub start: [f32; 3],
    /// Control period (s).
    pub dt: f32,
    /// Ticks per displacement segment.
    pub segment_ticks: u32,
    /// Ticks the final target is held.
    pub hold_ticks: u32,
    /// The object is sampled after every `sample_every` ticks.
    pub sample_every: u32,
    /// Samples per series.
    pub samples: usize,
}

impl Default for TrialPlan {
    /// 240 Hz, 0.5 s per segment, 1.0 s hold, 20 Hz sampling: 50 samples.
    fn default() -> Self {
        Self {
            start: [1.0, 0.0, 0.3],
            dt: 1.0 / 240.0,
            segment_ticks: 120,
            hold_ticks: 240,
            sample_every: 12,
            samples: 50,
        }
    }
}

/// What is wrong with a trial plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlanError {
    /// A field is not finite or not positive.
    Field {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The samples do not fit in the trial: `samples * sample_every > ticks`.
    SamplesExceedTrial {
        /// Requested samples.
        samples: usize,
        /// Ticks between samples.
        sample_every: u32,
        /// Ticks in the trial.
        ticks: u32,
    },
    /// The trial is longer than [`MAX_TICKS`].
    TooLong {
        /// Ticks in the trial.
        ticks: u64,
    },
    /// More samples than the series capacity.
    Capacity {
        /// Requested samples.
        samples: usize,
        /// Capacity `T`.
        capacity: usize,
    },
}

impl core::fmt::Display for PlanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Field { field, value } => write!(f, "trial field `{field}` must be finite and > 0, got {value}"),
            Self::SamplesExceedTrial {
                samples,
                sample_every,
                ticks,
            } => {
                write!(
                    f,
                    "{samples} samples every {sample_every} ticks do not fit in a trial of {ticks} ticks"
                )
            }
            Self::TooLong { ticks } => write!(f, "trial of {ticks} ticks exceeds the limit of {MAX_TICKS}"),
            Self::Capacity { samples, capacity } => {
                write!(f, "{samples} samples per series exceed the compiled capacity of {capacity}")
            }
        }
    }
}

impl TrialPlan {
    /// Ticks in a trial of `segments` segments (saturating).
    pub fn total_ticks(&self, segments: usize) -> u64 {
        u64::try_from(segments)
            .unwrap_or(u64::MAX)
            .saturating_mul(u64::from(self.segment_ticks))
            .saturating_add(u64::from(self.hold_ticks))
    }

    /// Checks the plan for `W` segments and series of capacity `T`; returns its ticks.
    ///
    /// # Errors
    /// [`PlanError`] naming the bad field or the misfit.
    pub fn validate<const W: usize, const T: usize>(&self) -> Result<u32, PlanError> {
        for (field, value) in self.start.iter().map(|&v| ("start", v)).chain([("dt", self.dt)]) {
            if !value.is_finite() {
                return Err(PlanError::Field { field, value });
            }
        }
        if !(1e-5..=1.0).contains(&self.dt) {
            return Err(PlanError::Field {
                field: "dt",
                value: self.dt,
            });
        }
        for (field, zero) in [
            ("segment_ticks", self.segment_ticks == 0),
            ("sample_every", self.sample_every == 0),
            ("samples", self.samples == 0),
        ] {
            if zero {
                return Err(PlanError::Field { field, value: 0.0 });
            }
        }
        let ticks = self.total_ticks(W);
        let Some(ticks) = u32::try_from(ticks).ok().filter(|&t| t <= MAX_TICKS) else {
            return Err(PlanError::TooLong { ticks });
        };
        let needed = u64::try_from(self.samples)
            .ok()
            .and_then(|s| s.checked_mul(u64::from(self.sample_every)));
        if needed.is_none_or(|n| n > u64::from(ticks)) {
            return Err(PlanError::SamplesExceedTrial {
                samples: self.samples,
                sample_every: self.sample_every,
                ticks,
            });
        }
        if self.samples > T {
            return Err(PlanError::Capacity {
                samples: self.samples,
                capacity: T,
            });
        }
        Ok(ticks)
    }

    /// The straight-line end-effector target after `tick` ticks (tick 0 = start).
    // nalgebra `f32` vector sums and scaling: float math, it cannot panic.
    #[allow(clippy::arithmetic_side_effects)]
    pub fn target<const W: usize>(&self, action: &Action<W>, tick: u32) -> Vec3 {
        let mut p = Vec3::from(self.start);
        let mut remaining = tick;
        for step in action.steps.iter() {
            let d = Vec3::from(*step);
            if remaining >= self.segment_ticks {
                p += d;
                remaining = remaining.saturating_sub(self.segment_ticks);
            } else {
                return p + d * (crate::num::ticks_f32(remaining) / crate::num::ticks_f32(self.segment_ticks));
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_validation_names_the_misfit_without_overflow() {
        let plan = TrialPlan::default();
        assert_eq!(plan.validate::<3, 50>(), Ok(600));
        let huge = TrialPlan {
            samples: usize::MAX,
            ..plan
        };
        assert!(matches!(huge.validate::<3, 50>(), Err(PlanError::SamplesExceedTrial { .. })));
        let long = TrialPlan {
            segment_ticks: u32::MAX,
            ..plan
        };
        assert!(matches!(long.validate::<3, 50>(), Err(PlanError::TooLong { .. })));
        let dt = TrialPlan { dt: 1e-9, ..plan };
        assert!(matches!(dt.validate::<3, 50>(), Err(PlanError::Field { field: "dt", .. })));
        assert!(matches!(
            plan.validate::<3, 10>(),
            Err(PlanError::Capacity { samples: 50, capacity: 10 })
        ));
    }
}
