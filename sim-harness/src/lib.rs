//! # causal-probe-sim
//!
//! The simulated planetary test bench of causal-probe: the core's HAL traits implemented on
//! rapier3d worlds, so the *same core code* that would run on rover compute learns here, and
//! the `causal-probe` command-line program that runs, reproduces and reports it.
//!
//! Its modules form a one-way stack (docs/architecture.md, "Layers"; checked by
//! `scripts/layers.py`), bottom first:
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`output`] | atomic file writes, the output folder check |
//! | [`asset`] | the arm's URDF, read once, and the core's arm model from it |
//! | [`scenario`] | scenario files -> validated configuration; overrides; the `[faults]` section |
//! | [`world`] | one rapier world (arm from the URDF, cube, ground, rover) as a per-trial rig |
//! | [`inject`] | deterministic fault injection around a rig |
//! | [`bench`](mod@bench) | the batch interface over many worlds: factor sampling, parallel rollouts |
//! | [`phases`] | where a rollout's time goes, tick by tick, by phase of the trial |
//! | [`budget`] | the core's RAM per structure and measured stack use |
//! | [`runner`] | one seed of the learner, held-out scoring |
//! | `stats` | statistics over seeds (means, confidence intervals, curves) |
//! | [`ceiling`] | the Bayes ceilings of F1 and R for a case |
//! | [`report`] | tables, JSON, CSV |
//! | `plot` | reward curves and clustered series as PNG and SVG |
//! | [`checkpoint`] | results.json after every seed; `--resume` refuses edited files |
//! | [`calibration`] | the factor's value read from one trial of a learned action, fitted and scored in simulation |
//! | [`hierarchy`] | a two-factor case learned without labels, one action per factor, scored per factor |
//! | [`replay`] | a seed's final action re-simulated tick by tick, written as MCAP for Foxglove |
//! | [`link`] | HIL over a socket: the plant server and the flight side; the firmware's plant |
//! | [`recorded`] | series recorded elsewhere (a CSV, a flight recorder's MCAP), read for `classify` |
//! | [`study`] | many seeds: checkpoints, output files, a reproduction's plan, shards, tables, merge |

pub mod asset;
pub mod bench;
pub mod budget;
pub mod calibration;
pub mod ceiling;
pub mod checkpoint;
pub(crate) mod counts;
pub mod hierarchy;
pub mod inject;
pub mod link;
pub mod output;
pub mod phases;
pub(crate) mod plot;
pub mod recorded;
pub mod replay;
pub mod report;
pub mod runner;
pub mod scenario;
pub(crate) mod stats;
pub mod study;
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
/// Held-out environments this bench scores at most, in batches of [`HELDOUT_BATCH`].
/// Held-out scoring is a bench statistic (it needs the objects' true classes, which a rover
/// does not have), so it goes beyond the firmware's capacity for its HIL runs.
pub const HELDOUT: usize = 256;
/// Held-out environments scored together (one clustering): the firmware's capacity,
/// [`reference::HELDOUT`], within the k-means work the core allows one fit.
pub const HELDOUT_BATCH: usize = reference::HELDOUT;

/// Most kinds of object (clusters) this bench learns: a case's peaks, 2 to 4. The firmware and
/// the C API keep the core's default of 2.
pub const CLUSTERS: usize = 4;

/// The learner at this build's capacities.
pub type SimLearner = causal_probe_core::learner::Learner<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS, CLUSTERS>;
/// A learned action at this build's capacities.
pub type SimLearned = causal_probe_core::learner::Learned<WAYPOINTS, SAMPLES, CLUSTERS>;
/// A series at this build's capacity.
pub type SimSeries = causal_probe_core::series::Series<SAMPLES>;
/// An action at this build's capacity.
pub type SimAction = causal_probe_core::trajectory::Action<WAYPOINTS>;
