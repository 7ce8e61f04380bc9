//! Clock bring-up, with a probe for emulators that do not model the clock tree.
//!
//! On silicon the core leaves reset on the 16 MHz internal RC oscillator (HSI). The PLL is
//! fed from it, not from a crystal, so that one image runs on every STM32F405 board whatever
//! its crystal (8 MHz on the STM32F4-Discovery, 12 MHz on the Feather, 25 MHz on the Netduino
//! Plus 2): VCO input 16 MHz / M 16 = 1 MHz, VCO 1 MHz x N 336 = 336 MHz, SYSCLK = VCO / P 2 =
//! 168 MHz, the 48 MHz domain VCO / Q 7 (RM0090 §6.3.2, RCC_PLLCFGR). The HSI's +/-1 % over
//! temperature (datasheet DS8626 Table 37) is well inside a UART receiver's tolerance.
//! AHB 168 MHz, APB1 42 MHz (/4, at most 42), APB2 84 MHz (/2, at most 84); five flash wait
//! states for 168 MHz at 2.7-3.6 V (RM0090 Table 10).
//!
//! QEMU's netduinoplus2 maps the RCC as an unimplemented device: every register reads 0, so
//! the PLL never reports lock, and even HSION, which silicon always reads as 1 while running
//! on the HSI, reads 0. That is the probe: RCC_CR reading 0 means no clock controller, and the
//! emulator's fixed 168 MHz system clock is what the core and SysTick run on.

use controller::can::ClockSource;
use stm32f4::stm32f405 as pac;

/// Polls of RCC_CR for the PLL lock: the lock takes about 100 us (DS8626 Table 41, t_LOCK
/// 100-300 us), i.e. under 4000 polls of a few cycles at 16 MHz; 100000 is a generous bound.
const LOCK_POLLS: u32 = 100_000;

/// The clocks the peripherals run on.
#[derive(Clone, Copy, Debug)]
pub struct Clocks {
    /// What drives the core.
    pub source: ClockSource,
    /// Core and SysTick clock, Hz.
    pub sysclk: u32,
    /// APB1 (USART2, USART3), Hz.
    pub pclk1: u32,
    /// APB2 (USART1), Hz.
    pub pclk2: u32,
}

/// HSI frequency, Hz (RM0090 §6.2.2).
const HSI_HZ: u32 = 16_000_000;
/// The PLL's output, Hz.
const PLL_HZ: u32 = 168_000_000;

/// Starts the PLL and switches the core to it; falls back to the HSI if it does not lock.
pub fn bring_up(rcc: &pac::RCC, flash: &pac::FLASH) -> Clocks {
    if rcc.cr().read().bits() == 0 {
        return Clocks {
            source: ClockSource::Unmodelled,
            sysclk: PLL_HZ,
            pclk1: PLL_HZ / 4,
            pclk2: PLL_HZ / 2,
        };
    }
    // SAFETY (field widths): M 16 and N 336 are within PLLM 2..63 and PLLN 50..432; Q 7 within 2..15.
    rcc.pllcfgr()
        .write(|w| unsafe { w.pllsrc().hsi().pllm().bits(16).plln().bits(336).pllp().div2().pllq().bits(7) });
    rcc.cr().modify(|_, w| w.pllon().set_bit());
    let locked = (0..LOCK_POLLS).any(|_| rcc.cr().read().pllrdy().bit_is_set());
    if !locked {
        return Clocks {
            source: ClockSource::InternalOscillator,
            sysclk: HSI_HZ,
            pclk1: HSI_HZ,
            pclk2: HSI_HZ,
        };
    }
    flash.acr().write(|w| w.latency().ws5().prften().set_bit().icen().set_bit().dcen().set_bit());
    rcc.cfgr().modify(|_, w| w.hpre().div1().ppre1().div4().ppre2().div2());
    rcc.cfgr().modify(|_, w| w.sw().pll());
    // The switch takes a few cycles; SWS reports it.
    if !(0..LOCK_POLLS).any(|_| rcc.cfgr().read().sws().is_pll()) {
        rcc.cfgr().modify(|_, w| w.sw().hsi());
        return Clocks {
            source: ClockSource::InternalOscillator,
            sysclk: HSI_HZ,
            pclk1: HSI_HZ,
            pclk2: HSI_HZ,
        };
    }
    Clocks { source: ClockSource::Pll, sysclk: PLL_HZ, pclk1: PLL_HZ / 4, pclk2: PLL_HZ / 2 }
}

/// Why the chip last reset (RCC_CSR flags, cleared here so that the next boot reads fresh ones).
pub fn reset_cause(rcc: &pac::RCC) -> controller::can::ResetCause {
    use controller::can::ResetCause as R;
    let csr = rcc.csr().read();
    let flags = [
        (csr.porrstf().bit_is_set(), R::POWER_ON),
        (csr.padrstf().bit_is_set(), R::PIN),
        (csr.sftrstf().bit_is_set(), R::SOFTWARE),
        (csr.wdgrstf().bit_is_set(), R::WATCHDOG),
        (csr.wwdgrstf().bit_is_set(), R::WINDOW_WATCHDOG),
        (csr.lpwrrstf().bit_is_set(), R::LOW_POWER),
        (csr.borrstf().bit_is_set(), R::BROWN_OUT),
    ];
    rcc.csr().modify(|_, w| w.rmvf().set_bit());
    R(flags.iter().filter(|(set, _)| *set).fold(0, |bits, (_, bit)| bits | bit))
}
