//! The one framing of every file the project writes: weights (`RIPW`), expert demonstrations
//! (`RIDS`) and training checkpoints (`RICK`). `weights/FORMAT.md` documents every byte.
//!
//! ```text
//! frame = magic (4 bytes) | version (postcard varint u16) | body length (postcard varint u32)
//!         | body | CRC-32 (IEEE 802.3, little-endian) of everything before it
//! ```
//!
//! Reading takes two steps, so that a reader knows the version before it trusts anything
//! else: [`open`] checks the magic and reads the version; [`Opened::body`] then checks the
//! length, the trailer and the CRC. A reader that meets an older version can migrate its body,
//! and one that meets a newer version can say so, naming both, instead of reporting a damaged
//! file. Writing is [`write`] for a body in one piece, or [`write_header`] + [`seal`] for a body
//! serialised in place (the weights encoder, which has no allocator).

use crate::crc32::crc32;

/// Bytes of the magic number.
pub const MAGIC_BYTES: usize = 4;

/// Bytes of the CRC-32 trailer.
pub const CRC_BYTES: usize = 4;

/// A framing integer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// The format version after the magic.
    Version,
    /// The body length after the version.
    BodyLength,
}

/// Why bytes are not a well-framed file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// The file ends before the framing says it should.
    Truncated {
        /// Bytes the framing requires (at least this many when the file ends inside a varint).
        needed: usize,
        /// Bytes present.
        available: usize,
    },
    /// The first four bytes are not the magic of the expected kind of file.
    BadMagic {
        /// The magic the reader expects.
        expected: [u8; MAGIC_BYTES],
        /// The bytes found.
        found: [u8; MAGIC_BYTES],
    },
    /// A framing varint is longer than its type allows.
    BadVarint {
        /// Which one.
        field: Field,
    },
    /// Bytes follow the CRC trailer.
    TrailingBytes {
        /// How many.
        count: usize,
    },
    /// The CRC-32 trailer does not match the content: the file is damaged.
    ChecksumMismatch {
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the content.
        computed: u32,
    },
}

/// Why a frame could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameWriteError {
    /// The output buffer is shorter than [`frame_len`].
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// The body is 4 GiB or longer: its length does not fit the u32 field.
    TooLarge {
        /// The body's length.
        body: usize,
    },
}

/// A file whose magic matched and whose version was read; its body is not yet checked.
#[derive(Clone, Copy, Debug)]
pub struct Opened<'a> {
    file: &'a [u8],
    version: u16,
    /// Bytes of the magic and the version varint.
    consumed: usize,
}

/// Splits `n` bytes off the front of `bytes`, or reports how many the file needed.
fn take(bytes: &[u8], n: usize, offset: usize, file_len: usize) -> Result<(&[u8], &[u8]), FrameError> {
    bytes
        .split_at_checked(n)
        .ok_or(FrameError::Truncated { needed: offset.saturating_add(n), available: file_len })
}

/// Maps postcard's verdict on a framing varint: the bytes ran out inside it (at least one more
/// is needed), or it is too long for its type.
fn varint_error(field: Field, error: postcard::Error, file_len: usize) -> FrameError {
    if error == postcard::Error::DeserializeUnexpectedEnd {
        FrameError::Truncated { needed: file_len.saturating_add(1), available: file_len }
    } else {
        FrameError::BadVarint { field }
    }
}

/// Checks `file`'s magic against `magic` and reads its version.
pub fn open(file: &[u8], magic: [u8; MAGIC_BYTES]) -> Result<Opened<'_>, FrameError> {
    let file_len = file.len();
    let (found, rest) = take(file, MAGIC_BYTES, 0, file_len)?;
    if found != magic {
        let mut bytes = [0u8; MAGIC_BYTES];
        bytes.copy_from_slice(found);
        return Err(FrameError::BadMagic { expected: magic, found: bytes });
    }
    let (version, rest) =
        postcard::take_from_bytes::<u16>(rest).map_err(|e| varint_error(Field::Version, e, file_len))?;
    Ok(Opened { file, version, consumed: file_len - rest.len() })
}

impl<'a> Opened<'a> {
    /// The file's format version.
    pub fn version(&self) -> u16 {
        self.version
    }

    /// The body, after checking the length, that nothing follows the trailer, and the CRC.
    pub fn body(&self) -> Result<&'a [u8], FrameError> {
        let file_len = self.file.len();
        let (_, rest) = take(self.file, self.consumed, 0, file_len)?;
        let (body_len, rest) = postcard::take_from_bytes::<u32>(rest)
            .map_err(|e| varint_error(Field::BodyLength, e, file_len))?;
        let body_start = file_len - rest.len();
        let (body, rest) = take(rest, body_len as usize, body_start, file_len)?;
        let content_len = body_start + body.len();
        let (stored, trailing) = take(rest, CRC_BYTES, content_len, file_len)?;
        if !trailing.is_empty() {
            return Err(FrameError::TrailingBytes { count: trailing.len() });
        }
        let mut crc_bytes = [0u8; CRC_BYTES];
        crc_bytes.copy_from_slice(stored);
        let stored = u32::from_le_bytes(crc_bytes);
        let (content, _) = take(self.file, content_len, 0, file_len)?;
        let computed = crc32(content);
        if stored != computed {
            return Err(FrameError::ChecksumMismatch { stored, computed });
        }
        Ok(body)
    }
}

/// Bytes of a postcard varint holding `value` (7 bits per byte).
fn varint_len(value: u32) -> usize {
    let bits = 32 - value.leading_zeros() as usize;
    bits.div_ceil(7).max(1)
}

/// Bytes before the body: magic, version and length.
pub fn header_len(version: u16, body_len: usize) -> Result<usize, FrameWriteError> {
    let length = u32::try_from(body_len).map_err(|_| FrameWriteError::TooLarge { body: body_len })?;
    Ok(MAGIC_BYTES + varint_len(u32::from(version)) + varint_len(length))
}

/// Bytes of the whole frame around a body of `body_len` bytes.
pub fn frame_len(version: u16, body_len: usize) -> Result<usize, FrameWriteError> {
    Ok(header_len(version, body_len)? + body_len + CRC_BYTES)
}

/// Writes the magic, version and length at the front of `out` (which must hold the whole
/// frame, [`frame_len`] bytes) and returns the body's slot: exactly `body_len` bytes. Fill it,
/// then [`seal`] the frame.
pub fn write_header(
    magic: [u8; MAGIC_BYTES],
    version: u16,
    body_len: usize,
    out: &mut [u8],
) -> Result<&mut [u8], FrameWriteError> {
    let needed = frame_len(version, body_len)?;
    let available = out.len();
    let too_small = FrameWriteError::BufferTooSmall { needed, available };
    let frame = out.get_mut(..needed).ok_or(too_small)?;
    let (front, rest) = frame.split_at_mut(MAGIC_BYTES);
    front.copy_from_slice(&magic);
    // Both varints fit: `needed` counted their bytes with `varint_len`.
    let written = postcard::to_slice(&version, rest).map_err(|_| too_small)?.len();
    let rest = rest.get_mut(written..).ok_or(too_small)?;
    let written = postcard::to_slice(&(body_len as u32), rest).map_err(|_| too_small)?.len();
    rest.get_mut(written..written.saturating_add(body_len)).ok_or(too_small)
}

/// Writes the CRC-32 of all but the last [`CRC_BYTES`] of `frame` into them.
pub fn seal(frame: &mut [u8]) -> Result<(), FrameWriteError> {
    let available = frame.len();
    let (content, trailer) = frame
        .split_at_mut_checked(available.wrapping_sub(CRC_BYTES))
        .ok_or(FrameWriteError::BufferTooSmall { needed: CRC_BYTES, available })?;
    trailer.copy_from_slice(&crc32(content).to_le_bytes());
    Ok(())
}

/// Frames `body` into the front of `out` and returns the frame's length.
pub fn write(
    magic: [u8; MAGIC_BYTES],
    version: u16,
    body: &[u8],
    out: &mut [u8],
) -> Result<usize, FrameWriteError> {
    let needed = frame_len(version, body.len())?;
    write_header(magic, version, body.len(), out)?.copy_from_slice(body);
    let available = out.len();
    let frame = out.get_mut(..needed).ok_or(FrameWriteError::BufferTooSmall { needed, available })?;
    seal(frame)?;
    Ok(needed)
}

impl core::fmt::Display for Field {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Field::Version => "format version",
            Field::BodyLength => "body length",
        })
    }
}

/// The magic as text when it is printable ASCII, else as bytes.
struct MagicText([u8; MAGIC_BYTES]);

impl core::fmt::Display for MagicText {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match core::str::from_utf8(&self.0) {
            Ok(text) if self.0.iter().all(|b| b.is_ascii_graphic()) => write!(f, "\"{text}\""),
            _ => write!(f, "{:02X?}", self.0),
        }
    }
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::Truncated { needed, available } => {
                write!(f, "truncated: {available} bytes, the framing needs at least {needed}")
            }
            FrameError::BadMagic { expected, found } => write!(
                f,
                "wrong kind of file: it starts with {}, expected {}",
                MagicText(*found),
                MagicText(*expected)
            ),
            FrameError::BadVarint { field } => write!(f, "the {field} is too long a varint"),
            FrameError::TrailingBytes { count } => write!(f, "{count} bytes follow the CRC trailer"),
            FrameError::ChecksumMismatch { stored, computed } => write!(
                f,
                "damaged: the CRC-32 of the content is {computed:#010x}, the file stores {stored:#010x}"
            ),
        }
    }
}

impl core::error::Error for FrameError {}

impl core::fmt::Display for FrameWriteError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameWriteError::BufferTooSmall { needed, available } => {
                write!(f, "the frame needs {needed} bytes, the buffer holds {available}")
            }
            FrameWriteError::TooLarge { body } => {
                write!(f, "a body of {body} bytes does not fit a frame (at most 4 GiB - 1)")
            }
        }
    }
}

impl core::error::Error for FrameWriteError {}
