//! Stack high-water mark: at boot the free RAM between the end of the statics (`__sheap`)
//! and the live stack is painted with a pattern; the deepest word no longer holding it marks
//! the most stack ever used.

/// The pattern.
const PAINT: u32 = 0xDEAD_BEEF;
/// Bytes left unpainted below the stack pointer at the time of painting (the painter's own
/// frame).
const MARGIN: usize = 256;

unsafe extern "C" {
    /// End of .bss/.uninit, from cortex-m-rt's linker script.
    static __sheap: u32;
    /// Initial stack pointer: the top of RAM.
    static _stack_start: u32;
}

fn bottom() -> usize {
    core::ptr::addr_of!(__sheap) as usize
}

fn top() -> usize {
    core::ptr::addr_of!(_stack_start) as usize
}

/// Paints the free RAM. Call first thing in `main`.
#[inline(never)]
pub fn paint() {
    let limit = (cortex_m::register::msp::read() as usize).saturating_sub(MARGIN);
    let mut p = bottom();
    while p < limit {
        // SAFETY: [__sheap, sp - MARGIN) is RAM that no static and no live frame occupies.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack used so far (from the top of RAM to the deepest overwritten word).
pub fn high_water() -> u32 {
    let mut p = bottom();
    // SAFETY: reads of the painted range, word-aligned (`__sheap` is 4-aligned).
    while p < top() && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    u32::try_from(top() - p).unwrap_or(u32::MAX)
}
