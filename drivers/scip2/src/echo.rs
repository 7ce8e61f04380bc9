//! Recognising the echo line that starts every reply (ref. §2.2; SPEC p.9).
//!
//! The echo has no check character, so it is recognised by shape alone: a known command code,
//! its exact number of decimal parameter digits, then nothing or a `;tag` of at most 16
//! characters from the spec's set (letters, digits, space, `.` `_` `+` `@`; SPEC p.9).
//!
//! Garbage that lost its LF (a reply cut short, noise before the first reply) ends up in front
//! of the echo on the same line. Such a line is still taken as an echo when it *ends* with a
//! well-formed `GD`/`GS`/`MD`/`MS` echo: at least 10 digits in a fixed pattern, which a data
//! line matches by chance with negligible probability. The short echoes (`QT`, `BM`, ...) must
//! fill the whole line, or the last two characters of any data line could fake one.

use super::command::ScanCommand;

/// Longest echo kept: `MD0000108001000` (15) + `;` + a 16-character tag.
pub(crate) const MAX_ECHO_LEN: usize = 32;

/// Longest `;tag` (SPEC p.9).
const MAX_TAG_LEN: usize = 16;

/// What a recognised echo is the echo of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EchoKind {
    /// A distance command, with its parameters.
    Scan(ScanEcho),
    /// Any other known command: its reply is reported, not interpreted.
    Other,
}

/// The parameters echoed by a distance command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ScanEcho {
    pub command: ScanCommand,
    pub start: u16,
    pub end: u16,
    pub cluster: u8,
    /// `MD`/`MS` only: (scan interval, scans: requested in the acknowledgement, remaining in
    /// scan messages).
    pub stream: Option<(u8, u8)>,
}

impl ScanEcho {
    pub(crate) const EMPTY: ScanEcho =
        ScanEcho { command: ScanCommand::Gd, start: 0, end: 0, cluster: 0, stream: None };
}

/// A command code and how many decimal digits follow it.
struct Known {
    code: &'static [u8],
    digits: usize,
    scan: Option<ScanCommand>,
}

const fn other(code: &'static [u8], digits: usize) -> Known {
    Known { code, digits, scan: None }
}

const fn scan(command: ScanCommand) -> Known {
    Known {
        code: match command {
            ScanCommand::Gd => b"GD",
            ScanCommand::Gs => b"GS",
            ScanCommand::Md => b"MD",
            ScanCommand::Ms => b"MS",
        },
        digits: command.parameter_digits(),
        scan: Some(command),
    }
}

/// The commands whose replies the decoder frames (ref. §5.1, §6). `GE`/`ME` (intensities) are
/// framed but not decoded.
const KNOWN: [Known; 18] = [
    scan(ScanCommand::Gd),
    scan(ScanCommand::Gs),
    scan(ScanCommand::Md),
    scan(ScanCommand::Ms),
    other(b"GE", 10),
    other(b"ME", 13),
    other(b"QT", 0),
    other(b"RS", 0),
    other(b"RT", 0),
    other(b"BM", 0),
    other(b"VV", 0),
    other(b"PP", 0),
    other(b"II", 0),
    other(b"TM", 1),
    other(b"HS", 1),
    other(b"CR", 2),
    other(b"SS", 6),
    other(b"SCIP2.0", 0),
];

/// The shortest and the longest scan echo, bytes: a code, its digits, and at most `;` and a
/// tag of MAX_TAG_LEN characters.
const SCAN_ECHO_LEN: (usize, usize) = {
    let (mut shortest, mut longest) = (usize::MAX, 0);
    let mut rest: &[Known] = &KNOWN;
    while let [known, tail @ ..] = rest {
        if known.scan.is_some() {
            let len = known.code.len() + known.digits;
            if len < shortest {
                shortest = len;
            }
            if len + 1 + MAX_TAG_LEN > longest {
                longest = len + 1 + MAX_TAG_LEN;
            }
        }
        rest = tail;
    }
    (shortest, longest)
};

/// If `line` is an echo, the offset where it begins and what it echoes.
///
/// `cut` means the line overflowed the line buffer and only its tail is in `line`: the front is
/// lost, so only a scan echo at the very end can be trusted.
///
/// The rightmost scan echo wins: in `QT;GD0540054201` (garbage `QT;` before a `GD` echo) the
/// whole line would also parse as a `QT` echo with a tag, but tags are never sent.
pub(crate) fn recognise(line: &[u8], cut: bool) -> Option<(usize, EchoKind)> {
    // Only the last MAX_ECHO_LEN bytes can hold the start of an echo.
    let first = if cut { 0 } else { 1 };
    let first = first.max(line.len().saturating_sub(MAX_ECHO_LEN));
    // A scan echo is `GD`, `GS`, `MD` or `MS`, its digits and a tag of at most `;` and
    // MAX_TAG_LEN characters: only an offset that leaves a suffix of such a length and starts
    // with G or M can hold one. Checking that first keeps a 65-byte data line, which holds no
    // echo, from being parsed at every offset (it made decoding a 1080-beam scan cost
    // 0.87 M instructions on the Cortex-M4).
    let last = line.len().saturating_sub(SCAN_ECHO_LEN.0);
    let first = first.max(line.len().saturating_sub(SCAN_ECHO_LEN.1));
    let suffix = (first..=last)
        .rev()
        .filter(|&offset| matches!(line.get(offset), Some(b'G' | b'M')))
        .find_map(|offset| Some((offset, parse(line.get(offset..)?, true)?)));
    if suffix.is_some() || cut {
        return suffix;
    }
    Some((0, parse(line, false)?))
}

fn parse(echo: &[u8], scan_only: bool) -> Option<EchoKind> {
    if echo.len() > MAX_ECHO_LEN {
        return None;
    }
    KNOWN.iter().filter(|known| !scan_only || known.scan.is_some()).find_map(|known| {
        let (digits, tail) = echo.strip_prefix(known.code)?.split_at_checked(known.digits)?;
        if !digits.iter().all(u8::is_ascii_digit) || !is_tag(tail) {
            return None;
        }
        Some(match known.scan {
            Some(command) => EchoKind::Scan(scan_echo(command, digits)?),
            None => EchoKind::Other,
        })
    })
}

/// Nothing, or `;` and at most 16 characters of the spec's set.
fn is_tag(tail: &[u8]) -> bool {
    match tail.split_first() {
        None => true,
        Some((b';', tag)) => {
            tag.len() <= MAX_TAG_LEN
                && tag
                    .iter()
                    .all(|&c| c.is_ascii_alphanumeric() || matches!(c, b' ' | b'.' | b'_' | b'+' | b'@'))
        }
        Some(_) => false,
    }
}

/// Decimal digits (already checked to be digits) as a number; at most 4 digits are passed.
fn decimal(digits: &[u8]) -> Option<u16> {
    digits.iter().try_fold(0u16, |v, &d| v.checked_mul(10)?.checked_add(u16::from(d.wrapping_sub(b'0'))))
}

fn scan_echo(command: ScanCommand, digits: &[u8]) -> Option<ScanEcho> {
    let field = |from: usize, to: usize| digits.get(from..to).and_then(decimal);
    let byte = |from: usize, to: usize| field(from, to).and_then(|v| u8::try_from(v).ok());
    let stream = if command.is_continuous() { Some((byte(10, 11)?, byte(11, 13)?)) } else { None };
    Some(ScanEcho { command, start: field(0, 4)?, end: field(4, 8)?, cluster: byte(8, 10)?, stream })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_echoes_are_12_to_32_bytes_long() {
        // `GD` + 10 digits (start, end, cluster: ref. §5.1) is the shortest; `MD` + 13 digits
        // (and interval, scans) with `;` and a 16-character tag the longest.
        assert_eq!(SCAN_ECHO_LEN, (2 + 10, 2 + 13 + 1 + 16));
    }

    fn scan_of(line: &[u8]) -> Option<(usize, ScanEcho)> {
        match recognise(line, false)? {
            (offset, EchoKind::Scan(echo)) => Some((offset, echo)),
            (_, EchoKind::Other) => None,
        }
    }

    #[test]
    fn scan_echoes_and_their_parameters() {
        assert_eq!(
            scan_of(b"GD0044072503"),
            Some((0, ScanEcho { command: ScanCommand::Gd, start: 44, end: 725, cluster: 3, stream: None }))
        );
        assert_eq!(
            scan_of(b"MS0000108001203;robot_1"),
            Some((
                0,
                ScanEcho { command: ScanCommand::Ms, start: 0, end: 1080, cluster: 1, stream: Some((2, 3)) }
            ))
        );
        // Garbage in front of a scan echo is skipped, even garbage that parses as an echo.
        assert_eq!(scan_of(b"\x00zzGDGD0000108001").map(|(o, _)| o), Some(5));
        assert_eq!(scan_of(b"QT;GD0540054201").map(|(o, _)| o), Some(3));
        assert_eq!(scan_of(b"GD0000000001;GD0540054201").map(|(o, e)| (o, e.start)), Some((13, 540)));
    }

    #[test]
    fn other_echoes_must_fill_the_line() {
        for line in [&b"QT"[..], b"BM", b"RS", b"PP", b"VV", b"II", b"TM2", b"SCIP2.0", b"CR00", b"QT;ab"] {
            assert_eq!(recognise(line, false), Some((0, EchoKind::Other)), "{line:?}");
        }
        for line in [&b"xQT"[..], b"QTx", b"TM", b"GD000010800", b"GD00001080011", b"GD00a0108001", b"QT;a*"]
        {
            assert_eq!(recognise(line, false), None, "{line:?}");
        }
        // A cut line (its front lost) can only end in a scan echo.
        assert_eq!(recognise(b"QT", true), None);
        assert_eq!(recognise(b"GD0000108001", true).map(|(o, _)| o), Some(0));
        assert_eq!(recognise(b"GD0000108001;12345678901234567", false), None); // 17-character tag
    }
}
