//! `firmware-sim drive` as a user runs it against a TurtleBot2, here the virtual Kobuki and
//! Hokuyo on pseudo-terminals in real time (`sil::realtime`): the same serial setup, bytes and
//! timing as on the robot's ports.

use firmware_sim::sil::realtime::{Devices, RobotLog, VirtualRobot};
use navsim::pairs::Pair;
use serde_json::Value;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn default_policy() -> String {
    format!("{}/../weights/default-int8.postcard", env!("CARGO_MANIFEST_DIR"))
}

/// The first evaluation pair of tm1 whose target is 1.5-3 m from its start: a drive of a few
/// seconds in a room the default policy trained in.
fn short_pair() -> (navsim::sim::world::World, Pair) {
    let world = navsim::maps::resolve_world("tm1").unwrap();
    let pairs = navsim::pairs::evaluation_set("tm1", &world).unwrap();
    let pair = pairs
        .into_iter()
        .find(|p| (1.5..3.0).contains(&(p.target[0] - p.start[0]).hypot(p.target[1] - p.start[1])))
        .expect("tm1 has a short pair");
    (world, pair)
}

/// The target in the start pose's frame, as the user gives it.
fn goal_in_start_frame(pair: &Pair) -> String {
    let [sx, sy, heading] = pair.start;
    let (dx, dy) = (pair.target[0] - sx, pair.target[1] - sy);
    let (x, y) = (heading.cos() * dx + heading.sin() * dy, -heading.sin() * dx + heading.cos() * dy);
    format!("{x},{y}")
}

fn drive(robot: &VirtualRobot, goal: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args(["drive", "--kobuki-port", &robot.kobuki_path, "--laser-port", &robot.laser_path])
        .args(["--policy", &default_policy(), "--goal", goal, "--json"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn summary(output: &Output) -> Value {
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}\n{stderr}"))
}

/// The base's last command is a stop, and the laser was started with an MD over the 1080
/// beams (steps 0-1079, cluster 1, every scan, until stopped: docs/scip2.md) and ended with QT.
fn assert_left_safe(log: &RobotLog) {
    assert_eq!(log.commands.last(), Some(&(0, 0)), "the last command the base got is a stop");
    let laser = String::from_utf8_lossy(&log.laser_input);
    assert!(laser.contains("MD0000107901000\n"), "the laser was started: {laser:?}");
    assert!(laser.ends_with("QT\n"), "the laser was stopped: {laser:?}");
}

#[test]
fn drives_the_virtual_turtlebot_to_a_goal_in_the_start_frame_and_stops() {
    let (world, pair) = short_pair();
    let robot = VirtualRobot::start(world, pair.start, Devices::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("drive.mcap");
    let args = ["--time-limit", "60", "--record", record.to_str().unwrap()];
    let output = drive(&robot, &goal_in_start_frame(&pair), &args).wait_with_output().unwrap();
    let log = robot.stop().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let s = summary(&output);
    assert_eq!(s["end"], "GoalReached", "{s}");
    // The robot's true position (the simulator's, not the odometry the controller used) is
    // at the target: within the 0.1 m success radius plus what one 200 ms cycle of driving
    // at the 0.7 m/s limit adds before the stop lands.
    let miss = (log.pose[0] - pair.target[0]).hypot(log.pose[1] - pair.target[1]);
    assert!(miss < 0.25, "{miss} m from the target: {s}");
    assert!(!log.crashed, "{s}");
    assert_left_safe(&log);
    assert!(log.commands.iter().any(|&(speed, _)| speed != 0), "it drove");
    assert!(s["scans"].as_u64().unwrap() > 5 && s["feedback_packets"].as_u64().unwrap() > 50, "{s}");
    assert_eq!((s["rejected_scans"].as_u64(), s["dropped_base_bytes"].as_u64()), (Some(0), Some(0)), "{s}");
    assert!(stderr.contains("to goal"), "a status line: {stderr}");
    // The recording: one scan, pose (odometry frame) and sent command per control cycle.
    let bytes = std::fs::read(&record).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/pose" {
            let pose: Value = serde_json::from_slice(&message.data).unwrap();
            assert_eq!(pose["frame_id"], "odom");
        }
        *counts.entry(message.channel.topic.clone()).or_default() += 1;
    }
    let cycles = s["steps"].as_u64().unwrap();
    for topic in ["/scan", "/pose", "/command/sent", "/controller"] {
        assert_eq!(counts.get(topic), Some(&cycles), "{topic}: {counts:?}, {cycles} cycles");
    }
}

#[test]
fn ctrl_c_stops_the_base_and_the_laser_and_exits_cleanly() {
    let (world, pair) = short_pair();
    let robot = VirtualRobot::start(world, pair.start, Devices::default()).unwrap();
    // A goal 40 m away: the drive is still under way when the signal comes.
    let child = drive(&robot, "40,0", &[]);
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: sending a signal to a child process we own.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) }, 0);
    let output = child.wait_with_output().unwrap();
    let log = robot.stop().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(summary(&output)["end"], "Interrupted");
    assert_left_safe(&log);
}

#[test]
fn a_silent_laser_ends_the_drive_with_an_error_naming_its_port_and_the_base_never_moves() {
    let (world, pair) = short_pair();
    let robot = VirtualRobot::start(world, pair.start, Devices { kobuki: true, laser: false }).unwrap();
    let laser_path = robot.laser_path.clone();
    let started = Instant::now();
    let output = drive(&robot, &goal_in_start_frame(&pair), &[]).wait_with_output().unwrap();
    let log = robot.stop().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains(&format!("laser on {laser_path}")), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(20), "it gave up after about 2 s");
    assert!(!log.commands.is_empty(), "the base was answered");
    assert!(log.commands.iter().all(|&c| c == (0, 0)), "no scan, no motion: {:?}", log.commands);
    let moved = (log.pose[0] - pair.start[0]).hypot(log.pose[1] - pair.start[1]);
    assert!(moved < 1e-9, "moved {moved} m");
}

#[test]
fn a_missing_port_is_an_error_naming_it() {
    let output = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args([
            "drive",
            "--kobuki-port",
            "/dev/no-such-kobuki",
            "--laser-port",
            "/dev/no-such-laser",
            "--goal",
            "1,0",
        ])
        .args(["--policy", &default_policy()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("/dev/no-such-kobuki"), "{stderr}");
    for bad in ["1", "1,nan", "a,b"] {
        let output = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
            .args(["drive", "--kobuki-port", "/dev/null", "--laser", "/dev/null", "--goal", bad])
            .output()
            .unwrap();
        assert!(!output.status.success(), "--goal {bad}");
        assert!(String::from_utf8_lossy(&output.stderr).contains("--goal"), "--goal {bad}");
    }
}
