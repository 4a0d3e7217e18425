//! Closed-form inverse kinematics for the azimuth-shoulder-elbow arm, with projection of an
//! unreachable target onto the *nearest* reachable point.
//!
//! The reachable set is every end-effector centre the joint ranges allow whose height is at
//! least [`ArmModel::min_effector_height`]. With the elbow folding downwards the in-plane
//! solution is unique, so a reachable target has one answer. For an unreachable target the
//! nearest point lies on the boundary of the set, which is made of the arcs traced when one
//! joint sits at a limit, and of the ground line; [`solve`] checks every candidate on them
//! (a fixed, bounded number) and keeps the closest.

use crate::Vec3;
use crate::arm::{ArmModel, ELBOW, JointAngles, SHOULDER};
use libm::{asinf, atan2f, cosf, sinf, sqrtf};

const PI: f32 = core::f32::consts::PI;
const TAU: f32 = core::f32::consts::TAU;

/// Options of the IK solver.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IkOptions {
    /// Slack (m, and rad for angles) when deciding that a target is reachable as it is.
    pub tolerance: f32,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self { tolerance: 1e-6 }
    }
}

/// The answer of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint angles `[azimuth, shoulder, elbow]`, inside the joint ranges.
    pub angles: JointAngles,
    /// Where the end-effector centre is for those angles (forward kinematics).
    pub reached: Vec3,
    /// True when the target was outside the reachable set and was projected.
    pub projected: bool,
    /// Distance from the target to `reached` (m); about 0 when not projected.
    pub distance: f32,
}

/// Why IK could not run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkError {
    /// A target coordinate is NaN or infinite.
    NonFinite {
        /// Which coordinate (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Its value.
        value: f32,
    },
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite { axis, value } => {
                write!(
                    f,
                    "IK target coordinate {} is not finite ({value})",
                    ["x", "y", "z"].get(*axis).unwrap_or(&"?")
                )
            }
        }
    }
}

/// `angle` moved by whole turns into `[from, from + 2π)`.
fn wrap_from(angle: f32, from: f32) -> f32 {
    let mut a = angle;
    // Inputs come from atan2/asin and limits within [-π, π]: two corrections always suffice.
    for _ in 0..4 {
        if a < from {
            a += TAU;
        } else if a >= from + TAU {
            a -= TAU;
        } else {
            break;
        }
    }
    a
}

/// `angle` wrapped into `(-π, π]`.
fn wrap_pi(angle: f32) -> f32 {
    let a = wrap_from(angle, -PI);
    if a <= -PI { a + TAU } else { a }
}

/// Exact in-plane IK: the unique `(shoulder, elbow)` placing the tip at `(r, z)`, if the
/// distance from the shoulder allows one (ignores joint ranges and the ground).
fn planar_raw(arm: &ArmModel, r: f32, z: f32) -> Option<(f32, f32)> {
    let (sr, sz) = arm.shoulder();
    let (dr, dz) = (r - sr, z - sz);
    let (l1, l2) = (arm.upper_arm, arm.forearm);
    let d2 = dr * dr + dz * dz;
    let c = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0 - 1e-5..=1.0 + 1e-5).contains(&c) {
        return None;
    }
    let c = c.clamp(-1.0, 1.0);
    let s = -sqrtf((1.0 - c * c).max(0.0));
    let b = atan2f(s, c);
    let (k1, k2) = (l1 + l2 * c, l2 * s);
    let a = atan2f(k1 * dz - k2 * dr, k1 * dr + k2 * dz);
    Some((wrap_pi(a), b))
}

/// In-plane IK with joint ranges and ground checked: `Some((a, b))` when `(r, z)` is
/// reachable within `tol`.
fn planar_reachable(arm: &ArmModel, r: f32, z: f32, tol: f32) -> Option<(f32, f32)> {
    if z < arm.min_effector_height() - tol {
        return None;
    }
    let (a, b) = planar_raw(arm, r, z)?;
    let (sh, el) = (&arm.joints[SHOULDER], &arm.joints[ELBOW]);
    // An elbow at -π may come back as +π from atan2.
    let b = if b > el.upper + tol && b - TAU >= el.lower - tol {
        b - TAU
    } else {
        b
    };
    (sh.contains(a, tol) && el.contains(b, tol)).then_some((sh.clamp(a), el.clamp(b)))
}

/// Direction offset of the tip seen from the shoulder, relative to the upper arm, for elbow `b`.
fn elbow_offset(arm: &ArmModel, b: f32) -> f32 {
    atan2f(arm.forearm * sinf(b), arm.upper_arm + arm.forearm * cosf(b))
}

/// A boundary arc of the planar reachable region: one joint held at a limit.
#[derive(Clone, Copy)]
struct Arc {
    /// Centre `(r, z)`.
    centre: (f32, f32),
    radius: f32,
    /// Start angle and sweep (rad), sweep >= 0.
    start: f32,
    sweep: f32,
    /// Which joint is held (SHOULDER or ELBOW) and at what angle.
    held: usize,
    held_angle: f32,
}

impl Arc {
    /// Joint angles `(a, b)` of the point at direction `phi` on the arc.
    fn joints(&self, arm: &ArmModel, phi: f32) -> (f32, f32) {
        if self.held == SHOULDER {
            (self.held_angle, phi - self.held_angle)
        } else {
            (phi - elbow_offset(arm, self.held_angle), self.held_angle)
        }
    }

    /// `phi` as an offset into the arc, if the arc covers it.
    fn covers(&self, phi: f32, tol: f32) -> Option<f32> {
        let t = wrap_from(phi, self.start - tol);
        (t <= self.start + self.sweep + tol).then_some(t)
    }
}

/// The four boundary arcs of the planar region.
fn arcs(arm: &ArmModel) -> [Arc; 4] {
    let (sr, sz) = arm.shoulder();
    let (sh, el) = (arm.joints[SHOULDER], arm.joints[ELBOW]);
    let shoulder_arc = |a: f32| Arc {
        centre: (sr + arm.upper_arm * cosf(a), sz + arm.upper_arm * sinf(a)),
        radius: arm.forearm,
        start: a + el.lower,
        sweep: el.upper - el.lower,
        held: SHOULDER,
        held_angle: a,
    };
    let elbow_arc = |b: f32| {
        let (l1, l2) = (arm.upper_arm, arm.forearm);
        Arc {
            centre: (sr, sz),
            radius: sqrtf((l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cosf(b)).max(0.0)),
            start: sh.lower + elbow_offset(arm, b),
            sweep: sh.upper - sh.lower,
            held: ELBOW,
            held_angle: b,
        }
    };
    [
        shoulder_arc(sh.lower),
        shoulder_arc(sh.upper),
        elbow_arc(el.lower),
        elbow_arc(el.upper),
    ]
}

/// Nearest reachable in-plane point to `(r, z)`: `(squared distance, a, b)`.
fn planar_nearest(arm: &ArmModel, r: f32, z: f32, tol: f32) -> Option<(f32, f32, f32)> {
    if let Some((a, b)) = planar_reachable(arm, r, z, tol) {
        return Some((0.0, a, b));
    }
    let zmin = arm.min_effector_height();
    let mut best: Option<(f32, f32, f32)> = None;
    let mut consider = |a: f32, b: f32| {
        let a = arm.joints[SHOULDER].clamp(a);
        let b = arm.joints[ELBOW].clamp(b);
        let (pr, pz) = arm.planar(a, b);
        if pz < zmin - 1e-5 {
            return;
        }
        let d2 = (pr - r) * (pr - r) + (pz - z) * (pz - z);
        if best.is_none_or(|(bd, _, _)| d2 < bd) {
            best = Some((d2, a, b));
        }
    };
    // The ground line: the foot of the perpendicular, if reachable.
    if let Some((a, b)) = planar_reachable(arm, r, zmin, 1e-5) {
        consider(a, b);
    }
    for arc in arcs(arm) {
        let (cr, cz) = arc.centre;
        let mut on_arc = |phi: f32| {
            if let Some(t) = arc.covers(phi, 1e-6) {
                let (a, b) = arc.joints(arm, t.min(arc.start + arc.sweep));
                consider(a, b);
            }
        };
        // Radial projection onto the arc's circle.
        if (r - cr).abs() > 0.0 || (z - cz).abs() > 0.0 {
            on_arc(atan2f(z - cz, r - cr));
        }
        // End points.
        on_arc(arc.start);
        on_arc(arc.start + arc.sweep);
        // Where the arc crosses the ground line.
        if arc.radius > 0.0 {
            let v = (zmin - cz) / arc.radius;
            if (-1.0..=1.0).contains(&v) {
                let phi = asinf(v);
                on_arc(phi);
                on_arc(PI - phi);
            }
        }
    }
    best
}

/// `|a - b|` computed in f64 (for targets whose f32 squared distance overflows).
#[allow(clippy::cast_possible_truncation)] // the f32 result saturates to f32::MAX at worst
fn distance_f64(a: &Vec3, b: &Vec3) -> f32 {
    let d2: f64 = a
        .iter()
        .zip(b.iter())
        .map(|(x, y)| {
            let d = f64::from(*x) - f64::from(*y);
            d * d
        })
        .sum();
    (libm::sqrt(d2) as f32).min(f32::MAX)
}

/// Inverse kinematics of `target`, projected onto the reachable set when outside it.
///
/// # Errors
/// [`IkError::NonFinite`] when a target coordinate is NaN or infinite.
pub fn solve(arm: &ArmModel, target: &Vec3, options: &IkOptions) -> Result<IkSolution, IkError> {
    for (axis, &value) in target.iter().enumerate() {
        if !value.is_finite() {
            return Err(IkError::NonFinite { axis, value });
        }
    }
    let (x, y, z) = (target.x, target.y, target.z);
    let az_lim = arm.joints[crate::arm::AZIMUTH];
    let theta = atan2f(y, x);
    let aligned = wrap_pi(theta);
    let opposite = wrap_pi(theta + PI);
    // Candidate azimuths: facing the target, facing away (reaching back), the two limits.
    let candidates = [
        (aligned, az_lim.contains(aligned, 0.0)),
        (opposite, az_lim.contains(opposite, 0.0)),
        (az_lim.lower, true),
        (az_lim.upper, true),
    ];
    let mut best: Option<(f32, JointAngles)> = None;
    for (az, usable) in candidates {
        if !usable {
            continue;
        }
        let (c, s) = (cosf(az), sinf(az));
        let radial = x * c + y * s;
        let off_plane = -x * s + y * c;
        let h2 = off_plane * off_plane;
        // Off-plane distance is a lower bound for this azimuth: skip it if it cannot win.
        if best.is_some_and(|(bd, _)| h2 >= bd) {
            continue;
        }
        if let Some((d2, a, b)) = planar_nearest(arm, radial, z, options.tolerance) {
            let total = h2 + d2;
            if best.is_none_or(|(bd, _)| total < bd) {
                best = Some((total, [az, a, b]));
            }
            if d2 == 0.0 && (az == aligned || az == opposite) {
                break; // reachable as it is: the common, fast path
            }
        }
    }
    // The region is never empty for a valid arm; fall back to the rest pose (inside every
    // joint range) for safety.
    let angles = match best {
        Some((_, q)) => q,
        None => [az_lim.clamp(0.0), arm.joints[SHOULDER].upper, arm.joints[ELBOW].lower],
    };
    let reached = arm.forward(&angles);
    // nalgebra `f32` vector subtraction: float math, it cannot panic.
    #[allow(clippy::arithmetic_side_effects)]
    let mut distance = (reached - target).norm();
    if !distance.is_finite() {
        // A huge finite target overflows the f32 squared norm: measure it in f64.
        distance = distance_f64(&reached, target);
    }
    Ok(IkSolution {
        angles,
        reached,
        projected: distance > options.tolerance.max(1e-5),
        distance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn uniform(rng: &mut Xoshiro256PlusPlus, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32)
    }

    fn random_joints(arm: &ArmModel, rng: &mut Xoshiro256PlusPlus) -> JointAngles {
        let mut q = [0.0; 3];
        for (qi, lim) in q.iter_mut().zip(arm.joints.iter()) {
            *qi = uniform(rng, lim.lower, lim.upper);
        }
        q
    }

    #[test]
    fn reachable_targets_round_trip_within_1e_5() {
        let arm = ArmModel::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut checked = 0;
        let mut worst = 0.0f32;
        for _ in 0..20_000 {
            let q = random_joints(&arm, &mut rng);
            let p = arm.forward(&q);
            if p.z < arm.min_effector_height() {
                continue;
            }
            let sol = solve(&arm, &p, &IkOptions::default()).unwrap();
            let err = (arm.forward(&sol.angles) - p).norm();
            worst = worst.max(err);
            assert!(err < 1e-5, "target {p:?} q {q:?} -> {sol:?} err {err}");
            assert!(arm.within_limits(&sol.angles, 0.0));
            checked += 1;
        }
        assert!(checked > 10_000);
        assert!(worst < 1e-5);
    }

    #[test]
    fn start_pose_is_reachable() {
        let arm = ArmModel::default();
        let sol = solve(&arm, &Vec3::new(1.0, 0.0, 0.3), &IkOptions::default()).unwrap();
        assert!(!sol.projected && sol.distance < 1e-5, "{sol:?}");
    }

    #[test]
    fn below_ground_projects_to_ground() {
        let arm = ArmModel::default();
        let sol = solve(&arm, &Vec3::new(1.2, 0.1, -0.4), &IkOptions::default()).unwrap();
        assert!(sol.projected);
        assert!((sol.reached - Vec3::new(1.2, 0.1, 0.05)).norm() < 1e-4, "{sol:?}");
        assert!((sol.distance - 0.45).abs() < 1e-4);
    }

    #[test]
    fn non_finite_target_is_an_error() {
        let arm = ArmModel::default();
        let err = solve(&arm, &Vec3::new(0.0, f32::NAN, 0.0), &IkOptions::default()).unwrap_err();
        assert!(matches!(err, IkError::NonFinite { axis: 1, .. }));
    }

    /// The projection is never farther than the nearest point of a dense joint-space grid.
    #[test]
    fn projection_beats_dense_grid_on_1000_targets() {
        let arm = ArmModel::default();
        const G: usize = 72;
        // Feasible in-plane points of the (shoulder, elbow) grid.
        let mut plane = [(0.0f32, 0.0f32); G * G];
        let mut n = 0;
        for i in 0..G {
            for j in 0..G {
                let sh = arm.joints[SHOULDER];
                let el = arm.joints[ELBOW];
                let a = sh.lower + (sh.upper - sh.lower) * i as f32 / (G - 1) as f32;
                let b = el.lower + (el.upper - el.lower) * j as f32 / (G - 1) as f32;
                let (r, z) = arm.planar(a, b);
                if z >= arm.min_effector_height() {
                    plane[n] = (r, z);
                    n += 1;
                }
            }
        }
        let az = arm.joints[0];
        let azs: [(f32, f32); G] = core::array::from_fn(|k| {
            let t = az.lower + (az.upper - az.lower) * k as f32 / (G - 1) as f32;
            (cosf(t), sinf(t))
        });
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut projected = 0;
        for _ in 0..1000 {
            let p = Vec3::new(
                uniform(&mut rng, -1.0, 2.8),
                uniform(&mut rng, -2.0, 2.0),
                uniform(&mut rng, -1.5, 2.5),
            );
            let sol = solve(&arm, &p, &IkOptions::default()).unwrap();
            assert!(arm.within_limits(&sol.angles, 0.0));
            assert!(sol.reached.z >= arm.min_effector_height() - 1e-5);
            let mut grid_best = f32::INFINITY;
            for &(c, s) in azs.iter() {
                for &(r, z) in plane[..n].iter() {
                    let d2 = (r * c - p.x).powi(2) + (r * s - p.y).powi(2) + (z - p.z).powi(2);
                    grid_best = grid_best.min(d2);
                }
            }
            let grid_best = grid_best.sqrt();
            assert!(
                sol.distance <= grid_best + 1e-5,
                "target {p:?}: ik {} grid {grid_best} {sol:?}",
                sol.distance
            );
            if sol.projected {
                projected += 1;
            }
        }
        assert!(projected > 300, "only {projected} of 1000 targets needed projection");
    }
}
