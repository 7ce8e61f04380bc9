//! SCIP 2.0: commands and the reply decoder, against byte vectors derived by hand from the
//! specification and against an independent encoder written here from the reference
//! `docs/scip2.md` ("ref. §N": §2.3, §3, §5.2-§5.4), plus deterministic fuzzing: no byte
//! sequence may panic, and the decoder must come back on the next valid reply after any error.

// Test code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use policy_core::obs::{ObsConfig, Target, observe};
use scip2::{
    AFRT, BEAMS, Command, CommandError, DecodeError, Decoder, Encoding, Event, Line, MAX_COMMAND_LEN, Repeat,
    ScanCommand, ScanRange, StreamInfo,
};

// ---------------------------------------------------------------------------------------------
// An independent encoder: the simplest thing that follows the reference, sharing no code with
// the crate.

/// Check character: the byte sum modulo 64, plus '0' (ref. §2.3).
fn sum(chars: &[u8]) -> u8 {
    let total: u32 = chars.iter().map(|&c| u32::from(c)).sum();
    (total % 64) as u8 + b'0'
}

/// `value` in `width` characters of 6 bits, most significant first, each + '0' (ref. §3).
fn enc(value: u32, width: usize) -> Vec<u8> {
    (0..width).rev().map(|i| ((value >> (6 * i)) & 63) as u8 + b'0').collect()
}

/// A line with its check character and LF.
fn checked_line(chars: &[u8]) -> Vec<u8> {
    let mut line = chars.to_vec();
    line.push(sum(chars));
    line.push(b'\n');
    line
}

/// A complete scan reply: echo, status, timestamp, 64-character blocks, empty line.
fn scan_reply(echo: &str, status: &str, timestamp: u32, values: &[u32], width: usize) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(echo.as_bytes());
    out.push(b'\n');
    out.extend(checked_line(status.as_bytes()));
    out.extend(checked_line(&enc(timestamp, 4)));
    let data: Vec<u8> = values.iter().flat_map(|&v| enc(v, width)).collect();
    for block in data.chunks(64) {
        out.extend(checked_line(block));
    }
    out.push(b'\n');
    out
}

/// The documented mapping, restated: 1 -> +inf, DMIN..=DMAX -> metres, anything else NaN.
fn metres(mm: u32) -> f32 {
    match mm {
        1 => f32::INFINITY,
        23..=60_000 => mm as f32 / 1000.0,
        _ => f32::NAN,
    }
}

/// A full-scan pattern that exercises every class of value, including all error codes.
fn pattern(step: usize, salt: u32) -> u32 {
    match step % 13 {
        0 => 1,
        1 => 2 + (step as u32 / 13) % 4, // codes 2..=5
        2 => 0,
        3 => 22,
        4 => 23,
        5 => 60_000,
        6 => 60_001,
        7 => 262_143,
        _ => 23 + (step as u32 * 7919 + salt * 104_729) % 59_978,
    }
}

// ---------------------------------------------------------------------------------------------
// Collecting what the decoder reports.

#[derive(Clone, Debug, PartialEq)]
enum Got {
    Scan {
        command: ScanCommand,
        start: u16,
        end: u16,
        cluster: u8,
        stream: Option<StreamInfo>,
        timestamp_ms: u32,
        /// Bit patterns, so that NaN compares equal to NaN.
        ranges: Vec<u32>,
    },
    Reply {
        echo: Vec<u8>,
        status: Vec<u8>,
    },
    Error(DecodeError),
}

impl Got {
    fn from(result: Result<Event<'_>, DecodeError>) -> Got {
        match result {
            Ok(Event::Scan(scan)) => Got::Scan {
                command: scan.command,
                start: scan.start_step,
                end: scan.end_step,
                cluster: scan.cluster,
                stream: scan.stream,
                timestamp_ms: scan.timestamp_ms,
                ranges: scan.ranges.iter().map(|r| r.to_bits()).collect(),
            },
            Ok(Event::Reply(reply)) => {
                Got::Reply { echo: reply.echo().to_vec(), status: reply.status().to_vec() }
            }
            Err(error) => Got::Error(error),
        }
    }

    fn is_scan(&self) -> bool {
        matches!(self, Got::Scan { .. })
    }
}

fn scan(
    command: ScanCommand,
    (start, end, cluster): (u16, u16, u8),
    stream: Option<StreamInfo>,
    timestamp_ms: u32,
    mm: &[u32],
) -> Got {
    Got::Scan {
        command,
        start,
        end,
        cluster,
        stream,
        timestamp_ms,
        ranges: mm.iter().map(|&v| metres(v).to_bits()).collect(),
    }
}

fn reply(echo: &str, status: &str) -> Got {
    Got::Reply { echo: echo.as_bytes().to_vec(), status: status.as_bytes().to_vec() }
}

fn err(error: DecodeError) -> Got {
    Got::Error(error)
}

/// Feeds slices through `push`, as a driver's read loop would.
fn run(decoder: &mut Decoder, mut bytes: &[u8]) -> Vec<Got> {
    let mut got = Vec::new();
    while !bytes.is_empty() {
        let (used, event) = decoder.push(bytes);
        assert!(used >= 1 && used <= bytes.len());
        if let Some(event) = event {
            got.push(Got::from(event));
        }
        bytes = &bytes[used..];
    }
    got
}

fn run_bytewise(decoder: &mut Decoder, bytes: &[u8]) -> Vec<Got> {
    bytes.iter().filter_map(|&b| decoder.push_byte(b).map(Got::from)).collect()
}

/// Decodes `bytes` from a fresh decoder, slice-wise and byte-wise, which must agree.
fn decode_all(bytes: &[u8]) -> Vec<Got> {
    let by_slices = run(&mut Decoder::new(), bytes);
    let by_bytes = run_bytewise(&mut Decoder::new(), bytes);
    assert_eq!(by_slices, by_bytes);
    by_slices
}

fn cat(parts: &[&[u8]]) -> Vec<u8> {
    parts.concat()
}

/// Deterministic LCG (Knuth's MMIX constants), top bits out.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 33) as u32
    }

    fn below(&mut self, n: usize) -> usize {
        self.next() as usize % n
    }
}

// ---------------------------------------------------------------------------------------------
// Hand-built vectors (every check character derived in the comments).

// Values: 1234 mm = "0CB" (the spec's 2-character "CB" with a leading 0 group), 5432 mm = "1Dh"
// (SPEC p.7), 1 = "001" (error code 1).
// Data "0CB1Dh001": 0x30+0x43+0x42+0x31+0x44+0x68+0x30+0x30+0x31 = 0x223; & 0x3F = 0x23; + 0x30 =
// 0x53 'S'.
// Timestamp "m2@0" = 16,000,000 ms (SPEC p.8): 0x6D+0x32+0x40+0x30 = 0x10F; & 0x3F = 0x0F;
// + 0x30 = 0x3F '?'.
// Status "00": 0x30+0x30 = 0x60; & 0x3F = 0x20; + 0x30 = 0x50 'P'.
const GD_3: &[u8] = b"GD0540054201\n00P\nm2@0?\n0CB1Dh001S\n\n";

fn gd_3_scan() -> Got {
    scan(ScanCommand::Gd, (540, 542, 1), None, 16_000_000, &[1234, 5432, 1])
}

#[test]
fn hand_built_gd_reply() {
    assert_eq!(decode_all(GD_3), [gd_3_scan()]);
    let mut decoder = Decoder::new();
    let (used, event) = decoder.push(GD_3);
    assert_eq!(used, GD_3.len());
    let Some(Ok(Event::Scan(scan))) = event else { panic!("{event:?}") };
    assert_eq!(scan.ranges, [1.234, 5.432, f32::INFINITY]);
    assert_eq!(scan.beams(), None, "not a full scan");
    assert!(decoder.is_idle());
}

#[test]
fn hand_built_gs_reply_uses_two_characters() {
    // "CB" = 1234 (SPEC p.6), "05" = 5 (error code 5), "oo" = 4095, the 2-character maximum.
    // Data "CB05oo": 0x43+0x42+0x30+0x35+0x6F+0x6F = 0x1C8; & 0x3F = 0x08; + 0x30 = 0x38 '8'.
    let got = decode_all(b"GS0540054201\n00P\nm2@0?\nCB05oo8\n\n");
    assert_eq!(got, [scan(ScanCommand::Gs, (540, 542, 1), None, 16_000_000, &[1234, 5, 4095])]);
}

#[test]
fn md_acknowledgement_then_scan_messages_count_down() {
    // The acknowledgement echoes the requested 2 scans, then each message the scans still to
    // come (ref. §5.3). Status "99": 0x39+0x39 = 0x72; & 0x3F = 0x32; + 0x30 = 0x62 'b'.
    let bytes = cat(&[
        b"MD0540054201002\n00P\n\n",
        b"MD0540054201001\n99b\nm2@0?\n0CB1Dh001S\n\n",
        b"MD0540054201000\n99b\nm2@0?\n0CB1Dh001S\n\n",
    ]);
    let message = |remaining| {
        scan(
            ScanCommand::Md,
            (540, 542, 1),
            Some(StreamInfo { interval: 0, remaining }),
            16_000_000,
            &[1234, 5432, 1],
        )
    };
    assert_eq!(decode_all(&bytes), [reply("MD0540054201002", "00"), message(1), message(0)]);
}

#[test]
fn value_split_across_two_blocks() {
    // 22 steps of 3 characters = 66: block 0 holds 21 values of "1Dh" and the first character
    // of value 21 ("0CB"), block 1 its other two.
    // Block 0: 21 * (0x31+0x44+0x68) + 0x30 = 21 * 221 + 48 = 4689 = 73 * 64 + 17; 17 + 0x30 =
    // 0x41 'A'. Block 1 "CB": 0x43+0x42 = 0x85 = 2 * 64 + 5; 5 + 0x30 = 0x35 '5'.
    let block0 = format!("{}0A\n", "1Dh".repeat(21));
    let bytes = cat(&[b"GD0000002101\n00P\nm2@0?\n", block0.as_bytes(), b"CB5\n\n"]);
    let mut mm = vec![5432; 21];
    mm.push(1234);
    assert_eq!(decode_all(&bytes), [scan(ScanCommand::Gd, (0, 21, 1), None, 16_000_000, &mm)]);
    // The same split, checked against the independent encoder.
    assert_eq!(bytes, scan_reply("GD0000002101", "00", 16_000_000, &mm, 3));
}

#[test]
fn replies_without_scans_are_reported_with_their_status() {
    // The UTM-30LX's PP reply, verbatim from a real sensor (ref. §6): its payload is skipped.
    let pp = b"PP\n00P\nMODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.);U\nDMIN:23;7\nDMAX:60000;J\nARES:1440;^\n\
AMIN:0;?\nAMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U\n\n";
    // SCIP2.0 answers with a one-character status and no check character (SPEC p.3).
    // BM with the laser already on: "02": 0x30+0x32 = 0x62; & 0x3F = 0x22; + 0x30 = 'R'.
    let bytes = cat(&[pp, b"SCIP2.0\n0\n\n", b"BM\n02R\n\n", b"QT\n00P\n\n", b"TM2;x\n03S\n\n"]);
    assert_eq!(
        decode_all(&bytes),
        [
            reply("PP", "00"),
            reply("SCIP2.0", "0"),
            reply("BM", "02"),
            reply("QT", "00"),
            reply("TM2;x", "03")
        ]
    );
    let mut decoder = Decoder::new();
    let (_, event) = decoder.push(b"BM\n02R\n\n");
    let Some(Ok(Event::Reply(bm))) = event else { panic!() };
    assert!(!bm.is_ok());
    let (_, event) = decoder.push(b"RS\n00P\n\n");
    let Some(Ok(Event::Reply(rs))) = event else { panic!() };
    assert!(rs.is_ok() && rs.echo() == b"RS");
    // A wrong check character on another command's status is still an error.
    assert_eq!(
        decode_all(b"QT\n00Q\n\n"),
        [err(DecodeError::Checksum { line: Line::Status, expected: b'P', found: b'Q' })]
    );
}

// ---------------------------------------------------------------------------------------------
// Full scans from the independent encoder.

fn full_values(salt: u32) -> Vec<u32> {
    (0..=1080).map(|step| pattern(step, salt)).collect()
}

#[test]
fn full_md_scan_spans_51_blocks() {
    let mm = full_values(1);
    let bytes = scan_reply("MD0000108001099", "99", 4_821_609, &mm, 3);
    // Ref. §5.4: 1081 * 3 = 3243 characters = 50 blocks of 64 + one of 43; 3372 bytes in all.
    assert_eq!(bytes.len(), 3372);
    let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
    assert_eq!(lines.len(), 3 + 51 + 2); // echo, status, timestamp, 51 blocks, empty, after the last LF
    assert!(lines[3..53].iter().all(|l| l.len() == 65));
    assert_eq!(lines[53].len(), 44);

    let stream = Some(StreamInfo { interval: 0, remaining: 99 });
    assert_eq!(decode_all(&bytes), [scan(ScanCommand::Md, (0, 1080, 1), stream, 4_821_609, &mm)]);

    let mut decoder = Decoder::new();
    let (used, event) = decoder.push(&bytes);
    assert_eq!(used, bytes.len());
    let Some(Ok(Event::Scan(scan))) = event else { panic!("{event:?}") };
    assert_eq!(scan.ranges.len(), 1081);
    let beams = scan.beams().unwrap();
    assert_eq!(beams.len(), BEAMS);
    // Beam i is step i: the front step AFRT = 540 is beam 540.
    for (i, (&beam, &raw)) in beams.iter().zip(&mm).enumerate() {
        assert_eq!(beam.to_bits(), metres(raw).to_bits(), "beam {i}");
    }
    assert_eq!(beams[usize::from(AFRT)].to_bits(), metres(mm[540]).to_bits());
}

#[test]
fn full_gd_scan_feeds_the_observation_pipeline() {
    let mm = full_values(2);
    let bytes = scan_reply("GD0000108001", "00", 0, &mm, 3);
    assert_eq!(bytes.len(), 3369); // ref. §5.4
    let mut decoder = Decoder::new();
    let (_, event) = decoder.push(&bytes);
    let Some(Ok(Event::Scan(scan))) = event else { panic!("{event:?}") };
    let beams = scan.beams().unwrap();
    let mut out = [0.0f32; 38];
    let report =
        observe(&ObsConfig::PAPER, beams, Target { x: 1.0, y: 0.0 }, policy_core::Action::STOP, &mut out)
            .unwrap();
    // In the pooled beams 180..900, code 1 is a no-return, every other code and out-of-range
    // value an invalid beam (an obstacle at 0 m).
    let pooled = &mm[180..900];
    let no_return = pooled.iter().filter(|&&v| v == 1).count();
    let invalid = pooled.iter().filter(|&&v| v != 1 && !(23..=60_000).contains(&v)).count();
    assert!(no_return > 0 && invalid > 0);
    assert_eq!(usize::from(report.no_return_beams), no_return);
    assert_eq!(usize::from(report.invalid_beams), invalid);
    // Requesting steps 0..=1079 gives the same beams.
    let short = scan_reply("GD0000107901", "00", 0, &mm[..1080], 3);
    let mut decoder = Decoder::new();
    let (_, event) = decoder.push(&short);
    let Some(Ok(Event::Scan(short_scan))) = event else { panic!() };
    let short_bits: Vec<u32> = short_scan.beams().unwrap().iter().map(|r| r.to_bits()).collect();
    let full_bits: Vec<u32> = mm[..1080].iter().map(|&v| metres(v).to_bits()).collect();
    assert_eq!(short_bits, full_bits);
}

#[test]
fn full_ms_scan_uses_two_characters() {
    let mm: Vec<u32> = full_values(3).into_iter().map(|v| v.min(4095)).collect();
    let bytes = scan_reply("MS0000108001203", "99", 77, &mm, 2);
    let stream = Some(StreamInfo { interval: 2, remaining: 3 });
    assert_eq!(decode_all(&bytes), [scan(ScanCommand::Ms, (0, 1080, 1), stream, 77, &mm)]);
}

#[test]
fn two_scans_back_to_back() {
    let first = full_values(4);
    let second = full_values(5);
    let bytes = cat(&[
        &scan_reply("MD0000108001001", "99", 1000, &first, 3),
        &scan_reply("MD0000108001000", "99", 1025, &second, 3),
    ]);
    let expected = [
        scan(ScanCommand::Md, (0, 1080, 1), Some(StreamInfo { interval: 0, remaining: 1 }), 1000, &first),
        scan(ScanCommand::Md, (0, 1080, 1), Some(StreamInfo { interval: 0, remaining: 0 }), 1025, &second),
    ];
    assert_eq!(decode_all(&bytes), expected);
    // Any split into reads gives the same result.
    let mut rng = Lcg(7);
    for _ in 0..20 {
        let mut decoder = Decoder::new();
        let mut got = Vec::new();
        let mut rest = &bytes[..];
        while !rest.is_empty() {
            let n = 1 + rng.below(300).min(rest.len() - 1);
            let mut chunk = &rest[..n];
            while !chunk.is_empty() {
                let (used, event) = decoder.push(chunk);
                if let Some(event) = event {
                    got.push(Got::from(event));
                }
                chunk = &chunk[used..];
            }
            rest = &rest[n..];
        }
        assert_eq!(got, expected);
    }
}

#[test]
fn cluster_count_sets_the_value_count() {
    // Steps 0..=10 in groups of 3: 11 / 3 -> 3 or 4 values (ref. §5.1 leaves it open).
    for count in [3, 4] {
        let mm = vec![1000; count];
        let bytes = scan_reply("GD0000001003", "00", 5, &mm, 3);
        assert_eq!(decode_all(&bytes), [scan(ScanCommand::Gd, (0, 10, 3), None, 5, &mm)]);
    }
    let two = scan_reply("GD0000001003", "00", 5, &[1000; 2], 3);
    assert_eq!(decode_all(&two), [err(DecodeError::TooFewValues { min: 3, found: 2 })]);
    let five = scan_reply("GD0000001003", "00", 5, &[1000; 5], 3);
    assert_eq!(decode_all(&five), [err(DecodeError::TooManyValues { max: 4 })]);
    // Cluster 00 means no grouping: exactly one value per step.
    let mm = [100, 200, 300, 400, 500];
    assert_eq!(
        decode_all(&scan_reply("GD0000000400", "00", 5, &mm, 3)),
        [scan(ScanCommand::Gd, (0, 4, 0), None, 5, &mm)]
    );
    assert_eq!(
        decode_all(&scan_reply("GD0000000400", "00", 5, &mm[..4], 3)),
        [err(DecodeError::TooFewValues { min: 5, found: 4 })]
    );
    // A full scan in groups of 3 (361 values, 17 blocks); clustered scans are not 1080 beams.
    let mm: Vec<u32> = (0..361).map(|i| pattern(i, 9)).collect();
    let bytes = scan_reply("MD0000108003000", "99", 9, &mm, 3);
    let mut decoder = Decoder::new();
    let (_, event) = decoder.push(&bytes);
    let Some(Ok(Event::Scan(scan))) = event else { panic!("{event:?}") };
    assert_eq!((scan.ranges.len(), scan.cluster, scan.beams()), (361, 3, None));
}

// ---------------------------------------------------------------------------------------------
// Errors, and recovery on the next valid reply.

#[test]
fn bad_checksum_in_any_block_rejects_the_scan() {
    let mm = full_values(6);
    let good = scan_reply("MD0000108001000", "99", 1, &mm, 3);
    let expected =
        scan(ScanCommand::Md, (0, 1080, 1), Some(StreamInfo { interval: 0, remaining: 0 }), 1, &mm);
    let block_start = "MD0000108001000\n99b\n".len() + 6;
    for block in 0..51usize {
        let mut bad = good.clone();
        let at = block_start + block * 66 + 10; // a data character of that block
        bad[at] = if bad[at] == b'5' { b'6' } else { b'5' };
        let sum_at = block_start + block * 66 + if block == 50 { 43 } else { 64 };
        let got = decode_all(&cat(&[&bad, &good]));
        assert_eq!(
            got,
            [
                err(DecodeError::Checksum {
                    line: Line::Data { block: block as u16 },
                    expected: sum(&bad[block_start + block * 66..sum_at]),
                    found: bad[sum_at],
                }),
                expected.clone(),
            ],
            "block {block}"
        );
    }
}

#[test]
fn every_single_byte_substitution_is_caught() {
    // 30 steps = 90 characters: a block of 64 and one of 26. Any one byte of the timestamp or
    // data lines replaced by any other byte must reject the scan: an in-alphabet substitution
    // changes the sum by 1..63 (mod 64), anything else is a framing error.
    let mm: Vec<u32> = (0..30).map(|i| pattern(i, 11)).collect();
    let good = scan_reply("GD0100012901", "00", 123_456, &mm, 3);
    let expected = scan(ScanCommand::Gd, (100, 129, 1), None, 123_456, &mm);
    assert_eq!(decode_all(&good), std::slice::from_ref(&expected));
    let first = "GD0100012901\n00P\n".len();
    let mut decoder = Decoder::new();
    let mut tried = 0;
    for at in first..good.len() - 1 {
        if good[at] == b'\n' {
            continue;
        }
        for byte in 0..=255u8 {
            if byte == good[at] {
                continue;
            }
            let mut bad = good.clone();
            bad[at] = byte;
            let got = run(&mut decoder, &bad);
            assert!(!got.is_empty() && !got.iter().any(Got::is_scan), "{at} {byte:#x}: {got:?}");
            // Recovery on the next valid reply.
            assert_eq!(
                run(&mut decoder, &cat(&[b"\n\n", &good])),
                std::slice::from_ref(&expected),
                "{at} {byte:#x}"
            );
            tried += 1;
        }
    }
    assert_eq!(tried, (5 + 65 + 27) * 255);
}

#[test]
fn invalid_characters_are_framing_errors_even_with_a_matching_sum() {
    // '~' (0x7E) in data, with the check character computed over it.
    let line = checked_line(b"0C~1Dh001");
    let bytes = cat(&[b"GD0540054201\n00P\nm2@0?\n", &line, b"\n", GD_3]);
    assert_eq!(
        decode_all(&bytes),
        [err(DecodeError::InvalidCharacter { line: Line::Data { block: 0 }, byte: b'~' }), gd_3_scan()]
    );
    // 'p' (0x70) in the timestamp: replacing '0' (0x30) adds 0x40 = 64, so the sum is still '?'.
    let bytes = cat(&[b"GD0540054201\n00P\nm2@p?\n0CB1Dh001S\n\n", GD_3]);
    assert_eq!(
        decode_all(&bytes),
        [err(DecodeError::InvalidCharacter { line: Line::Timestamp, byte: b'p' }), gd_3_scan()]
    );
}

#[test]
fn wrong_status_is_a_typed_error_with_both_characters() {
    // "10" laser off (GD without BM): 0x31+0x30 = 0x61; & 0x3F = 0x21; + 0x30 = 0x51 'Q'.
    // "0M" (UST "unstable"): 0x30+0x4D = 0x7D; & 0x3F = 0x3D; + 0x30 = 0x6D 'm'.
    // "04" MD end step out of range: 0x30+0x34 = 0x64; & 0x3F = 0x24; + 0x30 = 'T'.
    let bytes = cat(&[
        b"GD0000108001\n10Q\n\n",
        GD_3,
        b"MD0000108001000\n0Mm\nm2@0?\n0CB1Dh001S\n\n",
        b"MD0000200001000\n04T\n\n",
        b"GD0540054201\n99b\nm2@0?\n0CB1Dh001S\n\n", // 99 is for MD only
        b"GD0540054201\n00Q\nm2@0?\n0CB1Dh001S\n\n", // sum of "00" is 'P'
        GD_3,
    ]);
    assert_eq!(
        decode_all(&bytes),
        [
            err(DecodeError::Status { command: ScanCommand::Gd, status: *b"10" }),
            gd_3_scan(),
            err(DecodeError::Status { command: ScanCommand::Md, status: *b"0M" }),
            err(DecodeError::Status { command: ScanCommand::Md, status: *b"04" }),
            err(DecodeError::Status { command: ScanCommand::Gd, status: *b"99" }),
            err(DecodeError::Checksum { line: Line::Status, expected: b'P', found: b'Q' }),
            gd_3_scan(),
        ]
    );
}

#[test]
fn garbage_before_a_reply() {
    // Garbage without an LF lands in front of the echo, on the same line.
    assert_eq!(decode_all(&cat(&[b"\x00\xff\x13zz#GD", GD_3])), [gd_3_scan()]);
    // More garbage than the line buffer holds.
    let long: Vec<u8> = (0..300u32).map(|i| (i * 37 % 251) as u8).filter(|&b| b != b'\n').collect();
    assert_eq!(decode_all(&cat(&[&long, GD_3])), [gd_3_scan()]);
    // Garbage lines: reported once, then the reply.
    assert_eq!(decode_all(&cat(&[b"noise\n", GD_3])), [err(DecodeError::UnexpectedLine), gd_3_scan()]);
    assert_eq!(
        decode_all(&cat(&[b"%$\nmore noise\n\x01\n", b"QT\n00P\n\n"])),
        [err(DecodeError::UnexpectedLine), reply("QT", "00")]
    );
    // Joining a stream in the middle of a scan message: one error, then the next message.
    let mm = full_values(7);
    let message = scan_reply("MD0000108001000", "99", 3, &mm, 3);
    assert_eq!(
        decode_all(&cat(&[&message[1000..], &message])),
        [
            err(DecodeError::UnexpectedLine),
            scan(ScanCommand::Md, (0, 1080, 1), Some(StreamInfo { interval: 0, remaining: 0 }), 3, &mm)
        ]
    );
    // Stray empty lines between replies are ignored.
    assert_eq!(decode_all(&cat(&[b"\n\n\n", GD_3, b"\n", GD_3])), [gd_3_scan(), gd_3_scan()]);
}

#[test]
fn truncated_replies() {
    let mm = full_values(8);
    let message = scan_reply("MD0000108001000", "99", 3, &mm, 3);
    let expected =
        scan(ScanCommand::Md, (0, 1080, 1), Some(StreamInfo { interval: 0, remaining: 0 }), 3, &mm);
    let header = "MD0000108001000\n99b\n".len() + 6;
    // Cut after a whole block, after half a block, inside the timestamp and status lines: the
    // next echo (alone on its line or after the fragment) reports what was missing, and the
    // next message decodes.
    let cuts = [
        (header + 20 * 66, Line::Data { block: 20 }),
        (header + 5 * 66 + 30, Line::Data { block: 5 }),
        (header + 50 * 66 + 45, Line::End), // every block (the last is 43 + sum + LF), no empty line
        (header - 3, Line::Timestamp),
        (17, Line::Status),
    ];
    for (cut, missing) in cuts {
        let got = decode_all(&cat(&[&message[..cut], &message]));
        assert_eq!(got, [err(DecodeError::Truncated { missing }), expected.clone()], "cut at {cut}");
    }
    // Cut inside the echo: the fragment is garbage without an LF in front of the next echo,
    // skipped without an error.
    assert_eq!(decode_all(&cat(&[&message[..4], &message])), std::slice::from_ref(&expected));
    // The reply ends early.
    assert_eq!(decode_all(b"GD0000108001\n\n"), [err(DecodeError::Truncated { missing: Line::Status })]);
    assert_eq!(
        decode_all(b"GD0000108001\n00P\n\n"),
        [err(DecodeError::Truncated { missing: Line::Timestamp })]
    );
    let data_end = header + 48 * 66; // 48 blocks = 3072 characters = 1024 values
    assert_eq!(
        decode_all(&cat(&[&message[..data_end], b"\n"])),
        [err(DecodeError::TooFewValues { min: 1081, found: 1024 })]
    );
    let data_end = header + 50 * 66; // 3200 characters: 1066 values and 2 characters
    assert_eq!(
        decode_all(&cat(&[&message[..data_end], b"\n"])),
        [err(DecodeError::PartialValue { chars: 2 })]
    );
    // A short block that is not the last one.
    let bytes = cat(&[b"GD0540054201\n00P\nm2@0?\n0CB3\n1Dh001S\n\n", GD_3]);
    let got = decode_all(&bytes);
    assert!(matches!(got[0], Got::Error(DecodeError::Checksum { .. } | DecodeError::TooFewValues { .. })));
    assert_eq!(got[1..], [gd_3_scan()]);
    // Bytes still missing: nothing is reported, and the decoder knows it is inside a reply.
    let mut decoder = Decoder::new();
    assert_eq!(run(&mut decoder, &message[..2000]), []);
    assert!(!decoder.is_idle());
    decoder.reset();
    assert!(decoder.is_idle());
    assert_eq!(run(&mut decoder, &message), std::slice::from_ref(&expected));
    // A reply that lost its empty line, followed by the next reply.
    assert_eq!(
        decode_all(&cat(&[b"QT\n00P\n", GD_3])),
        [err(DecodeError::Truncated { missing: Line::End }), gd_3_scan()]
    );
    assert_eq!(
        decode_all(&cat(&[b"MD0000108001000\n00P\n", &message])),
        [err(DecodeError::Truncated { missing: Line::End }), expected]
    );
    // Another command's reply cut short: the next echo starts afresh.
    assert_eq!(
        decode_all(&cat(&[b"VV\n", GD_3, b"PP\n00P\nDMIN:23;7\nQT\n00P\n\n"])),
        [
            err(DecodeError::Truncated { missing: Line::Status }),
            gd_3_scan(),
            err(DecodeError::Truncated { missing: Line::End }),
            reply("QT", "00")
        ]
    );
}

#[test]
fn malformed_lines() {
    let cases: [(&[u8], DecodeError); 6] = [
        (b"GD0540054201\n000P\n\n", DecodeError::MalformedLine { line: Line::Status }),
        (b"GD0540054201\n00P\nm2@?\n\n", DecodeError::MalformedLine { line: Line::Timestamp }),
        (b"GD0540054201\n00P\nm2@0?\n0\n\n", DecodeError::MalformedLine { line: Line::Data { block: 0 } }),
        (b"GD0540054201\n00P\nm2@0?\n0CB1Dh001S\nG\n\n", DecodeError::MalformedLine { line: Line::End }),
        (
            b"GD0540054201\n00P\nm2@0?\n0CB1Dh001S\n0CB1Dh001S\n\n",
            DecodeError::MalformedLine { line: Line::End },
        ),
        (b"GD0542054001\n00P\nm2@0?\n0CB1Dh001S\n\n", DecodeError::InvalidEcho), // start > end
    ];
    for (bytes, error) in cases {
        assert_eq!(
            decode_all(&cat(&[bytes, GD_3])),
            [err(error), gd_3_scan()],
            "{:?}",
            String::from_utf8_lossy(bytes)
        );
    }
    // A data line longer than 64 characters + sum.
    let long = checked_line(&[b'0'; 66]);
    assert_eq!(
        decode_all(&cat(&[b"GD0000108001\n00P\nm2@0?\n", &long, b"\n", GD_3])),
        [err(DecodeError::MalformedLine { line: Line::Data { block: 0 } }), gd_3_scan()]
    );
}

#[test]
fn capacity_is_checked_before_any_value_is_stored() {
    let mut small = Decoder::<100>::with_capacity();
    assert_eq!(Decoder::<100>::CAPACITY, 100);
    let full = scan_reply("GD0000108001", "00", 0, &full_values(9), 3);
    let (_, event) = small.push(&full);
    assert_eq!(event, Some(Err(DecodeError::Capacity { needed: 1081, capacity: 100 })));
    let (_, event) = small.push(&full[full.len() - 1..]); // rest of the rejected reply
    assert_eq!(event, None);
    let (_, event) = small.push(GD_3);
    assert!(matches!(event, Some(Ok(Event::Scan(s))) if s.ranges == [1.234, 5.432, f32::INFINITY]));
    // A decoder can be built at compile time, e.g. for a `static`.
    const DECODER: Decoder = Decoder::new();
    assert!(DECODER.is_idle());
    assert!(core::mem::size_of::<Decoder>() < 4 * 1081 + 256);
}

#[test]
fn a_stopped_stream_may_deliver_scan_messages_before_the_qt_reply() {
    let mm = full_values(10);
    let bytes = cat(&[&scan_reply("MD0000108001000", "99", 8, &mm, 3), b"QT\n00P\n\n"]);
    let got = decode_all(&bytes);
    assert_eq!(got.len(), 2);
    assert!(got[0].is_scan());
    assert_eq!(got[1], reply("QT", "00"));
}

#[test]
fn echo_tags_are_accepted_and_kept() {
    let bytes = b"GD0540054201;robot.1\n00P\nm2@0?\n0CB1Dh001S\n\nBM;a_b\n00P\n\n";
    assert_eq!(decode_all(bytes), [gd_3_scan(), reply("BM;a_b", "00")]);
}

// ---------------------------------------------------------------------------------------------
// Commands.

fn encoded(command: Command) -> Vec<u8> {
    let mut out = [0u8; MAX_COMMAND_LEN];
    let n = command.encode(&mut out).unwrap();
    out[..n].to_vec()
}

#[test]
fn commands_encode_to_the_documented_bytes() {
    let three = Encoding::ThreeChar;
    let cases: [(Command, &[u8]); 14] = [
        (Command::Stop, b"QT\n"),
        (Command::Reset, b"RS\n"),
        (Command::Scip2, b"SCIP2.0\n"),
        (Command::LeaveTimeAdjust, b"TM2\n"),
        (Command::VersionInfo, b"VV\n"),
        (Command::SensorParameters, b"PP\n"),
        (Command::SensorState, b"II\n"),
        (Command::LaserOn, b"BM\n"),
        (Command::Single { encoding: three, range: ScanRange::FULL }, b"GD0000108001\n"),
        (Command::Single { encoding: three, range: ScanRange::BEAMS }, b"GD0000107901\n"),
        (
            Command::Single { encoding: three, range: ScanRange { start: 540, end: 540, cluster: 1 } },
            b"GD0540054001\n",
        ),
        (
            Command::Single {
                encoding: Encoding::TwoChar,
                range: ScanRange { start: 44, end: 725, cluster: 3 },
            },
            b"GS0044072503\n",
        ),
        (
            Command::Continuous { encoding: three, range: ScanRange::FULL, repeat: Repeat::UNLIMITED },
            b"MD0000108001000\n",
        ),
        (
            Command::Continuous {
                encoding: Encoding::TwoChar,
                range: ScanRange { start: 0, end: 1080, cluster: 10 },
                repeat: Repeat { interval: 9, scans: 5 },
            },
            b"MS0000108010905\n",
        ),
    ];
    for (command, bytes) in cases {
        assert_eq!(encoded(command), bytes, "{command:?}");
        assert_eq!(command.encoded_len(), Ok(bytes.len()));
    }
    assert_eq!(Command::Stop.scan_command(), None);
    assert_eq!(
        Command::Continuous { encoding: three, range: ScanRange::FULL, repeat: Repeat::UNLIMITED }
            .scan_command(),
        Some(ScanCommand::Md)
    );
}

#[test]
fn command_parameters_are_validated() {
    let single = |start, end, cluster| Command::Single {
        encoding: Encoding::ThreeChar,
        range: ScanRange { start, end, cluster },
    };
    let md = |interval, scans| Command::Continuous {
        encoding: Encoding::ThreeChar,
        range: ScanRange::FULL,
        repeat: Repeat { interval, scans },
    };
    let cases = [
        (single(0, 1081, 1), CommandError::EndOutOfRange { end: 1081, max: 1080 }),
        (single(600, 599, 1), CommandError::StartAfterEnd { start: 600, end: 599 }),
        (single(0, 1080, 100), CommandError::ClusterOutOfRange { cluster: 100 }),
        (md(10, 0), CommandError::IntervalOutOfRange { interval: 10 }),
        (md(0, 100), CommandError::ScanCountOutOfRange { scans: 100 }),
    ];
    for (command, error) in cases {
        let mut out = [0xAAu8; MAX_COMMAND_LEN];
        assert_eq!(command.encode(&mut out), Err(error), "{command:?}");
        assert_eq!(out, [0xAA; MAX_COMMAND_LEN], "nothing written");
        assert!(!error.to_string().is_empty());
    }
    let mut out = [0xAAu8; 15];
    assert_eq!(md(0, 0).encode(&mut out), Err(CommandError::BufferTooSmall { needed: 16, available: 15 }));
    assert_eq!(out, [0xAA; 15]);
    // Limits are inclusive.
    assert_eq!(encoded(single(1080, 1080, 99)), b"GD1080108099\n");
    assert_eq!(encoded(md(9, 99)), b"MD0000108001999\n");
}

#[test]
fn the_echo_of_an_encoded_command_is_recognised() {
    // The sensor echoes the command without its LF (ref. §2.2): what the driver sent is what
    // `Reply::echo` shows.
    let command = Command::Continuous {
        encoding: Encoding::ThreeChar,
        range: ScanRange::BEAMS,
        repeat: Repeat { interval: 1, scans: 3 },
    };
    let sent = encoded(command);
    let ack = cat(&[&sent, b"00P\n\n"]);
    assert_eq!(
        decode_all(&ack),
        [Got::Reply { echo: sent[..sent.len() - 1].to_vec(), status: b"00".to_vec() }]
    );
}

#[test]
fn errors_display() {
    let errors = [
        DecodeError::UnexpectedLine,
        DecodeError::Status { command: ScanCommand::Md, status: *b"0A" },
        DecodeError::Checksum { line: Line::Data { block: 3 }, expected: b'P', found: b'Q' },
        DecodeError::InvalidCharacter { line: Line::Timestamp, byte: 0x7F },
        DecodeError::MalformedLine { line: Line::End },
        DecodeError::Truncated { missing: Line::Status },
        DecodeError::InvalidEcho,
        DecodeError::Capacity { needed: 1081, capacity: 100 },
        DecodeError::TooManyValues { max: 4 },
        DecodeError::TooFewValues { min: 3, found: 2 },
        DecodeError::PartialValue { chars: 1 },
    ];
    for error in errors {
        assert!(!error.to_string().is_empty());
    }
    assert_eq!(
        DecodeError::Status { command: ScanCommand::Md, status: *b"0A" }.to_string(),
        "MD answered with status 0A"
    );
}

// ---------------------------------------------------------------------------------------------
// Fuzzing.

#[test]
fn random_bytes_never_panic_and_the_next_valid_reply_decodes() {
    // Random bytes, bytes of the protocol's alphabet and whole protocol fragments (echoes,
    // status, timestamp and data lines, some with bad sums), so that the decoder gets deep
    // into replies and through every state.
    const ALPHABET: &[u8] = b"0123456789GDMSQTB;@ohCm?\n";
    const TOKENS: [&[u8]; 20] = [
        b"GD0540054201\n00P\nm2@0?\n",
        b"MD0540054201001\n99b\nm2@0?\n",
        b"0C~1Dh001O\n",    // '~' with a matching sum
        b"0CB1Dh001001d\n", // 4 values where 3 steps allow 3
        b"GD0540054201\n",
        b"MD0540054201001\n",
        b"GS0540054201\n",
        b"QT\n",
        b"SCIP2.0\n",
        b"00P\n",
        b"99b\n",
        b"10Q\n",
        b"00Q\n",
        b"m2@0?\n",
        b"0CB1Dh001S\n",
        b"0CB1Dh001T\n",
        b"CB05oo8\n",
        b"0\n",
        b"\n",
        b"\n\n",
    ];
    let mut rng = Lcg(0x5C1B2);
    let mut decoder = Decoder::new();
    let mut kinds = std::collections::BTreeSet::new();
    let mut scans = 0;
    for round in 0..300 {
        let mut noise = Vec::new();
        while noise.len() < 2000 {
            match rng.below(8) {
                0 => noise.push(rng.next() as u8),
                1..=3 => noise.push(ALPHABET[rng.below(ALPHABET.len())]),
                _ => noise.extend_from_slice(TOKENS[rng.below(TOKENS.len())]),
            }
        }
        for got in run(&mut decoder, &noise) {
            match got {
                Got::Error(error) => {
                    kinds.insert(format!("{error:?}").split([' ', '{', '(']).next().unwrap().to_string());
                }
                Got::Scan { .. } => scans += 1,
                Got::Reply { .. } => {
                    kinds.insert("Reply".to_string());
                }
            }
        }
        // Whatever the noise left behind, the next complete scan reply decodes, with nothing
        // in between; so does another command's reply once an LF ends the noise's last line.
        match round % 3 {
            0 => {
                let got = run(&mut decoder, GD_3);
                assert_eq!(got.last(), Some(&gd_3_scan()), "round {round}: {got:?}");
            }
            1 => {
                let got = run(&mut decoder, b"\nQT\n00P\n\n");
                assert_eq!(got.last(), Some(&reply("QT", "00")), "round {round}: {got:?}");
            }
            _ => {
                // Two LFs always bring the decoder back between replies.
                let got = run(&mut decoder, b"\n\n");
                assert!(got.len() <= 2 && decoder.is_idle(), "round {round}: {got:?}");
            }
        }
    }
    // The noise reached every part of the state machine.
    for kind in [
        "Reply",
        "UnexpectedLine",
        "Status",
        "Checksum",
        "InvalidCharacter",
        "MalformedLine",
        "Truncated",
        "TooFewValues",
        "TooManyValues",
        "PartialValue",
    ] {
        assert!(kinds.contains(kind), "{kind} never seen: {kinds:?}");
    }
    assert!(scans > 0);
}

#[test]
fn mutated_streams_never_yield_a_wrong_scan() {
    let first = full_values(12);
    let second = full_values(13);
    let originals = [
        scan_reply("MD0000108001001", "99", 11, &first, 3),
        scan_reply("MD0000108001000", "99", 12, &second, 3),
    ];
    let good: Vec<(u32, Vec<u32>)> = [(11, &first), (12, &second)]
        .into_iter()
        .map(|(ts, mm)| (ts, mm.iter().map(|&v| metres(v).to_bits()).collect()))
        .collect();
    let stream = originals.concat();
    let mut rng = Lcg(42);
    let mut decoder = Decoder::new();
    let mut scans = 0;
    for _ in 0..1500 {
        let mut bytes = stream.clone();
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(bytes.len());
            match rng.below(5) {
                0 => bytes[at] = rng.next() as u8,
                1 => bytes[at] = b'0' + rng.below(64) as u8,
                2 => {
                    bytes.remove(at);
                }
                3 => bytes.insert(at, if rng.below(2) == 0 { b'\n' } else { b'0' + rng.below(64) as u8 }),
                _ => {
                    let len = rng.below(80).min(bytes.len() - at);
                    let copy = bytes[at..at + len].to_vec();
                    bytes.splice(at..at, copy);
                }
            }
        }
        for got in run(&mut decoder, &bytes) {
            if let Got::Scan { timestamp_ms, ranges, .. } = got {
                // Whatever got through is exactly one of the scans that was sent.
                assert!(good.iter().any(|(ts, r)| *ts == timestamp_ms && *r == ranges));
                scans += 1;
            }
        }
        let got = run(&mut decoder, &cat(&[b"\n\n", GD_3]));
        assert_eq!(got.last(), Some(&gd_3_scan()));
    }
    // Many mutations hit one message only: the other one still arrives.
    assert!(scans > 500, "{scans}");
}
