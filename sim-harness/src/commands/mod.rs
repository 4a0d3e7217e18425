//! One module per subcommand of `causal-probe`, and the pieces they share.

pub mod args;
pub mod bench;
pub mod budget;
pub mod calibrate;
pub mod classify;
pub mod factors;
pub mod flight;
pub mod plant;
pub mod progress;
pub mod replay;
pub mod reproduce;
pub mod run;
pub mod target;

use causal_probe_sim::runner::SeedResult;

/// How a subcommand failed: an error (exit 1), or a run that wrote its outputs but not a
/// result for every seed (exit 3: a seed stopped on faults, or has no held-out score).
pub enum Failure {
    /// Nothing usable: a bad flag or scenario, a failed write, a fatal error.
    Error(String),
    /// The outputs are written, and some seeds in them are not results (named).
    Incomplete(String),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Self::Error(e)
    }
}

/// The library's errors, as the message the program prints (each names what is wrong).
macro_rules! failure_from {
    ($($t:ty),* $(,)?) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Self {
                Self::Error(e.to_string())
            }
        }
    )*};
}

failure_from!(
    causal_probe_sim::output::OutputError,
    causal_probe_sim::output::ReadError,
    causal_probe_sim::report::LearnedError,
    causal_probe_sim::study::StudyError,
    causal_probe_sim::study::plan::PlanError,
    causal_probe_sim::study::merge::MergeError,
    causal_probe_sim::study::seeds::SeedsError,
    causal_probe_sim::link::transport::TimingError,
    causal_probe_sim::link::transport::AddressError,
    causal_probe_sim::link::transport::ListenError,
    causal_probe_sim::link::faults::LinkFaultError,
    causal_probe_sim::link::firmware::BoardLimit,
    causal_probe_sim::replay::ReplayError,
    causal_probe_sim::replay::McapError,
    causal_probe_sim::link::record::RecordError,
    causal_probe_sim::replay::trials::TrialLogError,
    causal_probe_sim::recorded::RecordedError,
    causal_probe_sim::calibration::CalibrateError,
);

impl From<&str> for Failure {
    fn from(e: &str) -> Self {
        Self::Error(e.into())
    }
}

/// `Err(Failure::Incomplete)` naming the seeds of `results` that are not results.
///
/// # Errors
/// As said.
pub fn every_seed_a_result(results: &[SeedResult]) -> Result<(), Failure> {
    match causal_probe_sim::study::status::not_results(results) {
        None => Ok(()),
        Some(why) => Err(Failure::Incomplete(why)),
    }
}
