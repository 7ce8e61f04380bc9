//! The shipped weights files survive corruption checks: any single-byte change is rejected.

use policy_core::{DecodeError, Model};

fn read(name: &str) -> Vec<u8> {
    std::fs::read(format!("{}/../weights/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Positions to corrupt: every byte of the framing and header, then a fixed stride through
/// the weights (exhaustive coverage is in policy-core's tests on a small file).
fn positions(len: usize) -> impl Iterator<Item = usize> {
    (0..256.min(len)).chain((256..len).step_by(len / 500 + 1)).chain(len.saturating_sub(8)..len)
}

#[test]
fn single_byte_corruptions_of_shipped_files_are_rejected() {
    for name in ["example-random-f32.postcard", "example-random-int8.postcard"] {
        let file = read(name);
        let original = Model::from_bytes(&file).unwrap();
        let mut checked = 0;
        for position in positions(file.len()) {
            let mut bad = file.clone();
            bad[position] ^= 0x5A;
            match Model::from_bytes(&bad) {
                Ok(model) => assert_eq!(model, original, "{name}: byte {position} decoded differently"),
                Err(DecodeError::ChecksumMismatch { .. })
                | Err(DecodeError::BadMagic { .. })
                | Err(DecodeError::UnsupportedVersion { .. })
                | Err(DecodeError::Truncated { .. })
                | Err(DecodeError::TrailingBytes { .. })
                | Err(DecodeError::Malformed { .. }) => checked += 1,
                Err(other) => {
                    panic!("{name}: byte {position}: a corrupted file reached validation: {other:?}")
                }
            }
        }
        assert!(checked > 700, "{name}: {checked}");
    }
}

#[test]
fn shipped_files_describe_the_paper_network() {
    for (name, numeric) in [
        ("example-random-f32.postcard", policy_core::NumericKind::F32),
        ("example-random-int8.postcard", policy_core::NumericKind::Int8),
    ] {
        let file = read(name);
        let model = Model::from_bytes(&file).unwrap();
        let header = model.header();
        assert_eq!(header.numeric, numeric);
        assert_eq!(header.layer_sizes.as_slice(), &[38, 1000, 300, 100, 2]);
        assert_eq!(header.observation, policy_core::ObsConfig::PAPER);
        assert_eq!(model.macs(), 38 * 1000 + 1000 * 300 + 300 * 100 + 100 * 2);
        assert_eq!(header.provenance.model, "example-random");
        assert_eq!(header.provenance.seed, 1);
        assert_eq!(
            header.provenance.git_commit.len(),
            40,
            "a full commit hash: {}",
            header.provenance.git_commit
        );
    }
}
