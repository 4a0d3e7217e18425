//! Hardware-in-the-loop over a real link (docs/hil.md): the plant (`causal-probe plant`)
//! serves one simulated rover over a socket; the flight side (`causal-probe flight`) runs the
//! learner over it through the no_std flight half of `causal-probe-link`.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`transport`] | addresses, sockets as `embedded-io` streams, reconnection |
//! | [`plant`] | the simulated plant and its server loop |
//! | [`pacer`] | real-time pacing at the plan's rate |
//! | [`faults`] | link faults injected at the plant |
//! | [`flight`] | the learner's batch interface over the link |
//! | [`firmware`] | the flight firmware on an emulated Cortex-M7 against this plant |
//! | [`report`] | `link.json`: a side's link counts as a file |
//! | [`record`] | the plant's flight recorder: every frame and logged event, as MCAP |

pub mod faults;
pub mod firmware;
pub mod flight;
pub mod pacer;
pub mod plant;
pub mod record;
pub mod report;
pub mod transport;

use crate::scenario::RunConfig;

/// What a plant simulates, as the handshake compares it: CRC-32 of the scenario's case, world
/// and trial sections (the sensor, the learner and the faults are the flight side's own).
pub fn setup_id(config: &RunConfig) -> u32 {
    let parts = serde_json::to_string(&(&config.scenario().case, &config.scenario().world, &config.scenario().trial)).unwrap_or_default();
    crc32(parts.as_bytes())
}

fn crc32(bytes: &[u8]) -> u32 {
    crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(bytes)
}
