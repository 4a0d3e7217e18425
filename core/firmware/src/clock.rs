//! The board's time: SysTick on the core clock (25 MHz on the MPS2 boards) as a 64-bit
//! count, its 24-bit wraps counted by the SysTick exception. Under QEMU's `-icount` the count
//! is the instruction counter (docs/target.md, "Timer and instruction counts").

use core::cell::Cell;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::interrupt::{self, Mutex};
use cortex_m::peripheral::{SYST, syst::SystClkSource};
use cortex_m_rt::exception;

/// Counts per second: the MPS2 core clock.
pub const TIMER_HZ: u32 = 25_000_000;
/// SysTick's reload value: the full 24 bits.
const RELOAD: u32 = 0x00FF_FFFF;
/// Counts per wrap.
const PERIOD: u64 = RELOAD as u64 + 1;

static WRAPS: AtomicU32 = AtomicU32::new(0);
/// The last count read.
static LAST: Mutex<Cell<u64>> = Mutex::new(Cell::new(0));

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::AcqRel);
}

/// A reader of the running count (the counter itself is global: one per core).
#[derive(Clone, Copy, Debug)]
pub struct Clock(());

impl Clock {
    /// Starts SysTick free-running on the core clock with its wrap exception.
    pub fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        Self(())
    }

    /// Counts since [`Clock::start`], never less than the last reading: a wrap whose
    /// exception has not run yet (the counter reloads before its exception is taken) shows as
    /// a count below the last one, and is added.
    pub fn now(&self) -> u64 {
        interrupt::free(|cs| {
            let current = SYST::get_current();
            let wraps = WRAPS.load(Ordering::Acquire);
            let mut count = u64::from(wraps) * PERIOD + u64::from(RELOAD.saturating_sub(current));
            let last = LAST.borrow(cs);
            if count < last.get() {
                count = count.saturating_add(PERIOD).max(last.get());
            }
            last.set(count);
            count
        })
    }

    /// Counts for `seconds` (at least 1).
    pub fn counts(seconds: f32) -> u64 {
        let c = seconds * TIMER_HZ as f32;
        if c.is_finite() && c >= 1.0 { c as u64 } else { 1 }
    }
}
