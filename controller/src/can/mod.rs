//! The controller's CAN mapping, over the `embedded-can` traits.
//!
//! The Kobuki has no CAN interface of its own (see `docs/kobuki-protocol.md` §7):
//! this is the project's mapping between the navigation controller and a host or a
//! CAN-to-serial bridge at the base. Standard 11-bit identifiers, all multi-byte fields
//! little-endian, every frame a data frame of the exact length below:
//!
//! | id | name | direction | bytes |
//! | --- | --- | --- | --- |
//! | 0x121 | goal | host -> controller | 8: x mm (i32), y mm (i32), odometry frame |
//! | 0x122 | base command | controller -> host | 6: v mm/s (i16), omega mrad/s (i16), sequence (u8), source (u8: 0 policy, 1 stop, 2 safety stop) |
//! | 0x123 | status / heartbeat | controller -> host | 8: state (u8), safety flags (u8), sequence (u8), layer actions (u8, [`LayerActions`] bits), distance to goal cm (u16, 65535 = none), cycle compute time in 0.1 ms (u16) |
//! | 0x124 | cycle timing | controller -> host | 8: busy core-clock cycles of the last control period (u32), deadline misses so far (u16), sequence (u8), received bytes lost so far (u8, saturating) |
//! | 0x125 | boot | controller -> host | 2: reset cause (u8, [`ResetCause`] bits), clock source (u8, [`ClockSource`]) |
//! | 0x126 | memory | controller -> host | 4: stack high-water mark, bytes (u32) |
//! | 0x127 | clock | controller -> host | 4: uptime, ms (u32), every 20 ms |
//! | 0x128 | Kobuki tunnel to the base | host -> base | 1..8: sequence (u8), then 0..7 bytes of the serial stream |
//! | 0x129 | Kobuki tunnel from the base | base -> host | 1..8: as 0x128 |
//!
//! The tunnels carry the Kobuki serial byte stream unchanged (packets, checksums and all), so
//! the receiving side runs the same packet finder as on a serial line; the sequence byte
//! counts frames modulo 256 so that the receiver can report lost frames ([`tunnel`]).
//!
//! On a serial line instead of a bus (the board image's host port), the same frames travel as
//! SLCAN text ([`slcan`]), so that Linux's `slcand` turns the line into a SocketCAN interface.

pub mod slcan;
pub mod tunnel;

use embedded_can::{Frame, Id, StandardId};

/// Identifier of the goal frame.
pub const GOAL_ID: u16 = 0x121;
/// Identifier of the base command frame.
pub const BASE_COMMAND_ID: u16 = 0x122;
/// Identifier of the status / heartbeat frame.
pub const STATUS_ID: u16 = 0x123;
/// Identifier of the cycle timing frame.
pub const TIMING_ID: u16 = 0x124;
/// Identifier of the boot frame.
pub const BOOT_ID: u16 = 0x125;
/// Identifier of the memory frame.
pub const MEMORY_ID: u16 = 0x126;
/// Identifier of the clock frame.
pub const CLOCK_ID: u16 = 0x127;
/// Identifier of the tunnel towards the base.
pub const TUNNEL_TO_BASE_ID: u16 = 0x128;
/// Identifier of the tunnel from the base.
pub const TUNNEL_FROM_BASE_ID: u16 = 0x129;
/// Serial bytes per tunnel frame (8 data bytes less the sequence byte).
pub const TUNNEL_PAYLOAD: usize = 7;
/// "No goal" in the status frame's distance field.
pub const NO_DISTANCE: u16 = u16::MAX;

/// A goal in the odometry frame, millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Goal {
    /// x, mm.
    pub x_mm: i32,
    /// y, mm.
    pub y_mm: i32,
}

/// Why the controller sent a base command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandSource {
    /// The policy's action.
    Policy,
    /// A stop: goal reached or no goal.
    Stop,
    /// A stop ordered by the safety supervisor.
    SafetyStop,
}

/// The command the controller sent to the base.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BaseCommand {
    /// Linear velocity, mm/s.
    pub v_mm_s: i16,
    /// Angular velocity, mrad/s.
    pub omega_mrad_s: i16,
    /// Control cycle counter, modulo 256.
    pub sequence: u8,
    /// Why.
    pub source: CommandSource,
}

/// The controller's heartbeat.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Status {
    /// Controller state code (defined by the controller).
    pub state: u8,
    /// Safety flags (bit set per active stop reason, defined by the controller).
    pub safety: u8,
    /// Heartbeat counter, modulo 256.
    pub sequence: u8,
    /// Which layer changed the policy's command in the cycle.
    pub layers: LayerActions,
    /// Distance to the goal, cm ([`NO_DISTANCE`] without a goal).
    pub distance_to_goal_cm: u16,
    /// Compute time of the last control cycle, units of 0.1 ms.
    pub cycle_time_100us: u16,
}

/// The layers that acted in a control cycle, one bit each (the status frame's byte 3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LayerActions(pub u8);

impl LayerActions {
    /// The laser safety field limited the command.
    pub const SAFETY_FIELD: u8 = 1;
    /// The escape drove instead of the policy.
    pub const ESCAPE: u8 = 2;
    /// The detour drove instead of the policy.
    pub const DETOUR: u8 = 4;
    /// The rear limit held a reversing command.
    pub const REVERSE_LIMIT: u8 = 8;

    /// Those of `cycle`.
    pub fn of_cycle(cycle: &crate::Cycle) -> Self {
        let bit = |on: bool, bit: u8| if on { bit } else { 0 };
        LayerActions(
            bit(cycle.safety.is_some_and(|s| s.intervened), Self::SAFETY_FIELD)
                | bit(cycle.escaping, Self::ESCAPE)
                | bit(cycle.detouring, Self::DETOUR)
                | bit(cycle.reverse_limited, Self::REVERSE_LIMIT),
        )
    }

    /// Whether the bit `bit` is set.
    pub fn has(self, bit: u8) -> bool {
        self.0 & bit != 0
    }
}

/// What the controller's last control period cost, for budgets and deadline checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timing {
    /// Core clock cycles spent working (not waiting for an interrupt) during the last
    /// control period: every byte received, the control cycle, the frames sent.
    pub busy_cycles: u32,
    /// Control cycles so far that started a whole tick late or overran their period.
    pub deadline_misses: u16,
    /// Counter, modulo 256.
    pub sequence: u8,
    /// Received bytes lost so far (receive buffers full, line errors), saturating at 255.
    pub lost_bytes: u8,
}

/// Why the controller last started, as its reset flags tell (several may be set).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResetCause(pub u8);

impl ResetCause {
    /// Power-on or power-down reset.
    pub const POWER_ON: u8 = 1 << 0;
    /// The reset pin.
    pub const PIN: u8 = 1 << 1;
    /// A software reset (the core's SYSRESETREQ).
    pub const SOFTWARE: u8 = 1 << 2;
    /// The independent watchdog.
    pub const WATCHDOG: u8 = 1 << 3;
    /// The window watchdog.
    pub const WINDOW_WATCHDOG: u8 = 1 << 4;
    /// A low-power management reset.
    pub const LOW_POWER: u8 = 1 << 5;
    /// A brown-out reset.
    pub const BROWN_OUT: u8 = 1 << 6;
}

/// What clocks the controller's core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockSource {
    /// The PLL locked: the full speed of the chip.
    Pll,
    /// The PLL did not lock: the internal RC oscillator, slower.
    InternalOscillator,
    /// No clock controller answers (an emulator that does not model the clock tree): the
    /// emulator's fixed clock.
    Unmodelled,
}

impl ClockSource {
    fn code(self) -> u8 {
        match self {
            ClockSource::Pll => 0,
            ClockSource::InternalOscillator => 1,
            ClockSource::Unmodelled => 2,
        }
    }
}

/// The controller started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Boot {
    /// Why.
    pub reset: ResetCause,
    /// On which clock.
    pub clock: ClockSource,
}

impl Status {
    /// The heartbeat after control cycle `cycle`, whose computation took `cycle_time_100us`.
    pub fn of_cycle(cycle: &crate::Cycle, sequence: u8, cycle_time_100us: u16) -> Self {
        Status {
            state: cycle.state.code(),
            safety: cycle.stops.bits(),
            sequence,
            layers: LayerActions::of_cycle(cycle),
            distance_to_goal_cm: cycle
                .distance_to_goal
                .map_or(NO_DISTANCE, |d| libm::roundf(d * 100.0).clamp(0.0, 65534.0) as u16),
            cycle_time_100us,
        }
    }
}

/// The controller's memory use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Memory {
    /// Deepest stack use so far, bytes.
    pub stack_bytes: u32,
}

/// The controller's clock, for a host that time-stamps what it receives or (the HIL) runs
/// simulated devices on the controller's time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Clock {
    /// Milliseconds since the controller started (wraps after 49 days).
    pub uptime_ms: u32,
}

/// A piece of the Kobuki serial stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TunnelChunk {
    /// Frame counter, modulo 256.
    pub sequence: u8,
    /// Bytes in `bytes` that are used.
    pub len: u8,
    /// The bytes.
    pub bytes: [u8; TUNNEL_PAYLOAD],
}

impl TunnelChunk {
    /// The used bytes.
    pub fn data(&self) -> &[u8] {
        self.bytes.get(..usize::from(self.len)).unwrap_or(&self.bytes)
    }
}

/// A decoded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Message {
    /// 0x121.
    Goal(Goal),
    /// 0x122.
    BaseCommand(BaseCommand),
    /// 0x123.
    Status(Status),
    /// 0x124.
    Timing(Timing),
    /// 0x125.
    Boot(Boot),
    /// 0x126.
    Memory(Memory),
    /// 0x127.
    Clock(Clock),
    /// 0x128.
    TunnelToBase(TunnelChunk),
    /// 0x129.
    TunnelFromBase(TunnelChunk),
}

/// Why a frame is not a message of this mapping, or a message cannot be sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CanError {
    /// An extended (29-bit) identifier: this mapping uses standard ones only.
    ExtendedId,
    /// A remote frame.
    RemoteFrame,
    /// A standard identifier this mapping does not define.
    UnknownId(u16),
    /// A data length other than the mapping's for this identifier.
    Length {
        /// Identifier.
        id: u16,
        /// Bytes received.
        found: usize,
    },
    /// A field value outside its definition (an unknown command source).
    Value {
        /// Identifier.
        id: u16,
    },
    /// The frame type refused the identifier or data.
    FrameConstruction,
}

impl core::fmt::Display for CanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CanError::ExtendedId => write!(f, "extended identifier (the mapping uses standard ones)"),
            CanError::RemoteFrame => write!(f, "remote frame"),
            CanError::UnknownId(id) => write!(f, "unknown identifier {id:#05x}"),
            CanError::Length { id, found } => write!(f, "frame {id:#05x} with {found} data bytes"),
            CanError::Value { id } => write!(f, "frame {id:#05x} holds an undefined value"),
            CanError::FrameConstruction => write!(f, "the CAN frame type refused the frame"),
        }
    }
}

impl core::error::Error for CanError {}

fn le16(b: &[u8], at: usize) -> [u8; 2] {
    let mut out = [0u8; 2];
    if let Some(s) = b.get(at..at + 2) {
        out.copy_from_slice(s);
    }
    out
}

fn le32(b: &[u8], at: usize) -> [u8; 4] {
    let mut out = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        out.copy_from_slice(s);
    }
    out
}

fn source_code(source: CommandSource) -> u8 {
    match source {
        CommandSource::Policy => 0,
        CommandSource::Stop => 1,
        CommandSource::SafetyStop => 2,
    }
}

/// A CAN 2.0 frame by value (no allocation), for devices and hosts without a CAN driver's
/// own frame type: what [`slcan`] parses into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BasicFrame {
    id: Id,
    remote: bool,
    dlc: u8,
    data: [u8; 8],
}

impl Frame for BasicFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        let mut bytes = [0u8; 8];
        bytes.get_mut(..data.len())?.copy_from_slice(data);
        Some(BasicFrame { id: id.into(), remote: false, dlc: data.len() as u8, data: bytes })
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        (dlc <= 8).then(|| BasicFrame { id: id.into(), remote: true, dlc: dlc as u8, data: [0; 8] })
    }

    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        self.id
    }

    fn dlc(&self) -> usize {
        usize::from(self.dlc)
    }

    fn data(&self) -> &[u8] {
        if self.remote { &[] } else { self.data.get(..usize::from(self.dlc)).unwrap_or(&self.data) }
    }
}

/// Builds the frame of a message.
pub fn encode<F: Frame>(message: &Message) -> Result<F, CanError> {
    let mut data = [0u8; 8];
    let (id, len) = match message {
        Message::Goal(g) => {
            data[..4].copy_from_slice(&g.x_mm.to_le_bytes());
            data[4..].copy_from_slice(&g.y_mm.to_le_bytes());
            (GOAL_ID, 8)
        }
        Message::BaseCommand(c) => {
            data[..2].copy_from_slice(&c.v_mm_s.to_le_bytes());
            data[2..4].copy_from_slice(&c.omega_mrad_s.to_le_bytes());
            data[4] = c.sequence;
            data[5] = source_code(c.source);
            (BASE_COMMAND_ID, 6)
        }
        Message::Status(s) => {
            data[0] = s.state;
            data[1] = s.safety;
            data[2] = s.sequence;
            data[3] = s.layers.0;
            data[4..6].copy_from_slice(&s.distance_to_goal_cm.to_le_bytes());
            data[6..8].copy_from_slice(&s.cycle_time_100us.to_le_bytes());
            (STATUS_ID, 8)
        }
        Message::Timing(t) => {
            data[..4].copy_from_slice(&t.busy_cycles.to_le_bytes());
            data[4..6].copy_from_slice(&t.deadline_misses.to_le_bytes());
            data[6] = t.sequence;
            data[7] = t.lost_bytes;
            (TIMING_ID, 8)
        }
        Message::Boot(b) => {
            data[0] = b.reset.0;
            data[1] = b.clock.code();
            (BOOT_ID, 2)
        }
        Message::Memory(m) => {
            data[..4].copy_from_slice(&m.stack_bytes.to_le_bytes());
            (MEMORY_ID, 4)
        }
        Message::Clock(c) => {
            data[..4].copy_from_slice(&c.uptime_ms.to_le_bytes());
            (CLOCK_ID, 4)
        }
        Message::TunnelToBase(t) | Message::TunnelFromBase(t) => {
            data[0] = t.sequence;
            let bytes = t.data();
            for (slot, b) in data.iter_mut().skip(1).zip(bytes) {
                *slot = *b;
            }
            let id = if matches!(message, Message::TunnelToBase(_)) {
                TUNNEL_TO_BASE_ID
            } else {
                TUNNEL_FROM_BASE_ID
            };
            (id, 1 + bytes.len())
        }
    };
    let id = StandardId::new(id).ok_or(CanError::FrameConstruction)?;
    F::new(id, data.get(..len).unwrap_or(&data)).ok_or(CanError::FrameConstruction)
}

/// Decodes a frame of this mapping.
pub fn decode<F: Frame>(frame: &F) -> Result<Message, CanError> {
    let id = match frame.id() {
        Id::Standard(id) => id.as_raw(),
        Id::Extended(_) => return Err(CanError::ExtendedId),
    };
    if frame.is_remote_frame() {
        return Err(CanError::RemoteFrame);
    }
    let data = frame.data();
    let exact =
        |n: usize| if data.len() == n { Ok(()) } else { Err(CanError::Length { id, found: data.len() }) };
    match id {
        GOAL_ID => {
            exact(8)?;
            Ok(Message::Goal(Goal {
                x_mm: i32::from_le_bytes(le32(data, 0)),
                y_mm: i32::from_le_bytes(le32(data, 4)),
            }))
        }
        BASE_COMMAND_ID => {
            exact(6)?;
            let source = match data.get(5) {
                Some(0) => CommandSource::Policy,
                Some(1) => CommandSource::Stop,
                Some(2) => CommandSource::SafetyStop,
                _ => return Err(CanError::Value { id }),
            };
            Ok(Message::BaseCommand(BaseCommand {
                v_mm_s: i16::from_le_bytes(le16(data, 0)),
                omega_mrad_s: i16::from_le_bytes(le16(data, 2)),
                sequence: data.get(4).copied().unwrap_or(0),
                source,
            }))
        }
        STATUS_ID => {
            exact(8)?;
            let byte = |i: usize| data.get(i).copied().unwrap_or(0);
            Ok(Message::Status(Status {
                state: byte(0),
                safety: byte(1),
                sequence: byte(2),
                layers: LayerActions(byte(3)),
                distance_to_goal_cm: u16::from_le_bytes(le16(data, 4)),
                cycle_time_100us: u16::from_le_bytes(le16(data, 6)),
            }))
        }
        TIMING_ID => {
            exact(8)?;
            Ok(Message::Timing(Timing {
                busy_cycles: u32::from_le_bytes(le32(data, 0)),
                deadline_misses: u16::from_le_bytes(le16(data, 4)),
                sequence: data.get(6).copied().unwrap_or(0),
                lost_bytes: data.get(7).copied().unwrap_or(0),
            }))
        }
        BOOT_ID => {
            exact(2)?;
            let clock = match data.get(1) {
                Some(0) => ClockSource::Pll,
                Some(1) => ClockSource::InternalOscillator,
                Some(2) => ClockSource::Unmodelled,
                _ => return Err(CanError::Value { id }),
            };
            Ok(Message::Boot(Boot { reset: ResetCause(data.first().copied().unwrap_or(0)), clock }))
        }
        MEMORY_ID => {
            exact(4)?;
            Ok(Message::Memory(Memory { stack_bytes: u32::from_le_bytes(le32(data, 0)) }))
        }
        CLOCK_ID => {
            exact(4)?;
            Ok(Message::Clock(Clock { uptime_ms: u32::from_le_bytes(le32(data, 0)) }))
        }
        TUNNEL_TO_BASE_ID | TUNNEL_FROM_BASE_ID => {
            let Some((&sequence, rest)) = data.split_first() else {
                return Err(CanError::Length { id, found: 0 });
            };
            let mut chunk = TunnelChunk { sequence, len: rest.len() as u8, bytes: [0; TUNNEL_PAYLOAD] };
            for (slot, b) in chunk.bytes.iter_mut().zip(rest) {
                *slot = *b;
            }
            Ok(if id == TUNNEL_TO_BASE_ID {
                Message::TunnelToBase(chunk)
            } else {
                Message::TunnelFromBase(chunk)
            })
        }
        other => Err(CanError::UnknownId(other)),
    }
}

#[cfg(test)]
pub(crate) mod mock {
    //! A loopback bus for tests.
    extern crate std;
    use super::BasicFrame;
    use std::collections::VecDeque;

    /// A bus that returns what was transmitted, optionally losing every n-th frame.
    #[derive(Default)]
    pub struct LoopbackBus {
        pub queue: VecDeque<BasicFrame>,
        pub drop_every: Option<usize>,
        pub sent: usize,
    }

    impl embedded_can::blocking::Can for LoopbackBus {
        type Frame = BasicFrame;
        type Error = embedded_can::ErrorKind;
        fn transmit(&mut self, frame: &BasicFrame) -> Result<(), Self::Error> {
            self.sent += 1;
            if self.drop_every.is_none_or(|n| !self.sent.is_multiple_of(n)) {
                self.queue.push_back(*frame);
            }
            Ok(())
        }
        fn receive(&mut self) -> Result<BasicFrame, Self::Error> {
            self.queue.pop_front().ok_or(embedded_can::ErrorKind::Other)
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_can::ExtendedId;

    #[test]
    fn layouts_match_the_table_byte_for_byte() {
        let f: BasicFrame = encode(&Message::Goal(Goal { x_mm: 1500, y_mm: -2 })).unwrap();
        // 1500 = 0x000005DC, -2 = 0xFFFFFFFE, little-endian.
        assert_eq!(
            (f.id(), f.data()),
            (Id::Standard(StandardId::new(0x121).unwrap()), &[0xDC, 0x05, 0, 0, 0xFE, 0xFF, 0xFF, 0xFF][..])
        );
        let c =
            BaseCommand { v_mm_s: 300, omega_mrad_s: -1000, sequence: 7, source: CommandSource::SafetyStop };
        let f: BasicFrame = encode(&Message::BaseCommand(c)).unwrap();
        // 300 = 0x012C, -1000 = 0xFC18.
        assert_eq!(f.data(), [0x2C, 0x01, 0x18, 0xFC, 7, 2]);
        let s = Status {
            state: 3,
            safety: 0b101,
            sequence: 255,
            layers: LayerActions(LayerActions::ESCAPE | LayerActions::REVERSE_LIMIT),
            distance_to_goal_cm: 0x1234,
            cycle_time_100us: 9,
        };
        let f: BasicFrame = encode(&Message::Status(s)).unwrap();
        assert_eq!(f.data(), [3, 5, 255, 0b1010, 0x34, 0x12, 9, 0]);
        let t = TunnelChunk { sequence: 9, len: 3, bytes: [0xAA, 0x55, 0x03, 0, 0, 0, 0] };
        let f: BasicFrame = encode(&Message::TunnelToBase(t)).unwrap();
        assert_eq!(
            (f.id(), f.data()),
            (Id::Standard(StandardId::new(0x128).unwrap()), &[9, 0xAA, 0x55, 0x03][..])
        );
        let timing = Timing { busy_cycles: 0x0102_0304, deadline_misses: 0x0506, sequence: 7, lost_bytes: 9 };
        let f: BasicFrame = encode(&Message::Timing(timing)).unwrap();
        assert_eq!(
            (f.id(), f.data()),
            (Id::Standard(StandardId::new(0x124).unwrap()), &[4, 3, 2, 1, 6, 5, 7, 9][..])
        );
        let boot = Boot {
            reset: ResetCause(ResetCause::WATCHDOG | ResetCause::PIN),
            clock: ClockSource::Unmodelled,
        };
        let f: BasicFrame = encode(&Message::Boot(boot)).unwrap();
        assert_eq!((f.id(), f.data()), (Id::Standard(StandardId::new(0x125).unwrap()), &[0b1010, 2][..]));
        let f: BasicFrame = encode(&Message::Memory(Memory { stack_bytes: 0x1234 })).unwrap();
        assert_eq!(
            (f.id(), f.data()),
            (Id::Standard(StandardId::new(0x126).unwrap()), &[0x34, 0x12, 0, 0][..])
        );
        let f: BasicFrame = encode(&Message::Clock(Clock { uptime_ms: 0x0A0B_0C0D })).unwrap();
        assert_eq!(
            (f.id(), f.data()),
            (Id::Standard(StandardId::new(0x127).unwrap()), &[0x0D, 0x0C, 0x0B, 0x0A][..])
        );
        for m in [
            Message::Clock(Clock { uptime_ms: 0x0A0B_0C0D }),
            Message::Memory(Memory { stack_bytes: 0x1234 }),
            Message::Goal(Goal { x_mm: 1500, y_mm: -2 }),
            Message::BaseCommand(c),
            Message::Status(s),
            Message::Timing(timing),
            Message::Boot(boot),
            Message::TunnelToBase(t),
        ] {
            let f: BasicFrame = encode(&m).unwrap();
            assert_eq!(decode(&f), Ok(m));
        }
    }

    #[test]
    fn foreign_frames_are_typed_errors() {
        let id = |raw| Id::Standard(StandardId::new(raw).unwrap());
        let frame = |id: Id, data: &[u8]| BasicFrame::new(id, data).unwrap();
        assert_eq!(decode(&frame(id(0x7FF), &[1])), Err(CanError::UnknownId(0x7FF)));
        assert_eq!(decode(&frame(id(0x121), &[0; 7])), Err(CanError::Length { id: 0x121, found: 7 }));
        assert_eq!(decode(&frame(id(0x122), &[0, 0, 0, 0, 0, 9])), Err(CanError::Value { id: 0x122 }));
        assert_eq!(decode(&frame(id(0x128), &[])), Err(CanError::Length { id: 0x128, found: 0 }));
        assert_eq!(decode(&frame(id(0x125), &[0, 3])), Err(CanError::Value { id: 0x125 }));
        assert_eq!(
            decode(&frame(Id::Extended(ExtendedId::new(0x121).unwrap()), &[0; 8])),
            Err(CanError::ExtendedId)
        );
        assert_eq!(decode(&BasicFrame::new_remote(id(0x123), 8).unwrap()), Err(CanError::RemoteFrame));
    }
}
