//! MCAP recordings (`navsim::record`) read back: by the Rust `mcap` reader on every test run,
//! and by Foxglove's Python `mcap` package (an independent implementation of the format) where
//! CI has installed it, each checked against what the simulator did.

use navsim::pairs::evaluation_set;
use navsim::rollout::{Recording, run_policy};
use navsim::sim::LaserSpec;
use navsim::sim::env::{Env, EpisodeConfig};
use policy_core::Policy;
use policy_core::robot::PERIOD_MS;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const POLICY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-int8.postcard");

/// Records the first two clutter episodes of the default policy; returns the file and what
/// the simulator did (the checker's expectations).
fn record(dir: &Path) -> (PathBuf, Value) {
    let world = navsim::maps::resolve_world("clutter").unwrap();
    let pairs = evaluation_set("clutter", &world).unwrap();
    let bytes = std::fs::read(POLICY).unwrap();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let laser = LaserSpec::UTM30LX;
    let path = dir.join("run.mcap");
    let mut recording = Recording::create(&path, &laser).unwrap();
    let mut env = Env::new(Arc::new(vec![world.clone()]), EpisodeConfig::evaluation(), 0);
    let mut episodes = Vec::new();
    for &pair in &pairs[..2] {
        let run = run_policy(&policy, &mut env, pair, None, Some(&mut recording));
        // The simulator's own scan from the start pose, cast again.
        let mut first = vec![0.0f32; laser.beams];
        laser.scan(world.caster(), pair.start, &mut first);
        let first: Vec<Value> =
            first.iter().map(|&r| if r.is_finite() { json!(r) } else { Value::Null }).collect();
        episodes.push(json!({"poses": run.poses, "first_scan": first, "steps": run.commands.len()}));
    }
    recording.finish().unwrap();
    (path, json!({"period_ns": PERIOD_MS * 1_000_000, "episodes": episodes}))
}

#[test]
fn a_recording_reads_back_with_every_period_of_every_episode() {
    let dir = tempfile::tempdir().unwrap();
    let (path, expected) = record(dir.path());
    let bytes = std::fs::read(&path).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut scan_times = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.channel.message_encoding, "json");
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        if message.channel.topic == "/scan" {
            assert_eq!(value["ranges"].as_array().unwrap().len(), 1080);
            scan_times.push(message.log_time);
        }
        *counts.entry(message.channel.topic.clone()).or_default() += 1;
    }
    let episodes = expected["episodes"].as_array().unwrap();
    let steps: Vec<usize> = episodes.iter().map(|e| e["steps"].as_u64().unwrap() as usize).collect();
    let periods: usize = steps.iter().map(|s| s + 1).sum();
    assert_eq!(counts["/scan"], periods, "{counts:?}");
    assert_eq!(counts["/command/policy"], steps.iter().sum::<usize>(), "{counts:?}");
    assert_eq!((counts["/map"], counts["/episode"]), (2, 2), "{counts:?}");
    // 200 ms apart within the first episode, on the simulated clock from 0.
    assert_eq!(scan_times[0], 0);
    assert!(scan_times[..=steps[0]].windows(2).all(|w| w[1] - w[0] == PERIOD_MS * 1_000_000));
}

/// The same recording through Foxglove's Python reader: `.ci/run` installs the `mcap` package
/// in a virtual environment and passes its interpreter in `RINAV_MCAP_PYTHON`.
#[test]
#[ignore = "needs the mcap Python package: .ci/run installs it and runs this with --include-ignored"]
fn foxglove_s_python_reader_finds_the_simulator_s_poses_times_and_scans() {
    let python = std::env::var("RINAV_MCAP_PYTHON")
        .expect("RINAV_MCAP_PYTHON: the Python that has the mcap package (.ci/install-mcap-reader.sh)");
    let dir = tempfile::tempdir().unwrap();
    let (path, expected) = record(dir.path());
    let expected_path = dir.path().join("expected.json");
    std::fs::write(&expected_path, expected.to_string()).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/mcap/check_recording.py");
    let output =
        std::process::Command::new(python).arg(script).arg(&path).arg(&expected_path).output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success() && stdout.ends_with("OK\n"), "{stdout}");
}

#[test]
fn a_sil_run_records_every_control_cycle_of_the_firmware_s_controller() {
    use firmware_sim::sil::report;
    use firmware_sim::sil::run::SilConfig;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sil.mcap");
    let bytes = std::fs::read(POLICY).unwrap();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let mut recording = Recording::create(&path, &LaserSpec::UTM30LX).unwrap();
    let maps = ["clutter".to_string()];
    let r = report::run(&policy, &maps, 1, SilConfig::default(), Some(&mut recording)).unwrap();
    recording.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut states = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/controller" {
            let status: Value = serde_json::from_slice(&message.data).unwrap();
            states.push(status["state"].as_str().unwrap().to_string());
        }
        *counts.entry(message.channel.topic.clone()).or_default() += 1;
    }
    // Every cycle and the end of the episode.
    let cycles = r.timing.cycles as u64;
    assert_eq!(counts["/scan"], cycles + 1, "{counts:?}");
    assert_eq!(counts["/episode"], 1);
    let end = if r.evaluation.overall.success == 1.0 { "success" } else { "not success" };
    assert_eq!(states.last().map(String::as_str), Some(end), "{states:?}");
    assert!(states[..states.len() - 1].iter().all(|s| s == "driving" || s == "safety_stop"), "{states:?}");
}
