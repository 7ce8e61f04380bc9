//! Host -> robot commands (`docs/kobuki-protocol.md` §2), each a typed value with its encoder.
//!
//! | command | ID | LEN | data (little-endian) |
//! | --- | --- | --- | --- |
//! | [`BaseControl`] | 0x01 | 4 | speed i16 mm/s, radius i16 mm |
//! | [`Sound`] | 0x03 | 3 | note u16, duration u8 ms |
//! | [`SoundSequence`] | 0x04 | 1 | sequence u8 |
//! | [`RequestExtra`] | 0x09 | 2 | flags u16 |
//! | [`GpOutput`] | 0x0C | 2 | gp_out u16 |
//! | [`SetControllerGain`] | 0x0D | 13 | type u8, P u32, I u32, D u32 |
//! | [`GetControllerGain`] | 0x0E | 1 | reserved u8 = 0 |
//!
//! The IDs and lengths are those of the reference code (`Command::Name`, `Command::serialise`);
//! the protocol tables give "Identifier 1" for the controller-gain commands, which is wrong
//! (§2 gotchas, §8 item 1). The driver's undocumented ChangeFrame (10) and RequestEeprom (11)
//! are never sent by the reference and are not modelled; [`PacketWriter::sub_payload`] can
//! send any raw sub-payload.

use super::frame::{EncodeError, PacketWriter, SUB_HEADER_LEN};

/// Data bytes of the longest command ([`SetControllerGain`]).
pub const MAX_COMMAND_DATA_LEN: usize = 13;

/// Bytes of the longest single-command packet: 3 + (2 + 13) + 1 = 19. A buffer of this size
/// holds any [`Command::encode`] output.
pub const MAX_COMMAND_PACKET_LEN: usize = 3 + SUB_HEADER_LEN + MAX_COMMAND_DATA_LEN + 1;

/// Command IDs (`command.hpp` `Command::Name`, §2).
pub mod id {
    /// Base control (speed, radius).
    pub const BASE_CONTROL: u8 = 0x01;
    /// Sound (note, duration).
    pub const SOUND: u8 = 0x03;
    /// Sound sequence.
    pub const SOUND_SEQUENCE: u8 = 0x04;
    /// Request extra (versions, unique id).
    pub const REQUEST_EXTRA: u8 = 0x09;
    /// General-purpose output (`SetDigitalOut` in the driver).
    pub const GP_OUTPUT: u8 = 0x0C;
    /// Set controller gain.
    pub const SET_CONTROLLER_GAIN: u8 = 0x0D;
    /// Get controller gain.
    pub const GET_CONTROLLER_GAIN: u8 = 0x0E;
}

/// Drive along an arc (§2.1): `speed` mm/s of the wheel farthest from the centre of rotation,
/// `radius` mm, positive with the centre on the left; `radius` 0 drives straight at `speed`
/// and 1 turns on the spot with the right wheel at `+speed`.
///
/// Build it from (v, omega) with [`velocity_commands`](super::velocity_commands), which
/// reproduces the reference driver bit for bit. The firmware has no command timeout (§2.1):
/// the caller must keep sending, and send [`BaseControl::STOP`] when its commands go stale.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BaseControl {
    /// mm/s, signed.
    pub speed: i16,
    /// mm, signed; 0 straight, 1 pure rotation.
    pub radius: i16,
}

impl BaseControl {
    /// Sub-payload ID.
    pub const ID: u8 = id::BASE_CONTROL;
    /// Data length.
    pub const LEN: usize = 4;
    /// Stand still (what the driver's `disable()` sends).
    pub const STOP: BaseControl = BaseControl { speed: 0, radius: 0 };

    /// The data bytes: speed LE, radius LE.
    pub fn data(&self) -> [u8; Self::LEN] {
        let [s0, s1] = self.speed.to_le_bytes();
        let [r0, r1] = self.radius.to_le_bytes();
        [s0, s1, r0, r1]
    }
}

/// Play a tone (§2, "implemented in firmware; the C++ driver never sends it").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sound {
    /// Period code `1 / (f * 0.00000275)`, see [`Sound::note_for_frequency`].
    pub note: u16,
    /// Duration in ms.
    pub duration_ms: u8,
}

impl Sound {
    /// Sub-payload ID.
    pub const ID: u8 = id::SOUND;
    /// Data length.
    pub const LEN: usize = 3;
    /// The constant `a` of the protocol's `note = 1 / (f * a)` (§2).
    pub const NOTE_CONSTANT: f32 = 0.000_002_75;

    /// `1 / (f * a)` truncated to u16 (e.g. 440 Hz -> 826). `None` for a frequency that is not
    /// finite and positive or whose note does not fit u16 (below about 5.55 Hz) or is 0.
    pub fn note_for_frequency(hz: f32) -> Option<u16> {
        if !(hz.is_finite() && hz > 0.0) {
            return None;
        }
        let note = 1.0 / (hz * Self::NOTE_CONSTANT);
        // `note` is positive here (+inf for a subnormal hz): keep what u16 holds, except 0.
        if (1.0..65536.0).contains(&note) { Some(note as u16) } else { None }
    }

    /// The data bytes: note LE, duration.
    pub fn data(&self) -> [u8; Self::LEN] {
        let [n0, n1] = self.note.to_le_bytes();
        [n0, n1, self.duration_ms]
    }
}

/// A built-in sound sequence (§2; `Command::Data::segment_name`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum SoundSequence {
    /// 0: turning on.
    On = 0,
    /// 1: turning off.
    Off = 1,
    /// 2: recharge start.
    Recharge = 2,
    /// 3: button press.
    Button = 3,
    /// 4: error.
    Error = 4,
    /// 5: cleaning start.
    CleaningStart = 5,
    /// 6: cleaning end.
    CleaningEnd = 6,
}

impl SoundSequence {
    /// Sub-payload ID.
    pub const ID: u8 = id::SOUND_SEQUENCE;
    /// Data length.
    pub const LEN: usize = 1;

    /// The data byte.
    pub fn data(&self) -> [u8; Self::LEN] {
        [*self as u8]
    }
}

/// Ask for the on-request feedback (§2, `Command::VersionFlag`); the robot answers with
/// [`HardwareVersion`](super::HardwareVersion), [`FirmwareVersion`](super::FirmwareVersion)
/// and [`UniqueDeviceId`](super::UniqueDeviceId) sub-payloads in a later feedback packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RequestExtra {
    /// OR of the `*_VERSION` / `UNIQUE_DEVICE_ID` flags.
    pub flags: u16,
}

impl RequestExtra {
    /// Sub-payload ID.
    pub const ID: u8 = id::REQUEST_EXTRA;
    /// Data length.
    pub const LEN: usize = 2;
    /// Hardware version (answered by sub-payload 10).
    pub const HARDWARE_VERSION: u16 = 0x0001;
    /// Firmware version (answered by sub-payload 11).
    pub const FIRMWARE_VERSION: u16 = 0x0002;
    /// Unique device id (answered by sub-payload 19). 0x0004 "Time" is commented out in the
    /// reference and not defined here.
    pub const UNIQUE_DEVICE_ID: u16 = 0x0008;
    /// All three: 0x000B, what the driver sends on connect (`GetVersionInfo`).
    pub const ALL: RequestExtra =
        RequestExtra { flags: Self::HARDWARE_VERSION | Self::FIRMWARE_VERSION | Self::UNIQUE_DEVICE_ID };

    /// The data bytes: flags LE.
    pub fn data(&self) -> [u8; Self::LEN] {
        self.flags.to_le_bytes()
    }
}

/// Colour of one of the two LEDs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LedColour {
    /// Off.
    Off,
    /// Red.
    Red,
    /// Green.
    Green,
    /// Red and green together.
    Orange,
}

impl LedColour {
    /// The LED1 bits (LED2 is these shifted left by 2, as in the driver).
    const fn led1_bits(self) -> u16 {
        match self {
            LedColour::Off => 0,
            LedColour::Red => GpOutput::LED1_RED,
            LedColour::Green => GpOutput::LED1_GREEN,
            LedColour::Orange => GpOutput::LED1_RED | GpOutput::LED1_GREEN,
        }
    }
}

/// Set every general-purpose output at once: digital outputs, external power rails and LEDs
/// (§2; the driver's `SetDigitalOut`).
///
/// This is a **whole-state** command: each send sets all 16 bits. Start from
/// [`GpOutput::DEFAULT`] (all power rails on, as the driver does) and change bits with the
/// `with_*` methods; sending `LED1_RED` alone would switch off every external power rail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpOutput {
    /// The 16 output bits.
    pub bits: u16,
}

impl Default for GpOutput {
    fn default() -> Self {
        GpOutput::DEFAULT
    }
}

impl GpOutput {
    /// Sub-payload ID.
    pub const ID: u8 = id::GP_OUTPUT;
    /// Data length.
    pub const LEN: usize = 2;
    /// Digital output 0 (DO1..DO3 are the next bits: `DO0 << n`).
    pub const DO0: u16 = 0x0001;
    /// Mask of the four digital outputs.
    pub const DIGITAL_MASK: u16 = 0x000F;
    /// External power 3.3 V.
    pub const EXT_3V3: u16 = 0x0010;
    /// External power 5 V.
    pub const EXT_5V: u16 = 0x0020;
    /// External power 12 V / 5 A.
    pub const EXT_12V_5A: u16 = 0x0040;
    /// External power 12 V / 1.5 A.
    pub const EXT_12V_1A5: u16 = 0x0080;
    /// Mask of the four power rails.
    pub const POWER_MASK: u16 = 0x00F0;
    /// LED1 red.
    pub const LED1_RED: u16 = 0x0100;
    /// LED1 green.
    pub const LED1_GREEN: u16 = 0x0200;
    /// LED2 red.
    pub const LED2_RED: u16 = 0x0400;
    /// LED2 green.
    pub const LED2_GREEN: u16 = 0x0800;
    /// The driver's initial state: all power rails on, digital outputs and LEDs off (0x00F0).
    pub const DEFAULT: GpOutput = GpOutput { bits: Self::POWER_MASK };

    /// This state with LED1 set to `colour` (driver: `gp_out & 0xFCFF | colour`).
    pub const fn with_led1(self, colour: LedColour) -> Self {
        GpOutput { bits: (self.bits & 0xFCFF) | colour.led1_bits() }
    }

    /// This state with LED2 set to `colour` (driver: `gp_out & 0xF3FF | colour << 2`).
    pub const fn with_led2(self, colour: LedColour) -> Self {
        GpOutput { bits: (self.bits & 0xF3FF) | (colour.led1_bits() << 2) }
    }

    /// This state with digital output `n` (0..=3) on or off; other `n` leave it unchanged.
    pub const fn with_digital_output(self, n: u8, on: bool) -> Self {
        if n > 3 {
            return self;
        }
        let bit = Self::DO0 << n;
        GpOutput { bits: if on { self.bits | bit } else { self.bits & !bit } }
    }

    /// This state with the power rails in `mask` (bits of [`POWER_MASK`](Self::POWER_MASK)) on
    /// or off.
    pub const fn with_power(self, mask: u16, on: bool) -> Self {
        let mask = mask & Self::POWER_MASK;
        GpOutput { bits: if on { self.bits | mask } else { self.bits & !mask } }
    }

    /// The data bytes: bits LE.
    pub fn data(&self) -> [u8; Self::LEN] {
        self.bits.to_le_bytes()
    }
}

/// Which controller gains (§2: "type 0 = factory default, 1 = user").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum GainType {
    /// 0: restore the factory gains (the P, I, D fields are then ignored by the firmware).
    Factory = 0,
    /// 1: user gains.
    User = 1,
}

/// Set the wheel velocity controller's PID gains (§2; needs firmware >= 1.2.0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SetControllerGain {
    /// Factory or user.
    pub gain_type: GainType,
    /// Kp x 1000.
    pub p: u32,
    /// Ki x 1000.
    pub i: u32,
    /// Kd x 1000.
    pub d: u32,
}

impl SetControllerGain {
    /// Sub-payload ID (13; the protocol tables wrongly say 1, §8 item 1).
    pub const ID: u8 = id::SET_CONTROLLER_GAIN;
    /// Data length.
    pub const LEN: usize = 13;
    /// The factory gains: Kp = 100, Ki = 0.1, Kd = 2, i.e. 100000, 100, 2000.
    pub const FACTORY: SetControllerGain =
        SetControllerGain { gain_type: GainType::Factory, p: 100_000, i: 100, d: 2_000 };

    /// The data bytes: type, P LE, I LE, D LE.
    pub fn data(&self) -> [u8; Self::LEN] {
        let [p0, p1, p2, p3] = self.p.to_le_bytes();
        let [i0, i1, i2, i3] = self.i.to_le_bytes();
        let [d0, d1, d2, d3] = self.d.to_le_bytes();
        [self.gain_type as u8, p0, p1, p2, p3, i0, i1, i2, i3, d0, d1, d2, d3]
    }
}

/// Ask for the controller gains (§2; needs firmware >= 1.2.0). The robot answers with a
/// [`ControllerInfo`](super::ControllerInfo) sub-payload (ID 21).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GetControllerGain;

impl GetControllerGain {
    /// Sub-payload ID (14; the protocol tables wrongly say 1, §8 item 1).
    pub const ID: u8 = id::GET_CONTROLLER_GAIN;
    /// Data length.
    pub const LEN: usize = 1;

    /// The data byte: reserved, 0.
    pub fn data(&self) -> [u8; Self::LEN] {
        [0]
    }
}

/// Any host -> robot command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// ID 0x01.
    BaseControl(BaseControl),
    /// ID 0x03.
    Sound(Sound),
    /// ID 0x04.
    SoundSequence(SoundSequence),
    /// ID 0x09.
    RequestExtra(RequestExtra),
    /// ID 0x0C.
    GpOutput(GpOutput),
    /// ID 0x0D.
    SetControllerGain(SetControllerGain),
    /// ID 0x0E.
    GetControllerGain(GetControllerGain),
}

/// The data bytes of one command, without allocation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CommandData {
    bytes: [u8; MAX_COMMAND_DATA_LEN],
    len: usize,
}

impl CommandData {
    fn new(data: &[u8]) -> Self {
        let mut bytes = [0; MAX_COMMAND_DATA_LEN];
        let len = data.len().min(MAX_COMMAND_DATA_LEN);
        for (slot, b) in bytes.iter_mut().zip(data) {
            *slot = *b;
        }
        CommandData { bytes, len }
    }

    /// The bytes.
    pub fn as_slice(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or(&[])
    }
}

impl Command {
    /// Sub-payload ID.
    pub fn id(&self) -> u8 {
        match self {
            Command::BaseControl(_) => BaseControl::ID,
            Command::Sound(_) => Sound::ID,
            Command::SoundSequence(_) => SoundSequence::ID,
            Command::RequestExtra(_) => RequestExtra::ID,
            Command::GpOutput(_) => GpOutput::ID,
            Command::SetControllerGain(_) => SetControllerGain::ID,
            Command::GetControllerGain(_) => GetControllerGain::ID,
        }
    }

    /// The data bytes (LEN of them).
    pub fn data(&self) -> CommandData {
        match self {
            Command::BaseControl(c) => CommandData::new(&c.data()),
            Command::Sound(c) => CommandData::new(&c.data()),
            Command::SoundSequence(c) => CommandData::new(&c.data()),
            Command::RequestExtra(c) => CommandData::new(&c.data()),
            Command::GpOutput(c) => CommandData::new(&c.data()),
            Command::SetControllerGain(c) => CommandData::new(&c.data()),
            Command::GetControllerGain(c) => CommandData::new(&c.data()),
        }
    }

    /// Bytes of the packet holding only this command: `3 + 2 + LEN + 1`.
    pub fn packet_len(&self) -> usize {
        3 + SUB_HEADER_LEN + self.data().len + 1
    }

    /// Writes a packet holding only this command (what the reference driver sends) into `out`;
    /// returns its length. [`MAX_COMMAND_PACKET_LEN`] bytes always suffice.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        encode_commands(core::slice::from_ref(self), out)
    }
}

impl PacketWriter<'_> {
    /// Appends `command` as a sub-payload.
    pub fn command(&mut self, command: &Command) -> Result<&mut Self, EncodeError> {
        self.sub_payload(command.id(), command.data().as_slice())
    }
}

/// Writes one packet holding `commands` in order (one sub-payload each) into `out`; returns its
/// length. Fails with [`EncodeError::NoSubPayloads`] for an empty list and
/// [`EncodeError::PayloadTooLong`] when they do not fit one 255-byte payload.
pub fn encode_commands(commands: &[Command], out: &mut [u8]) -> Result<usize, EncodeError> {
    let mut writer = PacketWriter::new(out)?;
    for command in commands {
        writer.command(command)?;
    }
    writer.finish()
}

macro_rules! command_from {
    ($($t:ident),*) => {$(
        impl From<$t> for Command {
            fn from(c: $t) -> Self {
                Command::$t(c)
            }
        }
    )*};
}

command_from!(
    BaseControl,
    Sound,
    SoundSequence,
    RequestExtra,
    GpOutput,
    SetControllerGain,
    GetControllerGain
);
