//! Any interleaving of base bytes, laser bytes, goals and clock ticks: the controller never
//! panics, never writes more than its output buffer, and commands a stop whenever the
//! supervisor holds one.
#![no_main]

use controller::{Controller, State};
use kobuki_protocol::BaseControl;
use libfuzzer_sys::fuzz_target;
use policy_core::Policy;

// A 38-8-6-2 int8 network (`trainer export --untrained he --hidden 8,6 --seed 7 --numeric int8`):
// the controller logic is what is fuzzed, and a small network keeps each run fast.
static WEIGHTS: &[u8] = include_bytes!("../weights/tiny-int8.postcard");

fuzz_target!(|data: &[u8]| {
    let Ok(policy) = Policy::from_bytes(WEIGHTS) else { return };
    let mut controller: Controller<'_> = Controller::new(policy);
    let mut now = 0u64;
    let mut out = [0u8; 64];
    // Records: a tag byte, then a length byte, then that many bytes.
    let mut rest = data;
    while let [tag, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (chunk, next) = tail.split_at(n);
        rest = next;
        match tag % 4 {
            0 => {
                let written = controller.on_kobuki_bytes(chunk, now, &mut out);
                assert!(written <= out.len());
            }
            1 => controller.on_laser_bytes(chunk, now),
            2 => {
                let goal = chunk.get(..8).map(|b| {
                    [
                        f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                        f32::from_le_bytes([b[4], b[5], b[6], b[7]]),
                    ]
                });
                controller.set_goal(goal);
            }
            _ => {
                now = now.saturating_add(u64::from(*len) * 3);
                if let Some(cycle) = controller.tick(now)
                    && (cycle.stops.any() || cycle.state != State::Driving)
                {
                    assert_eq!(cycle.command, BaseControl::STOP);
                }
            }
        }
    }
});
