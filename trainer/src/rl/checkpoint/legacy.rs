//! Checkpoints of format versions 1 and 2 (written until December 2026), kept only to read
//! them: the magic `RINAVCK`, the version as one ASCII digit, the CRC-32 (IEEE, little-endian)
//! of the body, then the postcard body: a [`Checkpoint`] of the configuration layout
//! [`super::v1::Config`] (version 1) or [`super::v3::Config`] (version 2).

use super::{Checkpoint, CheckpointError, decode_body, v1, v3};
use policy_core::crc32::crc32;
use policy_core::frame::FrameError;

/// The magic of versions 1 and 2, before their version digit.
const MAGIC: &[u8; 7] = b"RINAVCK";
/// Magic, version digit and CRC.
const PREFIX_BYTES: usize = 12;

/// Whether `bytes` start as a version 1 or 2 checkpoint does.
pub(super) fn is_legacy(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Decodes a version 1 or 2 checkpoint, migrating it to today's.
pub(super) fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let Some((prefix, body)) = bytes.split_at_checked(PREFIX_BYTES) else {
        return Err(CheckpointError::Frame(FrameError::Truncated {
            needed: PREFIX_BYTES,
            available: bytes.len(),
        }));
    };
    if !prefix[7].is_ascii_digit() {
        return Err(CheckpointError::NotACheckpoint);
    }
    let version = u16::from(prefix[7] - b'0');
    if !(1..=2).contains(&version) {
        return Err(CheckpointError::UnsupportedVersion { found: version, supported: super::VERSION });
    }
    let stored = u32::from_le_bytes([prefix[8], prefix[9], prefix[10], prefix[11]]);
    let computed = crc32(body);
    if stored != computed {
        return Err(CheckpointError::Frame(FrameError::ChecksumMismatch { stored, computed }));
    }
    if version == 1 { decode_body::<v1::Config>(body) } else { decode_body::<v3::Config>(body) }
}
