//! The independent watchdog (IWDG, RM0090 §21): clocked by the 32 kHz LSI, it resets the chip
//! unless fed. Prescaler 32 gives about 1 kHz, so a reload of 1000 is about one second: five
//! control periods. The LSI varies from 17 to 47 kHz (DS8626 Table 39), so the real timeout
//! lies between 0.68 and 1.9 s, never shorter than three periods. Once started it cannot be
//! stopped. QEMU's netduinoplus2 does not model the IWDG (writes are ignored).

use stm32f4::stm32f405 as pac;

/// Reload value, LSI / 32 ticks.
const RELOAD: u16 = 1000;

/// Starts the watchdog.
pub fn start(iwdg: &pac::IWDG) {
    iwdg.kr().write(|w| w.key().unlock());
    iwdg.pr().write(|w| w.pr().divide_by32());
    // SAFETY: RLR takes 12 bits; 1000 fits.
    iwdg.rlr().write(|w| unsafe { w.rl().bits(RELOAD) });
    iwdg.kr().write(|w| w.key().start());
}

/// Restarts the countdown.
pub fn feed(iwdg: &pac::IWDG) {
    iwdg.kr().write(|w| w.key().feed());
}
