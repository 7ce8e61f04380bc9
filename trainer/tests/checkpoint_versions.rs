//! Checkpoints written by older versions of the trainer still resume.

use navsim::sim::domain::Domain;
use trainer::rl::checkpoint::Checkpoint;

/// The shipped default's run, written in format version 1 (before domain randomisation).
#[test]
fn the_shipped_version_1_checkpoint_migrates_with_randomisation_off_and_re_encodes_as_version_4() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO/checkpoint.bin");
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"RINAVCK1", "the shipped file is version 1");
    let old = Checkpoint::from_bytes(&bytes).unwrap();
    // What results/c1000+CPO/config.json says the run was.
    let config: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO/config.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(serde_json::to_value(&old.config.maps).unwrap(), config["maps"]);
    assert_eq!(old.config.seed, config["seed"].as_u64().unwrap());
    assert_eq!(old.config.hidden, vec![1000, 300, 100]);
    assert_eq!(old.iteration, 450);
    assert_eq!(old.config.domain, Domain::OFF);
    assert!(!old.config.end_on_crash);
    let again = Checkpoint::from_bytes(&old.to_bytes().unwrap()).unwrap();
    assert_eq!(&old.to_bytes().unwrap()[..5], b"RICK\x04");
    assert_eq!(again, old);
}

/// The shipped default's run, written in format version 3 (randomised, episodes going on after
/// stalls).
#[test]
fn the_shipped_version_3_checkpoint_migrates_with_episodes_going_on_after_stalls() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO_buildings/rl");
    let bytes = std::fs::read(format!("{dir}/checkpoint.bin")).unwrap();
    assert_eq!(&bytes[..5], b"RICK\x03", "the shipped file is version 3");
    let old = Checkpoint::from_bytes(&bytes).unwrap();
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}/config.json")).unwrap()).unwrap();
    assert_eq!(serde_json::to_value(&old.config.maps).unwrap(), config["maps"]);
    assert_eq!(serde_json::to_value(old.config.domain).unwrap(), config["domain"]);
    assert_eq!(old.iteration, 1000);
    assert!(config.get("end_on_crash").is_none() && !old.config.end_on_crash);
    let again = Checkpoint::from_bytes(&old.to_bytes().unwrap()).unwrap();
    assert_eq!(again, old);
}
