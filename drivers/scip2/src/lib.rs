//! Hokuyo SCIP 2.0 for the UTM-30LX: the commands a driver sends and a streaming decoder of
//! the replies, without allocation and without a panic on any byte sequence.
//!
//! Sources: the Hokuyo specification C-42-03320B ("SPEC p.N") as summarised, with driver
//! sources and real captures, in the project's SCIP 2.0 reference page `docs/scip2.md`
//! ("ref. §N").
//!
//! - [`command`]: [`Command`] validated and encoded into a caller's buffer (`QT`, `RS`,
//!   `SCIP2.0`, `TM2`, `VV`, `PP`, `II`, `BM`, `GD`/`GS`, `MD`/`MS`);
//! - [`Decoder`]: bytes in, one at a time or in slices; out come checked [`Scan`]s,
//!   other [`Reply`]s (the `MD` acknowledgement, `QT`, `BM`, ...) and typed [`DecodeError`]s;
//! - [`encoding`]: the 2/3/4-character number encodings and the check character;
//! - [`range_from_mm`]: the error-code rule below.
//!
//! # Replies (ref. §2.2, §5.2-§5.4; SPEC p.9, p.11, p.13)
//!
//! ```text
//! MD0000108001099     echo of the command, no check character; in MD/MS scan messages the
//!                     last two digits count the scans still to come
//! 99b                 status + check character: 00 for GD/GS and the MD/MS acknowledgement,
//!                     99 for an MD/MS scan message, anything else is an error
//! m2@0?               timestamp: 4 characters (24-bit ms) + check character
//! <64 chars><sum>     data: the values of all steps concatenated, then cut into blocks of
//! ...                 64 characters with no regard to value boundaries, each block with
//! <43 chars><sum>     its own check character; only the last block is shorter
//!                     empty line: end of the reply
//! ```
//!
//! The decoder strips each block's check character and joins the blocks before cutting values
//! (3 characters for `GD`/`MD`, 2 for `GS`/`MS`), so a value split over two blocks is read
//! whole. Every line is checked before its content is used, and a scan is only reported at the
//! empty line after its last block: **one bad check character, one byte outside
//! `0x30..=0x6F`, one block of the wrong length, one value too many or too few rejects the
//! whole scan** (as `urg_library` does, ref. §2.3).
//!
//! The value count follows from the echo: `n = end - start + 1` steps in groups of `c` (0
//! and 1 meaning 1) give `n / c` values, or `ceil(n / c)` when `c` does not divide `n` (the
//! spec pages available leave that case open, ref. §5.1; both are accepted).
//!
//! # Ranges: raw millimetres -> metres (ref. §5.5; SPEC p.12, Table 4; PP `DMIN`/`DMAX`)
//!
//! Consistent with the bad-reading rules of `policy_core::obs` (+inf = no return -> r_max; NaN
//! -> obstacle at 0 m):
//!
//! | raw value (mm) | UTM-30LX meaning | reported as |
//! | --- | --- | --- |
//! | 1 | error code 1: no object in range | `f32::INFINITY` (REP 117 "no return") |
//! | 2 | error code 2: object too near (internal error) | NaN |
//! | 3 | error code 3: measurement error (interference) | NaN |
//! | 4 | error code 4: object out of range at the near end | NaN |
//! | 5 | error code 5: other errors | NaN |
//! | 0, 6..=22 | below DMIN = 23 mm: an error code, not a distance | NaN |
//! | 23..=60000 | a distance (DMIN..=DMAX) | `mm / 1000` m |
//! | > 60000 | above DMAX: undocumented (possible in 18 bits; nothing documents 65533..65535) | NaN |
//!
//! NaN makes `policy_core::obs` pool the beam as an obstacle touching the robot, so an error code
//! can only make the robot more cautious. Code 1 is the one exception the driver is allowed
//! (`obs` module docs): the UTM-30LX uses it when no echo came back within range, which is
//! free space by REP 117; `hokuyo_node` maps it to +inf too (ref. §5.5). Whether a dark or
//! specular surface close by can also produce code 1 is not documented in the sources; the
//! supervisor sees such beams counted in `policy_core::obs::ObsReport::no_return_beams`.
//!
//! # Steps and beams (ref. §4; SPEC p.5)
//!
//! The UTM-30LX measures 1081 steps, 0..=1080, 0.25 deg apart, counter-clockwise seen from
//! above: step 0 at -135 deg (right), the front AFRT = 540 at 0 deg, step 1080 at +135 deg.
//! That is already ROS `LaserScan` order (beam 0 at -fov/2, counter-clockwise), so
//! [`Scan::ranges`] is never reversed. The pipeline takes 1080 beams of 0.25 deg with beam 540
//! straight ahead (`obs` module docs), so **beam i = step i for i in 0..=1079, and step 1080 is
//! dropped** ([`Scan::beams`]): the only choice that keeps beam 540 on the front step
//! (steps 1..=1080 would turn the robot's view 0.25 deg to the left, resampling would blur
//! thin obstacles), and step 1080 lies outside the pooled frontal 180 deg (beams 180..=899)
//! anyway. A driver can request [`ScanRange::BEAMS`] (steps 0..=1079) and save the bytes of the
//! unused step. The 1080-beam scan covers -135 deg ..= +134.75 deg (ROS `angle_min` = -3pi/4,
//! `angle_increment` = pi/720). A sensor mounted upside down reverses the order; that is the
//! driver's business.
//!
//! # Resynchronisation
//!
//! The decoder knows nothing of what was sent: the echo says which command a reply answers
//! (the caller matches [`Reply::echo`] against what it sent). Two rules bring it back after
//! anything:
//!
//! - an empty line ends every reply, well-formed or not;
//! - a line that is the echo of a known command starts a new reply wherever it comes, and
//!   the reply it interrupts is reported as [`DecodeError::Truncated`]. A line that *ends* in a
//!   well-formed `GD`/`GS`/`MD`/`MS` echo counts too (garbage that lost its LF, such as a
//!   reply cut mid-line, in front of it; the rightmost such echo wins), while the short echoes
//!   (`QT`, `BM`, ...) must fill their line. No echo passes as a status, timestamp or data
//!   line (their check characters do not match; the exceptions need a `;tag` or a data block
//!   ending in a 12-character echo pattern by chance), so this never cuts a good reply.
//!
//! After an error the rest of the bad reply is dropped silently; between replies, a line that
//! is not an echo is reported once as [`DecodeError::UnexpectedLine`]. Hence (all fuzz-tested):
//! a complete scan reply is decoded whatever bytes came before it; any other reply is decoded
//! once an LF separates its echo from the garbage; two LFs always bring the decoder back
//! between replies. `QT` may be preceded by scan messages already on their way (ref. §5.3):
//! they decode as scans.
//!
//! # Not covered
//!
//! `GE`/`ME` (distance + intensity) replies are framed and reported as [`Reply`]s, their data
//! skipped. The payload lines of `VV`/`PP`/`II` are skipped: the UTM-30LX values are constants
//! here ([`AMAX`], [`AFRT`], [`DMIN_MM`], [`DMAX_MM`], ...).
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod command;
mod decode;
mod echo;
pub mod encoding;
mod range;

pub use command::{Command, CommandError, MAX_COMMAND_LEN, Repeat, ScanCommand, ScanRange};
pub use decode::{DecodeError, Decoder, Event, Line, Reply, Scan, StreamInfo};
pub use encoding::Encoding;
pub use range::{DMAX_MM, DMIN_MM, NO_OBJECT_CODE, range_from_mm};

/// First step of the UTM-30LX measuring range (PP `AMIN:0`; SPEC p.5).
pub const AMIN: u16 = 0;

/// Last step of the UTM-30LX measuring range (PP `AMAX:1080`; SPEC p.5).
pub const AMAX: u16 = 1080;

/// Front step of the UTM-30LX (PP `AFRT:540`; SPEC p.5).
pub const AFRT: u16 = 540;

/// Steps per full turn (PP `ARES:1440`): 0.25 deg per step.
pub const ARES: u16 = 1440;

/// Steps in a full UTM-30LX scan: 0..=1080. The default capacity of [`Decoder`].
pub const UTM30LX_STEPS: usize = AMAX as usize - AMIN as usize + 1;

/// Beams of the observation pipeline: steps 0..=1079 (see "Steps and beams").
pub const BEAMS: usize = 1080;

/// Data characters per block (SPEC p.11, p.13).
pub const BLOCK_LEN: usize = 64;

/// The decoder's line buffer: the longest line it interprets, a full data block and its check
/// character (the LF is not stored). Longer lines are errors, or skipped payload.
pub const LINE_CAPACITY: usize = BLOCK_LEN + 1;
