//! # causal-probe-sim
//!
//! The simulated planetary test bench of causal-probe: the core's HAL traits implemented on
//! rapier3d worlds, so the *same core code* that would run on rover compute learns here, and
//! the `causal-probe` command-line program that runs, reproduces and reports it.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`scenario`] | scenario files -> validated configuration |
//! | [`checkpoint`] | results.json after every seed; `--resume` refuses edited files |
//! | [`inject`] | deterministic fault injection around a rig |
//! | [`link`] | HIL over a socket: the plant server and the flight side |
//! | [`world`] | one rapier world (arm from the URDF, cube, ground, rover) as a per-trial rig |
//! | [`bench`](mod@bench) | the batch interface over many worlds: factor sampling, parallel rollouts |
//! | [`runner`] | seeds of the learner, held-out scoring, results |
//! | [`output`] | atomic file writes, the output folder check |
//! | [`report`] | tables, JSON, CSV |
//! | [`phases`] | where a rollout's time goes, tick by tick, by phase of the trial |
//! | [`plot`] | reward curves and clustered series as PNG and SVG |
//! | [`budget`] | the core's RAM per structure and measured stack use |

pub mod bench;
pub mod budget;
pub mod checkpoint;
pub mod inject;
pub mod link;
pub mod output;
pub mod phases;
pub mod plot;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod world;

use causal_probe_core::reference;

/// Displacement vectors per action compiled into this build.
pub const WAYPOINTS: usize = reference::WAYPOINTS;
/// Samples per series compiled into this build.
pub const SAMPLES: usize = reference::SAMPLES;
/// Environments per action.
pub const ENVIRONMENTS: usize = reference::ENVIRONMENTS;
/// Actions per iteration.
pub const ACTIONS: usize = reference::ACTIONS;
/// Iterations.
pub const ITERATIONS: usize = reference::ITERATIONS;
/// Held-out environments.
pub const HELDOUT: usize = reference::HELDOUT;

/// The learner at this build's capacities.
pub type SimLearner = causal_probe_core::learner::Learner<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS>;
/// A learned action at this build's capacities.
pub type SimLearned = causal_probe_core::learner::Learned<WAYPOINTS, SAMPLES>;
/// A series at this build's capacity.
pub type SimSeries = causal_probe_core::series::Series<SAMPLES>;
/// An action at this build's capacity.
pub type SimAction = causal_probe_core::trajectory::Action<WAYPOINTS>;
