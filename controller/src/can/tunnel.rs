//! The Kobuki byte stream over CAN: chunks of up to 7 bytes with a frame counter.
//!
//! The receiver hands every byte on in order and counts the frames it never saw (gaps in the
//! counter); it does not try to repair the stream: the Kobuki packet finder downstream drops
//! the broken packet by its checksum and resynchronises, exactly as after line noise.

use super::{CanError, Message, TUNNEL_PAYLOAD, TunnelChunk, encode};
use embedded_can::Frame;

/// Which tunnel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Host to base (0x128).
    ToBase,
    /// Base to host (0x129).
    FromBase,
}

/// Splits a byte stream into tunnel frames.
#[derive(Clone, Debug, Default)]
pub struct TunnelSender {
    next: u8,
}

impl TunnelSender {
    /// Sends `bytes` as frames in `direction`, through `transmit`; returns the frames sent.
    pub fn send<F: Frame, E>(
        &mut self,
        direction: Direction,
        bytes: &[u8],
        mut transmit: impl FnMut(&F) -> Result<(), E>,
    ) -> Result<usize, TunnelError<E>> {
        let mut frames = 0;
        for piece in bytes.chunks(TUNNEL_PAYLOAD) {
            let mut chunk =
                TunnelChunk { sequence: self.next, len: piece.len() as u8, bytes: [0; TUNNEL_PAYLOAD] };
            for (slot, b) in chunk.bytes.iter_mut().zip(piece) {
                *slot = *b;
            }
            let message = match direction {
                Direction::ToBase => Message::TunnelToBase(chunk),
                Direction::FromBase => Message::TunnelFromBase(chunk),
            };
            let frame: F = encode(&message).map_err(TunnelError::Can)?;
            transmit(&frame).map_err(TunnelError::Bus)?;
            self.next = self.next.wrapping_add(1);
            frames += 1;
        }
        Ok(frames)
    }
}

/// A tunnel send failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TunnelError<E> {
    /// The frame could not be built.
    Can(CanError),
    /// The bus refused it.
    Bus(E),
}

/// Receives tunnel chunks and counts lost frames.
#[derive(Clone, Debug, Default)]
pub struct TunnelReceiver {
    expected: Option<u8>,
    lost: u32,
}

impl TunnelReceiver {
    /// Accepts a chunk and returns its bytes. Frames missing before it are counted (a gap of
    /// more than 255 frames is indistinguishable from a shorter one, modulo 256).
    pub fn accept<'c>(&mut self, chunk: &'c TunnelChunk) -> &'c [u8] {
        if let Some(expected) = self.expected {
            self.lost = self.lost.saturating_add(u32::from(chunk.sequence.wrapping_sub(expected)));
        }
        self.expected = Some(chunk.sequence.wrapping_add(1));
        chunk.data()
    }

    /// Frames lost so far.
    pub fn lost(&self) -> u32 {
        self.lost
    }
}

impl<E: core::fmt::Display> core::fmt::Display for TunnelError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TunnelError::Can(e) => write!(f, "tunnel frame: {e}"),
            TunnelError::Bus(e) => write!(f, "the bus refused a tunnel frame: {e}"),
        }
    }
}

impl<E: core::error::Error + 'static> core::error::Error for TunnelError<E> {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            TunnelError::Can(e) => Some(e),
            TunnelError::Bus(e) => Some(e),
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::BasicFrame;
    use super::super::mock::LoopbackBus;
    use super::super::{Message, decode};
    use super::*;
    use embedded_can::blocking::Can;
    use std::vec::Vec;

    fn stream(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 37 + 11) as u8).collect()
    }

    fn relay(bus: &mut LoopbackBus, receiver: &mut TunnelReceiver) -> Vec<u8> {
        let mut out = Vec::new();
        while let Ok(frame) = bus.receive() {
            if let Ok(Message::TunnelFromBase(chunk)) = decode(&frame) {
                out.extend_from_slice(receiver.accept(&chunk));
            }
        }
        out
    }

    #[test]
    fn a_stream_crosses_the_bus_unchanged_in_seven_byte_pieces() {
        let mut bus = LoopbackBus::default();
        let mut sender = TunnelSender::default();
        let bytes = stream(3000);
        let frames = sender.send::<BasicFrame, _>(Direction::FromBase, &bytes, |f| bus.transmit(f)).unwrap();
        assert_eq!(frames, 3000usize.div_ceil(7));
        let mut receiver = TunnelReceiver::default();
        assert_eq!(relay(&mut bus, &mut receiver), bytes);
        assert_eq!(receiver.lost(), 0);
    }

    #[test]
    fn lost_frames_are_counted_across_the_counter_wrap() {
        let mut bus = LoopbackBus { drop_every: Some(100), ..LoopbackBus::default() };
        let mut sender = TunnelSender::default();
        let bytes = stream(7 * 1000);
        sender.send::<BasicFrame, _>(Direction::FromBase, &bytes, |f| bus.transmit(f)).unwrap();
        let mut receiver = TunnelReceiver::default();
        let received = relay(&mut bus, &mut receiver);
        // 1000 frames (the counter wraps three times), every 100th lost: 10 frames of 7 bytes,
        // the last of them the final frame, which no later frame can reveal.
        assert_eq!(received.len(), 7 * 990);
        assert_eq!(receiver.lost(), 9);
    }
}
