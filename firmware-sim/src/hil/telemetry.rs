//! What the board image tells its host port: SLCAN lines of the CAN mapping, gathered.

use controller::State;
use controller::can::slcan::{Line, LineDecoder};
use controller::can::{ClockSource, LayerActions, Message, Status, decode};
use navsim::evaluation::LayerCounts;

/// State code of the image's heartbeat after a fault (its panic handler's).
pub const FAULT_STATE: u8 = 0xFF;

/// Everything received from one run of the image.
#[derive(Clone, Debug, Default)]
pub struct Telemetry {
    lines: LineDecoder,
    /// Boot frames: the first is the start, every further one a reset.
    pub boots: Vec<ClockSource>,
    /// The last heartbeat.
    pub status: Option<Status>,
    /// Heartbeats received: one per control cycle.
    pub heartbeats: u32,
    /// Control cycles in which each layer acted, from the heartbeats.
    pub layers: LayerCounts,
    /// Heartbeats with the fault state.
    pub faults: u32,
    /// Busy core-clock cycles of every control period.
    pub busy_cycles: Vec<u32>,
    /// The image's count of late or overrun cycles (its last report).
    pub deadline_misses: u16,
    /// The image's count of received bytes it lost (its last report).
    pub lost_bytes: u8,
    /// The largest stack the image has reported, bytes.
    pub stack_bytes: u32,
    /// Lines that were not frames of the mapping.
    pub rejected: u32,
    /// Bytes received.
    pub bytes: usize,
    /// The image's clock, as last reported, ms since its boot.
    pub uptime_ms: Option<u32>,
}

impl Telemetry {
    /// Takes bytes from the host port.
    pub fn push(&mut self, bytes: &[u8]) {
        self.bytes += bytes.len();
        for &b in bytes {
            let Some(line) = self.lines.push(b) else { continue };
            let message = match line {
                Ok(Line::Frame(frame)) => decode(&frame),
                // The image's acknowledgements of adapter commands.
                Ok(Line::Reply(_)) => continue,
                Ok(Line::Command(_)) | Err(_) => {
                    self.rejected += 1;
                    continue;
                }
            };
            match message {
                Ok(Message::Boot(boot)) => self.boots.push(boot.clock),
                Ok(Message::Status(status)) => {
                    if status.state == FAULT_STATE {
                        self.faults += 1;
                    }
                    self.heartbeats += 1;
                    self.layers += layer_counts(status.layers);
                    self.status = Some(status);
                }
                Ok(Message::Timing(timing)) => {
                    self.busy_cycles.push(timing.busy_cycles);
                    self.deadline_misses = timing.deadline_misses;
                    self.lost_bytes = timing.lost_bytes;
                }
                Ok(Message::Clock(clock)) => self.uptime_ms = Some(clock.uptime_ms),
                Ok(Message::Memory(memory)) => self.stack_bytes = self.stack_bytes.max(memory.stack_bytes),
                Ok(_) | Err(_) => self.rejected += 1,
            }
        }
    }

    /// The controller's state in the last heartbeat, by name ("fault" after the panic handler
    /// ran, "none" before the first heartbeat, "unknown" for a code no state has).
    pub fn state_name(&self) -> &'static str {
        match self.status.map(|s| s.state) {
            None => "none",
            Some(FAULT_STATE) => "fault",
            Some(code) => State::from_code(code).map_or("unknown", State::name),
        }
    }

    /// Resets after the first boot.
    pub fn resets(&self) -> usize {
        self.boots.len().saturating_sub(1)
    }
}

/// One heartbeat's layer actions as counts of one cycle.
fn layer_counts(layers: LayerActions) -> LayerCounts {
    LayerCounts {
        safety_interventions: usize::from(layers.has(LayerActions::SAFETY_FIELD)),
        escapes: usize::from(layers.has(LayerActions::ESCAPE)),
        detours: usize::from(layers.has(LayerActions::DETOUR)),
        reverse_limits: usize::from(layers.has(LayerActions::REVERSE_LIMIT)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heartbeats_count_the_layers_that_acted_and_name_the_state() {
        // Status frames 0x123 as SLCAN lines, written from the mapping's table
        // (controller/src/can/mod.rs): state, safety, sequence, layer actions, distance
        // (u16 LE), cycle time (u16 LE). Driving with the safety field and the detour (0b0101),
        // then with the rear limit alone (0b1000), then a fault heartbeat.
        let mut t = Telemetry::default();
        t.push(b"t12380100050564000900\r");
        t.push(b"t12380100060864000900\r");
        assert_eq!(t.state_name(), "driving");
        t.push(b"t1238FF00000000000000\r");
        assert_eq!(t.state_name(), "fault");
        assert_eq!((t.heartbeats, t.faults, t.rejected), (3, 1, 0));
        let acted = LayerCounts { safety_interventions: 1, escapes: 0, detours: 1, reverse_limits: 1 };
        assert_eq!(t.layers, acted);
        assert_eq!(Telemetry::default().state_name(), "none");
    }
}
