//! The board's time: SysTick on the core clock (25 MHz on the MPS2 boards) as a 64-bit count.
//! The 24-bit down-counter's wraps are counted where it is read: a reading above the last
//! one means it reloaded in between. So the clock needs a reading at least once per wrap
//! (0.67 s), which every wait for the link and every request give; no interrupt is used (under
//! QEMU the wrap exception was seen taken late, by millions of readings). Under QEMU's
//! `-icount` the count is the instruction counter (docs/target.md, "Timer and instruction
//! counts").

use core::cell::Cell;
use cortex_m::interrupt::{self, Mutex};
use cortex_m::peripheral::{SYST, syst::SystClkSource};

/// Counts per second: the MPS2 core clock.
pub const TIMER_HZ: u32 = 25_000_000;
/// SysTick's reload value: the full 24 bits.
const RELOAD: u32 = 0x00FF_FFFF;
/// Counts per wrap.
const PERIOD: u64 = RELOAD as u64 + 1;

/// The last counter value read and the wraps counted.
static STATE: Mutex<Cell<(u32, u64)>> = Mutex::new(Cell::new((RELOAD, 0)));

/// A reader of the running count (the counter itself is global: one per core).
#[derive(Clone, Copy, Debug)]
pub struct Clock(());

impl Clock {
    /// Starts SysTick free-running on the core clock, without its interrupt.
    pub fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.disable_interrupt();
        syst.enable_counter();
        interrupt::free(|cs| STATE.borrow(cs).set((RELOAD, 0)));
        Self(())
    }

    /// Counts since [`Clock::start`].
    pub fn now(&self) -> u64 {
        interrupt::free(|cs| {
            let state = STATE.borrow(cs);
            let (last, mut wraps) = state.get();
            let current = SYST::get_current();
            if current > last {
                wraps = wraps.saturating_add(1);
            }
            state.set((current, wraps));
            wraps * PERIOD + u64::from(RELOAD.saturating_sub(current))
        })
    }

    /// Counts for `seconds` (at least 1).
    pub fn counts(seconds: f32) -> u64 {
        let c = seconds * TIMER_HZ as f32;
        if c.is_finite() && c >= 1.0 { c as u64 } else { 1 }
    }
}
