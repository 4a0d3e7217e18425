//! One module per subcommand of `causal-probe`, and the pieces they share.

pub mod args;
pub mod bench;
pub mod best_plot;
pub mod budget;
pub mod classify;
pub mod flight;
pub mod merge;
pub mod plan;
pub mod plant;
pub mod reproduce;
pub mod run;
pub mod seeds;
pub mod shard;
pub mod target;
