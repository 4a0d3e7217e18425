//! A polled driver for the CMSDK APB UART of the MPS2 boards (docs/target.md, "UART"): the
//! link's byte stream as `embedded-io` `Read` and `Write`, with a read timeout from the
//! timer. No maintained PAC or HAL exists for this board; the driver is three registers.
//! A rover port replaces this file with its own serial driver (or a HAL's `embedded-io` one).

use crate::clock::Clock;
use core::ptr;

/// UART0's registers.
const UART0: usize = 0x4000_4000;
/// Data register (bits 7:0).
const DATA: usize = 0x00;
/// State register: bit 0 TX buffer full, bit 1 RX buffer full.
const STATE: usize = 0x04;
/// Control register: bit 0 TX enable, bit 1 RX enable.
const CTRL: usize = 0x08;
/// Baud-rate divider: 25 MHz / 217 = 115,200 baud (QEMU ignores the rate).
const BAUDDIV: usize = 0x10;

const TX_FULL: u32 = 1;
const RX_FULL: u32 = 2;
/// A byte arrived while the last was unread (write 1 to clear).
const RX_OVERRUN: u32 = 8;

fn read_reg(offset: usize) -> u32 {
    // SAFETY: UART0's registers are 32-bit, aligned, always mapped on this board, and reading
    // them has no effect beyond the UART's own (DATA pops the received byte, as intended).
    #[allow(unsafe_code)]
    unsafe {
        ptr::read_volatile((UART0 + offset) as *const u32)
    }
}

fn write_reg(offset: usize, value: u32) {
    // SAFETY: as in `read_reg`; writes configure the UART or send a byte.
    #[allow(unsafe_code)]
    unsafe {
        ptr::write_volatile((UART0 + offset) as *mut u32, value);
    }
}

/// Why a UART transfer failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UartError {
    /// No byte came (or the transmitter stayed full) within the timeout.
    TimedOut,
}

impl core::fmt::Display for UartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("the UART moved no byte within its timeout")
    }
}

impl core::error::Error for UartError {}

impl embedded_io::Error for UartError {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::TimedOut
    }
}

/// UART0 as the link's stream; counts the timer's counts spent waiting on it.
#[derive(Debug)]
pub struct Uart {
    clock: Clock,
    timeout: u64,
    /// Timer counts spent waiting for bytes to arrive or to leave.
    pub waited: u64,
    /// Received bytes lost because the last was still unread (receiver overruns).
    pub overruns: u32,
}

impl Uart {
    /// UART0 enabled both ways; a transfer waits at most `timeout` timer counts for a
    /// byte.
    pub fn new(clock: Clock, timeout: u64) -> Self {
        write_reg(BAUDDIV, 217);
        write_reg(CTRL, 0b11);
        Self {
            clock,
            timeout,
            waited: 0,
            overruns: 0,
        }
    }

    /// Drops every byte already received (nothing of an earlier life is meant for this one).
    pub fn drain(&mut self) {
        for _ in 0..4096 {
            if read_reg(STATE) & RX_FULL == 0 {
                return;
            }
            let _ = read_reg(DATA);
        }
    }
}

impl embedded_io::ErrorType for Uart {
    type Error = UartError;
}

impl embedded_io::Read for Uart {
    /// Waits for one byte, then takes what else has arrived, up to `buf`'s length.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, UartError> {
        let Some((first, rest)) = buf.split_first_mut() else {
            return Ok(0);
        };
        let start = self.clock.now();
        while read_reg(STATE) & RX_FULL == 0 {
            if self.clock.now().saturating_sub(start) > self.timeout {
                self.waited = self.waited.saturating_add(self.clock.now().saturating_sub(start));
                return Err(UartError::TimedOut);
            }
        }
        self.waited = self.waited.saturating_add(self.clock.now().saturating_sub(start));
        *first = (read_reg(DATA) & 0xFF) as u8;
        if read_reg(STATE) & RX_OVERRUN != 0 {
            self.overruns = self.overruns.saturating_add(1);
            write_reg(STATE, RX_OVERRUN);
        }
        let mut n = 1;
        for b in rest {
            if read_reg(STATE) & RX_FULL == 0 {
                break;
            }
            *b = (read_reg(DATA) & 0xFF) as u8;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::Write for Uart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, UartError> {
        let start = self.clock.now();
        let mut result = Ok(buf.len());
        'bytes: for &b in buf {
            let since = self.clock.now();
            while read_reg(STATE) & TX_FULL != 0 {
                if self.clock.now().saturating_sub(since) > self.timeout {
                    result = Err(UartError::TimedOut);
                    break 'bytes;
                }
            }
            write_reg(DATA, u32::from(b));
        }
        self.waited = self.waited.saturating_add(self.clock.now().saturating_sub(start));
        result
    }

    fn flush(&mut self) -> Result<(), UartError> {
        Ok(())
    }
}
