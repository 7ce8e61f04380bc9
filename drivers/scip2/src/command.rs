//! The commands a UTM-30LX driver sends, validated and encoded into a caller's buffer.
//!
//! A command is `<code><fixed-width zero-padded decimal fields>` then LF (ref. §2.1; SPEC p.9-10;
//! `urg_library` `send_distance_command` uses `%04d%04d%02d` and `%04d%04d%02d%01d%02d`). The
//! optional `;string` tag is never sent, as in `urg_library` and `hokuyo_node`; the decoder
//! accepts it on echoes all the same. The sensor's echo of a command is its encoding without
//! the LF, except in `MD`/`MS` scan messages, whose last two digits count the scans still to
//! come (ref. §5.3).

use core::fmt;

use super::encoding::Encoding;
use super::{AMAX, BEAMS};

/// Longest encoded command, LF included: `MD0000108001000` + LF.
pub const MAX_COMMAND_LEN: usize = 16;

/// Largest cluster count: a 2-digit field (SPEC p.10). 0 and 1 both mean "no grouping".
pub const MAX_CLUSTER: u8 = 99;

/// Largest scan interval of `MD`/`MS`: a 1-digit field (ref. §5.1; `urg_library` accepts 0..=9).
pub const MAX_SCAN_INTERVAL: u8 = 9;

/// Largest number of scans of `MD`/`MS`: a 2-digit field; 0 means "until `QT`" (ref. §5.1).
pub const MAX_SCANS: u8 = 99;

/// The four distance commands the decoder reads (ref. §5.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScanCommand {
    /// `GD`: the latest scan, 3-character values. Needs the laser on (`BM`) first.
    Gd,
    /// `GS`: as `GD`, 2-character values (at most 4095 mm).
    Gs,
    /// `MD`: a stream of scans, 3-character values; switches the laser on by itself.
    Md,
    /// `MS`: as `MD`, 2-character values.
    Ms,
}

impl ScanCommand {
    /// The command for an encoding, single scan or stream.
    pub const fn new(encoding: Encoding, continuous: bool) -> Self {
        match (encoding, continuous) {
            (Encoding::ThreeChar, false) => ScanCommand::Gd,
            (Encoding::TwoChar, false) => ScanCommand::Gs,
            (Encoding::ThreeChar, true) => ScanCommand::Md,
            (Encoding::TwoChar, true) => ScanCommand::Ms,
        }
    }

    /// The two code letters, e.g. `*b"MD"`.
    pub const fn code(self) -> [u8; 2] {
        match self {
            ScanCommand::Gd => *b"GD",
            ScanCommand::Gs => *b"GS",
            ScanCommand::Md => *b"MD",
            ScanCommand::Ms => *b"MS",
        }
    }

    /// 3 characters per value for `GD`/`MD`, 2 for `GS`/`MS`.
    pub const fn encoding(self) -> Encoding {
        match self {
            ScanCommand::Gd | ScanCommand::Md => Encoding::ThreeChar,
            ScanCommand::Gs | ScanCommand::Ms => Encoding::TwoChar,
        }
    }

    /// `MD`/`MS`: a stream, acknowledged with `00` and answered with `99` scan messages.
    pub const fn is_continuous(self) -> bool {
        matches!(self, ScanCommand::Md | ScanCommand::Ms)
    }

    /// Digits after the code: start (4), end (4), cluster (2), and for streams interval (1) and
    /// scans (2).
    pub(crate) const fn parameter_digits(self) -> usize {
        if self.is_continuous() { 13 } else { 10 }
    }
}

impl fmt::Display for ScanCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b] = self.code();
        write!(f, "{}{}", char::from(a), char::from(b))
    }
}

/// Which steps a scan command asks for (ref. §4, §5.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScanRange {
    /// First step, 0..=[`AMAX`].
    pub start: u16,
    /// Last step, `start..=`[`AMAX`]. Start = end is allowed (one step; ref. §5.1).
    pub end: u16,
    /// Adjacent steps merged into one value (the group's minimum; SPEC p.10), 0..=99; 0 and 1
    /// both mean no grouping.
    pub cluster: u8,
}

impl ScanRange {
    /// All 1081 steps, 0..=1080, ungrouped: `0000108001`.
    pub const FULL: ScanRange = ScanRange { start: 0, end: AMAX, cluster: 1 };

    /// Steps 0..=1079, the 1080 beams of the observation pipeline (see the module docs):
    /// `0000107901`. Saves the 3 bytes of step 1080, which [`Scan::beams`](super::Scan::beams)
    /// drops anyway.
    pub const BEAMS: ScanRange = ScanRange { start: 0, end: BEAMS as u16 - 1, cluster: 1 };

    /// Checks `start <= end <= AMAX` and `cluster <= 99`.
    pub fn validate(&self) -> Result<(), CommandError> {
        if self.end > AMAX {
            return Err(CommandError::EndOutOfRange { end: self.end, max: AMAX });
        }
        if self.start > self.end {
            return Err(CommandError::StartAfterEnd { start: self.start, end: self.end });
        }
        if self.cluster > MAX_CLUSTER {
            return Err(CommandError::ClusterOutOfRange { cluster: self.cluster });
        }
        Ok(())
    }
}

/// How often and how many times `MD`/`MS` deliver a scan (ref. §5.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Repeat {
    /// Scans skipped between two delivered ones, 0..=9: the period is `(interval + 1) * 25 ms`.
    pub interval: u8,
    /// Scans to deliver, 0..=99; 0 = until `QT`.
    pub scans: u8,
}

impl Repeat {
    /// Every scan, until `QT`: `000`.
    pub const UNLIMITED: Repeat = Repeat { interval: 0, scans: 0 };

    /// Checks `interval <= 9` and `scans <= 99`.
    pub fn validate(&self) -> Result<(), CommandError> {
        if self.interval > MAX_SCAN_INTERVAL {
            return Err(CommandError::IntervalOutOfRange { interval: self.interval });
        }
        if self.scans > MAX_SCANS {
            return Err(CommandError::ScanCountOutOfRange { scans: self.scans });
        }
        Ok(())
    }
}

/// A command to the sensor (ref. §1, §5, §6).
///
/// Start-up as `urg_library` does it (ref. §1): send LF, drain, send [`Command::Stop`]; then
/// the reply tells the mode: `00` normal SCIP 2.0, a one-character `E` SCIP 1.1 (send
/// [`Command::Scip2`]), `0E` time-adjust mode (send [`Command::LeaveTimeAdjust`]), a scan echo a
/// stream still running (send [`Command::Stop`] again).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Command {
    /// `QT`: laser off, stops `MD`/`MS` (scan messages may still arrive before its reply).
    Stop,
    /// `RS`: reset: laser off, default motor speed and bit rate, timer to 0 (SPEC p.14).
    Reset,
    /// `SCIP2.0`: switch a SCIP 1.1 sensor to SCIP 2.0; the UTM-30LX boots in 2.0 (SPEC p.3).
    Scip2,
    /// `TM2`: leave time-adjust mode (SPEC p.15).
    LeaveTimeAdjust,
    /// `VV`: version information.
    VersionInfo,
    /// `PP`: sensor parameters (DMIN, DMAX, ARES, AMIN, AMAX, AFRT, SCAN).
    SensorParameters,
    /// `II`: sensor state.
    SensorState,
    /// `BM`: laser on, needed before `GD`/`GS`. Status `02` (already on) is harmless (ref. §6).
    LaserOn,
    /// `GD`/`GS`: one scan, the latest.
    Single {
        /// 3 characters (`GD`) or 2 (`GS`) per value.
        encoding: Encoding,
        /// Steps and cluster count.
        range: ScanRange,
    },
    /// `MD`/`MS`: a stream of scans.
    Continuous {
        /// 3 characters (`MD`) or 2 (`MS`) per value.
        encoding: Encoding,
        /// Steps and cluster count.
        range: ScanRange,
        /// Interval and number of scans.
        repeat: Repeat,
    },
}

impl Command {
    /// The distance command, for `Single` and `Continuous`.
    pub const fn scan_command(&self) -> Option<ScanCommand> {
        match self {
            Command::Single { encoding, .. } => Some(ScanCommand::new(*encoding, false)),
            Command::Continuous { encoding, .. } => Some(ScanCommand::new(*encoding, true)),
            _ => None,
        }
    }

    /// Validates the parameters and writes the command, LF-terminated, to the front of `out`;
    /// returns the number of bytes written (at most [`MAX_COMMAND_LEN`]). Nothing is written
    /// on error.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, CommandError> {
        let line = self.line()?;
        let bytes = line.as_bytes();
        let available = out.len();
        let dst = out
            .get_mut(..bytes.len())
            .ok_or(CommandError::BufferTooSmall { needed: bytes.len(), available })?;
        dst.copy_from_slice(bytes);
        Ok(bytes.len())
    }

    /// The encoded length, LF included, after validation.
    pub fn encoded_len(&self) -> Result<usize, CommandError> {
        Ok(self.line()?.len)
    }

    fn line(&self) -> Result<Builder, CommandError> {
        let mut b = Builder { buf: [0; MAX_COMMAND_LEN], len: 0 };
        match *self {
            Command::Stop => b.text(b"QT"),
            Command::Reset => b.text(b"RS"),
            Command::Scip2 => b.text(b"SCIP2.0"),
            Command::LeaveTimeAdjust => b.text(b"TM2"),
            Command::VersionInfo => b.text(b"VV"),
            Command::SensorParameters => b.text(b"PP"),
            Command::SensorState => b.text(b"II"),
            Command::LaserOn => b.text(b"BM"),
            Command::Single { encoding, range } => {
                range.validate()?;
                b.text(&ScanCommand::new(encoding, false).code());
                b.range(range);
            }
            Command::Continuous { encoding, range, repeat } => {
                range.validate()?;
                repeat.validate()?;
                b.text(&ScanCommand::new(encoding, true).code());
                b.range(range);
                b.decimal(u16::from(repeat.interval), 1);
                b.decimal(u16::from(repeat.scans), 2);
            }
        }
        b.text(b"\n");
        Ok(b)
    }
}

/// A fixed buffer the longest command fits in (checked by the tests).
struct Builder {
    buf: [u8; MAX_COMMAND_LEN],
    len: usize,
}

impl Builder {
    fn text(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
        }
    }

    /// The last `digits` decimal digits of `value`, zero-padded; callers validated that it fits.
    fn decimal(&mut self, value: u16, digits: usize) {
        let mut all = [b'0'; 5]; // u16::MAX has 5 digits
        let mut rest = value;
        for slot in all.iter_mut().rev() {
            *slot = b'0' + (rest % 10) as u8;
            rest /= 10;
        }
        self.text(all.get(all.len().saturating_sub(digits)..).unwrap_or(&all));
    }

    fn range(&mut self, range: ScanRange) {
        self.decimal(range.start, 4);
        self.decimal(range.end, 4);
        self.decimal(u16::from(range.cluster), 2);
    }

    fn as_bytes(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

/// A command that cannot be sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CommandError {
    /// The end step is beyond the last step of the UTM-30LX (sensor status `04`).
    EndOutOfRange {
        /// Requested end step.
        end: u16,
        /// [`AMAX`].
        max: u16,
    },
    /// The start step is after the end step (sensor status `05`).
    StartAfterEnd {
        /// Requested start step.
        start: u16,
        /// Requested end step.
        end: u16,
    },
    /// The cluster count does not fit its 2 digits.
    ClusterOutOfRange {
        /// Requested cluster count.
        cluster: u8,
    },
    /// The scan interval does not fit its 1 digit.
    IntervalOutOfRange {
        /// Requested interval.
        interval: u8,
    },
    /// The number of scans does not fit its 2 digits (use 0 for "until `QT`").
    ScanCountOutOfRange {
        /// Requested number of scans.
        scans: u8,
    },
    /// The output buffer is too short.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CommandError::EndOutOfRange { end, max } => write!(f, "end step {end} is beyond step {max}"),
            CommandError::StartAfterEnd { start, end } => {
                write!(f, "start step {start} is after end step {end}")
            }
            CommandError::ClusterOutOfRange { cluster } => {
                write!(f, "cluster count {cluster} exceeds {MAX_CLUSTER}")
            }
            CommandError::IntervalOutOfRange { interval } => {
                write!(f, "scan interval {interval} exceeds {MAX_SCAN_INTERVAL}")
            }
            CommandError::ScanCountOutOfRange { scans } => {
                write!(f, "number of scans {scans} exceeds {MAX_SCANS}")
            }
            CommandError::BufferTooSmall { needed, available } => {
                write!(f, "command needs {needed} bytes, buffer holds {available}")
            }
        }
    }
}

impl core::error::Error for CommandError {}

#[cfg(test)]
mod tests {
    use super::*;

    fn encoded(command: Command) -> ([u8; MAX_COMMAND_LEN], usize) {
        let mut out = [0u8; MAX_COMMAND_LEN];
        let n = command.encode(&mut out).unwrap();
        assert_eq!(command.encoded_len(), Ok(n));
        (out, n)
    }

    #[test]
    fn the_longest_command_fills_the_builder_exactly() {
        let longest = Command::Continuous {
            encoding: Encoding::ThreeChar,
            range: ScanRange { start: 1080, end: 1080, cluster: 99 },
            repeat: Repeat { interval: 9, scans: 99 },
        };
        let (out, n) = encoded(longest);
        assert_eq!(n, MAX_COMMAND_LEN);
        assert_eq!(&out[..n], b"MD1080108099999\n");
    }

    #[test]
    fn decimal_fields_are_zero_padded() {
        let range = ScanRange { start: 7, end: 65, cluster: 3 };
        let (out, n) = encoded(Command::Single { encoding: Encoding::TwoChar, range });
        assert_eq!(&out[..n], b"GS0007006503\n");
    }
}
