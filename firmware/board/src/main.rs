//! The navigation controller on an STM32F405: `controller::Controller` with the int8 policy
//! embedded in flash, between a Kobuki base and a SCIP 2.0 laser, with a host port for the goal
//! and the heartbeat. The same image runs on a board and in QEMU's netduinoplus2 machine
//! (`firmware-sim hil`).
//!
//! | port | pins (AF7) | peer | line |
//! | --- | --- | --- | --- |
//! | USART1 | PA9 TX, PA10 RX | Kobuki expansion serial port | 115200 8N1 (docs/kobuki-protocol.md) |
//! | USART2 | PA2 TX, PA3 RX | laser, SCIP 2.0 | 500000 8N1, one scan per control period |
//! | USART3 | PB10 TX, PB11 RX | host: CAN mapping as SLCAN lines | 115200 8N1 |
//!
//! The laser's rate: a 1080-beam MD scan message with 3-character values is 3,350 bytes
//! (3 x 1081 data characters in 64-character blocks, each with its check character and line
//! feed, plus echo, status and time stamp), 33,500 bits with start and stop bits. Five scans a
//! second need 167.5 kbit/s; 500000 baud (a rate SCIP's `SS` offers, and an exact divisor of
//! APB1's 42 MHz) carries one scan in 67 ms, a third of the period. A scan every 25 ms (40 Hz)
//! would need 1.34 Mbit/s, so the laser is asked for one scan in eight (interval 7).
//!
//! The loop: interrupts fill the receive rings; the main loop sleeps until an interrupt and,
//! once per millisecond of SysTick, feeds every received byte to the controller, answers
//! each Kobuki feedback packet with the current command, and runs the control cycle when it
//! is due (every 200 ms). Each cycle feeds the watchdog and sends the heartbeat and the cycle
//! timing to the host; the uptime goes to the host every 20 ms. A link that falls silent trips the supervisor's stale-feedback or
//! stale-scan stop; a silent laser is also asked to start again every second. A panic sends
//! the base a stop, then waits for the watchdog's reset.
#![no_std]
#![no_main]

mod clock;
mod host;
mod serial;
mod stack;
mod time;
mod watchdog;

use controller::can::{Boot, Clock, LayerActions, Memory, Message, Status, Timing};
use controller::{Controller, FIVE_HZ_INTERVAL, PERIOD_MS, laser_start_every};
use core::mem::MaybeUninit;
use cortex_m_rt::{entry, exception};
use host::{HostLink, Request};
use kobuki_protocol::{BaseControl, Command};
use pac::interrupt;
use policy_core::Policy;
use serial::Port;
use stm32f4::stm32f405 as pac;

static WEIGHTS: &[u8] = include_bytes!(env!("BOARD_WEIGHTS_PATH"));

/// Kobuki: feedback packets of up to about 100 bytes at 50 Hz; commands of 10 bytes.
static KOBUKI: Port<USART1, 512, 256> = Port::new();
/// Laser: one whole scan message fits, so a control cycle that runs while a scan arrives
/// loses nothing even on a line faster than the 500000 baud (QEMU's has no rate at all).
static LASER: Port<USART2, 4096, 64> = Port::new();
/// Host: SLCAN lines of up to 27 bytes, three per cycle out.
static HOST: Port<USART3, 256, 512> = Port::new();

/// The USARTs' register blocks (RM0090 Table 1).
const USART1: usize = 0x4001_1000;
const USART2: usize = 0x4000_4400;
const USART3: usize = 0x4000_4800;

/// Baud rates (see the table above).
const KOBUKI_BAUD: u32 = 115_200;
const LASER_BAUD: u32 = 500_000;
const HOST_BAUD: u32 = 115_200;
/// How long the laser may stay silent before it is asked to start again, ms.
const LASER_RESTART_MS: u64 = 1000;
/// A control cycle later than this after the previous one is a deadline miss: a tenth of a
/// period of slack.
const LATE_CYCLE_MS: u64 = PERIOD_MS + PERIOD_MS / 10;
/// Milliseconds between two clock frames: the Kobuki's feedback period, so that a host
/// running simulated devices on this clock (`firmware-sim hil`) can keep them within one
/// feedback packet of it.
const CLOCK_PERIOD_MS: u64 = 20;
/// Control cycles between two memory reports (5 s). The report's scan of the painted RAM
/// (about 0.1 M cycles) runs after the cycle's timing is taken, outside the budget.
const MEMORY_REPORT_CYCLES: u8 = 25;
/// State code of the heartbeat after a fault (outside `controller::State`'s codes).
const FAULT_STATE: u8 = 0xFF;

/// The controller, in .bss (as a `static` initialiser it would put its 22 KB in flash too).
static mut CONTROLLER: MaybeUninit<Controller<'static>> = MaybeUninit::uninit();

/// Routes the three USARTs to their pins and clocks them.
fn pins(dp: &pac::Peripherals) {
    dp.RCC.ahb1enr().modify(|_, w| w.gpioaen().set_bit().gpioben().set_bit());
    dp.RCC.apb2enr().modify(|_, w| w.usart1en().set_bit());
    dp.RCC.apb1enr().modify(|_, w| w.usart2en().set_bit().usart3en().set_bit());
    dp.GPIOA.afrl().modify(|_, w| w.afrl2().af7().afrl3().af7());
    dp.GPIOA.afrh().modify(|_, w| w.afrh9().af7().afrh10().af7());
    // Pull-ups on the receive pins: an unplugged line idles high instead of floating into
    // garbage.
    dp.GPIOA.pupdr().modify(|_, w| w.pupdr3().pull_up().pupdr10().pull_up());
    dp.GPIOA.moder().modify(|_, w| {
        w.moder2().alternate().moder3().alternate().moder9().alternate().moder10().alternate()
    });
    dp.GPIOB.afrh().modify(|_, w| w.afrh10().af7().afrh11().af7());
    dp.GPIOB.pupdr().modify(|_, w| w.pupdr11().pull_up());
    dp.GPIOB.moder().modify(|_, w| w.moder10().alternate().moder11().alternate());
}

/// Starts whatever the rings hold on its way (see `serial::Port::pump`).
fn pump_all() {
    KOBUKI.pump();
    LASER.pump();
    HOST.pump();
}

fn send_to_host(message: &Message) {
    let mut line = [0u8; 32];
    let n = host::line(message, &mut line);
    HOST.write(line.get(..n).unwrap_or(&[]));
}

/// A stop command on the base's line, with interrupts off (the panic handler and the fault
/// path use it).
fn stop_base_now() {
    let mut packet = [0u8; 16];
    if let Ok(n) = Command::BaseControl(BaseControl::STOP).encode(&mut packet) {
        KOBUKI.write_blocking(packet.get(..n).unwrap_or(&[]));
    }
}

/// Stops the base, tells the host, and waits for the watchdog.
fn halt() -> ! {
    cortex_m::interrupt::disable();
    stop_base_now();
    let mut line = [0u8; 32];
    let status = Status {
        state: FAULT_STATE,
        safety: 0,
        sequence: 0,
        layers: LayerActions(0),
        distance_to_goal_cm: 0,
        cycle_time_100us: 0,
    };
    let n = host::line(&Message::Status(status), &mut line);
    HOST.write_blocking(line.get(..n).unwrap_or(&[]));
    loop {
        cortex_m::asm::wfi();
    }
}

#[entry]
fn main() -> ! {
    stack::paint();
    let (Some(dp), Some(mut cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else { halt() };
    let reset = clock::reset_cause(&dp.RCC);
    let clocks = clock::bring_up(&dp.RCC, &dp.FLASH);
    pins(&dp);
    KOBUKI.start(clocks.pclk2, KOBUKI_BAUD);
    LASER.start(clocks.pclk1, LASER_BAUD);
    HOST.start(clocks.pclk1, HOST_BAUD);
    // SAFETY: the handlers below only touch their port and the time counters.
    unsafe {
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART1);
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART2);
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART3);
    }
    time::start(&mut cp.SYST, clocks.sysclk);
    watchdog::start(&dp.IWDG);
    send_to_host(&Message::Boot(Boot { reset, clock: clocks.source }));
    pump_all();

    let Ok(policy) = Policy::from_bytes(WEIGHTS) else { halt() };
    // SAFETY: the only reference to CONTROLLER, taken once, before any handler uses it
    // (none does).
    let controller = unsafe { &mut *core::ptr::addr_of_mut!(CONTROLLER) }.write(Controller::new(policy));
    let mut link = HostLink::default();
    let (mut kobuki_in, mut answer) = ([0u8; 64], [0u8; 128]);
    let mut laser_in = [0u8; 256];
    let mut host_in = [0u8; 32];
    let mut laser_command = [0u8; 32];
    let laser_command_len = laser_start_every(FIVE_HZ_INTERVAL, &mut laser_command).unwrap_or(0);
    let (mut scans_seen, mut last_scan_ms, mut laser_asked_ms) = (0u32, 0u64, None::<u64>);
    let (mut busy, mut misses, mut sequence) = (0u64, 0u16, 0u8);
    let mut last_cycle_ms = None::<u64>;
    let period_cycles = u64::from(time::cycles_per_ms()) * PERIOD_MS;
    let mut last_pass_ms = None::<u64>;
    let mut next_clock_ms = 0u64;
    loop {
        time::sleep();
        let start = time::now_cycles();
        let now = time::now_ms();
        // One pass per millisecond: a byte that wakes the core within the millisecond of the
        // last pass waits in its ring for the next SysTick, so the per-pass work is paid once
        // per millisecond (about 50 laser bytes at 500000 baud), not once per byte.
        if last_pass_ms == Some(now) {
            busy = busy.saturating_add(time::now_cycles().saturating_sub(start));
            continue;
        }
        last_pass_ms = Some(now);
        loop {
            let n = KOBUKI.read(&mut kobuki_in);
            if n == 0 {
                break;
            }
            let m = controller.on_kobuki_bytes(kobuki_in.get(..n).unwrap_or(&[]), now, &mut answer);
            KOBUKI.write(answer.get(..m).unwrap_or(&[]));
        }
        loop {
            let n = LASER.read(&mut laser_in);
            if n == 0 {
                break;
            }
            controller.on_laser_bytes(laser_in.get(..n).unwrap_or(&[]), now);
        }
        loop {
            let n = HOST.read(&mut host_in);
            if n == 0 {
                break;
            }
            for &byte in host_in.get(..n).unwrap_or(&[]) {
                match link.push(byte) {
                    Some(Request::Goal(goal)) => controller.set_goal(Some(goal)),
                    Some(Request::Acknowledge) => HOST.write(b"\r"),
                    None => {}
                }
            }
        }
        if now >= next_clock_ms {
            send_to_host(&Message::Clock(Clock { uptime_ms: now as u32 }));
            next_clock_ms = now - now % CLOCK_PERIOD_MS + CLOCK_PERIOD_MS;
        }
        let scans = controller.counters().scans;
        if scans != scans_seen {
            (scans_seen, last_scan_ms) = (scans, now);
        }
        let silent = now.saturating_sub(last_scan_ms) > LASER_RESTART_MS || scans == 0;
        if silent && laser_asked_ms.is_none_or(|t| now.saturating_sub(t) >= LASER_RESTART_MS) {
            LASER.write(laser_command.get(..laser_command_len).unwrap_or(&[]));
            laser_asked_ms = Some(now);
        }
        let Some(cycle) = controller.tick(now) else {
            pump_all();
            busy = busy.saturating_add(time::now_cycles().saturating_sub(start));
            continue;
        };
        watchdog::feed(&dp.IWDG);
        busy = busy
            .saturating_add(time::now_cycles().saturating_sub(start))
            .saturating_add(u64::from(time::take_sleep_handler_cycles()));
        let late = last_cycle_ms.is_some_and(|t| now.saturating_sub(t) > LATE_CYCLE_MS);
        if late || busy > period_cycles {
            misses = misses.saturating_add(1);
        }
        last_cycle_ms = Some(now);
        let tenth_ms = u64::from(time::cycles_per_ms() / 10).max(1);
        let cycle_time = u16::try_from(busy / tenth_ms).unwrap_or(u16::MAX);
        send_to_host(&Message::Status(Status::of_cycle(&cycle, sequence, cycle_time)));
        let busy_cycles = u32::try_from(busy).unwrap_or(u32::MAX);
        let lost = [KOBUKI.rx_lost(), LASER.rx_lost(), HOST.rx_lost()]
            .iter()
            .fold(0u32, |a, b| a.saturating_add(*b));
        let lost_bytes = u8::try_from(lost).unwrap_or(u8::MAX);
        send_to_host(&Message::Timing(Timing { busy_cycles, deadline_misses: misses, sequence, lost_bytes }));
        if sequence % MEMORY_REPORT_CYCLES == 0 {
            send_to_host(&Message::Memory(Memory { stack_bytes: stack::high_water() }));
        }
        sequence = sequence.wrapping_add(1);
        busy = 0;
        pump_all();
    }
}

#[interrupt]
fn USART1() {
    time::account_handler(|| KOBUKI.on_interrupt());
}

#[interrupt]
fn USART2() {
    time::account_handler(|| LASER.on_interrupt());
}

#[interrupt]
fn USART3() {
    time::account_handler(|| HOST.on_interrupt());
}

#[exception]
fn SysTick() {
    time::on_tick();
}

#[cfg(not(feature = "panic-check"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    halt()
}

/// With `--features panic-check` the handler calls a function that exists nowhere, so the
/// image links only if the optimiser removed every path to a panic (`firmware-sim hil`
/// builds it so before every run: a reachable panic fails the build, naming this symbol).
#[cfg(feature = "panic-check")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "C" {
        /// Defined nowhere: referencing it fails the link.
        fn reachable_panic_in_the_board_image() -> !;
    }
    // SAFETY: never runs; the link fails first if this is reachable.
    unsafe { reachable_panic_in_the_board_image() }
}
