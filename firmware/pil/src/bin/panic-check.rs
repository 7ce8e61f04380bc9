//! Link-time proof that the controller's cycle cannot panic: the panic handler calls a
//! function that exists nowhere, so the image links only if the optimiser removed every path
//! to a panic from what `main` runs (the bytes of the base and the laser, a goal, the clock:
//! everything a robot can send), for the weights embedded. `firmware-sim pil` builds it with
//! both images, so a reachable panic fails the PIL stage with the linker's message naming
//! this symbol. The reading of the weights file at boot is covered too.
#![no_std]
#![no_main]

use controller::Controller;
use core::mem::MaybeUninit;
use cortex_m_rt::entry;
use policy_core::Policy;

static WEIGHTS: &[u8] = include_bytes!(env!("PIL_WEIGHTS"));

/// Bytes arriving from outside: read through volatile loads, so the optimiser assumes
/// nothing about them.
static mut INPUT: [u8; 256] = [0; 256];

static mut CONTROLLER: MaybeUninit<Controller<'static>> = MaybeUninit::uninit();

fn input(k: usize) -> u8 {
    // SAFETY: a volatile read of a static in the single thread; `k % 256` is in bounds.
    unsafe { core::ptr::read_volatile(core::ptr::addr_of!(INPUT).cast::<u8>().add(k % 256)) }
}

#[entry]
fn main() -> ! {
    let Ok(policy) = Policy::from_bytes(WEIGHTS) else {
        loop {
            cortex_m::asm::wfi();
        }
    };
    // SAFETY: the only reference to CONTROLLER, taken once, in the single thread.
    let controller = unsafe { &mut *core::ptr::addr_of_mut!(CONTROLLER) }.write(Controller::new(policy));
    let mut chunk = [0u8; 64];
    let mut answer = [0u8; 64];
    let mut now = 0u64;
    loop {
        for (k, b) in chunk.iter_mut().enumerate() {
            *b = input(k);
        }
        let len = usize::from(input(64)) % 65;
        let bytes = chunk.get(..len).unwrap_or(&[]);
        now = now.wrapping_add(u64::from(input(65)));
        match input(66) % 4 {
            0 => {
                let n = controller.on_kobuki_bytes(bytes, now, &mut answer);
                // SAFETY: a volatile write of a static in the single thread.
                unsafe { core::ptr::write_volatile(core::ptr::addr_of_mut!(INPUT).cast::<u8>(), n as u8) };
            }
            1 => controller.on_laser_bytes(bytes, now),
            2 => {
                let goal = [f32::from(input(67)) - 128.0, f32::from(input(68)) - 128.0];
                controller.set_goal(if input(69).is_multiple_of(2) { Some(goal) } else { None });
            }
            _ => {
                if let Some(cycle) = controller.tick(now) {
                    // SAFETY: as above.
                    unsafe {
                        core::ptr::write_volatile(
                            core::ptr::addr_of_mut!(INPUT).cast::<u8>(),
                            cycle.state.code(),
                        )
                    };
                }
            }
        }
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "C" {
        /// Defined nowhere: referencing it fails the link.
        fn reachable_panic_in_the_controller_cycle() -> !;
    }
    // SAFETY: never runs; the link fails first if this is reachable.
    unsafe { reachable_panic_in_the_controller_cycle() }
}
