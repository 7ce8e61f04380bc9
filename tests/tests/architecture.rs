//! The crates' dependencies match the architecture (README, "Architecture"): the firmware
//! tools never build the learning stack, the runtime never builds a driver, and each driver
//! stands alone. Read from `cargo tree`, Cargo's own account of what each crate builds.

use std::process::Command;

/// Every package `package` builds for itself (normal and build dependencies, no dev ones).
fn dependencies(package: &str) -> Vec<String> {
    let out = Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-e",
            "normal,build",
            "--prefix",
            "none",
            "--format",
            "{p}",
            "-p",
            package,
        ])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

fn assert_free_of(package: &str, forbidden: &[&str]) {
    let deps = dependencies(package);
    assert!(deps.iter().any(|d| d == package), "{package}: {deps:?}");
    for f in forbidden {
        assert!(!deps.iter().any(|d| d == f), "{package} builds {f}");
    }
}

#[test]
fn firmware_sim_builds_no_learning_stack() {
    assert_free_of("firmware-sim", &["trainer", "nalgebra", "rayon", "plotters", "indicatif", "gemm"]);
}

#[test]
fn the_runtime_builds_no_driver_and_the_drivers_no_runtime() {
    assert_free_of("policy-core", &["embedded-can", "kobuki-protocol", "scip2", "controller"]);
    assert_free_of("kobuki-protocol", &["policy-core", "scip2", "embedded-can", "serde", "postcard"]);
    assert_free_of("scip2", &["policy-core", "kobuki-protocol", "embedded-can", "libm"]);
    // navsim drives policies through the controller's layers (`rollout::run_through_controller`),
    // the controller (and its drivers) above it in the README's table, without its CAN link.
    assert_free_of("navsim", &["nalgebra", "rayon", "plotters", "gemm", "embedded-can"]);
}

/// Every public error type of the `no_std` crates is a `core::error::Error` with a sentence
/// for Display (what a user sees), not a Debug dump.
#[test]
fn the_device_crates_errors_are_errors_with_sentences() {
    fn sentence<E: core::error::Error>(e: E) -> String {
        let text = e.to_string();
        assert!(!text.is_empty() && !text.contains('{') && !text.ends_with('.'), "{text:?} ({e:?})");
        text
    }
    use controller::can::CanError;
    use policy_core::mlp::InferError;
    use policy_core::quant::QuantError;
    let texts = [
        sentence(InferError::NonFiniteInput),
        sentence(policy_core::StepError::Inference(InferError::NonFiniteOutput)),
        sentence(QuantError::Multiplier { channel: 3 }),
        sentence(policy_core::weights::EncodeError::TooLarge),
        sentence(policy_core::Model::from_bytes(&[]).unwrap_err()),
        sentence(policy_core::ObsError::ScanLength { expected: 1080, found: 3 }),
        sentence(CanError::UnknownId(0x7FF)),
        sentence(controller::can::tunnel::TunnelError::<CanError>::Bus(CanError::RemoteFrame)),
        sentence(kobuki_protocol::frame::FrameError::Truncated { needed: 4, available: 3 }),
        sentence(scip2::CommandError::EndOutOfRange { end: 2000, max: 1080 }),
        sentence(scip2::DecodeError::UnexpectedLine),
    ];
    assert!(texts.iter().all(|t| t.len() > 8), "{texts:?}");
}
