//! # causal-probe-core
//!
//! The part of causal-probe that flies: a robotic arm learns, by itself, which pokes, pushes
//! and flips reveal a hidden physical property (mass, friction, gravity) of objects it has
//! never seen (after McDonnell et al., "Autonomous Robotic Arm Manipulation for Planetary
//! Missions using Causal Machine Learning", and Sontakke et al., "Causal Curiosity").
//!
//! The crate is `#![no_std]` with **no heap**: every buffer has a capacity fixed at compile time
//! by a const generic, so its RAM, stack and time can be budgeted before flight. It talks to the
//! arm through the small traits of [`hal`]; a simulator or the rover implements them.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`arm`] | arm model: geometry, joint and torque limits, forward kinematics |
//! | [`ik`] | closed-form inverse kinematics with projection onto the reachable set |
//! | [`trajectory`] | an action, the trial plan and its straight-line targets |
//! | [`trial`] | one monitored trial with safe hold and retries ([`trial::Executor`]), host-driven tick by tick ([`trial::TrialMachine`]) or as a loop over a rig |
//! | `monitor` (internal) | the per-tick fault checks and the bridging of bad object samples |
//! | [`fault`] | monitor limits, the response policy, fault counters |
//! | [`series`] | fixed-size time series of object positions, and the sensor model |
//! | [`hal`] | the per-trial device traits, with portable error kinds (a leaf) |
//! | [`batch`] | the batch interface the learner runs against: N environments per action |
//! | [`kmeans`] | time-series k-means (Euclidean, k-means++, restarts, Lloyd) |
//! | [`score`] | F1 with the best cluster-to-class mapping, silhouette, reward |
//! | [`cem`] | the cross-entropy method with smoothing |
//! | [`learner`] | the loop: plan, roll out, cluster, score, update (a whole iteration, or trial by trial); its [`learner::Evaluator`] scores one action in the batch's environments (and the held-out set) |
//! | [`sequential`] | the batch interface on one real rig: the environments one after the other |
//! | [`classify`] | use a learned action and its centroids on a new object |
//! | [`calibrate`] | the factor's value from one trial: the response curve fitted in simulation, and the checkpoint that carries it with the learner |
//! | [`rng`] | uniform and normal samplers on any `rand_core` generator |
//! | `synthetic` | an analytic stand-in for physics, to test the learner without a simulator (feature `testing`) |
//! | `testing` | `KinematicRig`, a rig test double (feature `testing`) |
#![no_std]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss,
        clippy::cast_possible_wrap
    )
)]

pub mod arm;
pub mod batch;
pub mod calibrate;
pub mod cem;
pub mod classify;
pub mod face;
pub mod fault;
pub mod hal;
pub mod ik;
pub mod kinds;
pub mod kmeans;
pub mod learner;
pub(crate) mod monitor;
mod num;
pub mod rng;
pub mod score;
pub mod sequential;
pub mod series;
#[cfg(any(test, feature = "testing"))]
pub mod synthetic;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod trajectory;
pub mod trial;
mod wire;

pub use nalgebra::Vector3;

/// A point or displacement in the arm's frame (metres, z up).
pub type Vec3 = Vector3<f32>;

/// Capacities of the reference scenario (docs/scenario.md), for users who want the defaults.
pub mod reference {
    /// Displacement vectors per action (W).
    pub const WAYPOINTS: usize = 3;
    /// Samples per time series (20 Hz over 2.5 s).
    pub const SAMPLES: usize = 50;
    /// Environments per action (N).
    pub const ENVIRONMENTS: usize = 16;
    /// Most actions per iteration (the paper's largest setting).
    pub const ACTIONS: usize = 60;
    /// Most CEM iterations.
    pub const ITERATIONS: usize = 20;
    /// Held-out environments the final action is scored on (at most).
    pub const HELDOUT: usize = 64;
    /// Clusters (k).
    pub const CLUSTERS: usize = 2;
}
