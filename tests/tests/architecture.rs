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
    assert_free_of("navsim", &["nalgebra", "rayon", "plotters", "controller", "embedded-can"]);
}
