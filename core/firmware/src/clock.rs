//! The board's time: SysTick on the core clock (25 MHz on the MPS2 boards) as a 64-bit count,
//! and in real-time mode the control period's timer.
//!
//! The 24-bit down-counter's wraps are counted where it is read: a reading above the last
//! one means it reloaded in between. So the clock needs a reading at least once per wrap,
//! which every wait for the link and every request give. Lock-stepped, the counter runs its
//! full 24 bits (a wrap each 0.67 s) without its interrupt. In real time it wraps once per
//! control period, and [`pace`] sleeps (WFI) until the wrap: the SysTick exception is enabled
//! but masked (PRIMASK), so it is only pending, never taken, and wakes the core (under QEMU the
//! wrap exception was seen taken late, by millions of readings; a pending flag read after the
//! wake is not). Under QEMU's `-icount` the count is the instruction counter (docs/target.md,
//! "Timer and instruction counts").

use causal_probe_link::session::Cost;
use core::cell::Cell;
use cortex_m::interrupt::{self, Mutex};
use cortex_m::peripheral::{SCB, SYST, syst::SystClkSource};

/// Counts per second: the MPS2 core clock.
pub const TIMER_HZ: u32 = 25_000_000;
/// SysTick's reload value when lock-stepped: the full 24 bits.
const FULL: u32 = 0x00FF_FFFF;
/// Wake-ups [`pace`] waits through for its wrap at most (each wake is a pending exception).
const MAX_WAKES: u32 = 1_000_000;

/// What the clock keeps between readings.
#[derive(Clone, Copy)]
struct State {
    /// The last counter value read.
    last: u32,
    /// Wraps counted.
    wraps: u64,
    /// The reload value (counts per wrap, less one).
    reload: u32,
    /// When the last paced period began (counts), and the periods measured so far.
    paced_at: u64,
    periods: Cost,
    late: u64,
    /// Counts spent asleep waiting for a period to begin.
    idle: u64,
}

static STATE: Mutex<Cell<State>> = Mutex::new(Cell::new(State {
    last: FULL,
    wraps: 0,
    reload: FULL,
    paced_at: 0,
    periods: Cost {
        count: 0,
        total: 0,
        max: 0,
    },
    late: 0,
    idle: 0,
}));

/// A reader of the running count (the counter itself is global: one per core).
#[derive(Clone, Copy, Debug)]
pub struct Clock(());

impl Clock {
    /// Starts SysTick free-running on the core clock: its full 24 bits without its interrupt
    /// (`period`: none), or wrapping once per `period` counts with its exception pending at
    /// each wrap and masked (real time, for [`pace`]).
    pub fn start(mut syst: SYST, period: Option<u32>) -> Self {
        let reload = period.map_or(FULL, |p| p.clamp(2, FULL + 1) - 1);
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(reload);
        syst.clear_current();
        if period.is_some() {
            interrupt::disable();
            syst.enable_interrupt();
        } else {
            syst.disable_interrupt();
        }
        syst.enable_counter();
        interrupt::free(|cs| {
            STATE.borrow(cs).set(State {
                last: reload,
                wraps: 0,
                reload,
                paced_at: 0,
                periods: Cost::default(),
                late: 0,
                idle: 0,
            });
        });
        SCB::clear_pendst();
        Self(())
    }

    /// Counts since [`Clock::start`].
    pub fn now(&self) -> u64 {
        interrupt::free(|cs| {
            let cell = STATE.borrow(cs);
            let mut s = cell.get();
            let current = SYST::get_current();
            if current > s.last {
                s.wraps = s.wraps.saturating_add(1);
            }
            s.last = current;
            cell.set(s);
            s.wraps * (u64::from(s.reload) + 1) + u64::from(s.reload.saturating_sub(current))
        })
    }

    /// Counts for `seconds` (at least 1).
    pub fn counts(seconds: f32) -> u64 {
        let c = seconds * TIMER_HZ as f32;
        if c.is_finite() && c >= 1.0 { c as u64 } else { 1 }
    }

    /// Counts spent asleep in [`pace`], waiting for periods to begin.
    pub fn idle(&self) -> u64 {
        interrupt::free(|cs| STATE.borrow(cs).get().idle)
    }

    /// The control periods [`pace`] measured, and how many began late.
    pub fn paced(&self) -> (Cost, u64) {
        interrupt::free(|cs| {
            let s = STATE.borrow(cs).get();
            (s.periods, s.late)
        })
    }
}

/// Waits for the next control period's start (SysTick's wrap) and returns the period that
/// ended (s): from the last call, or from now for a trial's `first` tick (a stale wrap from
/// the trial's set-up is dropped first; that partial period is not counted). A wrap already
/// pending on entry is a late start.
pub fn pace(first: bool) -> Option<f32> {
    let clock = Clock(());
    if first {
        SCB::clear_pendst();
        let now = clock.now();
        interrupt::free(|cs| {
            let cell = STATE.borrow(cs);
            cell.set(State {
                paced_at: now,
                ..cell.get()
            });
        });
    }
    let late = SCB::is_pendst_pending();
    let asleep = clock.now();
    for _ in 0..MAX_WAKES {
        if SCB::is_pendst_pending() {
            break;
        }
        cortex_m::asm::wfi();
    }
    SCB::clear_pendst();
    let now = clock.now();
    let counts = interrupt::free(|cs| {
        let cell = STATE.borrow(cs);
        let mut s = cell.get();
        let counts = now.saturating_sub(s.paced_at);
        s.paced_at = now;
        s.idle = s.idle.saturating_add(now.saturating_sub(asleep));
        if !first {
            s.periods.add(counts);
            s.late = s.late.saturating_add(u64::from(late));
        }
        cell.set(s);
        counts
    });
    Some(counts as f32 / TIMER_HZ as f32)
}
