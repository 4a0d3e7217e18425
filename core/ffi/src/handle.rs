//! Handles that defend themselves: every object the C API builds in caller memory starts with
//! a validity marker (a constant of its type mixed with its own address), written last by the
//! call that builds it and checked first by every call that uses it. Memory that was never
//! initialised, was zeroed or overwritten, was copied or moved elsewhere, or is misaligned is
//! `CP_BAD_MEMORY`, never a dereference of whatever it holds.

use crate::types::CpStatus;
use core::mem::{align_of, size_of};

/// A `#[repr(C)]` type whose first field is its `u64` marker.
pub(crate) trait Marked {
    /// The type's constant; the marker is this XOR the object's address.
    const MAGIC: u64;
}

/// The marker an object of type `T` at `p` carries.
fn marker<T: Marked>(p: *const T) -> u64 {
    T::MAGIC ^ u64::try_from(p.addr()).unwrap_or(u64::MAX)
}

/// `p` checked to be a non-null, aligned `T` carrying its marker.
fn checked<T: Marked>(p: *const T) -> Result<*const T, CpStatus> {
    if p.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    if p.addr() % align_of::<T>() != 0 {
        return Err(CpStatus::CpBadMemory);
    }
    // SAFETY: `p` is non-null and aligned for `T`, hence for the `u64` at its start (a
    // `Marked` type is `repr(C)` with the marker first); the caller's contract is that it
    // points to readable memory of the object's size, and any bits are a valid `u64`. The
    // read is volatile so that it is never assumed from earlier writes.
    let found = unsafe { p.cast::<u64>().read_volatile() };
    if found == marker(p) { Ok(p) } else { Err(CpStatus::CpBadMemory) }
}

/// A shared reference to the live `T` at `p`.
pub(crate) fn get<'a, T: Marked>(p: *const T) -> Result<&'a T, CpStatus> {
    let p = checked(p)?;
    // SAFETY: the marker is written only after a whole valid `T` was put at `p` (`seal`),
    // and is cleared before that memory is rebuilt (`place`).
    Ok(unsafe { &*p })
}

/// An exclusive reference to the live `T` at `p` (the caller does not use it from two
/// threads at once: the documented contract).
pub(crate) fn get_mut<'a, T: Marked>(p: *mut T) -> Result<&'a mut T, CpStatus> {
    let p = checked(p.cast_const())?.cast_mut();
    // SAFETY: as `get`, and the caller holds the only access to the handle during the call.
    Ok(unsafe { &mut *p })
}

/// `CP_BAD_MEMORY` unless the `a` bytes at `p` and the `b` bytes at `q` share none: a buffer
/// read or written beside a live handle, or two handles built by one call, must not overlap.
pub(crate) fn disjoint(p: *const core::ffi::c_void, a: usize, q: *const core::ffi::c_void, b: usize) -> Result<(), CpStatus> {
    let (p, q) = (p.addr(), q.addr());
    let apart = p.checked_add(a).is_some_and(|end| end <= q) || q.checked_add(b).is_some_and(|end| end <= p);
    if apart || a == 0 || b == 0 {
        Ok(())
    } else {
        Err(CpStatus::CpBadMemory)
    }
}

/// Whether `mem` could hold a `T` (non-null, at least `size_of::<T>()` bytes, aligned),
/// without touching it.
pub(crate) fn fits<T>(mem: *const core::ffi::c_void, size: usize) -> Result<(), CpStatus> {
    if mem.is_null() {
        return Err(CpStatus::CpNullPointer);
    }
    if size < size_of::<T>() || mem.addr() % align_of::<T>() != 0 {
        return Err(CpStatus::CpBadMemory);
    }
    Ok(())
}

/// `mem` as a place to build a `T`: non-null, at least `size_of::<T>()` bytes, aligned. Any
/// marker there is cleared first, so that a build that fails half-way leaves no live handle.
pub(crate) fn place<T: Marked>(mem: *mut core::ffi::c_void, size: usize) -> Result<*mut T, CpStatus> {
    fits::<T>(mem, size)?;
    let p = mem.cast::<T>();
    // SAFETY: `p` is non-null, aligned and `size_of::<T>()` bytes are writable (checked,
    // with the caller's contract that `size` bytes at `mem` are writable).
    unsafe { p.cast::<u64>().write_volatile(0) };
    Ok(p)
}

/// Marks the fully built `T` at `p` (from `place`) as live.
pub(crate) fn seal<T: Marked>(p: *mut T) {
    // SAFETY: `p` came from `place` (non-null, aligned, writable) and holds a valid `T`.
    unsafe { p.cast::<u64>().write_volatile(marker(p.cast_const())) };
}
