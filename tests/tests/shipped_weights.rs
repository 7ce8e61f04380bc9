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
        "c1000+CPO-f32.postcard",
        "c1000+CPO-int8.postcard",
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

/// The two trained policies shipped: the default (the building recipe) and the paper's
/// c1000+CPO at 450 iterations, each as f32 and int8 exports of one checkpoint.
#[test]
fn the_shipped_policies_are_trained_paper_networks_with_the_il_action_ranges() {
    for (prefix, model_name, iterations) in
        [("default", "c1000+CPO_buildings", 1000), ("c1000+CPO", "c1000+CPO", 450)]
    {
        let f32_file = read(&format!("{prefix}-f32.postcard"));
        let int8_file = read(&format!("{prefix}-int8.postcard"));
        let (f, q) = (Model::from_bytes(&f32_file).unwrap(), Model::from_bytes(&int8_file).unwrap());
        for (model, numeric) in [(&f, policy_core::NumericKind::F32), (&q, policy_core::NumericKind::Int8)] {
            let h = model.header();
            assert_eq!(h.numeric, numeric);
            assert_eq!(h.layer_sizes.as_slice(), &[38, 1000, 300, 100, 2]);
            assert_eq!(h.observation, policy_core::ObsConfig::PAPER);
            assert_eq!(h.actions, trainer::architecture::IL_ACTIONS, "RL from IL keeps the IL ranges");
            assert_eq!(h.provenance.model, model_name);
            assert!(h.provenance.recipe.contains("Cpo") && h.provenance.recipe.contains("il.postcard"));
            assert_eq!(h.provenance.iterations, iterations);
            assert_eq!(h.provenance.git_commit.len(), 40, "{}", h.provenance.git_commit);
        }
        assert_eq!(f.header().provenance, q.header().provenance, "{prefix}: both exports of one checkpoint");
    }
}

/// The evaluation the shipped default's claims rest on (weights/MANIFEST.md): `trainer eval`
/// of `default-int8.postcard` on all 100 fixed pairs of maze and clutter.
const DEFAULT_EVALUATION: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO_buildings/eval-int8.json");

/// Bounds that episodes drawn from maps with outcome rates `rates` (one per map, `per_map`
/// episodes each) stay within with 99.7% probability: mean -/+ 3 binomial standard
/// deviations of the total, as a share of all episodes.
fn three_sigma(rates: &[f64], per_map: usize) -> (f64, f64) {
    let n = per_map as f64;
    let mean: f64 = rates.iter().map(|p| n * p).sum();
    let sd = rates.iter().map(|p| n * p * (1.0 - p)).sum::<f64>().sqrt();
    let total = n * rates.len() as f64;
    ((mean - 3.0 * sd) / total, (mean + 3.0 * sd) / total)
}

/// The shipped default is the policy its evaluation record says: on the first 20 fixed pairs
/// of maze and clutter, its success and crash shares are those of the recorded evaluation on
/// all 100, within the sampling noise of 20 of 100 pairs; the untrained example crashes.
#[test]
fn the_default_policy_navigates_the_test_maps_as_its_evaluation_record_says() {
    use navsim::evaluation::Summary;
    use navsim::sim::env::EpisodeConfig;
    use trainer::eval::{Driver, evaluate_map};
    const PAIRS: usize = 20;
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(DEFAULT_EVALUATION).unwrap()).unwrap();
    let rate = |map: &str, outcome: &str| record["maps"][map][outcome].as_f64().unwrap();
    let maps = ["maze", "clutter"];
    let success = three_sigma(&maps.map(|m| rate(m, "success")), PAIRS);
    let crash = three_sigma(&maps.map(|m| rate(m, "crash")), PAIRS);
    for name in ["default-int8.postcard", "example-random-int8.postcard"] {
        let file = read(name);
        let policy = policy_core::Policy::from_bytes(&file).unwrap();
        let mut episodes = Vec::new();
        for map in maps {
            let world = navsim::maps::resolve_world(map).unwrap();
            let pairs = navsim::pairs::evaluation_set(map, &world).unwrap();
            episodes.extend(evaluate_map(
                Driver::Policy { policy: &policy, layers: None },
                world,
                &pairs[..PAIRS],
                EpisodeConfig::evaluation(),
                None,
            ));
        }
        let r = Summary::of(&episodes);
        println!("{name}: success {:.2}, timeout {:.2}, crash {:.2}", r.success, r.timeout, r.crash);
        if name.starts_with("default") {
            println!("  recorded: success in {success:.3?}, crash in {crash:.3?} (3 sigma)");
            assert!(r.success >= success.0 && r.success <= success.1, "{name}: {r:?}");
            assert!(r.crash <= crash.1, "{name}: {r:?}");
        } else {
            assert!(r.success < 0.1, "the untrained example: {r:?}");
        }
    }
}
