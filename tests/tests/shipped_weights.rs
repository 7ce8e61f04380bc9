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
    for name in [
        "example-random-f32.postcard",
        "example-random-int8.postcard",
        "default-f32.postcard",
        "default-int8.postcard",
    ] {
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

#[test]
fn the_default_policy_is_the_trained_c1000_cpo_network_with_the_il_action_ranges() {
    let (f32_file, int8_file) = (read("default-f32.postcard"), read("default-int8.postcard"));
    let (f, q) = (Model::from_bytes(&f32_file).unwrap(), Model::from_bytes(&int8_file).unwrap());
    for (model, numeric) in [(&f, policy_core::NumericKind::F32), (&q, policy_core::NumericKind::Int8)] {
        let h = model.header();
        assert_eq!(h.numeric, numeric);
        assert_eq!(h.layer_sizes.as_slice(), &[38, 1000, 300, 100, 2]);
        assert_eq!(h.observation, policy_core::ObsConfig::PAPER);
        assert_eq!(h.actions, trainer::il::IL_ACTIONS, "RL from IL keeps the IL ranges");
        assert_eq!(h.provenance.model, "c1000+CPO");
        assert!(h.provenance.recipe.contains("Cpo") && h.provenance.recipe.contains("il.postcard"));
        assert!(h.provenance.iterations > 0);
        assert_eq!(h.provenance.git_commit.len(), 40, "{}", h.provenance.git_commit);
    }
    assert_eq!(f.header().provenance, q.header().provenance, "both exports of the same checkpoint");
}

/// The shipped default is a trained policy: on the first 20 fixed pairs of each test map it
/// reaches the target far more often than the untrained example, which crashes everywhere.
#[test]
fn the_default_policy_navigates_the_test_maps() {
    use navsim::sim::env::EpisodeConfig;
    use trainer::eval::{evaluate_map, summarise};
    for (name, minimum) in [("default-int8.postcard", 0.4), ("example-random-int8.postcard", 0.0)] {
        let file = read(name);
        let policy = policy_core::Policy::from_bytes(&file).unwrap();
        let mut episodes = Vec::new();
        for map in ["maze", "clutter"] {
            let world = navsim::maps::resolve_world(map).unwrap();
            let pairs = navsim::pairs::evaluation_set(map, &world).unwrap();
            episodes.extend(evaluate_map(&policy, world, &pairs[..20], EpisodeConfig::evaluation(), None));
        }
        let r = summarise(&episodes);
        println!("{name}: success {:.2}, timeout {:.2}, crash {:.2}", r.success, r.timeout, r.crash);
        if minimum > 0.0 {
            assert!(r.success >= minimum, "{name}: {r:?}");
            assert!(r.crash <= 0.2, "{name}: {r:?}");
        } else {
            assert!(r.success < 0.1, "the untrained example: {r:?}");
        }
    }
}
