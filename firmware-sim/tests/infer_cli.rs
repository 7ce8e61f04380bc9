//! `firmware-sim infer` as a user runs it: a process, JSON lines on stdin and stdout.

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Output, Stdio};

fn weights(name: &str) -> String {
    format!("{}/../weights/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn infer(weights_path: &str, stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args(["infer", "--policy", weights_path])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    child.wait_with_output().unwrap()
}

fn lines(output: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&output.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn request(scan: &str, target: &str) -> String {
    format!("{{\"scan\": [{scan}], \"target\": {target}}}\n")
}

fn uniform_scan(range: &str) -> String {
    vec![range; 1080].join(",")
}

#[test]
fn answers_each_line_with_the_action_and_the_observation() {
    for file in ["example-random-f32.postcard", "example-random-int8.postcard"] {
        let out = infer(&weights(file), &request(&uniform_scan("3.0"), "[3.0, 4.0]"));
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let answers = lines(&out);
        assert_eq!(answers.len(), 1);
        let obs: Vec<f64> =
            answers[0]["obs"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(obs.len(), 38);
        // Every sector sees 3 m: 1 - 2 * 3 / 10. Target (3, 4): bearing atan2(4, 3)/pi, 5 m -> 0.
        assert!(obs[..36].iter().all(|&s| (s - 0.4).abs() < 1e-6));
        assert!((obs[36] - 4f64.atan2(3.0) / std::f64::consts::PI).abs() < 1e-6);
        assert!(obs[37].abs() < 1e-6);
        let (v, w) = (answers[0]["v"].as_f64().unwrap(), answers[0]["w"].as_f64().unwrap());
        assert!((0.0..=1.0).contains(&v) && (-1.0..=1.0).contains(&w), "{file}: v {v} w {w}");
    }
}

#[test]
fn bad_lines_get_numbered_errors_and_the_run_goes_on() {
    let good = request(&uniform_scan("2.0"), "[1.0, 0.0]");
    let input = [
        good.clone(),
        "{not json\n".to_string(),
        request(&vec!["2.0"; 1079].join(","), "[1.0, 0.0]"),
        "\n".to_string(),
        request(&uniform_scan("2.0"), "[1.0]"),
        request(&uniform_scan("true"), "[1.0, 0.0]"),
        request(&uniform_scan("2.0"), "[1.0, null]"),
        good,
    ]
    .concat();
    let out = infer(&weights("example-random-int8.postcard"), &input);
    assert!(out.status.success());
    let answers = lines(&out);
    assert_eq!(answers.len(), 7, "the blank line is skipped");
    assert!(answers[0].get("v").is_some() && answers[6].get("v").is_some());
    let errors: Vec<(u64, &str)> =
        answers[1..6].iter().map(|a| (a["line"].as_u64().unwrap(), a["error"].as_str().unwrap())).collect();
    assert_eq!(errors[0].0, 2);
    assert!(errors[0].1.contains("not JSON"));
    assert_eq!(errors[1], (3, "scan has 1079 values, expected 1080"));
    assert_eq!(errors[2].0, 5);
    assert!(errors[2].1.contains("target has 1 values"));
    assert_eq!(errors[3], (6, "scan[0] is not a number"));
    assert_eq!(errors[4], (7, "target y is not a number"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("5 rejected"));
}

#[test]
fn non_finite_ranges_are_spelled_as_null_or_strings() {
    let mut scan = vec!["5.0"; 1080];
    scan[400] = "null";
    scan[401] = "\"-inf\"";
    scan[402] = "\"inf\"";
    let out = infer(&weights("example-random-f32.postcard"), &request(&scan.join(","), "[1.0, 1.0]"));
    let answers = lines(&out);
    let obs = answers[0]["obs"].as_array().unwrap();
    // Beams 400..402 lie in sector (400 - 180) / 20 = 11: NaN and -inf read as touching.
    assert_eq!(obs[11].as_f64(), Some(1.0));
    assert!((obs[10].as_f64().unwrap() - 0.0).abs() < 1e-6);
}

#[test]
fn a_bad_weights_file_ends_the_run_with_a_message() {
    let dir = std::env::temp_dir().join(format!("firmware-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut bytes = std::fs::read(weights("example-random-int8.postcard")).unwrap();
    bytes[1000] ^= 0x40;
    let corrupt = dir.join("corrupt.postcard");
    std::fs::write(&corrupt, &bytes).unwrap();
    for (path, expected) in [
        (corrupt.to_str().unwrap().to_string(), "corrupted: CRC-32"),
        (dir.join("missing.postcard").to_str().unwrap().to_string(), "cannot read weights file"),
    ] {
        let out = infer(&path, "");
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(expected), "{stderr}");
        assert!(out.stdout.is_empty());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_policy_file_is_named_policy_in_every_command() {
    for command in ["infer", "compare", "run", "pil"] {
        let help =
            Command::new(env!("CARGO_BIN_EXE_firmware-sim")).args([command, "--help"]).output().unwrap();
        let help = String::from_utf8(help.stdout).unwrap();
        assert!(help.contains("--policy <POLICY>"), "{command}: {help}");
        for retired in ["--weights", "--f32-weights", "--candidate"] {
            assert!(!help.contains(retired), "{command}: {retired}");
        }
    }
}

#[test]
fn a_policy_that_reads_its_previous_command_needs_it_in_the_line() {
    let file = weights("example-random-command-f32.postcard");
    let scan = uniform_scan("3.0");
    let without = request(&scan, "[3.0, 4.0]");
    let with = format!("{{\"scan\": [{scan}], \"target\": [3.0, 4.0], \"previous\": [0.525, -0.785398]}}\n");
    let bad = format!("{{\"scan\": [{scan}], \"target\": [3.0, 4.0], \"previous\": [0.5]}}\n");
    let out = infer(&file, &(without.clone() + &with + &bad));
    let answers = lines(&out);
    assert_eq!(answers.len(), 3);
    assert_eq!(answers[0]["line"], 1);
    assert!(answers[0]["error"].as_str().unwrap().contains("previous"), "{}", answers[0]);
    let obs: Vec<f64> = answers[1]["obs"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    // By hand: v 0.525 over [0, 0.7] is 0.5; omega -pi/4 over [-pi/2, pi/2] is -0.5.
    assert_eq!(obs.len(), 40);
    assert!((obs[38] - 0.5).abs() < 1e-6 && (obs[39] + 0.5).abs() < 1e-5, "{:?}", &obs[36..]);
    assert!(answers[2]["error"].as_str().unwrap().contains("expected 2"), "{}", answers[2]);
    // The paper's network ignores the key, and needs no such key.
    let out = infer(&weights("example-random-f32.postcard"), &(with + &without));
    assert!(lines(&out).iter().all(|a| a["obs"].as_array().is_some_and(|o| o.len() == 38)));
}
