//! The host end of the controller's CAN mapping (`controller::can`), generic over the
//! `embedded-can` blocking trait: Linux SocketCAN plugs in with the `socketcan` feature
//! ([`open_socketcan`]), tests plug in a mock bus.

use controller::can::tunnel::{Direction, TunnelError, TunnelReceiver, TunnelSender};
use controller::can::{CanError, Goal, Message, Status, decode, encode};
use controller::{Cycle, State};
use embedded_can::blocking::Can;

/// Why a bridge operation failed.
#[derive(Debug)]
pub enum BridgeError<E> {
    /// The mapping refused a frame.
    Can(CanError),
    /// The bus failed.
    Bus(E),
}

impl<E> From<TunnelError<E>> for BridgeError<E> {
    fn from(e: TunnelError<E>) -> Self {
        match e {
            TunnelError::Can(e) => BridgeError::Can(e),
            TunnelError::Bus(e) => BridgeError::Bus(e),
        }
    }
}

/// The host (or the base's CAN-to-serial adapter) on the bus.
#[derive(Debug)]
pub struct HostBridge<C> {
    can: C,
    to_base: TunnelSender,
    from_base: TunnelReceiver,
}

impl<C: Can> HostBridge<C> {
    /// A bridge on `can`.
    pub fn new(can: C) -> Self {
        HostBridge { can, to_base: TunnelSender::default(), from_base: TunnelReceiver::default() }
    }

    /// Sends a goal (odometry frame, metres; rounded to millimetres).
    pub fn send_goal(&mut self, x: f64, y: f64) -> Result<(), BridgeError<C::Error>> {
        let goal = Goal { x_mm: (x * 1000.0).round() as i32, y_mm: (y * 1000.0).round() as i32 };
        let frame: C::Frame = encode(&Message::Goal(goal)).map_err(BridgeError::Can)?;
        self.can.transmit(&frame).map_err(BridgeError::Bus)
    }

    /// Sends Kobuki serial bytes from the base through the tunnel (the base's adapter).
    pub fn send_from_base(&mut self, bytes: &[u8]) -> Result<usize, BridgeError<C::Error>> {
        let can = &mut self.can;
        Ok(self.to_base.send(Direction::FromBase, bytes, |f| can.transmit(f))?)
    }

    /// Receives one frame: the message, the tunnelled bytes appended to `base_bytes` for
    /// tunnel frames. Frames outside the mapping are errors, never guesses.
    pub fn receive(&mut self, base_bytes: &mut Vec<u8>) -> Result<Message, BridgeError<C::Error>> {
        let frame = self.can.receive().map_err(BridgeError::Bus)?;
        let message = decode(&frame).map_err(BridgeError::Can)?;
        if let Message::TunnelFromBase(chunk) = &message {
            base_bytes.extend_from_slice(self.from_base.accept(chunk));
        }
        Ok(message)
    }

    /// Tunnel frames lost so far.
    pub fn lost_tunnel_frames(&self) -> u32 {
        self.from_base.lost()
    }

    /// The bus.
    pub fn bus(&mut self) -> &mut C {
        &mut self.can
    }
}

/// The heartbeat for a control cycle.
pub fn status_of(cycle: &Cycle, sequence: u8, cycle_time_ms: f64) -> Status {
    Status::of_cycle(cycle, sequence, (cycle_time_ms * 10.0).round().clamp(0.0, 65535.0) as u16)
}

/// Whether the controller is driving, as the host reads the heartbeat.
pub fn is_driving(status: &Status) -> bool {
    status.state == State::Driving.code()
}

/// Opens a Linux SocketCAN interface (e.g. `can0`, `vcan0`).
#[cfg(feature = "socketcan")]
pub fn open_socketcan(interface: &str) -> std::io::Result<socketcan::CanSocket> {
    use socketcan::Socket;
    socketcan::CanSocket::open(interface)
}
