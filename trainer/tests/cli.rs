//! The `trainer` commands of the simulator and the expert, run as a user runs them.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn trainer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trainer")).args(args).output().unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trainer-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A 4 m x 3 m room at 0.05 m: a one-pixel black border, white inside, origin (-1, -0.5).
fn write_room(dir: &Path) -> PathBuf {
    let (w, h) = (80, 60);
    let mut pgm = format!("P2\n{w} {h}\n255\n");
    for row in 0..h {
        for col in 0..w {
            let border = row == 0 || col == 0 || row == h - 1 || col == w - 1;
            pgm.push_str(if border { "0 " } else { "255 " });
        }
        pgm.push('\n');
    }
    std::fs::write(dir.join("room.pgm"), pgm).unwrap();
    let yaml = "image: room.pgm\nresolution: 0.05\norigin: [-1.0, -0.5, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let path = dir.join("room.yaml");
    std::fs::write(&path, yaml).unwrap();
    path
}

#[test]
fn scan_prints_1080_ranges_matching_the_room_geometry() {
    let dir = temp_dir("scan");
    let yaml = write_room(&dir);
    // Free interior: x in [-0.95, 2.95), y in [-0.45, 2.45). Robot centre at (0.87, 1.0)
    // heading +x puts the laser at (1.0, 1.0).
    let out = trainer(&["scan", "--map", yaml.to_str().unwrap(), "--pose", "0.87,1.0,0"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    let ranges: Vec<f64> = json["scan"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(ranges.len(), 1080);
    for (beam, expected) in [(540, 1.95), (180, 1.45), (900, 1.45), (0, 1.45 * 2f64.sqrt())] {
        assert!((ranges[beam] - expected).abs() < 1e-4, "beam {beam}: {} vs {expected}", ranges[beam]);
    }
    // A bad pose and a bad map are errors, not output.
    assert!(!trainer(&["scan", "--map", yaml.to_str().unwrap(), "--pose", "1,2"]).status.success());
    let missing = trainer(&["scan", "--map", "no-such-map", "--pose", "0,0,0"]);
    assert!(!missing.status.success() && missing.stdout.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pairs_demos_and_expert_eval_on_a_builtin_map() {
    let dir = temp_dir("demos");
    let pairs = dir.join("pairs.jsonl");
    let out = trainer(&["pairs", "--map", "simple", "--count", "5", "--out", pairs.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let parsed = navsim::pairs::read(&pairs).unwrap();
    assert_eq!(parsed.len(), 5);

    let demos = dir.join("s2.rids");
    let out = trainer(&[
        "demos",
        "--maps",
        "simple",
        "--count",
        "2",
        "--seed",
        "3",
        "--out",
        demos.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let data = trainer::demos::Demonstrations::load(&demos).unwrap();
    assert_eq!(data.trajectories(), 2);
    assert!(data.len() > 10);
    assert_eq!(data.observations.len(), data.len() * 38);
    // Every action is within the expert's limits.
    assert!(data.actions.chunks(2).all(|a| (-0.15..=0.5).contains(&a[0]) && a[1].abs() <= 1.0 + 1e-6));

    let out = trainer(&["expert-eval", "--map", "simple", "--episodes", "5", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["crash"].as_f64(), Some(0.0));
    assert_eq!(report["episodes"].as_u64(), Some(5));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_sim_reports_the_documented_keys() {
    let out = trainer(&["bench", "sim", "--map", "tm1", "--seconds", "0.2", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["rays_per_sec_per_core", "steps_per_sec_per_core", "threads"] {
        assert!(json[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {json}");
    }
}

#[test]
fn eval_on_a_map_without_free_space_or_an_unknown_family_names_what_was_given() {
    let dir = temp_dir("no-room");
    // A 4 x 4 cell map, all black: nowhere to stand.
    let mut pgm = b"P5\n4 4\n255\n".to_vec();
    pgm.extend([0u8; 16]);
    std::fs::write(dir.join("wall.pgm"), pgm).unwrap();
    let yaml = dir.join("wall.yaml");
    std::fs::write(&yaml, "image: wall.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        .unwrap();
    let policy = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-int8.postcard");
    let out = trainer(&["eval", "--policy", policy, "--maps", yaml.to_str().unwrap(), "--episodes", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains(yaml.to_str().unwrap()) && stderr.contains("no start/target pair"), "{stderr}");
    let out = trainer(&["eval", "--policy", policy, "--maps", "house-x", "--episodes", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("house-SEED"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_sums_generated_maps_by_family() {
    let policy = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-int8.postcard");
    let out = trainer(&[
        "eval",
        "--policy",
        policy,
        "--maps",
        "house-9001,house-9002,maze",
        "--episodes",
        "2",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let families = report["families"].as_object().unwrap();
    assert_eq!(families.keys().collect::<Vec<_>>(), ["house"], "a family of one map is its map");
    let house = &families["house"];
    assert_eq!(house["episodes"], 4);
    for outcome in ["success", "timeout", "crash"] {
        let per_map: f64 =
            ["house-9001", "house-9002"].iter().map(|m| report["maps"][m][outcome].as_f64().unwrap()).sum();
        assert!((house[outcome].as_f64().unwrap() - per_map / 2.0).abs() < 1e-12, "{outcome}");
    }
}

#[test]
fn the_command_line_lists_generates_and_renders() {
    let list = trainer(&["maps", "list"]);
    assert!(list.status.success());
    let text = String::from_utf8(list.stdout).unwrap();
    for b in navsim::maps::builtin::BUILTINS {
        assert!(text.lines().any(|l| l.starts_with(b.name) && l.contains(b.description)), "{text}");
    }
    assert!(text.lines().any(|l| l.starts_with("complex") && l.contains("20 x 14") && l.contains("400x280")));

    let dir = temp_dir("maps");
    let out = dir.to_str().unwrap();
    let generated =
        trainer(&["maps", "generate", "--family", "maze", "--seed", "4", "--count", "2", "--out", out]);
    assert!(generated.status.success(), "{}", String::from_utf8_lossy(&generated.stderr));
    for seed in [4, 5] {
        let loaded = navsim::maps::load_map_yaml(&dir.join(format!("maze-{seed}.yaml"))).unwrap();
        assert_eq!(
            loaded.grid,
            navsim::maps::generate::generate(navsim::maps::generate::Family::Maze, seed).grid
        );
    }

    let crash =
        r#"{"start":[1.5,2.5,0.0],"target":[2.5,2.7],"path":[[1.5,2.5],[2.0,2.5]],"outcome":"crash"}"#;
    std::fs::write(dir.join("e.jsonl"), format!("{crash}\n")).unwrap();
    let png_path = dir.join("m.png");
    let yaml_path = dir.join("maze-4.yaml");
    let episodes = dir.join("e.jsonl");
    let args = ["maps", "render", "--map", yaml_path.to_str().unwrap(), "-o", png_path.to_str().unwrap()];
    let rendered =
        trainer(&[&args[..], &["--trajectories", episodes.to_str().unwrap(), "--scale", "3"]].concat());
    assert!(rendered.status.success(), "{}", String::from_utf8_lossy(&rendered.stderr));
    let png = std::fs::read(&png_path).unwrap();
    let reader = png::Decoder::new(std::io::Cursor::new(&png)).read_info().unwrap();
    assert_eq!(reader.info().size(), (600, 600));

    let failed = trainer(&["maps", "render", "--map", "tm9", "-o", png_path.to_str().unwrap()]);
    assert!(!failed.status.success());
    assert!(String::from_utf8_lossy(&failed.stderr).contains("tm9"));
}

#[test]
fn rl_resume_rejects_the_settings_it_would_ignore() {
    let dir = temp_dir("resume-flags");
    let out = dir.join("run");
    for flag in
        [&["--maps", "simple"][..], &["--seed", "3"], &["--architecture", "v2r"], &["--init", "x.postcard"]]
    {
        let args = [&["rl", "--out", out.to_str().unwrap(), "--resume"][..], flag].concat();
        let run = trainer(&args);
        assert!(!run.status.success());
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains("--resume") && stderr.contains(flag[0]), "{stderr}");
    }
    assert!(!out.exists(), "nothing was started");
}

#[test]
fn export_of_a_checkpoint_names_the_model_after_its_run() {
    let dir = temp_dir("export-name");
    let out = dir.join("policy.postcard");
    let checkpoint = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/c1000+CPO/checkpoint.bin");
    let run = trainer(&["export", "--checkpoint", checkpoint, "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let bytes = std::fs::read(&out).unwrap();
    let model = policy_core::weights::Model::from_bytes(&bytes).unwrap();
    assert_eq!(model.header().provenance.model, "c1000+CPO");
    let named =
        trainer(&["export", "--checkpoint", checkpoint, "--name", "mine", "--out", out.to_str().unwrap()]);
    assert!(named.status.success());
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(policy_core::weights::Model::from_bytes(&bytes).unwrap().header().provenance.model, "mine");
}

/// Every subcommand path of a binary, read from its `--help` ("Commands:" sections).
fn subcommands(binary: &str, prefix: &[String]) -> Vec<Vec<String>> {
    let args: Vec<&str> = prefix.iter().map(String::as_str).chain(["--help"]).collect();
    let help = String::from_utf8(Command::new(binary).args(&args).output().unwrap().stdout).unwrap();
    let mut found = vec![prefix.to_vec()];
    let commands = help.split("Commands:").nth(1).map(|s| s.split("\n\n").next().unwrap_or(""));
    for line in commands.unwrap_or("").lines() {
        let Some(name) = line.split_whitespace().next() else { continue };
        if name != "help" && line.starts_with("  ") && !line.starts_with("   ") {
            let mut path = prefix.to_vec();
            path.push(name.to_string());
            found.extend(subcommands(binary, &path));
        }
    }
    found
}

/// The names one concept had in different commands before they were made one (issue 13): the
/// policy file is `--policy`, one map `--map` and several `--maps`, the network
/// `--architecture`, gradient steps `--il-steps`, environment steps `--steps-per-iteration`.
const RETIRED_FLAGS: [&str; 7] =
    ["--weights", "--f32-weights", "--candidate", "--v2r", "--relu", "--observation ", "--steps "];

#[test]
fn one_name_per_concept_and_every_output_is_dash_o() {
    let binary = env!("CARGO_BIN_EXE_trainer");
    let paths = subcommands(binary, &[]);
    assert!(paths.len() > 20, "{paths:?}");
    for path in paths {
        let args: Vec<&str> = path.iter().map(String::as_str).chain(["--help"]).collect();
        let help = String::from_utf8(trainer(&args).stdout).unwrap();
        for flag in RETIRED_FLAGS {
            assert!(!help.contains(flag), "trainer {}: {flag}", path.join(" "));
        }
        if help.contains("--out <") {
            assert!(help.contains("-o, --out <"), "trainer {}: --out without -o", path.join(" "));
        }
        assert!(!help.contains("Arguments:\n  <MAP"), "trainer {}: a positional map", path.join(" "));
    }
}

#[test]
fn the_baseline_is_evaluated_like_a_policy_on_a_users_map_and_pairs() {
    let dir = temp_dir("baseline");
    let yaml = write_room(&dir);
    // Two pairs across the empty room, map frame.
    let pairs = dir.join("pairs.jsonl");
    std::fs::write(
        &pairs,
        "{\"start\":[0.0,0.5,0.0],\"target\":[2.0,1.8]}\n{\"start\":[2.5,2.0,3.1],\"target\":[-0.4,0.0]}\n",
    )
    .unwrap();
    let trajectories = dir.join("paths.jsonl");
    let (yaml, pairs_arg, paths_arg) =
        (yaml.to_str().unwrap(), pairs.to_str().unwrap(), trajectories.to_str().unwrap());
    let out = trainer(&[
        "eval",
        "--planner",
        "move-base",
        "--maps",
        yaml,
        "--pairs",
        pairs_arg,
        "--json",
        "--trajectories",
        paths_arg,
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    let overall = &json["overall"];
    // The same report as a policy's, with the recovery counts beside it.
    assert_eq!(overall["episodes"], 2);
    assert_eq!(overall["success"], 1.0, "{overall}");
    for key in ["timeout", "crash", "lambda_d", "lambda_t", "recoveries", "recovery_seconds", "aborted"] {
        assert!(overall.get(key).is_some(), "{key} missing from {overall}");
    }
    assert_eq!(std::fs::read_to_string(&trajectories).unwrap().lines().count(), 2);
    // A policy and a planner together, or neither, are refused before any work.
    for bad in [&["eval", "--planner", "move-base", "--policy", "x"][..], &["eval", "--maps", "simple"][..]] {
        let out = trainer(bad);
        assert!(!out.status.success() && out.stdout.is_empty(), "{bad:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn zoo_lists_its_recipes_as_json_with_the_papers_names() {
    let out = trainer(&["zoo", "--list", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let recipes: Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = recipes.as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    // Table II of the paper names these models.
    for paper in ["c1000+CPO", "s10+CPO", "s10+CPO_sparse", "CPO123", "s1000+TRPO_c0.1"] {
        assert!(names.contains(&paper), "{paper} missing from {names:?}");
    }
    let il_only = recipes.as_array().unwrap().iter().find(|r| r["rl"].is_null()).unwrap();
    assert!(il_only["demos"].is_string(), "{il_only}");
    assert!(!trainer(&["zoo", "--json"]).status.success(), "--json needs --list");
}
