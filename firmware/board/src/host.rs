//! The host port: the project's CAN mapping (`controller::can`) as SLCAN text lines
//! (`controller::can::slcan`). In: the goal frame, and adapter commands from `slcand`, which
//! are acknowledged with a bare CR. Out: the boot frame once, then every control cycle the
//! base command, the status heartbeat and the cycle timing.

use controller::can::slcan::{self, Line, LineDecoder};
use controller::can::{BasicFrame, Message, decode, encode};

/// What a received line asks of the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// A new goal, odometry frame, metres.
    Goal([f32; 2]),
    /// An adapter command: answer CR.
    Acknowledge,
}

/// Host-side protocol state and counters.
#[derive(Clone, Debug, Default)]
pub struct HostLink {
    lines: LineDecoder,
    /// Lines that were not SLCAN (bad hex, lengths) or frames not of the mapping.
    pub rejected: u32,
}

impl HostLink {
    /// Takes one received byte.
    pub fn push(&mut self, byte: u8) -> Option<Request> {
        match self.lines.push(byte)? {
            Ok(Line::Frame(frame)) => match decode(&frame) {
                Ok(Message::Goal(goal)) => {
                    Some(Request::Goal([goal.x_mm as f32 / 1000.0, goal.y_mm as f32 / 1000.0]))
                }
                // Frames of the mapping that the controller sends, not receives, are ignored.
                Ok(_) => None,
                Err(_) => {
                    self.rejected = self.rejected.saturating_add(1);
                    None
                }
            },
            Ok(Line::Command(_)) => Some(Request::Acknowledge),
            Ok(Line::Reply(_)) => None,
            Err(_) => {
                self.rejected = self.rejected.saturating_add(1);
                None
            }
        }
    }
}

/// Writes `message` as an SLCAN line into `out`; returns its length (0 if it cannot be built).
pub fn line(message: &Message, out: &mut [u8]) -> usize {
    encode::<BasicFrame>(message).ok().and_then(|frame| slcan::encode(&frame, out).ok()).unwrap_or(0)
}
