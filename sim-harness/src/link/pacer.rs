//! Real-time pacing of a plant: ticks at the plan's rate on the plant's clock, with the
//! measured period and the worst lateness, for `plant --realtime`.

use std::time::{Duration, Instant};

/// The last part of a wait spent spinning instead of sleeping (µs): a sleeping thread wakes late.
const SPIN_US: u64 = 1000;

/// Ticks at a fixed rate from the start of each trial.
#[derive(Clone, Debug)]
pub struct Pacer {
    period: Duration,
    next: Instant,
    last: Instant,
    /// Ticks paced.
    pub ticks: u64,
    /// Ticks that came after their deadline (the flight side or the link was late).
    pub late: u64,
    /// Worst lateness of a tick after its deadline.
    pub worst_late: Duration,
    /// Longest measured period.
    pub worst_period: Duration,
    /// Sum of measured periods (for the mean).
    pub total: Duration,
}

impl Pacer {
    /// A pacer of `dt` seconds per tick.
    pub fn new(dt: f64) -> Self {
        let now = Instant::now();
        Self {
            period: Duration::from_secs_f64(dt),
            next: now,
            last: now,
            ticks: 0,
            late: 0,
            worst_late: Duration::ZERO,
            worst_period: Duration::ZERO,
            total: Duration::ZERO,
        }
    }

    /// A trial starts now: the first tick is one period later.
    pub fn start(&mut self) {
        self.last = Instant::now();
        self.next = self.last + self.period;
    }

    /// Waits for the next tick's deadline (sleeping, then spinning the last millisecond); returns
    /// the measured period (µs) since the previous tick.
    pub fn wait(&mut self) -> u32 {
        let spin = Duration::from_micros(SPIN_US);
        let now = Instant::now();
        if let Some(left) = self.next.checked_duration_since(now) {
            if left > spin {
                std::thread::sleep(left - spin);
            }
            while Instant::now() < self.next {
                std::hint::spin_loop();
            }
        }
        let now = Instant::now();
        let late = now.saturating_duration_since(self.next);
        if late > Duration::from_micros(500) {
            self.late += 1;
            eprintln!(
                "plant: late tick: {:.0} µs after its deadline (tick {} of this connection)",
                late.as_secs_f64() * 1e6,
                self.ticks
            );
        }
        self.worst_late = self.worst_late.max(late);
        let period = now.saturating_duration_since(self.last);
        self.worst_period = self.worst_period.max(period);
        self.total += period;
        self.ticks += 1;
        self.last = now;
        // Keep the absolute schedule, so the rate holds over a late tick; far behind (a stall
        // of more than 10 periods), start it again rather than rush through the backlog.
        self.next = if late > 10 * self.period {
            now + self.period
        } else {
            self.next + self.period
        };
        u32::try_from(period.as_micros()).unwrap_or(u32::MAX)
    }

    /// One line for the log: ticks, mean and worst period, late ticks, worst lateness.
    pub fn summary(&self) -> String {
        let mean = if self.ticks == 0 {
            0.0
        } else {
            self.total.as_secs_f64() / self.ticks as f64
        };
        format!(
            "{} ticks paced at {:.1} Hz (mean period {:.1} µs, worst {:.1} µs); {} late by > 0.5 ms, worst lateness {:.1} µs",
            self.ticks,
            if mean > 0.0 { 1.0 / mean } else { 0.0 },
            mean * 1e6,
            self.worst_period.as_secs_f64() * 1e6,
            self.late,
            self.worst_late.as_secs_f64() * 1e6
        )
    }
}
