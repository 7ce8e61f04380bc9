//! The `rinav-ros` command line refuses bad values before it contacts a master: each case
//! exits non-zero, says what is wrong, and never panics.

use std::process::Command;

fn rinav_ros(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rinav-ros"))
        .args(args)
        // Nothing listens here: a command that got past its arguments would fail differently.
        .env("ROS_MASTER_URI", "http://127.0.0.1:9")
        .output()
        .unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_values_are_refused_with_the_flag_named() {
    let cases: [(&[&str], &str); 4] = [
        (&["node", "--layers", "safety"], "--layers"),
        (&["node", "--layers", "all,field"], "stand alone"),
        (&["virtual-robot", "--pose", "1,2"], "--pose"),
        (&["virtual-robot", "--pose", "1,NaN,0"], "--pose"),
    ];
    for (args, expected) in cases {
        let (ok, stderr) = rinav_ros(args);
        assert!(!ok, "{args:?} was accepted");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
