//! The Kobuki (TurtleBot2 base) serial protocol: framing, commands, feedback, packet finder,
//! the (v, omega) -> (speed, radius) conversion and wheel odometry.
//!
//! The source of truth is `docs/kobuki-protocol.md` (cited below as §n), which
//! follows the reference C++ driver (kobuki_core 1.4.0) wherever its code and the prose
//! protocol documentation disagree, because the code is what talks to real robots.
//!
//! - [`frame`]: `AA 55 | LENGTH | sub-payloads | XOR` (§1.1); [`PacketWriter`] encodes into a
//!   caller's buffer, [`Packet`] is a validated frame, [`SubPayloads`] walks its payload;
//! - [`command`]: every host -> robot command as a typed value with its encoder (§2);
//! - [`feedback`]: every robot -> host sub-payload decoded into a typed struct (§3), with
//!   the reference's length rules; [`Packet::feedback`] iterates them;
//! - [`finder`]: the streaming [`PacketFinder`] with a static 259-byte buffer, resync after
//!   garbage and bad checksums, and a report of every dropped byte run (§1.3);
//! - [`diff_drive`]: [`velocity_commands`], bit-exact with `DiffDrive::velocityCommands` (§2.1);
//! - [`odometry`]: tick deltas across the 16-bit wrap and the pose update of
//!   `DiffDrive::update` (§4).
//!
//! Everything is `no_std`, allocation-free and panic-free on any input: lengths come from the
//! wire and are checked before every access, and arithmetic on wire values wraps or
//! saturates explicitly.
//!
//! ```
//! use kobuki_protocol::{Command, Event, Feedback, MAX_COMMAND_PACKET_LEN, PacketFinder};
//! use kobuki_protocol::velocity_commands;
//!
//! // Host -> robot: 0.2 m/s forward turning left at 0.5 rad/s.
//! let mut out = [0u8; MAX_COMMAND_PACKET_LEN];
//! let n = Command::BaseControl(velocity_commands(0.2, 0.5)).encode(&mut out).unwrap();
//! assert_eq!(&out[..n], &[0xAA, 0x55, 0x06, 0x01, 0x04, 0x01, 0x01, 0x90, 0x01, 0x92]);
//!
//! // Robot -> host: bytes from the serial port, packets out.
//! let mut finder = PacketFinder::default();
//! // A Current sub-payload (ID 6, LEN 2: 120 mA left, 130 mA right); XOR 04^06^02^0C^0D = 01.
//! let bytes = [0xAA, 0x55, 0x04, 0x06, 0x02, 0x0C, 0x0D, 0x01];
//! let mut currents = None;
//! finder.feed(&bytes, |event| {
//!     if let Event::Packet(packet) = event {
//!         for feedback in packet.feedback() {
//!             if let Ok(Feedback::Current(c)) = feedback {
//!                 currents = Some((c.left, c.right));
//!             }
//!         }
//!     }
//! });
//! assert_eq!(currents, Some((12, 13)));
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod command;
pub mod diff_drive;
pub mod feedback;
pub mod finder;
pub mod frame;
pub mod odometry;

pub use command::{
    BaseControl, Command, CommandData, GainType, GetControllerGain, GpOutput, LedColour,
    MAX_COMMAND_DATA_LEN, MAX_COMMAND_PACKET_LEN, RequestExtra, SetControllerGain, Sound, SoundSequence,
    encode_commands,
};
pub use diff_drive::{bound, velocity_commands, velocity_commands_unbounded};
pub use feedback::{
    BasicSensorData, Cliff, ControllerInfo, Current, DockingIr, Eeprom, Feedback, FeedbackError,
    FeedbackIter, FirmwareVersion, GpInput, GyroSample, HardwareVersion, Inertia, MAX_GYRO_SAMPLES, RawGyro,
    UniqueDeviceId, Version, VersionWord,
};
pub use finder::{DropReason, Dropped, Event, FINDER_CAPACITY, FinderStats, PacketFinder, Resync};
pub use frame::{
    EncodeError, FrameError, HEADER, MAX_PACKET_LEN, MAX_PAYLOAD_LEN, Packet, PacketWriter, SubPayload,
    SubPayloadError, SubPayloads, checksum,
};
pub use odometry::{Odometry, OdometryStep, Pose2D, PoseUpdate, Twist, tick_delta, wrap_angle};
