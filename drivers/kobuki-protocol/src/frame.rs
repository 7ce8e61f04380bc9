//! Packet framing: `AA 55 | LENGTH | payload | XOR checksum`, the same in both directions.
//!
//! Reference: `docs/kobuki-protocol.md` §1.1 (layout, checksum, byte order) and §1.2 (sizes).
//!
//! ```text
//! +------+------+--------+----------------------------+----------+
//! | 0xAA | 0x55 | LENGTH | payload (LENGTH bytes)      | CHECKSUM |
//! +------+------+--------+----------------------------+----------+
//! payload = sub-payload*, sub-payload = | ID | LEN | LEN data bytes |
//! CHECKSUM = LENGTH ^ payload[0] ^ ... ^ payload[LENGTH-1]
//! ```
//!
//! - [`PacketWriter`] builds a packet of one or more sub-payloads in a caller's buffer;
//! - [`Packet::parse`] validates one complete frame (the [`PacketFinder`](super::PacketFinder)
//!   hands out the same [`Packet`] type for frames it found in a byte stream);
//! - [`SubPayloads`] walks a validated payload sub-payload by sub-payload, by the LEN bytes.

use core::fmt;

/// The two header bytes that start every packet in both directions (§1.1).
pub const HEADER: [u8; 2] = [0xAA, 0x55];

/// Bytes before the payload: the two header bytes and the LENGTH byte.
pub const PREFIX_LEN: usize = 3;

/// Largest payload: LENGTH is one byte (§1.2).
pub const MAX_PAYLOAD_LEN: usize = 255;

/// Largest packet: 2 header bytes + LENGTH + 255 payload bytes + checksum = 259 (§1.2).
pub const MAX_PACKET_LEN: usize = PREFIX_LEN + MAX_PAYLOAD_LEN + 1;

/// Smallest packet the framing can express: `AA 55 00 00` (LENGTH 0). The reference receiver
/// accepts it (§8 item 4); the documented minimum of a *useful* packet is 7 bytes (§1.2).
pub const MIN_FRAME_LEN: usize = PREFIX_LEN + 1;

/// Bytes of a sub-payload before its data: ID and LEN.
pub const SUB_HEADER_LEN: usize = 2;

/// XOR of `bytes`. The checksum of a packet is `checksum(&frame[2..frame.len() - 1])`, i.e.
/// from LENGTH through the last payload byte; a valid frame has `checksum(&frame[2..]) == 0`
/// (`PacketFinder::checkSum()`, §1.1).
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |acc, b| acc ^ b)
}

/// Why a packet could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer cannot hold the packet.
    BufferTooSmall {
        /// Bytes the packet needs so far (including the checksum byte).
        needed: usize,
        /// Length of the output buffer.
        available: usize,
    },
    /// The payload would exceed [`MAX_PAYLOAD_LEN`] bytes (LENGTH is one byte).
    PayloadTooLong {
        /// Payload length the sub-payload would have produced.
        len: usize,
    },
    /// A sub-payload with no data: the protocol's smallest sub-payload has one data byte
    /// (§1.2), and every command has at least one.
    EmptySubPayload {
        /// Its ID.
        id: u8,
    },
    /// [`PacketWriter::finish`] was called before any sub-payload was added.
    NoSubPayloads,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, available } => {
                write!(f, "packet needs {needed} bytes, the buffer holds {available}")
            }
            EncodeError::PayloadTooLong { len } => {
                write!(f, "payload of {len} bytes exceeds the {MAX_PAYLOAD_LEN}-byte limit of LENGTH")
            }
            EncodeError::EmptySubPayload { id } => write!(f, "sub-payload {id} has no data"),
            EncodeError::NoSubPayloads => write!(f, "a packet needs at least one sub-payload"),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Writes one packet into a caller's buffer, sub-payload by sub-payload; no allocation.
///
/// The header is written by [`new`](Self::new), each [`sub_payload`](Self::sub_payload) call
/// appends `ID LEN data` and [`finish`](Self::finish) writes LENGTH and the checksum and
/// returns the packet's length. A failed call leaves the packet as it was before the call.
///
/// The reference driver sends one sub-payload per packet with a 64-byte buffer (§1.2); the
/// framing allows several, up to 255 payload bytes.
#[derive(Debug)]
pub struct PacketWriter<'a> {
    out: &'a mut [u8],
    /// Bytes written: header, LENGTH placeholder and the sub-payloads so far.
    end: usize,
}

impl<'a> PacketWriter<'a> {
    /// Starts a packet at the beginning of `out`. Needs room for at least the header, LENGTH
    /// and checksum ([`MIN_FRAME_LEN`] bytes).
    pub fn new(out: &'a mut [u8]) -> Result<Self, EncodeError> {
        let available = out.len();
        match out.get_mut(..PREFIX_LEN) {
            Some(prefix) if available >= MIN_FRAME_LEN => {
                prefix.copy_from_slice(&[HEADER[0], HEADER[1], 0]);
                Ok(PacketWriter { out, end: PREFIX_LEN })
            }
            _ => Err(EncodeError::BufferTooSmall { needed: MIN_FRAME_LEN, available }),
        }
    }

    /// Payload bytes written so far.
    pub fn payload_len(&self) -> usize {
        self.end - PREFIX_LEN
    }

    /// Appends the sub-payload `id`, `data.len()`, `data`.
    pub fn sub_payload(&mut self, id: u8, data: &[u8]) -> Result<&mut Self, EncodeError> {
        if data.is_empty() {
            return Err(EncodeError::EmptySubPayload { id });
        }
        let payload = self.payload_len().saturating_add(SUB_HEADER_LEN).saturating_add(data.len());
        if payload > MAX_PAYLOAD_LEN {
            return Err(EncodeError::PayloadTooLong { len: payload });
        }
        // `payload <= 255`, so `data.len() <= 253` fits LEN and none of this can overflow.
        let start = self.end;
        let data_start = start + SUB_HEADER_LEN;
        let data_end = data_start + data.len();
        let available = self.out.len();
        // One more byte for the checksum that `finish` will write.
        if data_end + 1 > available {
            return Err(EncodeError::BufferTooSmall { needed: data_end + 1, available });
        }
        let Some((head, body)) =
            self.out.get_mut(start..data_end).and_then(|dst| dst.split_at_mut_checked(SUB_HEADER_LEN))
        else {
            return Err(EncodeError::BufferTooSmall { needed: data_end + 1, available });
        };
        head.copy_from_slice(&[id, data.len() as u8]);
        body.copy_from_slice(data);
        self.end = data_end;
        Ok(self)
    }

    /// Writes LENGTH and the checksum; returns the packet's length in bytes
    /// (`3 + payload + 1`).
    pub fn finish(self) -> Result<usize, EncodeError> {
        let payload = self.payload_len();
        if payload == 0 {
            return Err(EncodeError::NoSubPayloads);
        }
        let available = self.out.len();
        let end = self.end;
        let too_small = EncodeError::BufferTooSmall { needed: end + 1, available };
        let len_byte = self.out.get_mut(2).ok_or(too_small)?;
        // `sub_payload` keeps the payload within 255 bytes.
        *len_byte = payload as u8;
        let cs = checksum(self.out.get(2..end).ok_or(too_small)?);
        *self.out.get_mut(end).ok_or(too_small)? = cs;
        Ok(end + 1)
    }
}

/// Why a byte slice is not one valid frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// Fewer bytes than the framing requires.
    Truncated {
        /// Bytes required: [`MIN_FRAME_LEN`], or `3 + LENGTH + 1` once LENGTH is known.
        needed: usize,
        /// Bytes given.
        available: usize,
    },
    /// The slice does not start with `AA 55`.
    BadHeader {
        /// The first two bytes.
        found: [u8; 2],
    },
    /// More bytes than `3 + LENGTH + 1`.
    TrailingBytes {
        /// How many.
        count: usize,
    },
    /// The XOR of LENGTH, payload and checksum is not 0.
    BadChecksum {
        /// The checksum byte of the frame.
        stored: u8,
        /// The XOR of LENGTH and the payload.
        computed: u8,
    },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::Truncated { needed, available } => {
                write!(f, "frame truncated: {available} bytes, the framing needs {needed}")
            }
            FrameError::BadHeader { found } => write!(f, "header {found:02X?}, expected [AA, 55]"),
            FrameError::TrailingBytes { count } => write!(f, "{count} bytes after the checksum"),
            FrameError::BadChecksum { stored, computed } => {
                write!(f, "checksum 0x{stored:02X}, the bytes XOR to 0x{computed:02X}")
            }
        }
    }
}

impl core::error::Error for FrameError {}

/// A frame with a valid header, length and checksum: `AA 55 LENGTH payload checksum`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Packet<'a> {
    frame: &'a [u8],
}

impl<'a> Packet<'a> {
    /// Validates `frame` as exactly one packet.
    pub fn parse(frame: &'a [u8]) -> Result<Self, FrameError> {
        let available = frame.len();
        let Some(&[h0, h1, length]) = frame.first_chunk::<3>() else {
            return Err(FrameError::Truncated { needed: MIN_FRAME_LEN, available });
        };
        if [h0, h1] != HEADER {
            return Err(FrameError::BadHeader { found: [h0, h1] });
        }
        let needed = frame_len(length);
        if available < needed {
            return Err(FrameError::Truncated { needed, available });
        }
        if available > needed {
            return Err(FrameError::TrailingBytes { count: available - needed });
        }
        let (Some(covered), Some(&stored)) = (frame.get(2..needed - 1), frame.last()) else {
            return Err(FrameError::Truncated { needed, available });
        };
        let computed = checksum(covered);
        if computed != stored {
            return Err(FrameError::BadChecksum { stored, computed });
        }
        Ok(Packet { frame })
    }

    /// Wraps a frame the caller has already validated (the finder).
    pub(super) fn from_validated(frame: &'a [u8]) -> Self {
        Packet { frame }
    }

    /// The whole frame, header to checksum.
    pub fn as_bytes(&self) -> &'a [u8] {
        self.frame
    }

    /// The payload: LENGTH bytes after the LENGTH byte.
    pub fn payload(&self) -> &'a [u8] {
        self.frame.get(PREFIX_LEN..self.frame.len().saturating_sub(1)).unwrap_or(&[])
    }

    /// The checksum byte.
    pub fn checksum(&self) -> u8 {
        self.frame.last().copied().unwrap_or(0)
    }

    /// The sub-payloads of the payload, by their LEN bytes.
    pub fn sub_payloads(&self) -> SubPayloads<'a> {
        SubPayloads::new(self.payload())
    }
}

/// `3 + LENGTH + 1`: the length of a frame whose LENGTH byte is `length`.
pub const fn frame_len(length: u8) -> usize {
    PREFIX_LEN + length as usize + 1
}

/// One `ID LEN data` unit of a payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubPayload<'a> {
    /// The ID byte.
    pub id: u8,
    /// The LEN data bytes.
    pub data: &'a [u8],
}

/// A payload that does not tile into sub-payloads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SubPayloadError {
    /// A single byte (an ID without LEN) is left at the end of the payload.
    Truncated {
        /// Offset of the byte in the payload.
        offset: usize,
    },
    /// LEN runs past the end of the payload (§1.3 (g)).
    Overrun {
        /// Offset of the sub-payload's ID in the payload.
        offset: usize,
        /// Its ID.
        id: u8,
        /// Its LEN.
        len: u8,
        /// Data bytes actually left in the payload.
        available: usize,
    },
}

impl fmt::Display for SubPayloadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SubPayloadError::Truncated { offset } => {
                write!(f, "a lone byte at payload offset {offset}: no room for a sub-payload")
            }
            SubPayloadError::Overrun { offset, id, len, available } => write!(
                f,
                "sub-payload {id} at offset {offset} claims {len} bytes, {available} are left in the payload"
            ),
        }
    }
}

impl core::error::Error for SubPayloadError {}

/// Iterator over the sub-payloads of a payload, driven by the LEN bytes (§1.3 step 6).
///
/// Yields `Ok` for each complete sub-payload. A malformed tail (a lone ID byte, or a LEN that
/// runs past the end) yields one `Err` and then the iterator ends: the rest of the payload is
/// dropped, as the reference's `fixPayload()` drops it. Deviation: the reference also drops a
/// 2-byte tail (`remaining < 3`, "too small sub-payload"); here `ID 00` is a well-formed empty
/// sub-payload (no known ID has LEN 0, so the typed decoder reports it as a length error).
#[derive(Clone, Debug)]
pub struct SubPayloads<'a> {
    rest: &'a [u8],
    offset: usize,
}

impl<'a> SubPayloads<'a> {
    /// Walks `payload`.
    pub fn new(payload: &'a [u8]) -> Self {
        SubPayloads { rest: payload, offset: 0 }
    }
}

impl<'a> Iterator for SubPayloads<'a> {
    type Item = Result<SubPayload<'a>, SubPayloadError>;

    fn next(&mut self) -> Option<Self::Item> {
        let offset = self.offset;
        let item = match self.rest {
            [] => return None,
            [_] => Err(SubPayloadError::Truncated { offset }),
            [id, len, tail @ ..] => match tail.split_at_checked(usize::from(*len)) {
                Some((data, rest)) => {
                    self.rest = rest;
                    self.offset = offset.saturating_add(SUB_HEADER_LEN).saturating_add(data.len());
                    return Some(Ok(SubPayload { id: *id, data }));
                }
                None => Err(SubPayloadError::Overrun { offset, id: *id, len: *len, available: tail.len() }),
            },
        };
        self.rest = &[];
        Some(item)
    }
}

impl core::iter::FusedIterator for SubPayloads<'_> {}
