//! The SCIP 2.0 character encodings and the check character.
//!
//! Numbers travel as printable characters of 6 bits each: a 6-bit group g is sent as the byte
//! `g + 0x30`, most significant group first (SPEC p.6-8; ref. §3). Every line after the echo ends
//! in a check character `(sum of the covered bytes & 0x3F) + 0x30` (ref. §2.3, the rule of
//! `urg_library` `scip_checksum`).

/// The byte that encodes 0: `'0'` (SPEC p.6).
pub const CHAR_OFFSET: u8 = 0x30;

/// The byte that encodes 63: `'o'`. Bytes outside `0x30..=0x6F` are never part of an encoded
/// number (ref. §3).
pub const CHAR_MAX: u8 = 0x6F;

/// How many characters one distance takes (ref. §3, §5.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// 12 bits, at most 4095 mm: `GS`/`MS`.
    TwoChar,
    /// 18 bits, at most 262143: `GD`/`MD`.
    ThreeChar,
}

impl Encoding {
    /// Characters per value: 2 or 3.
    pub const fn chars(self) -> usize {
        match self {
            Encoding::TwoChar => 2,
            Encoding::ThreeChar => 3,
        }
    }
}

/// The check character of `bytes`: `(sum & 0x3F) + 0x30`, always in `0x30..=0x6F` (ref. §2.3).
///
/// The sum is taken modulo 256 (as `urg_library`'s `unsigned char`); only its low 6 bits
/// matter, so this equals the sum over any wider integer.
pub fn check_char(bytes: &[u8]) -> u8 {
    let sum = bytes.iter().fold(0u8, |sum, &b| sum.wrapping_add(b));
    (sum & 0x3F) + CHAR_OFFSET
}

/// The 6-bit value of one encoded character, or `None` for a byte outside `0x30..=0x6F`.
pub fn decode_char(c: u8) -> Option<u8> {
    if (CHAR_OFFSET..=CHAR_MAX).contains(&c) { Some(c - CHAR_OFFSET) } else { None }
}

/// Decodes 1 to 4 characters, most significant first (SPEC p.6-8): `CB` = 1234, `1Dh` = 5432,
/// `m2@0` = 16,000,000.
///
/// `None` if a character is outside `0x30..=0x6F` or `chars` is empty or longer than 4 (the
/// longest encoding, the 24-bit timestamp), so the result always fits in 24 bits.
pub fn decode(chars: &[u8]) -> Option<u32> {
    if chars.is_empty() || chars.len() > 4 {
        return None;
    }
    chars.iter().try_fold(0u32, |value, &c| Some((value << 6) | u32::from(decode_char(c)?)))
}

/// The first byte of `chars` that is not an encoded character, if any.
pub(crate) fn first_invalid(chars: &[u8]) -> Option<u8> {
    chars.iter().copied().find(|&c| decode_char(c).is_none())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_characters_of_the_reference() {
        // 0x30 + 0x30 = 0x60, & 0x3F = 0x20, + 0x30 = 0x50 'P'.
        assert_eq!(check_char(b"00"), b'P');
        // 0x39 + 0x39 = 0x72, & 0x3F = 0x32, + 0x30 = 0x62 'b'.
        assert_eq!(check_char(b"99"), b'b');
        for (status, sum) in [(b"02", b'R'), (b"03", b'S'), (b"04", b'T'), (b"0E", b'e')] {
            assert_eq!(check_char(status), sum);
        }
        assert_eq!(check_char(b""), b'0');
        // 256 bytes of 0xFF: the u8 sum wraps, the low 6 bits are those of 256 * 255.
        assert_eq!(check_char(&[0xFF; 256]), (((256u32 * 255) & 0x3F) as u8) + 0x30);
    }

    #[test]
    fn worked_encodings_of_the_spec() {
        assert_eq!(decode(b"CB"), Some(1234));
        assert_eq!(decode(b"1Dh"), Some(5432));
        assert_eq!(decode(b"m2@0"), Some(16_000_000));
        assert_eq!(decode(b"oooo"), Some(0xFF_FFFF));
        assert_eq!(decode(b"0"), Some(0));
    }

    #[test]
    fn bytes_outside_the_alphabet_and_bad_lengths_are_rejected() {
        for c in 0..=255u8 {
            assert_eq!(decode_char(c).is_some(), (0x30..=0x6F).contains(&c), "{c:#x}");
        }
        assert_eq!(decode(b"0p"), None);
        assert_eq!(decode(b"/0"), None);
        assert_eq!(decode(b""), None);
        assert_eq!(decode(b"00000"), None);
        assert_eq!(first_invalid(b"00~0\n"), Some(b'~'));
        assert_eq!(first_invalid(b"0Ao"), None);
    }
}
