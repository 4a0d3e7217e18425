//! Checked numeric conversions: every integer-to-float and float-to-integer conversion of the
//! core goes through here, with its bound stated, so the lossy-cast lints can stay denied.

/// A tick count as `f32`; exact for every count up to [`crate::trajectory::MAX_TICKS`]
/// (2^20 < 2^24).
#[allow(clippy::cast_precision_loss)]
pub const fn ticks_f32(ticks: u32) -> f32 {
    ticks as f32
}

/// A count (series, actions, environments) as `f32`; exact up to 2^24, far above every
/// capacity of the core.
#[allow(clippy::cast_precision_loss)]
pub const fn count_f32(n: usize) -> f32 {
    n as f32
}

/// `floor(x)` as a count, saturating: NaN and negatives give 0, values past `usize::MAX` give
/// `usize::MAX`.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
pub fn floor_count(x: f32) -> usize {
    // `as` from float to integer saturates and maps NaN to 0 (Rust reference, numeric casts).
    x as usize
}

/// A count as `u32`, saturating.
pub fn count_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// A `u32` as `usize`, saturating on targets with a narrower `usize`.
pub fn u32_count(n: u32) -> usize {
    usize::try_from(n).unwrap_or(usize::MAX)
}

/// A `u32` as `f32`; exact up to 2^24, which covers the rng's 24-bit values and every count
/// of the core.
#[allow(clippy::cast_precision_loss)]
pub const fn u32_f32(n: u32) -> f32 {
    n as f32
}

/// A cluster index as a `u8` label, saturating; exact for every `k < K <= u8::MAX`.
pub fn label_u8(k: usize) -> u8 {
    u8::try_from(k).unwrap_or(u8::MAX)
}

/// `v` clipped into `[low, high]` without `f32::clamp`'s panic on an inverted range (the options
/// are validated; this keeps the flight code free of panic paths). Same result as `clamp` for
/// `low <= high`, NaN included.
pub fn clip(v: f32, low: f32, high: f32) -> f32 {
    if v < low {
        low
    } else if v > high {
        high
    } else {
        v
    }
}
