//! `firmware-sim kobuki ...` and `firmware-sim scip decode` as a user runs them.

use firmware_sim::sil::hokuyo::VirtualHokuyo;
use firmware_sim::sil::kobuki::VirtualKobuki;
use navsim::sim::Grid;
use navsim::sim::raycast::RayCaster;
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Output, Stdio};

/// Runs `firmware-sim ARGS` with `stdin`.
fn firmware_sim(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin).unwrap();
    child.wait_with_output().unwrap()
}

/// Whether the command succeeded, and its stdout's JSON lines.
fn run(args: &[&str], stdin: &[u8]) -> (bool, Vec<Value>) {
    let out = firmware_sim(args, stdin);
    let lines =
        String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    (out.status.success(), lines)
}

fn room() -> RayCaster {
    let mut grid = Grid::free(80, 80, 0.05, [-2.0, -2.0]);
    for k in 0..80 {
        for (i, j) in [(k, 0), (k, 79), (0, k), (79, k)] {
            grid.set(i, j, navsim::sim::Cell::Occupied);
        }
    }
    RayCaster::new(grid)
}

#[test]
fn kobuki_decode_reads_hex_with_garbage_and_prints_every_field() {
    let mut base = VirtualKobuki::new([0.0, 0.0, 0.0]);
    base.command = (200, 0);
    base.advance(40, &room());
    let mut stream = vec![0x42, 0xAA];
    stream.extend(&base.output);
    let hex: String = stream.iter().map(|b| format!("{b:02x}\n")).collect();
    let (ok, lines) = run(&["kobuki", "decode"], hex.as_bytes());
    assert!(ok);
    assert_eq!(lines[0]["dropped"], 2);
    let packets: Vec<&Value> = lines.iter().filter(|l| l.get("packet").is_some()).collect();
    assert_eq!(packets.len(), 3, "feedback at 0, 20 and 40 ms");
    let basic = &packets[2]["sub_payloads"][0];
    assert_eq!(basic["type"], "basic_sensor_data");
    assert_eq!(basic["timestamp_ms"], 40);
    // 0.2 m/s for two 20 ms periods = 8 mm = 93.8 ticks.
    assert_eq!(basic["left_encoder"], 93);
    let (ok, raw) = run(&["kobuki", "decode", "--raw"], &base.output);
    assert!(ok && raw.len() == 3);
}

/// Runs `firmware-sim kobuki decode` (hex mode) on `stdin`: its exit code, and stderr.
fn decode_hex(stdin: &[u8]) -> (Option<i32>, String) {
    let out = firmware_sim(&["kobuki", "decode"], stdin);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn kobuki_decode_rejects_binary_and_malformed_hex_with_a_sentence_not_a_panic() {
    // A binary capture given without --raw: the feedback packets hold bytes >= 0x80, which
    // are not UTF-8 (the old parser sliced a lossy string at byte offsets and panicked).
    let mut base = VirtualKobuki::new([0.0, 0.0, 0.0]);
    base.advance(20, &room());
    let binary = [&[0xAAu8, 0x55, 0xC3, 0xE9][..], &base.output].concat();
    let (code, stderr) = decode_hex(&binary);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("not hex text") && stderr.contains("--raw"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Multi-byte UTF-8 among hex digits, an odd digit count.
    let (code, stderr) = decode_hex("AA 55 é0".as_bytes());
    assert_eq!(code, Some(1));
    assert!(stderr.contains("'é' at digit 4 is not hex"), "{stderr}");
    let (code, stderr) = decode_hex(b"AA 5");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("odd number of hex digits (3)"), "{stderr}");
}

#[test]
fn scip_decode_prints_the_scan_of_the_virtual_sensor() {
    let mut sensor = VirtualHokuyo::default();
    sensor.receive(b"MD0000107901001\n", 0);
    sensor.advance(0, &room(), [0.0, 0.0, 0.0]);
    let (ok, lines) = run(&["scip", "decode"], &sensor.output);
    assert!(ok);
    assert_eq!(lines[0]["status"], "00");
    let ranges = lines[1]["ranges"].as_array().unwrap();
    assert_eq!(ranges.len(), 1080);
    // Straight ahead (step 540) from (0.13, 0): the wall face at x = 1.95.
    assert!((ranges[540].as_f64().unwrap() - 1.82).abs() < 0.0015, "{}", ranges[540]);
}

#[test]
fn kobuki_encode_prints_the_packet() {
    let out = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args(["kobuki", "encode", "--v", "0", "--w", "1"])
        .output()
        .unwrap();
    // Pure rotation: speed 115 mm/s = 0x0073, radius 1; checksum 06^01^04^73^00^01^00 = 0x71.
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "AA 55 06 01 04 73 00 01 00 71");
}
