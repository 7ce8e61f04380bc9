//! CAN frames as SLCAN text on a serial line: the Lawicel CANUSB ASCII protocol that Linux's
//! `slcand` (can-utils) and python-can's `slcan` interface speak.
//!
//! A frame is one line ended by a carriage return (13), hexadecimal digits upper case on
//! output, either case on input:
//!
//! | line | frame |
//! | --- | --- |
//! | `t` iii l dd... CR | standard data frame: 3-digit identifier (000-7FF), length digit 0-8, two digits per byte |
//! | `T` iiiiiiii l dd... CR | extended data frame: 8-digit identifier (up to 1FFFFFFF) |
//! | `r` iii l CR, `R` iiiiiiii l CR | remote frames |
//!
//! Any other line that starts with a letter is a command to the adapter (`O` open, `C` close,
//! `S`n bit rate, `V` version, ...). Adapters answer a command with a bare CR (done) or BEL (7,
//! refused) and a transmitted frame with `z` CR (`Z` CR for extended ones). This module gives
//! them to the caller as [`Line::Command`] and [`Line::Reply`], and decodes the frames.

use super::BasicFrame;
use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// Longest line, without its CR: `T`, 8 identifier digits, the length digit, 16 data digits.
pub const MAX_LINE: usize = 26;
/// Line terminator.
pub const CR: u8 = b'\r';
/// The adapter's "refused".
pub const BEL: u8 = 7;

/// Why a line is not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SlcanError {
    /// More than [`MAX_LINE`] characters before the CR (the line is dropped whole).
    TooLong,
    /// A character that is not a hexadecimal digit where one must be.
    NotHex {
        /// Position in the line.
        at: usize,
    },
    /// The length digit is above 8, or the data digits do not match it.
    Length,
    /// An identifier above the frame type's range.
    Identifier,
    /// The output buffer is too small for the line.
    BufferTooSmall,
    /// The frame type refused the frame.
    FrameConstruction,
}

impl core::fmt::Display for SlcanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SlcanError::TooLong => write!(f, "SLCAN line longer than {MAX_LINE} characters"),
            SlcanError::NotHex { at } => write!(f, "SLCAN line: character {at} is not a hexadecimal digit"),
            SlcanError::Length => write!(f, "SLCAN line: the length digit and the data disagree"),
            SlcanError::Identifier => write!(f, "SLCAN line: identifier out of range"),
            SlcanError::BufferTooSmall => write!(f, "buffer too small for an SLCAN line"),
            SlcanError::FrameConstruction => write!(f, "the CAN frame type refused the frame"),
        }
    }
}

impl core::error::Error for SlcanError {}

/// One line received.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    /// A frame.
    Frame(BasicFrame),
    /// A command to the adapter: its letter (the rest of the line is not interpreted).
    Command(u8),
    /// An adapter's answer: an empty line (done), BEL (refused), `z`/`Z` (frame sent).
    Reply(u8),
}

/// The upper-case hexadecimal digit of the low four bits of `n`.
fn hex_digit(n: u32) -> u8 {
    char::from_digit(n & 0xF, 16).map_or(b'0', |c| c.to_ascii_uppercase() as u8)
}

fn hex_value(c: u8) -> Option<u32> {
    (c as char).to_digit(16)
}

/// Writes `frame` as one SLCAN line, CR included, into `out`; returns its length.
pub fn encode<F: Frame>(frame: &F, out: &mut [u8]) -> Result<usize, SlcanError> {
    let (letter, raw, digits) = match (frame.id(), frame.is_remote_frame()) {
        (Id::Standard(id), false) => (b't', u32::from(id.as_raw()), 3),
        (Id::Standard(id), true) => (b'r', u32::from(id.as_raw()), 3),
        (Id::Extended(id), false) => (b'T', id.as_raw(), 8),
        (Id::Extended(id), true) => (b'R', id.as_raw(), 8),
    };
    let dlc = frame.dlc().min(8);
    let data = if frame.is_remote_frame() { &[][..] } else { frame.data() };
    let len = 1 + digits + 1 + 2 * data.len() + 1;
    let line = out.get_mut(..len).ok_or(SlcanError::BufferTooSmall)?;
    let mut at = 0;
    let mut put = |c: u8| {
        if let Some(slot) = line.get_mut(at) {
            *slot = c;
        }
        at += 1;
    };
    put(letter);
    for k in (0..digits).rev() {
        put(hex_digit(raw >> (4 * k)));
    }
    put(b'0' + dlc as u8);
    for b in data {
        put(hex_digit(u32::from(b >> 4)));
        put(hex_digit(u32::from(*b)));
    }
    put(CR);
    Ok(len)
}

/// Parses one line (without its CR).
pub fn parse(line: &[u8]) -> Result<Line, SlcanError> {
    let Some((&letter, rest)) = line.split_first() else { return Ok(Line::Reply(CR)) };
    let (digits, extended, remote) = match letter {
        b't' => (3, false, false),
        b'T' => (8, true, false),
        b'r' => (3, false, true),
        b'R' => (8, true, true),
        b'z' | b'Z' | BEL => return Ok(Line::Reply(letter)),
        other => return Ok(Line::Command(other)),
    };
    let digit = |at: usize| -> Result<u32, SlcanError> {
        line.get(at).copied().and_then(hex_value).ok_or(SlcanError::NotHex { at })
    };
    let mut raw = 0u32;
    for at in 1..=digits {
        raw = (raw << 4) | digit(at)?;
    }
    let dlc = usize::try_from(digit(1 + digits)?).unwrap_or(usize::MAX);
    if dlc > 8 {
        return Err(SlcanError::Length);
    }
    let id: Id = if extended {
        ExtendedId::new(raw).ok_or(SlcanError::Identifier)?.into()
    } else {
        StandardId::new(raw as u16).filter(|_| raw <= 0x7FF).ok_or(SlcanError::Identifier)?.into()
    };
    let data_digits = rest.len().saturating_sub(digits + 1);
    let frame = if remote {
        if data_digits != 0 {
            return Err(SlcanError::Length);
        }
        BasicFrame::new_remote(id, dlc)
    } else {
        if data_digits != 2 * dlc {
            return Err(SlcanError::Length);
        }
        let mut data = [0u8; 8];
        for (k, b) in data.iter_mut().take(dlc).enumerate() {
            let at = 2 + digits + 2 * k;
            *b = ((digit(at)? << 4) | digit(at + 1)?) as u8;
        }
        BasicFrame::new(id, data.get(..dlc).unwrap_or(&[]))
    };
    frame.map(Line::Frame).ok_or(SlcanError::FrameConstruction)
}

/// Splits a byte stream into lines and parses them. A line longer than [`MAX_LINE`] is
/// dropped up to its CR and reported once as [`SlcanError::TooLong`]; line feeds are ignored,
/// so CR LF endings work too.
#[derive(Clone, Debug, Default)]
pub struct LineDecoder {
    buffer: [u8; MAX_LINE],
    len: usize,
    overflowed: bool,
}

impl LineDecoder {
    /// A decoder at the start of a line.
    pub const fn new() -> Self {
        LineDecoder { buffer: [0; MAX_LINE], len: 0, overflowed: false }
    }

    /// Takes one byte; at the end of a line, gives what the line was.
    pub fn push(&mut self, byte: u8) -> Option<Result<Line, SlcanError>> {
        match byte {
            b'\n' => None,
            CR | BEL => {
                let result = if self.overflowed {
                    Err(SlcanError::TooLong)
                } else if byte == BEL && self.len == 0 {
                    Ok(Line::Reply(BEL))
                } else {
                    parse(self.buffer.get(..self.len).unwrap_or(&[]))
                };
                self.len = 0;
                self.overflowed = false;
                Some(result)
            }
            _ => {
                match self.buffer.get_mut(self.len) {
                    Some(slot) if !self.overflowed => {
                        *slot = byte;
                        self.len += 1;
                    }
                    _ => self.overflowed = true,
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn std_frame(id: u16, data: &[u8]) -> BasicFrame {
        BasicFrame::new(StandardId::new(id).unwrap(), data).unwrap()
    }

    fn lines(bytes: &[u8]) -> ([Option<Result<Line, SlcanError>>; 4], usize) {
        let mut decoder = LineDecoder::new();
        let mut out = [None; 4];
        let mut n = 0;
        for &b in bytes {
            if let Some(line) = decoder.push(b) {
                out[n] = Some(line);
                n += 1;
            }
        }
        (out, n)
    }

    #[test]
    fn frames_are_written_as_the_lawicel_protocol_spells_them() {
        let mut out = [0u8; 32];
        // The goal frame of x = 1500 mm, y = -2 mm (controller::can's table).
        let goal = std_frame(0x121, &[0xDC, 0x05, 0, 0, 0xFE, 0xFF, 0xFF, 0xFF]);
        let n = encode(&goal, &mut out).unwrap();
        assert_eq!(&out[..n], b"t1218DC050000FEFFFFFF\r");
        let n = encode(&std_frame(0x7FF, &[]), &mut out).unwrap();
        assert_eq!(&out[..n], b"t7FF0\r");
        let ext = BasicFrame::new(ExtendedId::new(0x1234_5678).unwrap(), &[0xAB]).unwrap();
        let n = encode(&ext, &mut out).unwrap();
        assert_eq!(&out[..n], b"T123456781AB\r");
        let remote = BasicFrame::new_remote(StandardId::new(0x123).unwrap(), 8).unwrap();
        let n = encode(&remote, &mut out).unwrap();
        assert_eq!(&out[..n], b"r1238\r");
        assert_eq!(encode(&goal, &mut out[..21]), Err(SlcanError::BufferTooSmall));
    }

    #[test]
    fn lines_parse_back_in_either_case_and_with_crlf() {
        let (got, n) = lines(b"t1218dc050000feffffff\r\nT123456781AB\rO\r\r");
        assert_eq!(n, 4);
        assert_eq!(
            got[0],
            Some(Ok(Line::Frame(std_frame(0x121, &[0xDC, 0x05, 0, 0, 0xFE, 0xFF, 0xFF, 0xFF]))))
        );
        let ext = BasicFrame::new(ExtendedId::new(0x1234_5678).unwrap(), &[0xAB]).unwrap();
        assert_eq!(got[1], Some(Ok(Line::Frame(ext))));
        assert_eq!(got[2], Some(Ok(Line::Command(b'O'))));
        assert_eq!(got[3], Some(Ok(Line::Reply(CR))));
    }

    #[test]
    fn malformed_lines_are_typed_errors_and_the_next_line_still_parses() {
        assert_eq!(parse(b"t12G0"), Err(SlcanError::NotHex { at: 3 }));
        assert_eq!(parse(b"t1239"), Err(SlcanError::Length));
        assert_eq!(parse(b"t123200"), Err(SlcanError::Length), "two data bytes announced, one sent");
        assert_eq!(parse(b"t12320011"), Ok(Line::Frame(std_frame(0x123, &[0, 0x11]))));
        assert_eq!(parse(b"t8000"), Err(SlcanError::Identifier));
        assert_eq!(parse(b"T2000000000"), Err(SlcanError::Identifier));
        assert_eq!(parse(b"t12"), Err(SlcanError::NotHex { at: 3 }));
        assert_eq!(parse(b"r1232AA"), Err(SlcanError::Length));
        let mut long = [b'1'; 40];
        long[0] = b't';
        long[39] = CR;
        let mut bytes = long.to_vec();
        bytes.extend_from_slice(b"t1000\r");
        let mut decoder = LineDecoder::new();
        let results: std::vec::Vec<_> = bytes.iter().filter_map(|&b| decoder.push(b)).collect();
        assert_eq!(results, [Err(SlcanError::TooLong), Ok(Line::Frame(std_frame(0x100, &[])))]);
    }
}
