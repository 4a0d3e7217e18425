//! The host's files and exit by Arm semihosting (QEMU `-semihosting-config enable=on`): the
//! session's configuration in, its report out, and the non-volatile storage of this board
//! (a host file: QEMU's flash does not outlive the emulator). A rover port replaces these with
//! its uplinked parameter table, its telemetry downlink and its flash or MRAM driver.

use core::ffi::CStr;
use cortex_m_semihosting::{nr, syscall1};

/// Semihosting's "exit with a status" (SYS_EXIT_EXTENDED).
const EXIT_EXTENDED: usize = 0x20;
/// The exit reason "application exit" (ADP_Stopped_ApplicationExit).
const APPLICATION_EXIT: usize = 0x20026;

/// A host file operation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HostError;

fn call(op: usize, args: &[usize]) -> usize {
    // SAFETY: `op` is one of the semihosting operations below and `args` is the parameter
    // block the operation reads (pointers in it point to live buffers of the lengths given).
    #[allow(unsafe_code)]
    unsafe {
        syscall1(op, args.as_ptr() as usize)
    }
}

/// An open host file.
#[derive(Debug)]
pub struct File(usize);

impl File {
    fn open(name: &CStr, mode: usize) -> Result<Self, HostError> {
        let bytes = name.to_bytes();
        match call(nr::OPEN, &[bytes.as_ptr() as usize, mode, bytes.len()]) as isize {
            -1 => Err(HostError),
            fd => Ok(Self(fd as usize)),
        }
    }

    /// Opens `name` to read (binary).
    ///
    /// # Errors
    /// [`HostError`] when the host cannot open it.
    pub fn read_only(name: &CStr) -> Result<Self, HostError> {
        Self::open(name, nr::open::R_BINARY)
    }

    /// Creates or truncates `name` to write (binary).
    ///
    /// # Errors
    /// [`HostError`] when the host cannot create it.
    pub fn create(name: &CStr) -> Result<Self, HostError> {
        Self::open(name, nr::open::W_TRUNC_BINARY)
    }

    /// Reads up to `buf.len()` bytes; the number read (0 at the end).
    ///
    /// # Errors
    /// [`HostError`] when the host fails.
    pub fn read(&mut self, buf: &mut [u8]) -> Result<usize, HostError> {
        let left = call(nr::READ, &[self.0, buf.as_mut_ptr() as usize, buf.len()]);
        buf.len().checked_sub(left).ok_or(HostError)
    }

    /// Reads the whole file into `buf`; its length.
    ///
    /// # Errors
    /// [`HostError`] when the host fails or the file is longer than `buf`.
    pub fn read_all(&mut self, buf: &mut [u8]) -> Result<usize, HostError> {
        let n = self.read(buf)?;
        let mut probe = [0u8; 1];
        if self.read(&mut probe)? != 0 {
            return Err(HostError);
        }
        Ok(n)
    }

    /// Writes all of `bytes`.
    ///
    /// # Errors
    /// [`HostError`] when the host writes less.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), HostError> {
        match call(nr::WRITE, &[self.0, bytes.as_ptr() as usize, bytes.len()]) {
            0 => Ok(()),
            _ => Err(HostError),
        }
    }
}

impl Drop for File {
    fn drop(&mut self) {
        let _ = call(nr::CLOSE, &[self.0]);
    }
}

/// Renames host file `from` to `to` (replacing it: the host's rename is atomic).
///
/// # Errors
/// [`HostError`] when the host refuses.
pub fn rename(from: &CStr, to: &CStr) -> Result<(), HostError> {
    let (a, b) = (from.to_bytes(), to.to_bytes());
    match call(nr::RENAME, &[a.as_ptr() as usize, a.len(), b.as_ptr() as usize, b.len()]) {
        0 => Ok(()),
        _ => Err(HostError),
    }
}

/// Ends the emulation with exit status `code`.
pub fn exit(code: u32) -> ! {
    loop {
        let _ = call(EXIT_EXTENDED, &[APPLICATION_EXIT, code as usize]);
    }
}
