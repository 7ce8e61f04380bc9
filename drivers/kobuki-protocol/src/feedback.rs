//! Robot -> host feedback sub-payloads (`docs/kobuki-protocol.md` §3), decoded into typed values.
//!
//! | ID | sub-payload | LEN |
//! | --- | --- | --- |
//! | 0x01 | [`BasicSensorData`] | 15 |
//! | 0x03 | [`DockingIr`] | 3 |
//! | 0x04 | [`Inertia`] | 7 |
//! | 0x05 | [`Cliff`] | 6 |
//! | 0x06 | [`Current`] | 2 (the doc's "2 bytes each" is wrong, §8 item 2) |
//! | 0x0A | [`HardwareVersion`] | 4, or 2 from old firmware |
//! | 0x0B | [`FirmwareVersion`] | 4, or 2 from old firmware |
//! | 0x0D | [`RawGyro`] | `2 + 2 * followed_len`, at least 4 |
//! | 0x0F | [`Eeprom`] | 17 (not decoded by the reference driver) |
//! | 0x10 | [`GpInput`] | 16 |
//! | 0x13 | [`UniqueDeviceId`] | 12 |
//! | 0x15 | [`ControllerInfo`] | 13 |
//!
//! # Length rules and what happens to a bad sub-payload
//!
//! The accepted lengths are exactly those of the reference deserialisers (§1.3 step 6):
//! fixed LEN for each ID, 2 or 4 for the versions, and for the gyro `LEN >= 4` and
//! `LEN == 2 + 2 * followed_len`. A known ID with any other LEN is reported as
//! [`FeedbackError::BadLength`] and **skipped by its LEN**, and the walk goes on with the next
//! sub-payload. That is the behaviour the reference document calls right; the reference driver
//! itself has already popped ID and LEN when it notices and then resynchronises at the wrong
//! offset (a quirk not copied). An unknown ID is yielded as [`Feedback::Unknown`] with its
//! data, i.e. skipped by its LEN (§1.3 (f)); the caller can log or ignore it. A LEN that runs
//! past the payload, or a lone trailing byte, ends the walk with a
//! [`FeedbackError::Framing`] error (§1.3 (g)).

use core::fmt;

use super::frame::{Packet, SubPayload, SubPayloadError, SubPayloads};

/// Feedback sub-payload IDs (`payload_headers.hpp`, §3.1).
pub mod id {
    /// Basic sensor data (core sensors).
    pub const BASIC_SENSOR_DATA: u8 = 1;
    /// Docking infra-red.
    pub const DOCKING_IR: u8 = 3;
    /// Inertial sensor.
    pub const INERTIA: u8 = 4;
    /// Cliff sensors.
    pub const CLIFF: u8 = 5;
    /// Motor currents.
    pub const CURRENT: u8 = 6;
    /// Hardware version.
    pub const HARDWARE_VERSION: u8 = 10;
    /// Firmware version.
    pub const FIRMWARE_VERSION: u8 = 11;
    /// Raw 3-axis gyro.
    pub const RAW_GYRO: u8 = 13;
    /// EEPROM contents.
    pub const EEPROM: u8 = 15;
    /// General-purpose input.
    pub const GP_INPUT: u8 = 16;
    /// Unique device id.
    pub const UNIQUE_DEVICE_ID: u8 = 19;
    /// Reserved (not decoded; yielded as [`Feedback::Unknown`](super::Feedback::Unknown)).
    pub const RESERVED: u8 = 20;
    /// Controller info (PID gains).
    pub const CONTROLLER_INFO: u8 = 21;
}

/// ID 0x01: the 50 Hz core sensor block (§3.2, `core_sensors.hpp`). Bit fields are kept raw;
/// the associated consts name their bits (note that `wheel_drop` and `over_current` order
/// left and right differently, §8 item 6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BasicSensorData {
    /// Milliseconds, free running, wraps 65535 -> 0.
    pub timestamp_ms: u16,
    /// `BUMPER_*` bits.
    pub bumper: u8,
    /// `WHEEL_DROP_*` bits.
    pub wheel_drop: u8,
    /// `CLIFF_*` bits.
    pub cliff: u8,
    /// Left encoder ticks, accumulating (forward increases), wraps.
    pub left_encoder: u16,
    /// Right encoder ticks.
    pub right_encoder: u16,
    /// Left motor PWM, negative backward.
    pub left_pwm: i8,
    /// Right motor PWM.
    pub right_pwm: i8,
    /// `BUTTON_*` bits.
    pub buttons: u8,
    /// Charger state: `CHARGER_ADAPTER` bit plus a `CHARGER_STATE_MASK` state.
    pub charger: u8,
    /// Battery voltage in 0.1 V.
    pub battery: u8,
    /// `OVER_CURRENT_*` bits.
    pub over_current: u8,
}

impl BasicSensorData {
    /// Data length.
    pub const LEN: usize = 15;
    /// Right bumper.
    pub const BUMPER_RIGHT: u8 = 0x01;
    /// Centre bumper.
    pub const BUMPER_CENTRE: u8 = 0x02;
    /// Left bumper.
    pub const BUMPER_LEFT: u8 = 0x04;
    /// Right wheel dropped.
    pub const WHEEL_DROP_RIGHT: u8 = 0x01;
    /// Left wheel dropped.
    pub const WHEEL_DROP_LEFT: u8 = 0x02;
    /// Right cliff.
    pub const CLIFF_RIGHT: u8 = 0x01;
    /// Centre cliff.
    pub const CLIFF_CENTRE: u8 = 0x02;
    /// Left cliff.
    pub const CLIFF_LEFT: u8 = 0x04;
    /// Button B0.
    pub const BUTTON_0: u8 = 0x01;
    /// Button B1.
    pub const BUTTON_1: u8 = 0x02;
    /// Button B2.
    pub const BUTTON_2: u8 = 0x04;
    /// Charging from the adapter (clear: from the dock).
    pub const CHARGER_ADAPTER: u8 = 0x10;
    /// Mask of the charging state.
    pub const CHARGER_STATE_MASK: u8 = 0x0F;
    /// State: discharging.
    pub const CHARGER_DISCHARGING: u8 = 0x00;
    /// State: charged.
    pub const CHARGER_CHARGED: u8 = 0x02;
    /// State: charging.
    pub const CHARGER_CHARGING: u8 = 0x06;
    /// Left wheel over current.
    pub const OVER_CURRENT_LEFT: u8 = 0x01;
    /// Right wheel over current.
    pub const OVER_CURRENT_RIGHT: u8 = 0x02;

    fn decode(d: &[u8; Self::LEN]) -> Self {
        let [t0, t1, bumper, wheel_drop, cliff, l0, l1, r0, r1, lp, rp, buttons, charger, battery, oc] = *d;
        BasicSensorData {
            timestamp_ms: u16::from_le_bytes([t0, t1]),
            bumper,
            wheel_drop,
            cliff,
            left_encoder: u16::from_le_bytes([l0, l1]),
            right_encoder: u16::from_le_bytes([r0, r1]),
            left_pwm: i8::from_le_bytes([lp]),
            right_pwm: i8::from_le_bytes([rp]),
            buttons,
            charger,
            battery,
            over_current: oc,
        }
    }

    /// Battery voltage in volts (`battery / 10`).
    pub fn battery_volts(&self) -> f32 {
        f32::from(self.battery) / 10.0
    }
}

/// ID 0x03: the three docking IR receivers (§3.2). Each byte holds the `NEAR_*` / `FAR_*`
/// bits of the dock's beams that receiver sees (`dock_drive.hpp`; a third-party crate swaps
/// `FAR_CENTRE` and `FAR_LEFT`, which is wrong).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DockingIr {
    /// Right receiver.
    pub right: u8,
    /// Central receiver.
    pub central: u8,
    /// Left receiver.
    pub left: u8,
}

impl DockingIr {
    /// Data length.
    pub const LEN: usize = 3;
    /// Near left beam.
    pub const NEAR_LEFT: u8 = 0x01;
    /// Near centre beam.
    pub const NEAR_CENTRE: u8 = 0x02;
    /// Near right beam.
    pub const NEAR_RIGHT: u8 = 0x04;
    /// Far centre beam.
    pub const FAR_CENTRE: u8 = 0x08;
    /// Far left beam.
    pub const FAR_LEFT: u8 = 0x10;
    /// Far right beam.
    pub const FAR_RIGHT: u8 = 0x20;
}

/// ID 0x04: the factory-calibrated z gyro (§3.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inertia {
    /// Heading, 0.01 degree.
    pub angle: i16,
    /// Yaw rate, 0.01 degree/s.
    pub angle_rate: i16,
    /// Three unused bytes.
    pub unused: [u8; 3],
}

impl Inertia {
    /// Data length.
    pub const LEN: usize = 7;

    /// Heading in radians (`angle / 100 * pi / 180`, `Kobuki::getHeading()` without the
    /// driver's first-reading offset).
    pub fn heading_rad(&self) -> f32 {
        f32::from(self.angle) / 100.0 * (core::f32::consts::PI / 180.0)
    }

    /// Yaw rate in rad/s.
    pub fn rate_rad_s(&self) -> f32 {
        f32::from(self.angle_rate) / 100.0 * (core::f32::consts::PI / 180.0)
    }
}

/// ID 0x05: the three cliff PSD sensors, raw 12-bit ADC (0..4095 = 0..3.3 V), §3.2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cliff {
    /// Right sensor.
    pub right: u16,
    /// Central sensor.
    pub central: u16,
    /// Left sensor.
    pub left: u16,
}

impl Cliff {
    /// Data length.
    pub const LEN: usize = 6;
}

/// ID 0x06: wheel motor currents in 10 mA, **one byte each** (§3.2, §8 item 2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Current {
    /// Left motor, 10 mA.
    pub left: u8,
    /// Right motor, 10 mA.
    pub right: u8,
}

impl Current {
    /// Data length.
    pub const LEN: usize = 2;
}

/// A `major.minor.patch` version.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Version {
    /// Major.
    pub major: u8,
    /// Minor.
    pub minor: u8,
    /// Patch.
    pub patch: u8,
}

impl Version {
    /// Unpacks the 4-byte form: byte 0 patch, byte 1 minor, byte 2 major (byte 3 ignored).
    pub const fn from_packed(v: u32) -> Self {
        Version { major: (v >> 16) as u8, minor: (v >> 8) as u8, patch: v as u8 }
    }
}

impl fmt::Display for Version {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
    }
}

/// The version word as sent: 4 bytes from current firmware, 2 from the first releases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VersionWord {
    /// LEN 4: `0x00MMmmpp`.
    Packed(u32),
    /// LEN 2: an old decimal-ish code (e.g. 104), see the `version` methods.
    Legacy(u16),
}

/// ID 0x0A: hardware version (on request, [`RequestExtra::HARDWARE_VERSION`](super::RequestExtra)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HardwareVersion {
    /// The raw word.
    pub word: VersionWord,
}

impl HardwareVersion {
    /// The version. Legacy codes: only 104 -> 1.0.4 is known (`hardware.hpp`); any other
    /// legacy code gives `None` (the reference then keeps its previous value).
    pub fn version(&self) -> Option<Version> {
        match self.word {
            VersionWord::Packed(v) => Some(Version::from_packed(v)),
            VersionWord::Legacy(104) => Some(Version { major: 1, minor: 0, patch: 4 }),
            VersionWord::Legacy(_) => None,
        }
    }
}

/// ID 0x0B: firmware version (on request, [`RequestExtra::FIRMWARE_VERSION`](super::RequestExtra)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FirmwareVersion {
    /// The raw word.
    pub word: VersionWord,
}

impl FirmwareVersion {
    /// The version. Legacy codes (`firmware.cpp`): 123 -> 1.0.0, 10100 or 110 -> 1.1.0,
    /// 10101 or 111 -> 1.1.1; any other legacy code gives `None`.
    pub fn version(&self) -> Option<Version> {
        let v = |minor, patch| Some(Version { major: 1, minor, patch });
        match self.word {
            VersionWord::Packed(p) => Some(Version::from_packed(p)),
            VersionWord::Legacy(123) => v(0, 0),
            VersionWord::Legacy(10100 | 110) => v(1, 0),
            VersionWord::Legacy(10101 | 111) => v(1, 1),
            VersionWord::Legacy(_) => None,
        }
    }
}

/// One raw L3G4200D sample, sensor axes, digits of 0.00875 deg/s (§3.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GyroSample {
    /// Sensor x.
    pub x: i16,
    /// Sensor y.
    pub y: i16,
    /// Sensor z.
    pub z: i16,
}

impl GyroSample {
    /// Degrees per second per digit.
    pub const DEG_PER_S_PER_DIGIT: f32 = 0.008_75;

    /// Angular rates in the robot frame, deg/s. The sensor is mounted rotated 90 degrees
    /// counter-clockwise: robot x = -y, robot y = +x, robot z = +z (§3.2).
    pub fn robot_frame_deg_s(&self) -> [f32; 3] {
        let k = Self::DEG_PER_S_PER_DIGIT;
        [-k * f32::from(self.y), k * f32::from(self.x), k * f32::from(self.z)]
    }
}

/// ID 0x0D: raw 3-axis gyro samples, a variable number of them (§3.2).
///
/// Layout: `frame_id`, `followed_len` (the number of 16-bit values that follow, 3 per
/// sample), then the values. The data is borrowed, not copied, so there is no capacity
/// limit; the firmware sends 2 or 3 samples and at most [`MAX_GYRO_SAMPLES`]. As in the
/// reference, `followed_len` is not required to be a multiple of 3: [`values`](Self::values)
/// yields every value and [`samples`](Self::samples) the whole (x, y, z) triples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawGyro<'a> {
    /// Frame counter of the first sample.
    pub frame_id: u8,
    /// Number of 16-bit values (3 per sample).
    pub followed_len: u8,
    values: &'a [u8],
}

/// The firmware's largest gyro batch (`MAX_DATA_SIZE = 3 * 8` in `three_axis_gyro.hpp`).
/// The reference stores the values in an array of that size and would overflow it on a
/// longer sub-payload; [`RawGyro`] borrows and has no such limit.
pub const MAX_GYRO_SAMPLES: usize = 8;

impl<'a> RawGyro<'a> {
    /// Minimum LEN (`payloadBase(true, 4)`: frame id, length and one value).
    pub const MIN_LEN: usize = 4;

    /// The values as signed 16-bit numbers (sent as `unsigned short`, cast to `short`).
    pub fn values(&self) -> impl Iterator<Item = i16> + 'a {
        self.values.chunks_exact(2).map(|c| match *c {
            [lo, hi] => i16::from_le_bytes([lo, hi]),
            _ => 0,
        })
    }

    /// Whole (x, y, z) samples: `followed_len / 3` of them.
    pub fn samples(&self) -> impl Iterator<Item = GyroSample> + 'a {
        self.values.chunks_exact(6).map(|c| match *c {
            [x0, x1, y0, y1, z0, z1] => GyroSample {
                x: i16::from_le_bytes([x0, x1]),
                y: i16::from_le_bytes([y0, y1]),
                z: i16::from_le_bytes([z0, z1]),
            },
            _ => GyroSample::default(),
        })
    }

    /// Number of whole samples.
    pub fn sample_count(&self) -> usize {
        usize::from(self.followed_len) / 3
    }

    /// The raw value bytes (2 per value, little-endian).
    pub fn value_bytes(&self) -> &'a [u8] {
        self.values
    }
}

/// ID 0x0F: EEPROM contents (§3.2; unused by the reference driver).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Eeprom {
    /// Frame id.
    pub frame_id: u8,
    /// The 16 bytes.
    pub data: [u8; 16],
}

impl Eeprom {
    /// Data length.
    pub const LEN: usize = 17;
}

/// ID 0x10: general-purpose inputs on the DB25 port (§3.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpInput {
    /// Bits 0..3: DI0..DI3.
    pub digital_in: u16,
    /// AI0..AI3, 12-bit ADC (0..4095 = 0..3.3 V).
    pub analog_in: [u16; 4],
    /// Three more values documented as unused (a capture shows 0x0FF0, 0, 0).
    pub unused: [u16; 3],
}

impl GpInput {
    /// Data length.
    pub const LEN: usize = 16;
}

/// ID 0x13: the unique device id, three words (printed "udid0-udid1-udid2" in decimal).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UniqueDeviceId {
    /// udid0, udid1, udid2.
    pub udid: [u32; 3],
}

impl UniqueDeviceId {
    /// Data length.
    pub const LEN: usize = 12;
}

/// ID 0x15: the wheel controller's PID gains (answer to
/// [`GetControllerGain`](super::GetControllerGain); the protocol table's ID 1 is wrong, §8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ControllerInfo {
    /// 0 factory, 1 user (kept raw: the firmware may report other values).
    pub gain_type: u8,
    /// Kp x 1000.
    pub p: u32,
    /// Ki x 1000.
    pub i: u32,
    /// Kd x 1000.
    pub d: u32,
}

impl ControllerInfo {
    /// Data length.
    pub const LEN: usize = 13;
}

/// One decoded feedback sub-payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Feedback<'a> {
    /// ID 0x01.
    BasicSensorData(BasicSensorData),
    /// ID 0x03.
    DockingIr(DockingIr),
    /// ID 0x04.
    Inertia(Inertia),
    /// ID 0x05.
    Cliff(Cliff),
    /// ID 0x06.
    Current(Current),
    /// ID 0x0A.
    HardwareVersion(HardwareVersion),
    /// ID 0x0B.
    FirmwareVersion(FirmwareVersion),
    /// ID 0x0D.
    RawGyro(RawGyro<'a>),
    /// ID 0x0F.
    Eeprom(Eeprom),
    /// ID 0x10.
    GpInput(GpInput),
    /// ID 0x13.
    UniqueDeviceId(UniqueDeviceId),
    /// ID 0x15.
    ControllerInfo(ControllerInfo),
    /// Any other ID (including reserved 20), with its data: skipped by its LEN.
    Unknown(SubPayload<'a>),
}

/// A feedback sub-payload that could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FeedbackError {
    /// A known ID with a LEN its deserialiser rejects. The walk skips it by LEN and goes on.
    BadLength {
        /// The ID.
        id: u8,
        /// The LEN found.
        len: u8,
        /// The LEN expected: the fixed length; 4 for the versions (2 is also accepted); for
        /// the gyro `2 + 2 * followed_len`, or 4 when LEN is below the minimum.
        expected: u16,
    },
    /// The payload does not tile into sub-payloads; the rest of the payload is dropped.
    Framing(SubPayloadError),
}

impl From<SubPayloadError> for FeedbackError {
    fn from(e: SubPayloadError) -> Self {
        FeedbackError::Framing(e)
    }
}

impl fmt::Display for FeedbackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FeedbackError::BadLength { id, len, expected } => {
                write!(f, "sub-payload {id} has LEN {len}, expected {expected}: skipped")
            }
            FeedbackError::Framing(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for FeedbackError {}

/// Borrows `data` as a fixed-size array, or reports the length error for `id`.
fn exact<const N: usize>(id: u8, data: &[u8]) -> Result<&[u8; N], FeedbackError> {
    data.try_into().map_err(|_| FeedbackError::BadLength { id, len: data.len() as u8, expected: N as u16 })
}

fn u16_at(lo: u8, hi: u8) -> u16 {
    u16::from_le_bytes([lo, hi])
}

fn version_word(id: u8, data: &[u8]) -> Result<VersionWord, FeedbackError> {
    match *data {
        [a, b] => Ok(VersionWord::Legacy(u16_at(a, b))),
        [a, b, c, d] => Ok(VersionWord::Packed(u32::from_le_bytes([a, b, c, d]))),
        _ => Err(FeedbackError::BadLength { id, len: data.len() as u8, expected: 4 }),
    }
}

impl<'a> Feedback<'a> {
    /// Decodes one sub-payload. LEN comes from `sub.data.len()`, which the framing keeps
    /// within 253.
    pub fn decode(sub: SubPayload<'a>) -> Result<Self, FeedbackError> {
        let SubPayload { id, data } = sub;
        Ok(match id {
            id::BASIC_SENSOR_DATA => Feedback::BasicSensorData(BasicSensorData::decode(exact(id, data)?)),
            id::DOCKING_IR => {
                let &[right, central, left] = exact(id, data)?;
                Feedback::DockingIr(DockingIr { right, central, left })
            }
            id::INERTIA => {
                let &[a0, a1, r0, r1, u0, u1, u2] = exact(id, data)?;
                Feedback::Inertia(Inertia {
                    angle: i16::from_le_bytes([a0, a1]),
                    angle_rate: i16::from_le_bytes([r0, r1]),
                    unused: [u0, u1, u2],
                })
            }
            id::CLIFF => {
                let &[r0, r1, c0, c1, l0, l1] = exact(id, data)?;
                Feedback::Cliff(Cliff {
                    right: u16_at(r0, r1),
                    central: u16_at(c0, c1),
                    left: u16_at(l0, l1),
                })
            }
            id::CURRENT => {
                let &[left, right] = exact(id, data)?;
                Feedback::Current(Current { left, right })
            }
            id::HARDWARE_VERSION => {
                Feedback::HardwareVersion(HardwareVersion { word: version_word(id, data)? })
            }
            id::FIRMWARE_VERSION => {
                Feedback::FirmwareVersion(FirmwareVersion { word: version_word(id, data)? })
            }
            id::RAW_GYRO => Feedback::RawGyro(decode_gyro(data)?),
            id::EEPROM => {
                let &[frame_id, data @ ..] = exact::<{ Eeprom::LEN }>(id, data)?;
                Feedback::Eeprom(Eeprom { frame_id, data })
            }
            id::GP_INPUT => {
                let &[d0, d1, a0, a1, b0, b1, c0, c1, e0, e1, u0, u1, v0, v1, w0, w1] = exact(id, data)?;
                Feedback::GpInput(GpInput {
                    digital_in: u16_at(d0, d1),
                    analog_in: [u16_at(a0, a1), u16_at(b0, b1), u16_at(c0, c1), u16_at(e0, e1)],
                    unused: [u16_at(u0, u1), u16_at(v0, v1), u16_at(w0, w1)],
                })
            }
            id::UNIQUE_DEVICE_ID => {
                let &[a0, a1, a2, a3, b0, b1, b2, b3, c0, c1, c2, c3] = exact(id, data)?;
                Feedback::UniqueDeviceId(UniqueDeviceId {
                    udid: [
                        u32::from_le_bytes([a0, a1, a2, a3]),
                        u32::from_le_bytes([b0, b1, b2, b3]),
                        u32::from_le_bytes([c0, c1, c2, c3]),
                    ],
                })
            }
            id::CONTROLLER_INFO => {
                let &[t, p0, p1, p2, p3, i0, i1, i2, i3, d0, d1, d2, d3] = exact(id, data)?;
                Feedback::ControllerInfo(ControllerInfo {
                    gain_type: t,
                    p: u32::from_le_bytes([p0, p1, p2, p3]),
                    i: u32::from_le_bytes([i0, i1, i2, i3]),
                    d: u32::from_le_bytes([d0, d1, d2, d3]),
                })
            }
            _ => Feedback::Unknown(sub),
        })
    }
}

/// The gyro rule of `ThreeAxisGyro::deserialise`: `LEN >= 4` and `LEN == 2 + 2 * followed_len`.
fn decode_gyro(data: &[u8]) -> Result<RawGyro<'_>, FeedbackError> {
    let len = data.len() as u8;
    match data {
        [frame_id, followed_len, values @ ..] if data.len() >= RawGyro::MIN_LEN => {
            let expected = 2 + 2 * u16::from(*followed_len);
            if usize::from(expected) != data.len() {
                return Err(FeedbackError::BadLength { id: id::RAW_GYRO, len, expected });
            }
            Ok(RawGyro { frame_id: *frame_id, followed_len: *followed_len, values })
        }
        _ => Err(FeedbackError::BadLength { id: id::RAW_GYRO, len, expected: RawGyro::MIN_LEN as u16 }),
    }
}

/// Iterator over the typed feedback of a payload: [`SubPayloads`] mapped through
/// [`Feedback::decode`]. See the module docs for what each error means for the walk.
#[derive(Clone, Debug)]
pub struct FeedbackIter<'a> {
    subs: SubPayloads<'a>,
}

impl<'a> FeedbackIter<'a> {
    /// Walks `payload`.
    pub fn new(payload: &'a [u8]) -> Self {
        FeedbackIter { subs: SubPayloads::new(payload) }
    }
}

impl<'a> Iterator for FeedbackIter<'a> {
    type Item = Result<Feedback<'a>, FeedbackError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.subs.next().map(|sub| Feedback::decode(sub?))
    }
}

impl core::iter::FusedIterator for FeedbackIter<'_> {}

impl<'a> Packet<'a> {
    /// The typed feedback sub-payloads of this packet, in order.
    pub fn feedback(&self) -> FeedbackIter<'a> {
        FeedbackIter::new(self.payload())
    }
}
