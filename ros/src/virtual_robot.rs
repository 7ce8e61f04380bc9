//! The simulator behind ROS topics, for trying the node without a robot (and for testing it):
//! a Kobuki with a UTM-30LX in a map, in real time.
//!
//! - `/cmd_vel` (`geometry_msgs/Twist`) in: linear.x and angular.z drive the robot, within the
//!   Kobuki's limits; a command older than [`COMMAND_TIMEOUT`] is a stop, as the base's own
//!   watchdog makes it.
//! - `/odom` (`nav_msgs/Odometry`, frame `odom`, child `base_footprint`) out at 50 Hz: the pose
//!   in the start pose's frame (exact: the simulator has no wheel slip).
//! - the scan topic (`/scan` unless told; `sensor_msgs/LaserScan`, frame `laser`) out at
//!   10 Hz: the 1080 beams of the UTM-30LX from -135 deg, 0.023-30 m.
//! - `/virtual_robot/state` (`std_msgs/String`, JSON `{"pose": [x, y, heading], "crashed":
//!   bool, "laser": bool}`, map frame) out at 10 Hz: the truth, for tests.
//! - `/virtual_robot/laser` (`std_msgs/String`) in: `off` silences the laser, `on` restarts it
//!   (a test of what the node does when its scans stop).

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use navsim::sim::LaserSpec;
use navsim::sim::robot::{self, Pose};
use navsim::sim::world::World;
use roslibrust::ros1::NodeHandle;
use serde_json::json;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The simulation step and odometry period: the Kobuki's 50 Hz feedback.
const STEP: Duration = Duration::from_millis(20);
/// Scans every this many steps: 10 Hz.
const SCAN_EVERY: u32 = 5;
/// A velocity command older than this is a stop (the Kobuki's command timeout is 600 ms,
/// docs/kobuki-protocol.md; a little less here).
pub const COMMAND_TIMEOUT: Duration = Duration::from_millis(500);

/// Why the virtual robot stopped with an error.
#[derive(Debug)]
#[non_exhaustive]
pub enum VirtualRobotError {
    /// The master could not be reached, or a topic not set up (roslibrust's message).
    Ros(String),
}

impl std::fmt::Display for VirtualRobotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VirtualRobotError::Ros(e) => write!(f, "ROS: {e}"),
        }
    }
}

impl std::error::Error for VirtualRobotError {}

fn ros(e: impl std::fmt::Display) -> VirtualRobotError {
    VirtualRobotError::Ros(e.to_string())
}

/// How a run of the virtual robot ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotEnd {
    /// The pose, map frame.
    pub pose: Pose,
    /// Whether it ever hit something.
    pub crashed: bool,
}

struct Inputs {
    command: (f64, f64),
    received: Option<Instant>,
    laser_on: bool,
}

fn header(stamp: std::time::SystemTime, frame: &str) -> std_msgs::Header {
    let since = stamp.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    std_msgs::Header {
        seq: 0,
        stamp: roslibrust::codegen::integral_types::Time {
            secs: since.as_secs() as i32,
            nsecs: since.subsec_nanos() as i32,
        },
        frame_id: frame.to_string(),
    }
}

fn quaternion(heading: f64) -> geometry_msgs::Quaternion {
    let (s, c) = (heading / 2.0).sin_cos();
    geometry_msgs::Quaternion { x: 0.0, y: 0.0, z: s, w: c }
}

/// `pose` (map frame) in the frame of `start`.
fn relative(start: Pose, pose: Pose) -> Pose {
    let (dx, dy) = (pose[0] - start[0], pose[1] - start[1]);
    let (s, c) = start[2].sin_cos();
    [c * dx + s * dy, -s * dx + c * dy, pose[2] - start[2]]
}

/// Runs the robot in `world` from `start` on `master_uri`, its scans on `scan_topic`, until
/// `stop` completes.
pub async fn run(
    world: World,
    start: Pose,
    master_uri: &str,
    scan_topic: &str,
    stop: impl std::future::Future<Output = ()>,
) -> Result<RobotEnd, VirtualRobotError> {
    let node = NodeHandle::new(master_uri, "virtual_robot").await.map_err(ros)?;
    let odom = node.advertise::<nav_msgs::Odometry>("/odom", 10, false).await.map_err(ros)?;
    let scan_out = node.advertise::<sensor_msgs::LaserScan>(scan_topic, 2, false).await.map_err(ros)?;
    let state = node.advertise::<std_msgs::String>("/virtual_robot/state", 2, false).await.map_err(ros)?;
    let mut cmd_vel = node.subscribe::<geometry_msgs::Twist>("/cmd_vel", 1).await.map_err(ros)?;
    let mut laser_switch =
        node.subscribe::<std_msgs::String>("/virtual_robot/laser", 1).await.map_err(ros)?;
    let inputs = Arc::new(Mutex::new(Inputs { command: (0.0, 0.0), received: None, laser_on: true }));
    let listen = {
        let inputs = inputs.clone();
        async move {
            loop {
                tokio::select! {
                    Some(Ok(t)) = cmd_vel.next() => if let Ok(mut i) = inputs.lock() {
                        i.command = (t.linear.x, t.angular.z);
                        i.received = Some(Instant::now());
                    },
                    Some(Ok(s)) = laser_switch.next() => if let Ok(mut i) = inputs.lock() {
                        i.laser_on = s.data.trim() != "off";
                    },
                    else => break,
                }
            }
        }
    };
    let laser = LaserSpec::UTM30LX;
    let mut end = RobotEnd { pose: start, crashed: false };
    let simulate = async {
        let mut ticks = tokio::time::interval(STEP);
        let mut ranges = vec![0.0f32; laser.beams];
        let mut step = 0u32;
        loop {
            ticks.tick().await;
            let ((v, omega), laser_on) = match inputs.lock() {
                Ok(i) => {
                    let fresh = i.received.is_some_and(|t| t.elapsed() < COMMAND_TIMEOUT);
                    (if fresh { i.command } else { (0.0, 0.0) }, i.laser_on)
                }
                Err(_) => ((0.0, 0.0), false),
            };
            let v = if v.is_finite() { v.clamp(-robot::MAX_LINEAR, robot::MAX_LINEAR) } else { 0.0 };
            let omega =
                if omega.is_finite() { omega.clamp(-robot::MAX_ANGULAR, robot::MAX_ANGULAR) } else { 0.0 };
            let motion = robot::drive_for(world.caster(), end.pose, v, omega, STEP.as_secs_f64(), 1);
            end.pose = motion.pose;
            end.crashed |= motion.stalled;
            let now = std::time::SystemTime::now();
            let [x, y, heading] = relative(start, end.pose);
            let odometry = nav_msgs::Odometry {
                header: header(now, "odom"),
                child_frame_id: "base_footprint".into(),
                pose: geometry_msgs::PoseWithCovariance {
                    pose: geometry_msgs::Pose {
                        position: geometry_msgs::Point { x, y, z: 0.0 },
                        orientation: quaternion(heading),
                    },
                    covariance: [0.0; 36],
                },
                twist: geometry_msgs::TwistWithCovariance {
                    twist: geometry_msgs::Twist {
                        linear: geometry_msgs::Vector3 { x: v, y: 0.0, z: 0.0 },
                        angular: geometry_msgs::Vector3 { x: 0.0, y: 0.0, z: omega },
                    },
                    covariance: [0.0; 36],
                },
            };
            if let Err(e) = odom.publish(&odometry).await {
                eprintln!("virtual robot: /odom: {e}");
            }
            step = step.wrapping_add(1);
            if !step.is_multiple_of(SCAN_EVERY) {
                continue;
            }
            if laser_on {
                laser.scan(world.caster(), end.pose, &mut ranges);
                let scan = sensor_msgs::LaserScan {
                    header: header(now, "laser"),
                    angle_min: laser.angle_min as f32,
                    angle_max: (laser.angle_min + laser.angle_increment * (laser.beams - 1) as f64) as f32,
                    angle_increment: laser.angle_increment as f32,
                    time_increment: 0.0,
                    scan_time: 0.1,
                    range_min: 0.023,
                    range_max: laser.max_range as f32,
                    ranges: ranges.clone(),
                    intensities: Vec::new(),
                };
                if let Err(e) = scan_out.publish(&scan).await {
                    eprintln!("virtual robot: {scan_topic}: {e}");
                }
            }
            let truth = json!({"pose": end.pose, "crashed": end.crashed, "laser": laser_on});
            if let Err(e) = state.publish(&std_msgs::String { data: truth.to_string() }).await {
                eprintln!("virtual robot: state: {e}");
            }
        }
    };
    tokio::select! {
        () = stop => {},
        () = listen => eprintln!("virtual robot: the subscriptions ended"),
        () = simulate => {},
    }
    Ok(end)
}
