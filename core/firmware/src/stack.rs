//! The stack's high-water mark: cortex-m-rt (feature `paint-stack`) fills the stack with
//! 0xCCCC_CCCC at reset; the deepest word no longer holding it bounds what was used.

/// cortex-m-rt's fill value.
const PAINT: u32 = 0xCCCC_CCCC;

#[allow(unsafe_code)]
unsafe extern "C" {
    /// Lowest address of the stack (cortex-m-rt's link.x).
    static _stack_end: u32;
    /// Initial stack pointer: the stack's top.
    static _stack_start: u32;
}

/// The stack's size and the most of it used so far (bytes).
pub fn high_water() -> (u32, u32) {
    // Taking the address of an extern static reads nothing.
    let low = core::ptr::addr_of!(_stack_end) as usize;
    let high = core::ptr::addr_of!(_stack_start) as usize;
    let size = high.saturating_sub(low);
    let mut untouched = 0usize;
    let mut addr = low;
    while addr < high {
        // SAFETY: `addr` is a word-aligned address inside the stack region link.x reserves,
        // which is RAM; reading a stale word there has no effect.
        #[allow(unsafe_code)]
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != PAINT {
            break;
        }
        untouched += 4;
        addr += 4;
    }
    let size32 = u32::try_from(size).unwrap_or(u32::MAX);
    (size32, u32::try_from(size - untouched).unwrap_or(u32::MAX))
}
