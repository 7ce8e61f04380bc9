//! Writing a weights file into a caller's buffer (no allocation).

use super::{DecodeError, FORMAT_VERSION, Header, LayerRecord, MAGIC, Malformation, Model};
use crate::frame::{self, FrameWriteError};
use postcard::ser_flavors::Size;

/// Why [`encode`] wrote no file.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is shorter than [`encoded_len`].
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// `layers.len()` is not `header.layer_sizes.len() - 1`.
    LayerCount {
        /// Layers the header describes.
        expected: usize,
        /// Layers given.
        found: usize,
    },
    /// The body is larger than 4 GiB.
    TooLarge,
    /// A part could not be serialised.
    Serialize(Malformation),
    /// The written file does not decode: the header and layers are inconsistent. The decoder's
    /// verdict is kept, so a trainer can never ship a file the robot rejects.
    Invalid(DecodeError),
}

fn serialize_error(error: postcard::Error) -> EncodeError {
    EncodeError::Serialize(Malformation::of(error))
}

impl From<FrameWriteError> for EncodeError {
    fn from(e: FrameWriteError) -> Self {
        match e {
            FrameWriteError::BufferTooSmall { needed, available } => {
                EncodeError::BufferTooSmall { needed, available }
            }
            FrameWriteError::TooLarge { .. } => EncodeError::TooLarge,
        }
    }
}

fn body_len(header: &Header<'_>, layers: &[LayerRecord<'_>]) -> Result<usize, EncodeError> {
    let mut total = postcard::serialize_with_flavor(header, Size::default()).map_err(serialize_error)?;
    for layer in layers {
        total += postcard::serialize_with_flavor(layer, Size::default()).map_err(serialize_error)?;
    }
    Ok(total)
}

/// Bytes [`encode`] writes for this header and these layers.
pub fn encoded_len(header: &Header<'_>, layers: &[LayerRecord<'_>]) -> Result<usize, EncodeError> {
    Ok(frame::frame_len(FORMAT_VERSION, body_len(header, layers)?)?)
}

/// Serialises `value` at the front of `out`, returning the rest of `out`.
fn put<'o, T: serde::Serialize + ?Sized>(value: &T, out: &'o mut [u8]) -> Result<&'o mut [u8], EncodeError> {
    let written = postcard::to_slice(value, out).map_err(serialize_error)?.len();
    let (_, rest) =
        out.split_at_mut_checked(written).ok_or(EncodeError::Serialize(Malformation::BufferFull))?;
    Ok(rest)
}

/// Writes a weights file into `out` and returns its length; the file is decoded again before
/// returning, so every file this function accepts is one [`Model::from_bytes`] accepts.
pub fn encode(header: &Header<'_>, layers: &[LayerRecord<'_>], out: &mut [u8]) -> Result<usize, EncodeError> {
    let expected = header.layer_sizes.len().saturating_sub(1);
    if layers.len() != expected {
        return Err(EncodeError::LayerCount { expected, found: layers.len() });
    }
    let body = body_len(header, layers)?;
    let needed = frame::frame_len(FORMAT_VERSION, body)?;
    let mut rest = frame::write_header(MAGIC, FORMAT_VERSION, body, out)?;
    rest = put(header, rest)?;
    for layer in layers {
        rest = put(layer, rest)?;
    }
    // `rest` is now empty: the body's size came from the same serialiser.
    let _ = rest;
    let available = out.len();
    let file = out.get_mut(..needed).ok_or(EncodeError::BufferTooSmall { needed, available })?;
    frame::seal(file)?;
    Model::from_bytes(file).map_err(EncodeError::Invalid)?;
    Ok(needed)
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, available } => {
                write!(f, "the weights file needs {needed} bytes, the buffer holds {available}")
            }
            EncodeError::LayerCount { expected, found } => {
                write!(f, "the header describes {expected} layers, {found} were given")
            }
            EncodeError::TooLarge => write!(f, "the weights file body is larger than 4 GiB"),
            EncodeError::Serialize(e) => write!(f, "a part could not be serialised: {e}"),
            EncodeError::Invalid(e) => write!(f, "the written file does not decode: {e}"),
        }
    }
}

impl core::error::Error for EncodeError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            EncodeError::Invalid(e) => Some(e),
            _ => None,
        }
    }
}
