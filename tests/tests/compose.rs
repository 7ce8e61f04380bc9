//! The tools compose: what `trainer scan --target` prints is a request `firmware-sim infer`
//! answers.

use serde_json::Value;
use trainer::cli::sim::{ScanArgs, scan_request};

#[test]
fn a_scan_request_from_the_trainer_is_answered_by_the_firmware_tools() {
    // Robot at (1, 1) facing +y (theta = pi/2) on `simple`; target 1 m further along +y: in the
    // robot frame (x forward, y left) that is (1, 0).
    let args = ScanArgs {
        map: "simple".into(),
        pose: [1.0, 1.0, std::f64::consts::FRAC_PI_2],
        target: Some([1.0, 2.0]),
    };
    let line = scan_request(&args).unwrap().to_string();
    let request: Value = serde_json::from_str(&line).unwrap();
    let target: Vec<f64> =
        request["target"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((target[0] - 1.0).abs() < 1e-6 && target[1].abs() < 1e-6, "{target:?}");
    assert_eq!(request["scan"].as_array().unwrap().len(), 1080);

    let bytes =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-f32.postcard")).unwrap();
    let policy = policy_core::Policy::from_bytes(&bytes).unwrap();
    let mut answer = Vec::new();
    let summary = firmware_sim::infer::run(&policy, line.as_bytes(), &mut answer).unwrap();
    assert_eq!((summary.answered, summary.rejected), (1, 0), "{}", String::from_utf8_lossy(&answer));
    let answer: Value = serde_json::from_slice(&answer).unwrap();
    assert_eq!(answer["obs"].as_array().unwrap().len(), 38);
    assert!(answer["v"].as_f64().unwrap().is_finite() && answer["w"].as_f64().unwrap().is_finite());
}
