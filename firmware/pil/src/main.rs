//! Processor-in-the-loop image: the observation pipeline and the policy of `policy-core`, on
//! a fixed set of embedded scans, timed stage by stage, outputs printed bit for bit over
//! semihosting.
//!
//! Embedded at build time: `PIL_WEIGHTS` (a weights file), `PIL_INPUTS` (little-endian:
//! u32 count, then per sample 1080 f32 ranges and the f32 target x, y) and `PIL_CYCLES` (the
//! same samples as the controller receives them: per sample a u32 length and the SCIP 2.0 MD
//! message of the scan, then a u32 length and one Kobuki feedback packet).
//!
//! Timing: SysTick runs on the core clock (25 MHz on mps2-an386), and QEMU with
//! `-icount shift=0` advances 1 ns of virtual time per instruction, so one tick is 40
//! instructions; the host converts. Lines printed:
//! `decode <ticks>`, per sample `sample <k> <v bits> <omega bits> <observe ticks> <layer ticks>...`,
//! per sample `cycle <k> <state code> <speed> <radius> <base ticks> <laser ticks> <tick ticks>`
//! (one whole control cycle of the controller: the feedback packet found and answered, the
//! scan's bytes decoded, then `tick`: the supervisor, the policy step, the safety field), then
//! `kernel <trials> <mismatches> <ticks>` (the int8 dot kernel against the definition on
//! random rows, `policy_core::quant::kernel_self_test`), `stack <high-water bytes>` and `done`.
#![no_std]
#![no_main]

use controller::Controller;
use core::mem::MaybeUninit;
use cortex_m::peripheral::{SYST, syst::SystClkSource};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprint, hprintln};
use panic_semihosting as _;
use policy_core::mlp::{DEFAULT_WIDTH, Workspace};
use policy_core::obs::{MAX_OBSERVATION, observe};
use policy_core::weights::MAX_LAYERS;
use policy_core::{Action, Policy, Target};

static WEIGHTS: &[u8] = include_bytes!(env!("PIL_WEIGHTS"));
static INPUTS: &[u8] = include_bytes!(env!("PIL_INPUTS"));
static CYCLES: &[u8] = include_bytes!(env!("PIL_CYCLES"));

const BEAMS: usize = policy_core::robot::laser::BEAMS;
/// One sample: 1080 ranges, the target (x, y) and the previous command (v, omega), f32 each
/// (`firmware-sim/src/pil.rs`, `encode_inputs`).
const SAMPLE_BYTES: usize = 4 * (BEAMS + 4);
/// Stack painted below the current stack pointer to measure the high-water mark.
const PAINTED_STACK: usize = 32 * 1024;
const PAINT: u32 = 0xDEAD_BEEF;

/// The inference buffers, in .bss.
static mut WORKSPACE: Workspace<DEFAULT_WIDTH> = Workspace::new();
/// The controller of the cycle measurement, in .bss (it holds its own workspace and scan;
/// `None` as its initial value would put all 22 KB of it in .data, and so in flash too).
static mut CONTROLLER: MaybeUninit<Controller<'static>> = MaybeUninit::uninit();
/// Random row pairs of the int8 kernel's self-test (every length 0..=60, 65 times over).
const KERNEL_TRIALS: u32 = 61 * 65;
/// Milliseconds between cycles: the 5 Hz period.
const PERIOD_MS: u64 = 200;

fn f32_at(bytes: &[u8], index: usize) -> f32 {
    let mut word = [0u8; 4];
    if let Some(b) = bytes.get(4 * index..4 * index + 4) {
        word.copy_from_slice(b);
    }
    f32::from_le_bytes(word)
}

/// Elapsed SysTick ticks since `start` (the counter counts down, 24 bits).
fn ticks_since(start: u32) -> u32 {
    start.wrapping_sub(SYST::get_current()) & 0x00FF_FFFF
}

/// Fills the stack below the current frame with a pattern, returning the painted range.
#[inline(never)]
fn paint_stack() -> (usize, usize) {
    let sp = cortex_m::register::msp::read() as usize - 256;
    let bottom = sp - PAINTED_STACK;
    let mut p = bottom;
    while p < sp {
        // SAFETY: [bottom, sp) lies in RAM below the live stack frames (4 MiB of SRAM).
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    (bottom, sp)
}

/// Bytes of stack used, from the top of RAM down to the deepest overwritten word (the frames
/// above the painted range, `main`'s included, count as used).
fn stack_used((bottom, top): (usize, usize), stack_top: usize) -> usize {
    let mut p = bottom;
    // SAFETY: reads of the range painted by `paint_stack`.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    stack_top - p
}

/// The next record of `rest`: a little-endian u32 length and that many bytes.
fn take_record(rest: &mut &'static [u8]) -> Option<&'static [u8]> {
    let (len, tail) = rest.split_first_chunk::<4>()?;
    let len = u32::from_le_bytes(*len) as usize;
    let record = tail.get(..len)?;
    *rest = tail.get(len..)?;
    Some(record)
}

unsafe extern "C" {
    /// Initial stack pointer, from cortex-m-rt's linker script (the top of RAM).
    static _stack_start: u32;
}

#[entry]
fn main() -> ! {
    let stack_top = core::ptr::addr_of!(_stack_start) as usize;
    let painted = paint_stack();
    let mut core = cortex_m::Peripherals::take().expect("first and only take");
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(0x00FF_FFFF);
    core.SYST.clear_current();
    core.SYST.enable_counter();

    let start = SYST::get_current();
    let policy = match Policy::from_bytes(WEIGHTS) {
        Ok(p) => p,
        Err(e) => {
            hprintln!("error weights {}", e);
            debug::exit(debug::EXIT_FAILURE);
            halt()
        }
    };
    hprintln!("decode {}", ticks_since(start));

    // SAFETY: the only reference to WORKSPACE, taken once, in the single thread.
    let workspace = unsafe { &mut *core::ptr::addr_of_mut!(WORKSPACE) };
    let config = policy.model().header().observation;
    let count = u32::from_le_bytes([INPUTS[0], INPUTS[1], INPUTS[2], INPUTS[3]]) as usize;
    let mut scan = [0.0f32; BEAMS];
    let mut observation = [0.0f32; MAX_OBSERVATION];
    for k in 0..count {
        let sample = &INPUTS[4 + k * SAMPLE_BYTES..4 + (k + 1) * SAMPLE_BYTES];
        for (i, r) in scan.iter_mut().enumerate() {
            *r = f32_at(sample, i);
        }
        let target = Target { x: f32_at(sample, BEAMS), y: f32_at(sample, BEAMS + 1) };
        let previous = Action { v: f32_at(sample, BEAMS + 2), omega: f32_at(sample, BEAMS + 3) };

        let t0 = SYST::get_current();
        let observed = observe(&config, &scan, target, previous, &mut observation);
        let observe_ticks = ticks_since(t0);
        let mut layer_ticks = [0u32; MAX_LAYERS];
        let len = config.observation_len();
        let mut mark = SYST::get_current();
        let action = observed.ok().and_then(|_| {
            policy
                .act_probed(&observation[..len], workspace, |layer| {
                    let now = SYST::get_current();
                    if let Some(t) = layer_ticks.get_mut(layer) {
                        *t = mark.wrapping_sub(now) & 0x00FF_FFFF;
                    }
                    mark = now;
                })
                .ok()
        });
        match action {
            Some(a) => {
                hprint!("sample {} {:08x} {:08x} {}", k, a.v.to_bits(), a.omega.to_bits(), observe_ticks);
                for t in &layer_ticks[..policy.model().layers().len()] {
                    hprint!(" {}", t);
                }
                hprintln!();
            }
            None => hprintln!("sample {} error", k),
        }
    }
    // SAFETY: the only reference to CONTROLLER, taken once, in the single thread.
    let controller =
        unsafe { &mut *core::ptr::addr_of_mut!(CONTROLLER) }.write(Controller::new(policy.clone()));
    let mut rest = CYCLES;
    let mut answer = [0u8; 64];
    for k in 0..count {
        let (Some(scan_bytes), Some(feedback)) = (take_record(&mut rest), take_record(&mut rest)) else {
            hprintln!("error cycles truncated at {}", k);
            break;
        };
        let target = INPUTS.get(4 + k * SAMPLE_BYTES..4 + (k + 1) * SAMPLE_BYTES).unwrap_or(&[]);
        controller.set_goal(Some([f32_at(target, BEAMS), f32_at(target, BEAMS + 1)]));
        let now = PERIOD_MS * (k as u64 + 1);
        let t0 = SYST::get_current();
        controller.on_kobuki_bytes(feedback, now, &mut answer);
        let base_ticks = ticks_since(t0);
        let t1 = SYST::get_current();
        controller.on_laser_bytes(scan_bytes, now);
        let laser_ticks = ticks_since(t1);
        let t2 = SYST::get_current();
        let cycle = controller.tick(now);
        let tick_ticks = ticks_since(t2);
        match cycle {
            Some(c) => hprintln!(
                "cycle {} {} {} {} {} {} {}",
                k,
                c.state.code(),
                c.command.speed,
                c.command.radius,
                base_ticks,
                laser_ticks,
                tick_ticks
            ),
            None => hprintln!("cycle {} none", k),
        }
    }
    let t3 = SYST::get_current();
    let mismatches = policy_core::quant::kernel_self_test(KERNEL_TRIALS, 0x1234_5678);
    hprintln!("kernel {} {} {}", KERNEL_TRIALS, mismatches, ticks_since(t3));
    hprintln!("stack {}", stack_used(painted, stack_top));
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    halt()
}

/// Where the image rests once QEMU has been told to exit (it never returns from there).
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}
