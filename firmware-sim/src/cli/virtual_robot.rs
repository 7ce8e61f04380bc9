//! `firmware-sim virtual-robot`: a virtual Kobuki and Hokuyo on pseudo-terminals in a
//! simulated map, for `drive` without a robot.

use super::STOP_REQUESTED;
use crate::sil::realtime::{Devices, VirtualRobot};
use navsim::numbers::parse_numbers;
use std::sync::atomic::Ordering;

/// `firmware-sim virtual-robot`.
#[derive(clap::Args)]
pub struct VirtualRobotArgs {
    /// The map: a built-in name or a map_server YAML file.
    #[arg(long, default_value = "tm1")]
    pub map: String,
    /// The start pose in the map frame: x, y (m), heading (rad). Default: the start of
    /// the map's first evaluation pair.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub pose: Option<[f64; 3]>,
}

fn parse_pose(text: &str) -> Result<[f64; 3], String> {
    parse_numbers::<3>(text)
}

/// Prints the two ports, runs the robot until Ctrl-C and prints where it ended.
pub fn run(args: &VirtualRobotArgs) -> Result<(), Box<dyn std::error::Error>> {
    let map = &args.map;
    let world = navsim::maps::resolve_world(map)?;
    let start = match args.pose {
        Some(pose) => pose,
        None => navsim::pairs::evaluation_set(map, &world)?
            .first()
            .map(|pair| pair.start)
            .ok_or_else(|| format!("{map} has no evaluation pairs: give --pose"))?,
    };
    let robot = VirtualRobot::start(world, start, Devices::default())?;
    super::install_stop_handler()?;
    println!("kobuki {}\nlaser {}", robot.kobuki_path, robot.laser_path);
    eprintln!("virtual robot in {map} at {start:?}: Ctrl-C ends it");
    while !STOP_REQUESTED.load(Ordering::Relaxed) && !robot.is_finished() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let log = robot.stop()?;
    println!(
        "{}",
        serde_json::json!({
            "pose": log.pose,
            "crashed": log.crashed,
            "commands": log.commands.len(),
            "feedback_bytes": log.feedback_bytes,
            "scan_bytes": log.scan_bytes,
        })
    );
    Ok(())
}
