//! Interrupt-driven USARTs: received bytes go into a ring that the main loop drains, bytes to
//! send into a ring that the transmit-empty interrupt empties. Neither side ever blocks: a
//! full receive ring drops the byte (counted, like a hardware overrun), a full transmit ring
//! refuses the rest of a write. The protocol layers above (Kobuki checksums, SCIP
//! check characters, SLCAN lines) notice the gap and resynchronise.
//!
//! The rings sit in a `RefCell` inside a critical-section mutex; every access is inside a
//! critical section, so a borrow never finds the ring borrowed, and `try_borrow_mut` keeps
//! the code free of the panic that `borrow_mut` would carry for that impossible case.
//!
//! Registers: RM0090 §30.6 (USART_SR, _DR, _BRR, _CR1). 8N1 is the reset configuration of
//! CR1/CR2, so only the rate, the enables and the interrupts are written.

use core::cell::RefCell;
use core::sync::atomic::{AtomicU32, Ordering};
use critical_section::Mutex;
use heapless::Deque;
use stm32f4::stm32f405 as pac;

/// The register block all USARTs share.
pub type Registers = pac::usart1::RegisterBlock;

/// The USART at address `BASE` with its rings: `RX` and `TX` bytes of capacity. All zero
/// at start, so that a `static` of it lives in .bss, not in flash.
pub struct Port<const BASE: usize, const RX: usize, const TX: usize> {
    rx: Mutex<RefCell<Deque<u8, RX>>>,
    tx: Mutex<RefCell<Deque<u8, TX>>>,
    rx_lost: AtomicU32,
    rx_errors: AtomicU32,
}

impl<const BASE: usize, const RX: usize, const TX: usize> Port<BASE, RX, TX> {
    /// The port, not started.
    pub const fn new() -> Self {
        Port {
            rx: Mutex::new(RefCell::new(Deque::new())),
            tx: Mutex::new(RefCell::new(Deque::new())),
            rx_lost: AtomicU32::new(0),
            rx_errors: AtomicU32::new(0),
        }
    }

    fn registers() -> &'static Registers {
        // SAFETY: BASE is a USART's register block (the `static`s in main.rs name them),
        // memory-mapped for the program's life; every access is in this port's interrupt
        // handler or in the main loop's short register writes, which the handler tolerates.
        unsafe { &*(BASE as *const Registers) }
    }

    /// Sets `baud` from the port's bus clock `pclk` (16x oversampling: USARTDIV = pclk /
    /// (16 baud), in 1/16ths, rounded; RM0090 §30.3.4) and enables receiver, transmitter and
    /// the receive interrupt.
    pub fn start(&self, pclk: u32, baud: u32) {
        let usart = Self::registers();
        let sixteenths = (pclk + baud / 2) / baud.max(1);
        // SAFETY: BRR takes any 16-bit value (mantissa 12 bits, fraction 4 bits).
        usart.brr().write(|w| unsafe { w.bits((sixteenths & 0xFFFF) as u16) });
        usart.cr1().write(|w| w.ue().set_bit().te().set_bit().re().set_bit().rxneie().set_bit());
    }

    /// The interrupt handler's work: takes a received byte, sends the next queued one.
    pub fn on_interrupt(&self) {
        let usart = Self::registers();
        let sr = usart.sr().read();
        if sr.rxne().bit_is_set() || sr.ore().bit_is_set() {
            // Reading DR after SR clears RXNE and the error flags (RM0090 §30.6.1).
            let byte = usart.dr().read().dr().bits() as u8;
            if sr.ore().bit_is_set() {
                self.rx_lost.fetch_add(1, Ordering::Relaxed);
            }
            if sr.fe().bit_is_set() || sr.nf().bit_is_set() {
                self.rx_errors.fetch_add(1, Ordering::Relaxed);
            } else if sr.rxne().bit_is_set() {
                let full = critical_section::with(|cs| {
                    self.rx.borrow(cs).try_borrow_mut().map_or(true, |mut rx| rx.push_back(byte).is_err())
                });
                if full {
                    self.rx_lost.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        if usart.cr1().read().txeie().bit_is_set() {
            self.pump();
        }
    }

    /// Moves queued bytes into the transmitter while it can take them, and turns the
    /// transmit interrupt off once the ring is empty. The interrupt handler calls it on
    /// silicon; the main loop calls it too, because QEMU 7.2's USART model raises no
    /// transmit interrupt (its TXE is always set, so there the ring empties at once).
    pub fn pump(&self) {
        let usart = Self::registers();
        critical_section::with(|cs| {
            let Ok(mut tx) = self.tx.borrow(cs).try_borrow_mut() else { return };
            while usart.sr().read().txe().bit_is_set() {
                match tx.pop_front() {
                    // SAFETY: DR takes any 9-bit value; 8N1 uses the low 8.
                    Some(byte) => {
                        usart.dr().write(|w| unsafe { w.dr().bits(u16::from(byte)) });
                    }
                    None => {
                        usart.cr1().modify(|_, w| w.txeie().clear_bit());
                        break;
                    }
                }
            }
        });
    }

    /// Moves received bytes into `out`; returns how many.
    pub fn read(&self, out: &mut [u8]) -> usize {
        critical_section::with(|cs| {
            let Ok(mut rx) = self.rx.borrow(cs).try_borrow_mut() else { return 0 };
            let mut n = 0;
            for slot in out.iter_mut() {
                match rx.pop_front() {
                    Some(b) => {
                        *slot = b;
                        n += 1;
                    }
                    None => break,
                }
            }
            n
        })
    }

    /// Queues `bytes` for sending; what does not fit is dropped (the rings are sized so that
    /// this does not happen while the peer reads: see main.rs).
    pub fn write(&self, bytes: &[u8]) {
        critical_section::with(|cs| {
            let Ok(mut tx) = self.tx.borrow(cs).try_borrow_mut() else { return };
            for &b in bytes {
                if tx.push_back(b).is_err() {
                    break;
                }
            }
        });
        Self::registers().cr1().modify(|_, w| w.txeie().set_bit());
    }

    /// Sends `bytes` by polling, bypassing the ring: for the panic handler, with interrupts off.
    pub fn write_blocking(&self, bytes: &[u8]) {
        let usart = Self::registers();
        for &b in bytes {
            // At most one character time (87 us at 115200 baud).
            while usart.sr().read().txe().bit_is_clear() {}
            // SAFETY: as in `on_interrupt`.
            usart.dr().write(|w| unsafe { w.dr().bits(u16::from(b)) });
        }
    }

    /// Received bytes lost so far: ring full, USART overrun, framing or noise errors.
    pub fn rx_lost(&self) -> u32 {
        self.rx_lost.load(Ordering::Relaxed).saturating_add(self.rx_errors.load(Ordering::Relaxed))
    }
}
