//! # causal-probe-firmware
//!
//! The learner of causal-probe as bare-metal flight firmware for a Cortex-M7, here the
//! `mps2-an500` board under `qemu-system-arm` (docs/target.md): cortex-m-rt start-up, the HIL
//! link over UART0 to `causal-probe plant`, SysTick as the clock, the session's configuration
//! and report by semihosting files, and checkpoints in non-volatile storage.
//!
//! It is also a link-time proof that this firmware cannot panic: the panic handler calls a
//! symbol defined nowhere, so the firmware links only when no panic path survives.
#![no_std]
#![no_main]

mod clock;
mod host;
mod nvm;
mod session;
mod stack;
mod uart;

use causal_probe_core::hal::ErrorKind;
use causal_probe_link::protocol::WireKind;
use causal_probe_link::session::{Record, SessionConfig};
use cortex_m_rt::entry;

/// Largest configuration file.
const CONFIG_MAX: usize = 1024;

#[entry]
fn main() -> ! {
    let code = match start() {
        Ok(()) => 0,
        Err((failure, Some(mut report))) => {
            let record = Record::Failed {
                stage: failure.stage,
                kind: WireKind::from(failure.kind),
            };
            let _ = report.write(&record);
            1
        }
        Err((_, None)) => 2,
    };
    host::exit(code)
}

/// Reads the configuration and runs the session; the report, once it exists, with a failure.
fn start() -> Result<(), (session::Failure, Option<session::Report>)> {
    let mut report = session::Report::create().map_err(|f| (f, None))?;
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        return Err((session::fail("peripherals", ErrorKind::InvalidConfig), Some(report)));
    };
    let mut buf = [0u8; CONFIG_MAX];
    let cfg = host::File::read_only(c"config.bin")
        .and_then(|mut f| f.read_all(&mut buf))
        .ok()
        .and_then(|n| postcard::from_bytes::<SessionConfig>(buf.get(..n)?).ok());
    let Some(cfg) = cfg else {
        return Err((session::fail("configuration", ErrorKind::InvalidConfig), Some(report)));
    };
    // Real time: SysTick wraps once per control period.
    let period = cfg
        .realtime
        .then(|| u32::try_from(clock::Clock::counts(cfg.plan.dt)).unwrap_or(u32::MAX));
    let clock = clock::Clock::start(peripherals.SYST, period);
    match session::run(&cfg, clock, &mut report) {
        Ok(()) => Ok(()),
        Err(f) => Err((f, Some(report))),
    }
}

#[cfg(not(feature = "panic-loop"))]
#[allow(unsafe_code)]
unsafe extern "C" {
    /// Defined nowhere: referenced only if a panic path survives optimisation.
    safe fn causal_probe_firmware_panic_path_is_linked() -> !;
}

#[cfg(not(feature = "panic-loop"))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    causal_probe_firmware_panic_path_is_linked()
}

/// With feature `panic-loop` (to find a panic path the proof refused: disassemble and look
/// for calls of the handler), a panic stops the emulation with status 101.
#[cfg(feature = "panic-loop")]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    host::exit(101)
}
