//! One module per subcommand of `causal-probe`, and the pieces they share.

pub mod args;
pub mod bench;
pub mod budget;
pub mod classify;
pub mod flight;
pub mod plant;
pub mod reproduce;
pub mod run;
pub mod seeds;
