//! The time base: SysTick on the core clock interrupts every millisecond; the millisecond
//! count is the controller's clock, and the count together with SysTick's current value is a
//! core-clock cycle counter for the budgets. Under QEMU's `-icount shift=0` one instruction
//! takes one nanosecond of virtual time, so at the emulated 168 MHz a cycle of this counter
//! is 1/0.168 instructions: the host converts.

use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use cortex_m::peripheral::{SYST, syst::SystClkSource};

static MILLIS_LOW: AtomicU32 = AtomicU32::new(0);
static MILLIS_HIGH: AtomicU32 = AtomicU32::new(0);
static CYCLES_PER_MS: AtomicU32 = AtomicU32::new(1);
/// Cycles spent in interrupt handlers while the main loop slept, since the last `take`.
static SLEEP_ISR_CYCLES: AtomicU32 = AtomicU32::new(0);
static SLEEPING: AtomicBool = AtomicBool::new(false);

/// Starts SysTick at 1 kHz from the `sysclk` core clock.
pub fn start(syst: &mut SYST, sysclk: u32) {
    let per_ms = sysclk / 1000;
    CYCLES_PER_MS.store(per_ms, Ordering::Relaxed);
    syst.set_clock_source(SystClkSource::Core);
    // 168000 - 1 fits SysTick's 24 bits (and 16000 - 1 on the HSI).
    syst.set_reload(per_ms.saturating_sub(1));
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
}

/// The SysTick handler's work.
pub fn on_tick() {
    if MILLIS_LOW.fetch_add(1, Ordering::Relaxed) == u32::MAX {
        MILLIS_HIGH.fetch_add(1, Ordering::Relaxed);
    }
}

fn millis_parts() -> (u32, u32) {
    loop {
        let high = MILLIS_HIGH.load(Ordering::Relaxed);
        let low = MILLIS_LOW.load(Ordering::Relaxed);
        if MILLIS_HIGH.load(Ordering::Relaxed) == high {
            return (high, low);
        }
    }
}

/// Milliseconds since start.
pub fn now_ms() -> u64 {
    let (high, low) = millis_parts();
    (u64::from(high) << 32) | u64::from(low)
}

/// Core clock cycles since start (wraps after 2^64).
pub fn now_cycles() -> u64 {
    let per_ms = u64::from(CYCLES_PER_MS.load(Ordering::Relaxed));
    loop {
        let before = now_ms();
        let value = u64::from(SYST::get_current());
        // A tick between the two reads leaves `value` ambiguous: read again.
        if now_ms() == before {
            return before * per_ms + per_ms.saturating_sub(1).saturating_sub(value);
        }
    }
}

/// Cycles since `start` read from SysTick inside one handler (shorter than 1 ms).
fn handler_cycles(start: u32) -> u32 {
    let per_ms = CYCLES_PER_MS.load(Ordering::Relaxed);
    let now = SYST::get_current();
    if start >= now { start - now } else { start + per_ms - now }
}

/// Runs an interrupt handler's `work`, charging its cycles to the busy count when it woke
/// the main loop from its sleep (while the main loop runs, its own count already holds them).
pub fn account_handler(work: impl FnOnce()) {
    let start = SYST::get_current();
    work();
    if SLEEPING.load(Ordering::Relaxed) {
        SLEEP_ISR_CYCLES.fetch_add(handler_cycles(start), Ordering::Relaxed);
    }
}

/// Sleeps until the next interrupt.
pub fn sleep() {
    SLEEPING.store(true, Ordering::Relaxed);
    cortex_m::asm::wfi();
    SLEEPING.store(false, Ordering::Relaxed);
}

/// Takes the cycles handlers spent while the main loop slept.
pub fn take_sleep_handler_cycles() -> u32 {
    SLEEP_ISR_CYCLES.swap(0, Ordering::Relaxed)
}

/// Core clock cycles per millisecond.
pub fn cycles_per_ms() -> u32 {
    CYCLES_PER_MS.load(Ordering::Relaxed)
}
