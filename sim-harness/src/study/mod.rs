//! Studies over many seeds, the orchestration above a single seed: running a scenario's seeds
//! with a checkpoint after each ([`seeds`]), a run's output files ([`outputs`]), a
//! reproduction's rows and their division into shards ([`plan`]), running one shard
//! ([`shard`]), the tables ([`tables`]), a whole reproduction ([`reproduce`]) and the assembly
//! of shards ([`merge`]).
//!
//! Nothing here prints: progress and the lines for the user go to a [`Progress`] the caller
//! gives (the program's bars, or [`Quiet`] in tests).

pub mod best_plot;
pub mod merge;
pub mod outputs;
pub mod plan;
pub mod reproduce;
pub mod seeds;
pub mod shard;
pub mod status;
pub mod tables;

pub use seeds::{Progress, Quiet};
