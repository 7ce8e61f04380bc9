//! Streaming packet finder: bytes in (one at a time or in slices), validated packets and
//! reports of dropped bytes out, from a static buffer of [`FINDER_CAPACITY`] bytes.
//!
//! # What it does (`docs/kobuki-protocol.md` §1.3, `PacketFinderBase::update`)
//!
//! The finder looks at the oldest byte it holds (the *head*) and:
//!
//! 1. **Header search.** A head byte that is not `AA`, or an `AA` not followed by `55`, is
//!    dropped, one byte at a time; the byte after it is examined next. So in `AA AA 55` the
//!    first `AA` is dropped and the second starts the header, exactly as the reference's
//!    `WaitForStx` (which pops one byte per mismatch). Consecutive such bytes form one
//!    [`DropReason::NoHeader`] run, reported when the next `AA 55` is found (or by
//!    [`finish`](PacketFinder::finish)).
//! 2. **Length.** The byte after `AA 55` is LENGTH; the frame is `3 + LENGTH + 1` bytes.
//!    Every LENGTH 0..=255 is accepted, as in the reference (the documented minimum of 3 is
//!    not enforced there either, §8 item 4), so `AA 55 00 00` is a valid empty packet.
//! 3. **Checksum.** Once the whole frame is buffered, the XOR from LENGTH through the
//!    checksum must be 0. If so the frame is reported as [`Event::Packet`] and all of it is
//!    consumed: framing is driven by length, so an `AA 55` inside a valid payload is never
//!    looked at (§1.3 (e)).
//! 4. **Bad checksum.** The frame is reported as [`DropReason::BadChecksum`] and dropped
//!    according to the [`Resync`] policy:
//!    - [`Resync::Reference`]: the whole claimed frame (`3 + LENGTH + 1` bytes) is dropped,
//!      like the reference, which clears its buffer. A LENGTH corrupted upwards then claims
//!      up to 259 bytes and takes the good packets inside them (about three feedback packets)
//!      down with it.
//!    - [`Resync::Rescan`] (the default, a **deliberate deviation**): only the two header
//!      bytes are dropped and the header search resumes at the byte after them, so every
//!      intact frame that starts inside the bad frame's claimed span is still found (allowed
//!      by §1.3, "may allow, but should not require"). Cost: those frames are reported late,
//!      when the bad frame's claimed length has arrived (at most 259 bytes, about 22 ms at
//!      115200 baud). Work stays bounded: the head only moves forward, so each byte position
//!      is tried as a header at most once, and each try costs one XOR pass over at most 257
//!      bytes; amortised that is at most about 128 byte-XORs per input byte (one `AA 55`
//!      every two bytes), and one push can complete at most about 129 nested frames of at
//!      most 17 k bytes in total. [`Resync::Reference`] XORs each byte at most once.
//! 5. **Optional tiling check** ([`with_tiling_check`](PacketFinder::with_tiling_check), off by
//!    default, another deliberate deviation when on): a frame whose checksum is valid but
//!    whose payload does not tile exactly into `ID LEN data` sub-payloads is treated like a
//!    bad checksum ([`DropReason::Malformed`]), because it is far more likely a false header
//!    in noise whose XOR matched by chance (1 in 256) than a real packet. Off by default
//!    because the reference emits such frames and decodes the good sub-payloads before the
//!    bad one.
//!
//! Every byte fed is accounted for exactly once: it ends up in an emitted packet, in the
//! `count` of exactly one [`Dropped`] report, in [`pending_garbage`](PacketFinder::pending_garbage)
//! (dropped, not yet reported) or in [`buffered`](PacketFinder::buffered) (held as a possible
//! frame start). No byte sequence makes it panic, allocate or hold more than
//! [`FINDER_CAPACITY`] bytes.
//!
//! Also deliberately not copied: the reference asks the serial port for `LENGTH + 1` bytes
//! again after a short read and can over-read into the next packet (§1.3 step 5); here bytes
//! are counted exactly, however the input is split.

use core::fmt;

use super::frame::{HEADER, MAX_PACKET_LEN, Packet, SubPayloadError, checksum, frame_len};

/// Bytes of the finder's buffer: the largest packet, 3 + 255 + 1 = 259. A partial frame
/// never exceeds 258 bytes (a complete one is processed at once), so the byte that
/// completes the largest frame always fits.
pub const FINDER_CAPACITY: usize = MAX_PACKET_LEN;

/// What to drop when a frame fails its checksum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resync {
    /// Drop the whole claimed frame, as the reference driver does.
    Reference,
    /// Drop only its `AA 55` header and search the rest again (see the module docs).
    #[default]
    Rescan,
}

/// Why bytes were dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DropReason<'a> {
    /// Bytes that do not start an `AA 55` header (line noise, a stream joined mid-packet,
    /// the tail of a frame whose LENGTH was corrupted downwards, a stray `AA`).
    NoHeader,
    /// A complete frame whose XOR is not 0 (corrupted bytes, or a false header).
    BadChecksum {
        /// The whole claimed frame, `AA 55` to its checksum byte. Its first `count` bytes are
        /// the dropped ones.
        frame: &'a [u8],
        /// Its checksum byte.
        stored: u8,
        /// The XOR of its LENGTH and payload bytes.
        computed: u8,
    },
    /// A frame with a valid checksum whose payload does not tile into sub-payloads, dropped
    /// because the tiling check is on (see the module docs).
    Malformed {
        /// The whole frame. Its first `count` bytes are the dropped ones.
        frame: &'a [u8],
        /// Where the sub-payload walk failed.
        error: SubPayloadError,
    },
    /// The start of a frame still incomplete at [`finish`](PacketFinder::finish).
    Incomplete {
        /// The bytes.
        bytes: &'a [u8],
    },
}

/// A run of dropped bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dropped<'a> {
    /// How many bytes.
    pub count: usize,
    /// Why.
    pub reason: DropReason<'a>,
}

impl<'a> Dropped<'a> {
    /// The dropped bytes themselves, where the finder still holds them (bad frames and
    /// incomplete ones; a [`DropReason::NoHeader`] run is discarded byte by byte as it
    /// arrives and only its length is known).
    pub fn bytes(&self) -> Option<&'a [u8]> {
        match self.reason {
            DropReason::NoHeader => None,
            DropReason::BadChecksum { frame, .. } | DropReason::Malformed { frame, .. } => {
                frame.get(..self.count)
            }
            DropReason::Incomplete { bytes } => Some(bytes),
        }
    }
}

impl fmt::Display for Dropped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let count = self.count;
        match self.reason {
            DropReason::NoHeader => write!(f, "dropped {count} bytes: no AA 55 header"),
            DropReason::BadChecksum { frame, stored, computed } => write!(
                f,
                "dropped {count} bytes: {}-byte frame failed its checksum (stored 0x{stored:02X}, computed 0x{computed:02X})",
                frame.len()
            ),
            DropReason::Malformed { frame, error } => {
                write!(f, "dropped {count} bytes: {}-byte frame does not tile: {error}", frame.len())
            }
            DropReason::Incomplete { .. } => {
                write!(f, "dropped {count} bytes: incomplete frame at end of input")
            }
        }
    }
}

/// What the finder reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event<'a> {
    /// A frame with a valid checksum.
    Packet(Packet<'a>),
    /// Bytes that were dropped.
    Dropped(Dropped<'a>),
}

/// Counters since construction or [`reset`](PacketFinder::reset); they saturate at `u32::MAX`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FinderStats {
    /// Valid packets emitted.
    pub packets: u32,
    /// Frames that failed their checksum.
    pub bad_checksums: u32,
    /// Frames dropped by the tiling check.
    pub malformed: u32,
    /// Bytes dropped for any reason (reported or still pending).
    pub dropped_bytes: u32,
}

/// The streaming packet finder (see the module docs for the exact rules).
///
/// ```
/// use kobuki_protocol::{Event, PacketFinder, Resync};
///
/// let mut finder = PacketFinder::new(Resync::Rescan);
/// let mut found = 0;
/// // Garbage, then a Sound Sequence command packet (AA 55 03 04 01 03 05).
/// finder.feed(&[0x12, 0xAA, 0xAA, 0x55, 0x03, 0x04, 0x01, 0x03, 0x05], |event| match event {
///     Event::Packet(p) => {
///         assert_eq!(p.payload(), &[0x04, 0x01, 0x03]);
///         found += 1;
///     }
///     Event::Dropped(d) => assert_eq!(d.count, 2), // 0x12 and the stray AA
/// });
/// assert_eq!(found, 1);
/// ```
#[derive(Clone, Debug)]
pub struct PacketFinder {
    buf: [u8; FINDER_CAPACITY],
    /// Start of the unconsumed bytes.
    head: usize,
    /// End of the unconsumed bytes.
    tail: usize,
    /// Bytes dropped as [`DropReason::NoHeader`] and not reported yet.
    garbage: usize,
    resync: Resync,
    tiling_check: bool,
    stats: FinderStats,
}

impl Default for PacketFinder {
    fn default() -> Self {
        PacketFinder::new(Resync::default())
    }
}

/// What the head of the buffer calls for.
enum Step {
    /// Wait for more bytes.
    Wait,
    /// Drop one byte as no-header garbage.
    Garbage,
    /// A complete frame of `len` bytes at the head: check it.
    Frame { len: usize },
}

impl PacketFinder {
    /// An empty finder with the given policy for bad frames.
    pub const fn new(resync: Resync) -> Self {
        PacketFinder {
            buf: [0; FINDER_CAPACITY],
            head: 0,
            tail: 0,
            garbage: 0,
            resync,
            tiling_check: false,
            stats: FinderStats { packets: 0, bad_checksums: 0, malformed: 0, dropped_bytes: 0 },
        }
    }

    /// This finder with the tiling check on (see the module docs, rule 5).
    pub const fn with_tiling_check(mut self) -> Self {
        self.tiling_check = true;
        self
    }

    /// The policy for bad frames.
    pub fn resync(&self) -> Resync {
        self.resync
    }

    /// Whether the tiling check is on.
    pub fn tiling_check(&self) -> bool {
        self.tiling_check
    }

    /// Feeds one byte; `on_event` is called for every packet found and every run dropped.
    pub fn push(&mut self, byte: u8, on_event: impl FnMut(Event<'_>)) {
        self.feed(core::slice::from_ref(&byte), on_event);
    }

    /// Feeds a slice of bytes; the result is the same as feeding them one by one.
    pub fn feed(&mut self, mut bytes: &[u8], mut on_event: impl FnMut(Event<'_>)) {
        while !bytes.is_empty() {
            self.compact();
            let free = FINDER_CAPACITY.saturating_sub(self.tail);
            if free == 0 {
                // Unreachable: after a scan at most 258 bytes are held. Should it ever happen,
                // drop the oldest byte rather than stall or overrun.
                self.drop_garbage(1);
                continue;
            }
            let (now, later) = bytes.split_at_checked(free).unwrap_or((bytes, &[]));
            if let Some(dst) = self.buf.get_mut(self.tail..self.tail + now.len()) {
                dst.copy_from_slice(now);
                self.tail += now.len();
            }
            bytes = later;
            self.scan(&mut on_event);
        }
    }

    /// Ends the input: reports the pending no-header run and any buffered partial frame as
    /// dropped ([`DropReason::Incomplete`]), then empties the finder (counters kept).
    pub fn finish(&mut self, mut on_event: impl FnMut(Event<'_>)) {
        self.report_garbage(&mut on_event);
        let held = self.buffered();
        if held > 0 {
            self.stats.dropped_bytes = self.stats.dropped_bytes.saturating_add(count_u32(held));
            if let Some(bytes) = self.buf.get(self.head..self.tail) {
                on_event(Event::Dropped(Dropped { count: held, reason: DropReason::Incomplete { bytes } }));
            }
        }
        self.head = 0;
        self.tail = 0;
    }

    /// Forgets everything buffered and pending, silently, and zeroes the counters (the
    /// configuration is kept).
    pub fn reset(&mut self) {
        *self = PacketFinder { tiling_check: self.tiling_check, ..PacketFinder::new(self.resync) };
    }

    /// Bytes held as the start of a possible frame (at most 258).
    pub fn buffered(&self) -> usize {
        self.tail.saturating_sub(self.head)
    }

    /// No-header bytes dropped but not reported yet (the run continues until a header).
    pub fn pending_garbage(&self) -> usize {
        self.garbage
    }

    /// The counters.
    pub fn stats(&self) -> FinderStats {
        self.stats
    }

    /// Moves the unconsumed bytes to the start of the buffer.
    fn compact(&mut self) {
        if self.head == 0 {
            return;
        }
        if self.head < self.tail && self.tail <= FINDER_CAPACITY {
            self.buf.copy_within(self.head..self.tail, 0);
            self.tail -= self.head;
        } else {
            self.tail = 0;
        }
        self.head = 0;
    }

    fn drop_garbage(&mut self, n: usize) {
        self.head = self.head.saturating_add(n).min(self.tail);
        self.garbage = self.garbage.saturating_add(n);
        self.stats.dropped_bytes = self.stats.dropped_bytes.saturating_add(count_u32(n));
    }

    fn report_garbage(&mut self, on_event: &mut impl FnMut(Event<'_>)) {
        if self.garbage > 0 {
            on_event(Event::Dropped(Dropped { count: self.garbage, reason: DropReason::NoHeader }));
            self.garbage = 0;
        }
    }

    fn next_step(&self) -> Step {
        let window = self.buf.get(self.head..self.tail).unwrap_or(&[]);
        match *window {
            [] => Step::Wait,
            [b0, ..] if b0 != HEADER[0] => Step::Garbage,
            [_] => Step::Wait,
            [_, b1, ..] if b1 != HEADER[1] => Step::Garbage,
            [_, _] => Step::Wait,
            [_, _, length, ..] => {
                let len = frame_len(length);
                if window.len() < len { Step::Wait } else { Step::Frame { len } }
            }
        }
    }

    /// Processes the buffered bytes until more input is needed.
    fn scan(&mut self, on_event: &mut impl FnMut(Event<'_>)) {
        loop {
            let step = self.next_step();
            if !matches!(step, Step::Garbage) && self.buffered() >= HEADER.len() {
                // The head is an `AA 55` header: the no-header run before it has ended.
                self.report_garbage(on_event);
            }
            match step {
                Step::Wait => return,
                Step::Garbage => self.drop_garbage(1),
                Step::Frame { len } => self.check_frame(len, on_event),
            }
        }
    }

    fn check_frame(&mut self, len: usize, on_event: &mut impl FnMut(Event<'_>)) {
        let start = self.head;
        let Some(frame) = self.buf.get(start..start.saturating_add(len)) else {
            // Unreachable (`next_step` saw `len` bytes); never loop on it.
            self.drop_garbage(1);
            return;
        };
        let (covered, stored) = match frame {
            [_, _, covered @ .., stored] => (covered, *stored),
            _ => (&[][..], 0),
        };
        let computed = checksum(covered);
        let reason = if computed != stored {
            self.stats.bad_checksums = self.stats.bad_checksums.saturating_add(1);
            DropReason::BadChecksum { frame, stored, computed }
        } else {
            let packet = Packet::from_validated(frame);
            let untiled = if self.tiling_check { packet.sub_payloads().find_map(Result::err) } else { None };
            match untiled {
                Some(error) => {
                    self.stats.malformed = self.stats.malformed.saturating_add(1);
                    DropReason::Malformed { frame, error }
                }
                None => {
                    on_event(Event::Packet(packet));
                    self.head = start + len;
                    self.stats.packets = self.stats.packets.saturating_add(1);
                    return;
                }
            }
        };
        let count = match self.resync {
            Resync::Reference => len,
            Resync::Rescan => HEADER.len(),
        };
        on_event(Event::Dropped(Dropped { count, reason }));
        self.head = start + count;
        self.stats.dropped_bytes = self.stats.dropped_bytes.saturating_add(count_u32(count));
    }
}

fn count_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}
