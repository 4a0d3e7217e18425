//! Face pushes: structured candidates for the learner's first iteration, built from where the
//! host sees the object before learning. Each comes down behind the object's near face, on
//! the horizontal line from the end effector's start through the object's centre, then pushes
//! towards the object in two stages: slowly over the first half of the gap, so that the arm
//! meets the face at a low speed, then on past the face. One per approach gap, push depth and
//! contact lead of a fixed grid. With a lead that can just move the lighter (or the more
//! slippery) objects, the response is a step: those objects travel with the arm, the others
//! stay, and the slow contact gives the heavier ones no impact to slide on (docs/results.md,
//! "Face pushes").

use crate::cem::CemOptions;
use crate::trajectory::{Action, NO_LEAD};

/// Gaps (m) between the object's near face and the end effector at the end of the approach.
pub const GAPS: [f32; 2] = [0.05, 0.06];
/// How far (m) past the face the push's target goes.
pub const DEPTHS: [f32; 2] = [0.02, 0.04];
/// Leads per push when the lead is searched: the centres of equal bins of the lead box.
pub const LEADS: usize = 5;
/// Most face pushes one call writes: every gap, depth and lead.
pub const MAX_FACE_PUSHES: usize = GAPS.len() * DEPTHS.len() * LEADS;

/// Where the object is, as the host sees it before learning (m, the frame of the actions).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaceGeometry {
    /// The end effector's start (the trial plan's start).
    pub start: [f32; 3],
    /// The object's centre.
    pub object: [f32; 3],
    /// Half the object's extent along the push (a cube's half side).
    pub half_extent: f32,
}

/// Why no face pushes could be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaceError {
    /// A coordinate or the half extent is not finite, or the half extent is not positive.
    Geometry {
        /// `start`, `object` or `half_extent`.
        field: &'static str,
        /// The value.
        value: f32,
    },
    /// The object is (horizontally) under the start: no direction to push along.
    NoDirection,
    /// An action has fewer than 2 displacement vectors (an approach and a push).
    TooFewSteps {
        /// Its displacement vectors.
        steps: usize,
    },
}

impl core::fmt::Display for FaceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Geometry { field, value } => write!(f, "face geometry `{field}` = {value} is not finite or not positive"),
            Self::NoDirection => write!(f, "the object is under the end effector's start: no direction to push along"),
            Self::TooFewSteps { steps } => write!(f, "face pushes need 2 displacement vectors, the action has {steps}"),
        }
    }
}

impl core::error::Error for FaceError {}

impl FaceGeometry {
    /// The unit horizontal direction from the start to the object.
    fn direction(&self) -> Result<[f32; 2], FaceError> {
        let finite = |field, v: &[f32; 3]| match v.iter().find(|x| !x.is_finite()) {
            Some(&value) => Err(FaceError::Geometry { field, value }),
            None => Ok(()),
        };
        finite("start", &self.start)?;
        finite("object", &self.object)?;
        if !(self.half_extent.is_finite() && self.half_extent > 0.0) {
            return Err(FaceError::Geometry {
                field: "half_extent",
                value: self.half_extent,
            });
        }
        let (dx, dy) = (self.object[0] - self.start[0], self.object[1] - self.start[1]);
        let n = libm::sqrtf(dx * dx + dy * dy); // finite: every input is
        if n <= 1e-3 {
            return Err(FaceError::NoDirection);
        }
        Ok([dx / n, dy / n])
    }
}

/// Writes the face pushes for `geometry` into `out` (as many as fit, at most
/// [`MAX_FACE_PUSHES`]; with the lead not searched only one lead, stiff) and returns how many.
/// Actions of 3 or more displacement vectors push in two stages (half the gap, then the rest
/// and the depth) and hold; actions of 2 push in one. Every entry is clipped to the action box
/// of `cem`, every lead lies in its lead box.
///
/// # Errors
/// [`FaceError`] for a bad geometry or actions of fewer than 2 displacement vectors.
pub fn face_pushes<const W: usize>(geometry: &FaceGeometry, cem: &CemOptions, out: &mut [Action<W>]) -> Result<usize, FaceError> {
    if W < 2 {
        return Err(FaceError::TooFewSteps { steps: W });
    }
    let u = geometry.direction()?;
    let (s, c, h) = (geometry.start, geometry.object, geometry.half_extent);
    let clip = |v: f32| crate::num::clip(v, cem.low, cem.high);
    let leads = if cem.search_lead { LEADS } else { 1 };
    let mut written = 0;
    let mut slots = out.iter_mut();
    for gap in GAPS {
        let behind = [c[0] - u[0] * (h + gap), c[1] - u[1] * (h + gap), c[2]];
        let approach = [clip(behind[0] - s[0]), clip(behind[1] - s[1]), clip(behind[2] - s[2])];
        for depth in DEPTHS {
            let along = |d: f32| [clip(u[0] * d), clip(u[1] * d), 0.0];
            let mut steps = [[0.0; 3]; W];
            match &mut steps[..] {
                [first, second, third, ..] => {
                    (*first, *second, *third) = (approach, along(0.5 * gap), along(0.5 * gap + depth));
                }
                [first, second] => (*first, *second) = (approach, along(gap + depth)),
                _ => {}
            }
            for k in 0..leads {
                let Some(slot) = slots.next() else {
                    return Ok(written);
                };
                *slot = Action {
                    steps,
                    lead: lead_of(cem, k, leads),
                };
                written = written.saturating_add(1);
            }
        }
    }
    Ok(written)
}

/// Lead `k` of `leads`: the centre of bin `k` of the lead box, or stiff when it is not searched.
fn lead_of(cem: &CemOptions, k: usize, leads: usize) -> f32 {
    if !cem.search_lead {
        return NO_LEAD;
    }
    let bin = (cem.lead_high - cem.lead_low) / crate::num::count_f32(leads);
    cem.lead_low + bin * (crate::num::count_f32(k) + 0.5)
}

#[cfg(test)]
mod tests;
