//! # causal-probe-link
//!
//! Hardware-in-the-loop over a real link: the flight software on one computer, the plant (the
//! simulated arm, object and planet, or an arm emulator) on another, joined by a serial line
//! or a socket. `no_std`, heap-free, written against the `embedded-io` traits, so the same code
//! drives a UART on rover compute and a Unix socket on a test bench.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`protocol`] | the messages and the protocol version |
//! | [`frame`] | postcard message, sequence number and CRC-32 in a COBS frame |
//! | [`endpoint`] | one end of a link: framed send and receive, traffic and fault counts |
//! | [`rig`] | the flight side: the core's HAL traits over the link |
//! | [`plant`] | the plant's side: requests to calls on a [`plant::Plant`], sequence checks |
//! | [`batch`] | the batch interface over the rig: an action's trials in turn, with the plant's noise seeds |
//! | [`session`] | a session on a flight computer: its configuration, report and resume state |
//!
//! docs/hil.md describes the protocol, its fault handling and its measured cost.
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

pub mod batch;
pub mod endpoint;
pub mod frame;
pub mod plant;
pub mod protocol;
pub mod rig;
pub mod session;

pub use batch::{LinkBatch, LinkTrial, trial_noise};
pub use endpoint::{Endpoint, LinkIoError, LinkStats};
pub use plant::{Dispatcher, Event, Plant};
pub use protocol::{Reply, Request, Snapshot, Truth, VERSION};
pub use rig::{LinkError, LinkRig, Pacer, PlantInfo};

#[cfg(test)]
mod tests;
