//! `firmware-sim compare --maps`: int8 against f32 on the states the f32 policy visits.

use firmware_sim::visited::visited_states;
use navsim::rollout::run_policy;
use navsim::sim::env::{Env, EpisodeConfig, target_in_robot_frame};
use serde_json::Value;
use std::process::Command;
use std::sync::Arc;

fn weights(name: &str) -> String {
    format!("{}/../weights/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// The states are those of the evaluation's own episodes (`navsim::rollout::run_policy`, an
/// independent loop): as many as its steps, each target the goal seen from that step's pose.
#[test]
fn visited_states_are_the_steps_of_the_evaluation_episodes() {
    let file = std::fs::read(weights("default-f32.postcard")).unwrap();
    let policy = policy_core::Policy::from_bytes(&file).unwrap();
    let states = visited_states(&policy, &["clutter".to_string()], 3).unwrap();
    let world = navsim::maps::resolve_world("clutter").unwrap();
    let pairs = navsim::pairs::evaluation_set("clutter", &world).unwrap();
    let mut env = Env::new(Arc::new(vec![world]), EpisodeConfig::evaluation(), 0);
    let mut expected = Vec::new();
    for pair in &pairs[..3] {
        let run = run_policy(&policy, &mut env, *pair, None, None);
        let steps = run.commands.len();
        expected.extend(run.poses[..steps].iter().map(|&pose| target_in_robot_frame(pose, pair.target)));
    }
    assert!(expected.len() > 30, "three episodes of some length: {}", expected.len());
    let targets: Vec<_> = states.iter().map(|s| s.target).collect();
    assert_eq!(targets, expected);
    assert!(states.iter().all(|s| s.scan.len() == 1080));
}

fn compare(policy: &str, reference: &str) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args([
            "compare",
            "--policy",
            policy,
            "--reference",
            reference,
            "--maps",
            "clutter",
            "--episodes",
            "2",
        ])
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The shipped int8 default is within 2% of its f32 source's range on the f32 policy's own
/// states (MANIFEST: 0.6-0.7% on maze and clutter), and a file against itself is exact.
#[test]
fn the_int8_default_follows_its_f32_source_on_its_own_paths() {
    let (f32_file, int8_file) = (weights("default-f32.postcard"), weights("default-int8.postcard"));
    let same = compare(&f32_file, &f32_file);
    assert_eq!(same["v"]["max_abs"], 0.0);
    assert_eq!(same["w"]["max_abs"], 0.0);
    let r = compare(&int8_file, &f32_file);
    assert!(r["observations"].as_u64().unwrap() > 30, "{r}");
    for k in ["v", "w"] {
        let mean = r[k]["mean_percent_of_range"].as_f64().unwrap();
        assert!(mean > 0.0 && mean < 2.0, "{k}: {r}");
    }
}
