//! Every way a weights file can be wrong gets its own error; nothing panics.

// Test and benchmark code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use policy_core::crc32::crc32;
use policy_core::obs::ObsConfig;
use policy_core::quant::Requant;
use policy_core::weights::{
    ActionRange, Activation, DecodeError, EncodeError, Header, HeaderError, LayerField, LayerRecord,
    Malformation, Model, NumericKind, Part, Provenance, encode, encoded_len,
};

const PROVENANCE: Provenance<'static> =
    Provenance { model: "tiny", recipe: "test", iterations: 3, seed: 42, git_commit: "abc" };

fn header(numeric: NumericKind, sizes: &[u16]) -> Header<'static> {
    Header {
        numeric,
        layer_sizes: sizes.iter().copied().collect(),
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::V2R,
        actions: [ActionRange { lo: 0.0, hi: 1.0 }, ActionRange { lo: -1.0, hi: 1.0 }],
        input_scale: if numeric == NumericKind::F32 { 1.0 } else { 1.0 / 127.0 },
        provenance: PROVENANCE,
    }
}

fn f32_bytes(n: usize, seed: f32) -> Vec<u8> {
    (0..n).flat_map(|i| ((i as f32 * 0.37 + seed).sin() * 0.5).to_le_bytes()).collect()
}

/// A 12-4-2 f32 model (the V2R observation: 10 sectors + target).
struct Tiny {
    arrays: Vec<(Vec<u8>, Vec<u8>)>,
}

impl Tiny {
    fn new() -> Self {
        Tiny { arrays: vec![(f32_bytes(48, 0.1), f32_bytes(4, 0.2)), (f32_bytes(8, 0.3), f32_bytes(2, 0.4))] }
    }

    fn records(&self) -> Vec<LayerRecord<'_>> {
        self.arrays
            .iter()
            .map(|(w, b)| LayerRecord {
                weights: w,
                bias: b,
                weight_scales: &[],
                requant: &[],
                output_scale: 1.0,
            })
            .collect()
    }

    fn file(&self) -> Vec<u8> {
        let h = header(NumericKind::F32, &[12, 4, 2]);
        let mut out = vec![0; encoded_len(&h, &self.records()).unwrap()];
        encode(&h, &self.records(), &mut out).unwrap();
        out
    }
}

/// Rewrites the CRC trailer so that a deliberate edit passes the checksum.
fn fix_crc(file: &mut [u8]) {
    let n = file.len() - 4;
    let crc = crc32(&file[..n]);
    file[n..].copy_from_slice(&crc.to_le_bytes());
}

/// Offset of the body (after magic, version 01 and the length varint) for small test files.
fn body_offset(file: &[u8]) -> usize {
    let mut i = 5;
    while file[i] & 0x80 != 0 {
        i += 1;
    }
    i + 1
}

#[test]
fn round_trip_decodes_the_same_values() {
    let tiny = Tiny::new();
    let file = tiny.file();
    let model = Model::from_bytes(&file).unwrap();
    assert_eq!(model.header(), &header(NumericKind::F32, &[12, 4, 2]));
    assert_eq!(model.layers(), tiny.records().as_slice());
    assert_eq!(model.macs(), 12 * 4 + 4 * 2);
    assert_eq!(model.max_width(), 12);
}

#[test]
fn decoding_is_zero_copy() {
    let file = Tiny::new().file();
    let model = Model::from_bytes(&file).unwrap();
    let range = file.as_ptr_range();
    for layer in model.layers() {
        assert!(range.contains(&layer.weights.as_ptr()), "weights must borrow the file");
    }
    assert!(range.contains(&model.header().provenance.model.as_ptr()));
}

#[test]
fn every_truncation_is_reported_as_truncated() {
    let file = Tiny::new().file();
    for len in 0..file.len() {
        match Model::from_bytes(&file[..len]) {
            Err(DecodeError::Truncated { needed, available }) => {
                assert_eq!(available, len);
                assert!(needed > len, "len {len}: needed {needed}");
            }
            other => panic!("prefix of {len} bytes: {other:?}"),
        }
    }
}

#[test]
fn wrong_magic_and_version_are_distinct() {
    let mut file = Tiny::new().file();
    file[0] = b'X';
    assert_eq!(Model::from_bytes(&file), Err(DecodeError::BadMagic { found: *b"XIPW" }));
    let mut file = Tiny::new().file();
    file[4] = 4;
    assert_eq!(Model::from_bytes(&file), Err(DecodeError::UnsupportedVersion { found: 4, supported: 3 }));
    let mut file = Tiny::new().file();
    file[4] = 0;
    assert_eq!(Model::from_bytes(&file), Err(DecodeError::UnsupportedVersion { found: 0, supported: 3 }));
}

#[test]
fn every_single_byte_corruption_is_rejected_or_harmless() {
    let file = Tiny::new().file();
    let original = Model::from_bytes(&file).unwrap();
    let mut rejected = 0usize;
    for position in 0..file.len() {
        for delta in 1..=255u8 {
            let mut bad = file.clone();
            bad[position] = bad[position].wrapping_add(delta);
            match Model::from_bytes(&bad) {
                Ok(model) => assert_eq!(model, original, "byte {position} + {delta} decoded differently"),
                Err(_) => rejected += 1,
            }
        }
    }
    // CRC-32 detects every error burst of up to 32 bits, so nothing slips through.
    assert_eq!(rejected, file.len() * 255);
}

#[test]
fn trailing_bytes_after_crc_or_inside_body() {
    let mut file = Tiny::new().file();
    file.push(0);
    assert_eq!(Model::from_bytes(&file), Err(DecodeError::TrailingBytes { count: 1 }));

    // A body with one extra byte after the last layer, framed and checksummed correctly.
    let file = Tiny::new().file();
    let start = body_offset(&file);
    let mut body = file[start..file.len() - 4].to_vec();
    body.push(7);
    let mut framed = b"RIPW\x03".to_vec();
    let mut len = body.len();
    while len >= 0x80 {
        framed.push((len as u8 & 0x7F) | 0x80);
        len >>= 7;
    }
    framed.push(len as u8);
    framed.extend_from_slice(&body);
    framed.extend_from_slice(&[0; 4]);
    fix_crc(&mut framed);
    assert_eq!(Model::from_bytes(&framed), Err(DecodeError::TrailingBytes { count: 1 }));
}

#[test]
fn checksum_mismatch_names_both_values() {
    let mut file = Tiny::new().file();
    let i = file.len() - 10;
    file[i] ^= 0x01;
    match Model::from_bytes(&file) {
        Err(DecodeError::ChecksumMismatch { stored, computed }) => assert_ne!(stored, computed),
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_postcard_with_a_valid_crc() {
    let mut file = Tiny::new().file();
    let start = body_offset(&file);
    file[start] = 9; // numeric kind: no such enum variant
    fix_crc(&mut file);
    let error = Model::from_bytes(&file).unwrap_err();
    assert_eq!(error, DecodeError::Malformed { part: Part::Header, error: Malformation::InvalidValue });
    assert!(error.to_string().contains("a value its type does not allow"), "{error}");
}

fn encode_error(h: &Header<'_>, records: &[LayerRecord<'_>]) -> DecodeError {
    let mut out = vec![0; encoded_len(h, records).unwrap()];
    match encode(h, records, &mut out) {
        Err(EncodeError::Invalid(e)) => e,
        other => panic!("expected an invalid file, got {other:?}"),
    }
}

#[test]
fn inconsistent_sizes_are_caught_by_the_decoder_and_so_by_the_encoder() {
    let tiny = Tiny::new();
    let mut records = tiny.records();
    let short = vec![0u8; 4 * 47];
    records[0].weights = &short;
    assert_eq!(
        encode_error(&header(NumericKind::F32, &[12, 4, 2]), &records),
        DecodeError::InconsistentSize { layer: 0, field: LayerField::Weights, expected: 192, found: 188 }
    );
    let records = tiny.records();
    assert_eq!(
        encode_error(&header(NumericKind::F32, &[12, 5, 2]), &records),
        DecodeError::InconsistentSize { layer: 0, field: LayerField::Weights, expected: 240, found: 192 }
    );
}

#[test]
fn header_rules() {
    let tiny = Tiny::new();
    let records = tiny.records();
    let cases: Vec<(Header<'_>, HeaderError)> = vec![
        (header(NumericKind::F32, &[38, 4, 2]), HeaderError::InputWidth { expected: 12, found: 38 }),
        (header(NumericKind::F32, &[12, 4, 3]), HeaderError::OutputWidth { found: 3 }),
        (header(NumericKind::F32, &[12, 0, 2]), HeaderError::ZeroWidth { index: 1 }),
        (
            Header {
                actions: [ActionRange { lo: 1.0, hi: 1.0 }; 2],
                ..header(NumericKind::F32, &[12, 4, 2])
            },
            HeaderError::ActionRange { index: 0 },
        ),
        (Header { input_scale: 0.5, ..header(NumericKind::F32, &[12, 4, 2]) }, HeaderError::InputScale),
        (
            Header {
                observation: ObsConfig { sectors: 7, ..ObsConfig::V2R },
                ..header(NumericKind::F32, &[9, 4, 2])
            },
            HeaderError::Observation(policy_core::obs::ObsConfigError::SectorCount),
        ),
    ];
    for (h, expected) in cases {
        assert_eq!(encode_error(&h, &records), DecodeError::Header(expected), "{h:?}");
    }
    assert_eq!(
        encode(&header(NumericKind::F32, &[12, 4, 2]), &records[..1], &mut [0; 4096]),
        Err(EncodeError::LayerCount { expected: 2, found: 1 })
    );
}

#[test]
fn invalid_quantisation_parameters() {
    let h = header(NumericKind::Int8, &[12, 4, 2]);
    let w0 = vec![1u8; 48];
    let w1 = vec![1u8; 8];
    let scales = |n: usize| (0..n).flat_map(|_| 0.01f32.to_le_bytes()).collect::<Vec<u8>>();
    let good = Requant::from_real(0.25).unwrap().to_bytes();
    let requant = |n: usize, bad: Option<usize>| {
        (0..n)
            .flat_map(|c| if Some(c) == bad { Requant { multiplier: 12, shift: 0 }.to_bytes() } else { good })
            .collect::<Vec<u8>>()
    };
    let (s4, s2) = (scales(4), scales(2));
    let (bias4, bias2) = (vec![0u8; 16], vec![0u8; 8]);
    let (r4_bad, r2) = (requant(4, Some(2)), requant(2, None));
    let records = [
        LayerRecord {
            weights: &w0,
            bias: &bias4,
            weight_scales: &s4,
            requant: &r4_bad,
            output_scale: 1.0 / 127.0,
        },
        LayerRecord {
            weights: &w1,
            bias: &bias2,
            weight_scales: &s2,
            requant: &r2,
            output_scale: 1.0 / 32768.0,
        },
    ];
    assert_eq!(encode_error(&h, &records), DecodeError::InvalidQuantisation { layer: 0, channel: 2 });
    let r4 = requant(4, None);
    let records = [LayerRecord { requant: &r4, output_scale: 0.0, ..records[0] }, records[1]];
    assert_eq!(
        encode_error(&h, &records),
        DecodeError::InvalidQuantisation { layer: 0, channel: usize::MAX }
    );
    // A hidden tanh layer at version 1's scale in a version 2 file (FORMAT.md §5); the output
    // layer's scale is not tied to the version.
    let records = [LayerRecord { output_scale: 1.0 / 128.0, ..records[0] }, records[1]];
    assert_eq!(
        encode_error(&h, &records),
        DecodeError::InvalidQuantisation { layer: 0, channel: usize::MAX }
    );
    let good = [
        LayerRecord { output_scale: 1.0 / 127.0, ..records[0] },
        LayerRecord { output_scale: 0.5, ..records[1] },
    ];
    let mut file = vec![0u8; 4096];
    let len = encode(&h, &good, &mut file).unwrap();
    assert!(Model::from_bytes(&file[..len]).is_ok());
}

#[test]
fn buffer_too_small_is_reported() {
    let tiny = Tiny::new();
    let h = header(NumericKind::F32, &[12, 4, 2]);
    let needed = encoded_len(&h, &tiny.records()).unwrap();
    assert_eq!(
        encode(&h, &tiny.records(), &mut vec![0; needed - 1]),
        Err(EncodeError::BufferTooSmall { needed, available: needed - 1 })
    );
}
