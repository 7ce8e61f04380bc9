//! The common framing against bytes written out from its specification (`weights/FORMAT.md`):
//! magic, LEB128 varints (7 bits per byte, low group first, high bit = more), body, CRC-32 LE.

// Test code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use policy_core::crc32::crc32;
use policy_core::frame::{self, Field, FrameError, FrameWriteError};

const MAGIC: [u8; 4] = *b"TEST";

fn framed(version: u16, body: &[u8]) -> Vec<u8> {
    let mut out = vec![0xAA; frame::frame_len(version, body.len()).unwrap() + 3];
    let len = frame::write(MAGIC, version, body, &mut out).unwrap();
    out.truncate(len);
    out
}

#[test]
fn a_small_frame_is_the_specified_bytes() {
    let bytes = framed(2, &[1, 2, 3]);
    let mut expected = b"TEST".to_vec();
    expected.extend_from_slice(&[0x02, 0x03, 1, 2, 3]);
    // CRC-32/IEEE of the eleven bytes, checked against `crc32`'s published check value below.
    let crc = crc32(&expected);
    expected.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(bytes, expected);
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926, "the CRC-32/IEEE check value");
    let opened = frame::open(&bytes, MAGIC).unwrap();
    assert_eq!(opened.version(), 2);
    assert_eq!(opened.body().unwrap(), &[1, 2, 3]);
}

#[test]
fn varints_take_one_more_byte_at_each_power_of_128() {
    // 300 = 0b10_0101100: low seven bits 0x2C with the continuation bit, then 0x02.
    let bytes = framed(300, &[0; 128]);
    assert_eq!(&bytes[4..8], &[0xAC, 0x02, 0x80, 0x01]);
    assert_eq!(frame::header_len(127, 127).unwrap(), 6);
    assert_eq!(frame::header_len(128, 128).unwrap(), 8);
    assert_eq!(frame::header_len(u16::MAX, 1 << 21).unwrap(), 4 + 3 + 4);
    assert_eq!(frame::header_len(1, u32::MAX as usize).unwrap(), 4 + 1 + 5);
    let opened = frame::open(&bytes, MAGIC).unwrap();
    assert_eq!((opened.version(), opened.body().unwrap().len()), (300, 128));
}

#[test]
fn the_version_is_read_before_the_body_is_trusted() {
    // A reader must be able to name a newer version even when it cannot check the rest.
    let mut bytes = framed(9, &[7; 20]);
    bytes.truncate(10);
    // 4 magic + 1 version + 1 length + 20 body bytes before the CRC can even be read.
    let opened = frame::open(&bytes, MAGIC).unwrap();
    assert_eq!(opened.version(), 9);
    assert!(matches!(opened.body(), Err(FrameError::Truncated { needed: 26, available: 10 })));
}

#[test]
fn every_damaged_or_missing_byte_is_an_error() {
    let bytes = framed(1, b"the body of a frame");
    for k in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[k] ^= 0x01;
        // The CRC covers the magic, the version and the length too.
        let result = frame::open(&bad, MAGIC).and_then(|o| o.body());
        assert!(result.is_err(), "byte {k}");
    }
    for len in 0..bytes.len() {
        let result = frame::open(&bytes[..len], MAGIC).and_then(|o| o.body());
        assert!(matches!(result, Err(FrameError::Truncated { .. })), "length {len}: {result:?}");
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(frame::open(&longer, MAGIC).unwrap().body(), Err(FrameError::TrailingBytes { count: 1 }));
}

#[test]
fn the_wrong_magic_and_overlong_varints_are_named() {
    let bytes = framed(1, &[5]);
    let error = frame::open(&bytes, *b"RIPW").unwrap_err();
    assert_eq!(error, FrameError::BadMagic { expected: *b"RIPW", found: *b"TEST" });
    assert_eq!(error.to_string(), "wrong kind of file: it starts with \"TEST\", expected \"RIPW\"");
    // A u16 varint of four bytes.
    let overlong = [b'T', b'E', b'S', b'T', 0xFF, 0xFF, 0xFF, 0x01];
    assert_eq!(frame::open(&overlong, MAGIC).unwrap_err(), FrameError::BadVarint { field: Field::Version });
}

#[test]
fn writing_into_a_short_buffer_writes_an_error_not_a_frame() {
    let mut out = [0u8; 12];
    let error = frame::write(MAGIC, 1, &[1, 2, 3, 4, 5], &mut out).unwrap_err();
    assert_eq!(error, FrameWriteError::BufferTooSmall { needed: 15, available: 12 });
    assert_eq!(out, [0; 12]);
}
