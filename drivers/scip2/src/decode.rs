//! The streaming reply decoder: bytes in, completed scans, other replies and typed errors out.

use core::fmt;

use super::command::ScanCommand;
use super::echo::{self, EchoKind, MAX_ECHO_LEN, ScanEcho};
use super::encoding::{check_char, decode, decode_char, first_invalid};
use super::range::range_from_mm;
use super::{BEAMS, BLOCK_LEN, LINE_CAPACITY, UTM30LX_STEPS};

/// The `MD`/`MS` fields of a scan message's echo (ref. §5.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamInfo {
    /// Scans skipped between two delivered ones.
    pub interval: u8,
    /// Scans still to come after this one; 0 in the last one of a finite stream, and always 0
    /// in an unlimited one (requested with 0 scans).
    pub remaining: u8,
}

/// A completed, fully checked scan. Borrows the decoder's range buffer until the next byte is
/// pushed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scan<'a> {
    /// The command that produced it.
    pub command: ScanCommand,
    /// First step, from the echo.
    pub start_step: u16,
    /// Last step, from the echo.
    pub end_step: u16,
    /// Cluster count, from the echo (0 and 1: one value per step).
    pub cluster: u8,
    /// `MD`/`MS` only.
    pub stream: Option<StreamInfo>,
    /// The sensor's 24-bit millisecond timer at step 0 of this scan; it wraps every
    /// 2^24 ms (about 4 h 40 min) and `RS` resets it (ref. §5.6).
    pub timestamp_ms: u32,
    /// One range per step (or cluster) from `start_step`, in metres, counter-clockwise, i.e.
    /// in ROS `LaserScan` order, error codes mapped as in the module docs.
    pub ranges: &'a [f32],
}

impl<'a> Scan<'a> {
    /// The 1080 beams of the observation pipeline: steps 0..=1079, beam i = step i, at
    /// `(i - 540) * 0.25` degrees (see the module docs). `None` unless the scan starts at step
    /// 0, is ungrouped and reaches step 1079 (e.g. [`ScanRange::FULL`](super::ScanRange::FULL)
    /// or [`ScanRange::BEAMS`](super::ScanRange::BEAMS)); step 1080 is dropped.
    pub fn beams(&self) -> Option<&'a [f32; BEAMS]> {
        if self.start_step != 0 || self.cluster > 1 {
            return None;
        }
        self.ranges.get(..BEAMS)?.try_into().ok()
    }
}

/// A reply that carries no scan, reported with its status for the caller to judge: the
/// acknowledgement of `MD`/`MS` (status `00`) and the replies to `QT`, `BM`, `RS`, `VV`, ...
/// (their payload lines, such as the `PP` parameters, are skipped, not interpreted).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reply {
    echo: [u8; MAX_ECHO_LEN],
    echo_len: u8,
    status: [u8; 2],
    status_len: u8,
}

impl Reply {
    const EMPTY: Reply = Reply { echo: [0; MAX_ECHO_LEN], echo_len: 0, status: [0; 2], status_len: 0 };

    /// The echo line: the command as sent, without its LF (ref. §2.2).
    pub fn echo(&self) -> &[u8] {
        self.echo.get(..usize::from(self.echo_len)).unwrap_or(&[])
    }

    /// The status: two characters, or one for the `SCIP2.0` reply and SCIP 1.1's `E`
    /// (SPEC p.3; ref. §1).
    pub fn status(&self) -> &[u8] {
        self.status.get(..usize::from(self.status_len)).unwrap_or(&[])
    }

    /// Status `00` (or the one-character `0`). Note that `BM` answers `02` when the laser was
    /// already on, which is harmless (ref. §6).
    pub fn is_ok(&self) -> bool {
        matches!(self.status(), b"00" | b"0")
    }

    fn set_echo(&mut self, echo: &[u8]) {
        *self = Reply::EMPTY;
        for (slot, &byte) in self.echo.iter_mut().zip(echo) {
            *slot = byte;
        }
        self.echo_len = echo.len().min(MAX_ECHO_LEN) as u8;
    }

    fn set_status(&mut self, status: &[u8]) {
        for (slot, &byte) in self.status.iter_mut().zip(status) {
            *slot = byte;
        }
        self.status_len = status.len().min(2) as u8;
    }
}

/// What [`Decoder::push`] completed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event<'a> {
    /// A `GD`/`GS` reply or an `MD`/`MS` scan message, every check passed.
    Scan(Scan<'a>),
    /// Any other reply, complete.
    Reply(Reply),
}

/// Which line of a reply an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    /// The status line (second line).
    Status,
    /// The timestamp line of a scan.
    Timestamp,
    /// A data block of a scan, numbered from 0.
    Data {
        /// Block index.
        block: u16,
    },
    /// The empty line that ends a reply.
    End,
}

impl fmt::Display for Line {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Line::Status => f.write_str("status line"),
            Line::Timestamp => f.write_str("timestamp line"),
            Line::Data { block } => write!(f, "data block {block}"),
            Line::End => f.write_str("empty end line"),
        }
    }
}

/// Why a reply was rejected. After any error the decoder drops the rest of that reply and
/// resynchronises by itself (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// Between replies, a line that is not the echo of a known command: noise, or the middle
    /// of a reply the decoder did not see begin. The following lines are dropped silently
    /// until an echo or an empty line.
    UnexpectedLine,
    /// A distance command answered with a status other than `00` (`GD`/`GS`; for `MD`/`MS`
    /// the acknowledgement) or `99` (`MD`/`MS` scan message), e.g. `10` laser off (SPEC p.11,
    /// p.13, p.23; ref. §5.2, §5.3, §7).
    Status {
        /// The command.
        command: ScanCommand,
        /// The two status characters, compared as bytes since they may be letters (`0A`...).
        status: [u8; 2],
    },
    /// A check character does not match its line: the whole reply is discarded.
    Checksum {
        /// The line.
        line: Line,
        /// Computed from the line.
        expected: u8,
        /// Received.
        found: u8,
    },
    /// A byte outside `0x30..=0x6F` where an encoded number is expected (a framing error).
    InvalidCharacter {
        /// The line.
        line: Line,
        /// The byte.
        byte: u8,
    },
    /// A line of the wrong length for its place: a status line not 2 characters + sum, a
    /// timestamp not 4 + sum, a data block empty or over 64 characters, a block after the
    /// short last one, or a non-empty line where the reply should end.
    MalformedLine {
        /// Where.
        line: Line,
    },
    /// The reply ended before this line: an empty line, or the echo of the next reply, came
    /// in its place.
    Truncated {
        /// The missing line.
        missing: Line,
    },
    /// A successful scan reply whose echo has the start step after the end step.
    InvalidEcho,
    /// A scan that may have more values than the decoder's range buffer holds.
    Capacity {
        /// Values the echo allows.
        needed: usize,
        /// The decoder's capacity `N`.
        capacity: usize,
    },
    /// More values than the echo's steps and cluster count allow.
    TooManyValues {
        /// The most the echo allows.
        max: usize,
    },
    /// The data ended with fewer values than the echo's steps and cluster count require.
    TooFewValues {
        /// The fewest the echo allows.
        min: usize,
        /// Values received.
        found: usize,
    },
    /// The data ended inside a value.
    PartialValue {
        /// Characters of the incomplete value.
        chars: usize,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::UnexpectedLine => f.write_str("line outside a reply is not a known command echo"),
            DecodeError::Status { command, status: [a, b] } => {
                write!(f, "{command} answered with status {}{}", char::from(*a), char::from(*b))
            }
            DecodeError::Checksum { line, expected, found } => {
                write!(
                    f,
                    "{line}: check character {:?}, expected {:?}",
                    char::from(*found),
                    char::from(*expected)
                )
            }
            DecodeError::InvalidCharacter { line, byte } => {
                write!(f, "{line}: byte {byte:#04x} is not an encoded character")
            }
            DecodeError::MalformedLine { line } => write!(f, "{line}: wrong length"),
            DecodeError::Truncated { missing } => write!(f, "reply ended before its {missing}"),
            DecodeError::InvalidEcho => f.write_str("echo has the start step after the end step"),
            DecodeError::Capacity { needed, capacity } => {
                write!(f, "scan may have {needed} values, decoder holds {capacity}")
            }
            DecodeError::TooManyValues { max } => write!(f, "scan has more than {max} values"),
            DecodeError::TooFewValues { min, found } => {
                write!(f, "scan has {found} values, at least {min} expected")
            }
            DecodeError::PartialValue { chars } => write!(f, "data ends {chars} characters into a value"),
        }
    }
}

impl core::error::Error for DecodeError {}

/// Where in a reply the decoder is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Between replies: the next line must be an echo.
    Idle,
    /// Inside a rejected reply: lines are dropped until an empty line or an echo.
    Discard,
    /// After a scan echo.
    ScanStatus,
    /// After an `MD`/`MS` acknowledgement's status: only the empty line may follow.
    ScanAck,
    /// After a scan's status.
    Timestamp,
    /// Data blocks; `closed` after a block shorter than 64, which must be the last.
    Data { closed: bool },
    /// After another command's echo.
    ReplyStatus,
    /// Another command's payload, skipped until the empty line.
    ReplyPayload,
}

/// A completed line's result, without borrows (the [`Event`] is built from it afterwards).
enum Outcome {
    Scan,
    Reply(Reply),
    Error(DecodeError),
}

/// The streaming decoder of SCIP 2.0 replies, for scans of up to `N` values.
///
/// Static memory: a [`LINE_CAPACITY`]-byte line buffer and `N` f32 ranges (the default
/// `N` = [`UTM30LX_STEPS`] = 1081 takes about 4.4 KB in all); `new` is `const`, so a decoder can
/// live in a `static` ([`Decoder::new`] builds the default, [`Decoder::with_capacity`] any
/// `N`). Each byte costs O(1) except the LF that ends a line, which costs O(line length). No
/// input can make it panic or allocate.
#[derive(Clone, Debug)]
pub struct Decoder<const N: usize = UTM30LX_STEPS> {
    line: [u8; LINE_CAPACITY],
    line_len: usize,
    /// The current line overflowed `line`, which holds its last LINE_CAPACITY bytes.
    line_cut: bool,
    state: State,
    /// Echo of the scan reply in progress.
    echo: ScanEcho,
    /// Echo and status of the reply in progress.
    reply: Reply,
    timestamp_ms: u32,
    min_values: usize,
    max_values: usize,
    count: usize,
    /// Characters of the value being assembled across blocks (6 bits each).
    carry: u32,
    carry_len: usize,
    block: u16,
    ranges: [f32; N],
}

impl<const N: usize> Default for Decoder<N> {
    fn default() -> Self {
        Self::with_capacity()
    }
}

impl Decoder {
    /// A decoder for full UTM-30LX scans (1081 values), waiting for the first echo.
    pub const fn new() -> Self {
        Self::with_capacity()
    }
}

impl<const N: usize> Decoder<N> {
    /// Values one scan may have at most.
    pub const CAPACITY: usize = N;

    /// A decoder for scans of up to `N` values, waiting for the first echo:
    /// `Decoder::<100>::with_capacity()`.
    pub const fn with_capacity() -> Self {
        Decoder {
            line: [0; LINE_CAPACITY],
            line_len: 0,
            line_cut: false,
            state: State::Idle,
            echo: ScanEcho::EMPTY,
            reply: Reply::EMPTY,
            timestamp_ms: 0,
            min_values: 0,
            max_values: 0,
            count: 0,
            carry: 0,
            carry_len: 0,
            block: 0,
            ranges: [0.0; N],
        }
    }

    /// Forgets any partial line or reply (e.g. after the driver drained the port).
    pub fn reset(&mut self) {
        self.line_len = 0;
        self.line_cut = false;
        self.state = State::Idle;
    }

    /// Between replies with no partial line: everything pushed so far has been accounted for.
    pub fn is_idle(&self) -> bool {
        self.state == State::Idle && self.line_len == 0
    }

    /// Feeds bytes until one completes a scan, a reply or an error, and returns how many bytes
    /// were consumed with that result; call again with the rest. `(bytes.len(), None)` when
    /// all were consumed without completing anything.
    pub fn push(&mut self, bytes: &[u8]) -> (usize, Option<Result<Event<'_>, DecodeError>>) {
        let mut used = 0;
        let mut outcome = None;
        for &byte in bytes {
            used += 1;
            outcome = self.step(byte);
            if outcome.is_some() {
                break;
            }
        }
        (used, outcome.map(|o| self.event(o)))
    }

    /// Feeds one byte.
    pub fn push_byte(&mut self, byte: u8) -> Option<Result<Event<'_>, DecodeError>> {
        let outcome = self.step(byte)?;
        Some(self.event(outcome))
    }

    fn event(&self, outcome: Outcome) -> Result<Event<'_>, DecodeError> {
        match outcome {
            Outcome::Scan => Ok(Event::Scan(Scan {
                command: self.echo.command,
                start_step: self.echo.start,
                end_step: self.echo.end,
                cluster: self.echo.cluster,
                stream: self.echo.stream.map(|(interval, remaining)| StreamInfo { interval, remaining }),
                timestamp_ms: self.timestamp_ms,
                ranges: self.ranges.get(..self.count).unwrap_or(&[]),
            })),
            Outcome::Reply(reply) => Ok(Event::Reply(reply)),
            Outcome::Error(error) => Err(error),
        }
    }

    fn step(&mut self, byte: u8) -> Option<Outcome> {
        if byte != b'\n' {
            if let Some(slot) = self.line.get_mut(self.line_len) {
                *slot = byte;
                self.line_len += 1;
            } else {
                // Keep the tail: an echo may follow garbage that lost its LF.
                self.line.rotate_left(1);
                if let Some(last) = self.line.last_mut() {
                    *last = byte;
                }
                self.line_cut = true;
            }
            return None;
        }
        let buf = self.line;
        let cut = self.line_cut;
        let line = buf.get(..self.line_len).unwrap_or(&[]);
        self.line_len = 0;
        self.line_cut = false;
        if line.is_empty() {
            return self.on_end();
        }
        // An echo starts a new reply wherever it comes: the reply in progress was cut short.
        // No echo is a valid status, timestamp or data line of its own (their check characters
        // do not match), except for a tag or garbage coinciding with one.
        let expected = match self.state {
            State::Idle | State::Discard => None,
            State::ScanStatus | State::ReplyStatus => Some(Line::Status),
            State::Timestamp => Some(Line::Timestamp),
            State::Data { closed: false } => Some(Line::Data { block: self.block }),
            State::ScanAck | State::Data { closed: true } | State::ReplyPayload => Some(Line::End),
        };
        if let Some(missing) = expected
            && echo::recognise(line, cut).is_some()
        {
            return self.fail(DecodeError::Truncated { missing }, line, cut);
        }
        match self.state {
            State::Idle => {
                if self.begin(line, cut) {
                    None
                } else {
                    self.state = State::Discard;
                    Some(Outcome::Error(DecodeError::UnexpectedLine))
                }
            }
            State::Discard => {
                self.begin(line, cut);
                None
            }
            State::ScanStatus => self.scan_status(line, cut),
            State::ScanAck | State::Data { closed: true } => {
                self.fail(DecodeError::MalformedLine { line: Line::End }, line, cut)
            }
            State::Timestamp => self.timestamp(line, cut),
            State::Data { closed: false } => self.data(line, cut),
            State::ReplyStatus => self.reply_status(line, cut),
            State::ReplyPayload => None,
        }
    }

    /// Starts a reply if `line` is an echo.
    fn begin(&mut self, line: &[u8], cut: bool) -> bool {
        let Some((offset, kind)) = echo::recognise(line, cut) else {
            return false;
        };
        self.reply.set_echo(line.get(offset..).unwrap_or(&[]));
        self.state = match kind {
            EchoKind::Scan(echo) => {
                self.echo = echo;
                State::ScanStatus
            }
            EchoKind::Other => State::ReplyStatus,
        };
        true
    }

    /// Rejects the reply in progress; the offending line may itself begin the next reply.
    fn fail(&mut self, error: DecodeError, line: &[u8], cut: bool) -> Option<Outcome> {
        self.state = State::Discard;
        self.begin(line, cut);
        Some(Outcome::Error(error))
    }

    /// The empty line: every reply ends here, well-formed or not, and the decoder is idle.
    fn on_end(&mut self) -> Option<Outcome> {
        let state = core::mem::replace(&mut self.state, State::Idle);
        let outcome = match state {
            State::Idle | State::Discard => return None,
            State::ScanStatus | State::ReplyStatus => {
                Outcome::Error(DecodeError::Truncated { missing: Line::Status })
            }
            State::Timestamp => Outcome::Error(DecodeError::Truncated { missing: Line::Timestamp }),
            State::ScanAck | State::ReplyPayload => Outcome::Reply(self.reply),
            State::Data { .. } => match self.check_complete() {
                Ok(()) => Outcome::Scan,
                Err(error) => Outcome::Error(error),
            },
        };
        Some(outcome)
    }

    fn scan_status(&mut self, line: &[u8], cut: bool) -> Option<Outcome> {
        let status = match checked(line, cut, 2, Line::Status) {
            Ok(&[a, b]) => [a, b],
            Ok(_) => return self.fail(DecodeError::MalformedLine { line: Line::Status }, line, cut),
            Err(error) => return self.fail(error, line, cut),
        };
        let command = self.echo.command;
        match (&status, command.is_continuous()) {
            (b"00", false) | (b"99", true) => match self.prepare() {
                Ok(()) => {
                    self.state = State::Timestamp;
                    None
                }
                Err(error) => self.fail(error, line, cut),
            },
            (b"00", true) => {
                self.reply.set_status(&status);
                self.state = State::ScanAck;
                None
            }
            _ => self.fail(DecodeError::Status { command, status }, line, cut),
        }
    }

    /// Value counts from the echo: n steps in groups of c give floor(n/c) or ceil(n/c) values.
    /// The spec pages available do not say which when c does not divide n (ref. §5.1), so both
    /// are accepted; when c divides n the count is exact.
    fn prepare(&mut self) -> Result<(), DecodeError> {
        let ScanEcho { start, end, cluster, .. } = self.echo;
        let steps = usize::from(end).checked_sub(usize::from(start)).ok_or(DecodeError::InvalidEcho)? + 1;
        let cluster = usize::from(cluster.max(1));
        self.min_values = steps / cluster;
        self.max_values = steps.div_ceil(cluster);
        if self.max_values > N {
            return Err(DecodeError::Capacity { needed: self.max_values, capacity: N });
        }
        self.count = 0;
        self.carry = 0;
        self.carry_len = 0;
        self.block = 0;
        Ok(())
    }

    fn timestamp(&mut self, line: &[u8], cut: bool) -> Option<Outcome> {
        let chars = match checked(line, cut, 4, Line::Timestamp) {
            Ok(chars) => chars,
            Err(error) => return self.fail(error, line, cut),
        };
        match decode(chars) {
            Some(ms) => {
                self.timestamp_ms = ms;
                self.state = State::Data { closed: false };
                None
            }
            None => {
                let byte = first_invalid(chars).unwrap_or(0);
                self.fail(DecodeError::InvalidCharacter { line: Line::Timestamp, byte }, line, cut)
            }
        }
    }

    /// One data block: check character, then characters, then values, which may have begun in
    /// the previous block (ref. §5.4).
    fn data(&mut self, line: &[u8], cut: bool) -> Option<Outcome> {
        let here = Line::Data { block: self.block };
        if cut || line.len() < 2 || line.len() > BLOCK_LEN + 1 {
            return self.fail(DecodeError::MalformedLine { line: here }, line, cut);
        }
        let chars = match checked(line, cut, line.len() - 1, here) {
            Ok(chars) => chars,
            Err(error) => return self.fail(error, line, cut),
        };
        let width = self.echo.command.encoding().chars();
        for &c in chars {
            let Some(bits) = decode_char(c) else {
                return self.fail(DecodeError::InvalidCharacter { line: here, byte: c }, line, cut);
            };
            self.carry = (self.carry << 6) | u32::from(bits);
            self.carry_len += 1;
            if self.carry_len == width {
                let mm = self.carry;
                self.carry = 0;
                self.carry_len = 0;
                let slot = if self.count < self.max_values { self.ranges.get_mut(self.count) } else { None };
                let Some(slot) = slot else {
                    return self.fail(DecodeError::TooManyValues { max: self.max_values }, line, cut);
                };
                *slot = range_from_mm(mm);
                self.count += 1;
            }
        }
        self.block = self.block.saturating_add(1);
        if chars.len() < BLOCK_LEN {
            // Only the last block is short (SPEC p.11, p.13): the data must be complete now.
            self.state = State::Data { closed: true };
            if let Err(error) = self.check_complete() {
                return self.fail(error, line, cut);
            }
        }
        None
    }

    fn check_complete(&self) -> Result<(), DecodeError> {
        if self.carry_len != 0 {
            return Err(DecodeError::PartialValue { chars: self.carry_len });
        }
        if self.count < self.min_values {
            return Err(DecodeError::TooFewValues { min: self.min_values, found: self.count });
        }
        Ok(())
    }

    fn reply_status(&mut self, line: &[u8], cut: bool) -> Option<Outcome> {
        let status = match line {
            // The one-character status of `SCIP2.0` (no check character; SPEC p.3).
            [_] if !cut => line,
            _ => match checked(line, cut, 2, Line::Status) {
                Ok(status) => status,
                Err(error) => return self.fail(error, line, cut),
            },
        };
        self.reply.set_status(status);
        self.state = State::ReplyPayload;
        None
    }
}

/// `line` is `len` characters and their check character: returns the characters.
fn checked(line: &[u8], cut: bool, len: usize, which: Line) -> Result<&[u8], DecodeError> {
    if cut || line.len() != len + 1 {
        return Err(DecodeError::MalformedLine { line: which });
    }
    let (&found, chars) = line.split_last().ok_or(DecodeError::MalformedLine { line: which })?;
    let expected = check_char(chars);
    if found != expected {
        return Err(DecodeError::Checksum { line: which, expected, found });
    }
    Ok(chars)
}
