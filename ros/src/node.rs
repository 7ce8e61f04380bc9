//! The node: the firmware's [`Controller`] (its layers, defaults and supervisor) between ROS
//! topics.
//!
//! - `sensor_msgs/LaserScan` on the scan topic: mapped onto the policy's beams
//!   ([`crate::scan`]); a scan that cannot be used is counted and logged and changes nothing,
//!   so the controller's scan goes stale and the supervisor stops the base.
//! - `nav_msgs/Odometry` on the odometry topic: its pose (position, yaw of the orientation) is
//!   the controller's odometry; a pose that is not finite is counted and logged.
//! - `geometry_msgs/PoseStamped` on the goal topic (RViz's "2D Nav Goal"): in the odometry
//!   frame it is the goal; in the robot's frame (the odometry's `child_frame_id`) it is turned
//!   into the odometry frame with the latest odometry pose; in any other frame, or with a
//!   coordinate that is not finite, it is refused with a log line that says why.
//! - Every control period (200 ms) the controller runs and its command goes out on
//!   `/cmd_vel` as `geometry_msgs/Twist` (linear.x, angular.z): a zero command whenever it is
//!   not driving (no goal, goal reached, any stop of the supervisor, a stale scan or
//!   odometry), and on shutdown. Its state goes out as JSON in a `std_msgs/String` on the
//!   status topic.

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use crate::scan::{ScanGeometry, resample};
use controller::layers::{LayerConfig, LayersError};
use controller::{Controller, Cycle};
use kobuki_protocol::Pose2D;
use navsim::rollout::Recording;
use policy_core::Policy;
use roslibrust::ros1::NodeHandle;
use serde_json::json;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The control period.
const PERIOD: Duration = Duration::from_millis(controller::PERIOD_MS);
/// Zero commands sent on shutdown, a period apart, so that one reaches the base.
const SHUTDOWN_STOPS: usize = 3;

/// Where the node listens and talks, and what runs between.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// The master, e.g. `http://localhost:11311` (`ROS_MASTER_URI`).
    pub master_uri: String,
    /// The node's name.
    pub name: String,
    /// `sensor_msgs/LaserScan` in.
    pub scan_topic: String,
    /// `nav_msgs/Odometry` in.
    pub odom_topic: String,
    /// `geometry_msgs/PoseStamped` goals in.
    pub goal_topic: String,
    /// `geometry_msgs/Twist` out.
    pub cmd_vel_topic: String,
    /// The state as JSON (`std_msgs/String`) out.
    pub status_topic: String,
    /// The odometry frame goals are given in (`odom`).
    pub frame: String,
    /// The controller's layers (all on by default, as in the firmware).
    pub layers: LayerConfig,
    /// Record the run as MCAP (`navsim::record`, in the odometry frame).
    pub record: Option<PathBuf>,
}

/// Why the node stopped with an error.
#[derive(Debug)]
#[non_exhaustive]
pub enum NodeError {
    /// The master could not be reached, or a topic not set up (roslibrust's message).
    Ros(String),
    /// The layers' parameters cannot be used.
    Layers(LayersError),
    /// The recording could not be written.
    Record(navsim::record::RecordError),
}

impl std::fmt::Display for NodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NodeError::Ros(e) => write!(f, "ROS: {e}"),
            NodeError::Layers(e) => write!(f, "the controller's layers: {e:?}"),
            NodeError::Record(e) => write!(f, "recording: {e}"),
        }
    }
}

impl std::error::Error for NodeError {}

fn ros(e: impl std::fmt::Display) -> NodeError {
    NodeError::Ros(e.to_string())
}

/// Messages the node could not use, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refused {
    /// Scans not mapped onto the policy's beams (coverage, angles, empty).
    pub scans: u64,
    /// Odometry with a pose that is not finite.
    pub odometry: u64,
    /// Goals in an unknown frame or with a coordinate that is not finite.
    pub goals: u64,
}

/// What the tasks share.
struct Shared {
    controller: Controller<'static>,
    started: Instant,
    /// The robot's frame (the odometry's `child_frame_id`), once odometry has come.
    robot_frame: Option<String>,
    /// The goal in the odometry frame.
    goal: Option<[f32; 2]>,
    refused: Refused,
}

impl Shared {
    fn now_ms(&self) -> u64 {
        self.started.elapsed().as_millis() as u64
    }
}

/// Logs a refused message: the first ten of each kind, then every hundredth.
fn log_refused(count: u64, what: &str) {
    if count <= 10 || count.is_multiple_of(100) {
        eprintln!("rinav-ros: {what} (refused so far: {count})");
    }
}

/// Yaw of a quaternion, rad.
fn yaw(q: &geometry_msgs::Quaternion) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

fn on_scan(shared: &Mutex<Shared>, scan: &sensor_msgs::LaserScan) {
    let geometry = ScanGeometry {
        angle_min: scan.angle_min,
        angle_increment: scan.angle_increment,
        range_min: scan.range_min,
        range_max: scan.range_max,
    };
    let Ok(mut s) = shared.lock() else { return };
    match resample(&scan.ranges, &geometry) {
        Ok(beams) => {
            let now = s.now_ms();
            s.controller.on_scan(&beams, now);
        }
        Err(e) => {
            s.refused.scans += 1;
            log_refused(s.refused.scans, &format!("scan refused: {e}"));
        }
    }
}

fn on_odometry(shared: &Mutex<Shared>, odometry: &nav_msgs::Odometry) {
    let p = &odometry.pose.pose;
    let pose = Pose2D { x: p.position.x as f32, y: p.position.y as f32, heading: yaw(&p.orientation) as f32 };
    let Ok(mut s) = shared.lock() else { return };
    let now = s.now_ms();
    if s.controller.on_odometry(pose, now) {
        s.robot_frame = Some(odometry.child_frame_id.clone());
    } else {
        s.refused.odometry += 1;
        log_refused(s.refused.odometry, "odometry refused: its pose is not finite");
    }
}

fn on_goal(shared: &Mutex<Shared>, frame: &str, goal: &geometry_msgs::PoseStamped) {
    let (x, y) = (goal.pose.position.x, goal.pose.position.y);
    let given = goal.header.frame_id.trim_start_matches('/');
    let Ok(mut s) = shared.lock() else { return };
    let converted = if !(x.is_finite() && y.is_finite()) {
        Err(format!("goal refused: ({x}, {y}) is not finite"))
    } else if given == frame {
        Ok([x as f32, y as f32])
    } else if s.robot_frame.as_deref().map(|f| f.trim_start_matches('/')) == Some(given) {
        let pose = s.controller.pose();
        let (sin, cos) = pose.heading.sin_cos();
        let (x, y) = (x as f32, y as f32);
        Ok([pose.x + cos * x - sin * y, pose.y + sin * x + cos * y])
    } else {
        let robot = s.robot_frame.clone().unwrap_or_else(|| "(no odometry yet)".into());
        Err(format!(
            "goal refused: frame {given:?} is neither the odometry frame {frame:?} nor the robot's {robot:?}"
        ))
    };
    match converted {
        Ok(goal) => {
            eprintln!("rinav-ros: goal ({:.2}, {:.2}) in {frame}", goal[0], goal[1]);
            s.controller.set_goal(Some(goal));
            s.goal = Some(goal);
        }
        Err(why) => {
            s.refused.goals += 1;
            log_refused(s.refused.goals, &why);
        }
    }
}

/// The status message of a cycle.
fn status(cycle: &Cycle, refused: Refused, counters: controller::Counters) -> std_msgs::String {
    let stops = cycle.stops;
    let data = json!({
        "state": cycle.state.name(),
        "distance_to_goal": cycle.distance_to_goal,
        "v": cycle.sent.v,
        "omega": cycle.sent.omega,
        "policy": cycle.action.map(|a| [a.v, a.omega]),
        "layers": {
            "safety_limited": cycle.safety.is_some_and(|l| l.intervened),
            "escaping": cycle.escaping,
            "detouring": cycle.detouring,
            "reverse_limited": cycle.reverse_limited,
        },
        "stops": {
            "bumper": stops.bumper, "wheel_drop": stops.wheel_drop, "cliff": stops.cliff,
            "stale_odometry": stops.stale_feedback, "stale_scan": stops.stale_scan,
        },
        "counters": {
            "cycles": counters.cycles, "safety_stops": counters.safety_stops,
            "safety_interventions": counters.safety_interventions, "escapes": counters.escapes,
            "detours": counters.detours, "reverse_limits": counters.reverse_limits,
            "scans": counters.scans, "odometry": counters.feedback_packets,
        },
        "refused": {"scans": refused.scans, "odometry": refused.odometry, "goals": refused.goals},
    });
    std_msgs::String { data: data.to_string() }
}

fn twist(v: f32, omega: f32) -> geometry_msgs::Twist {
    geometry_msgs::Twist {
        linear: geometry_msgs::Vector3 { x: f64::from(v), y: 0.0, z: 0.0 },
        angular: geometry_msgs::Vector3 { x: 0.0, y: 0.0, z: f64::from(omega) },
    }
}

/// Runs the node until `stop` completes; then sends the base zero commands and returns the
/// messages it refused.
pub async fn run(
    policy: Policy<'static>,
    config: NodeConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<Refused, NodeError> {
    let mut controller = Controller::new(policy);
    controller.set_layers(config.layers).map_err(NodeError::Layers)?;
    let mut recording = match &config.record {
        Some(path) => {
            Some(Recording::on_robot(path, &navsim::sim::LaserSpec::UTM30LX).map_err(NodeError::Record)?)
        }
        None => None,
    };
    let shared = Arc::new(Mutex::new(Shared {
        controller,
        started: Instant::now(),
        robot_frame: None,
        goal: None,
        refused: Refused::default(),
    }));
    let node = NodeHandle::new(&config.master_uri, &config.name).await.map_err(ros)?;
    let cmd_vel =
        node.advertise::<geometry_msgs::Twist>(&config.cmd_vel_topic, 1, false).await.map_err(ros)?;
    let status_out = node.advertise::<std_msgs::String>(&config.status_topic, 1, false).await.map_err(ros)?;
    let mut scans = node.subscribe::<sensor_msgs::LaserScan>(&config.scan_topic, 1).await.map_err(ros)?;
    let mut odometry = node.subscribe::<nav_msgs::Odometry>(&config.odom_topic, 1).await.map_err(ros)?;
    let mut goals = node.subscribe::<geometry_msgs::PoseStamped>(&config.goal_topic, 1).await.map_err(ros)?;
    eprintln!(
        "rinav-ros: {} on {}: {} and {} in, goals on {}, {} and {} out",
        config.name,
        config.master_uri,
        config.scan_topic,
        config.odom_topic,
        config.goal_topic,
        config.cmd_vel_topic,
        config.status_topic
    );
    let inputs = {
        let shared = shared.clone();
        let frame = config.frame.clone();
        async move {
            loop {
                tokio::select! {
                    Some(message) = scans.next() => match message {
                        Ok(scan) => on_scan(&shared, &scan),
                        Err(e) => eprintln!("rinav-ros: a scan message does not decode: {e}"),
                    },
                    Some(message) = odometry.next() => match message {
                        Ok(odometry) => on_odometry(&shared, &odometry),
                        Err(e) => eprintln!("rinav-ros: an odometry message does not decode: {e}"),
                    },
                    Some(message) = goals.next() => match message {
                        Ok(goal) => on_goal(&shared, &frame, &goal),
                        Err(e) => eprintln!("rinav-ros: a goal message does not decode: {e}"),
                    },
                    else => break,
                }
            }
        }
    };
    let control = async {
        let mut ticks = tokio::time::interval(PERIOD);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            ticks.tick().await;
            let Some((cycle, refused, counters, scan, pose, goal, now)) =
                shared.lock().ok().and_then(|mut s| {
                    let now = s.now_ms();
                    let cycle = s.controller.tick(now)?;
                    let p = s.controller.pose();
                    let pose = [f64::from(p.x), f64::from(p.y), f64::from(p.heading)];
                    let scan = recording.is_some().then(|| s.controller.scan().to_vec());
                    Some((cycle, s.refused, s.controller.counters(), scan, pose, s.goal, now))
                })
            else {
                continue;
            };
            if let Err(e) = cmd_vel.publish(&twist(cycle.sent.v, cycle.sent.omega)).await {
                eprintln!("rinav-ros: /cmd_vel: {e}");
            }
            if let Err(e) = status_out.publish(&status(&cycle, refused, counters)).await {
                eprintln!("rinav-ros: status: {e}");
            }
            if let (Some(recording), Some(scan)) = (recording.as_mut(), scan) {
                let goal = goal.map_or([f64::NAN; 2], |g| [f64::from(g[0]), f64::from(g[1])]);
                let sent = firmware_sim::sil::run::sent_of(&cycle);
                let policy = cycle.action.map(|a| (a.v, a.omega));
                recording.period_at(now * 1_000_000, &scan, pose, goal, policy, sent, cycle.state.name());
            }
        }
    };
    tokio::select! {
        () = stop => {},
        () = inputs => eprintln!("rinav-ros: the subscriptions ended"),
        () = control => {},
    }
    for _ in 0..SHUTDOWN_STOPS {
        if let Err(e) = cmd_vel.publish(&twist(0.0, 0.0)).await {
            eprintln!("rinav-ros: /cmd_vel: {e}");
        }
        tokio::time::sleep(PERIOD).await;
    }
    if let Some(recording) = recording {
        recording.finish().map_err(NodeError::Record)?;
    }
    Ok(shared.lock().map(|s| s.refused).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shared() -> Mutex<Shared> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-int8.postcard");
        let bytes: &'static [u8] = Box::leak(std::fs::read(path).unwrap().into_boxed_slice());
        Mutex::new(Shared {
            controller: Controller::new(Policy::from_bytes(bytes).unwrap()),
            started: Instant::now(),
            robot_frame: None,
            goal: None,
            refused: Refused::default(),
        })
    }

    fn odometry(x: f64, y: f64, heading: f64) -> nav_msgs::Odometry {
        let mut o = nav_msgs::Odometry { child_frame_id: "base_footprint".into(), ..Default::default() };
        o.pose.pose.position.x = x;
        o.pose.pose.position.y = y;
        o.pose.pose.orientation.z = (heading / 2.0).sin();
        o.pose.pose.orientation.w = (heading / 2.0).cos();
        o
    }

    fn goal(frame: &str, x: f64, y: f64) -> geometry_msgs::PoseStamped {
        let mut g = geometry_msgs::PoseStamped::default();
        g.header.frame_id = frame.into();
        (g.pose.position.x, g.pose.position.y, g.pose.orientation.w) = (x, y, 1.0);
        g
    }

    #[test]
    fn goals_in_the_robot_frame_are_turned_into_the_odometry_frame_with_its_pose() {
        let s = shared();
        on_odometry(&s, &odometry(1.0, 2.0, std::f64::consts::FRAC_PI_2));
        // 1 m ahead and 0.5 m to the left of a robot at (1, 2) facing +y: (0.5, 3).
        on_goal(&s, "odom", &goal("base_footprint", 1.0, 0.5));
        let g = s.lock().unwrap().goal.unwrap();
        assert!((g[0] - 0.5).abs() < 1e-5 && (g[1] - 3.0).abs() < 1e-5, "{g:?}");
        on_goal(&s, "odom", &goal("/odom", 4.0, -1.0));
        assert_eq!(s.lock().unwrap().goal, Some([4.0, -1.0]));
        assert_eq!(s.lock().unwrap().refused, Refused::default());
    }

    #[test]
    fn non_finite_goals_and_odometry_and_unknown_frames_are_counted_and_change_nothing() {
        let s = shared();
        on_odometry(&s, &odometry(1.0, 2.0, 0.0));
        on_goal(&s, "odom", &goal("odom", 3.0, 2.0));
        for bad in [goal("odom", f64::NAN, 0.0), goal("odom", 0.0, f64::INFINITY), goal("map", 1.0, 1.0)] {
            on_goal(&s, "odom", &bad);
        }
        for bad in [
            odometry(f64::NAN, 0.0, 0.0),
            odometry(0.0, f64::NEG_INFINITY, 0.0),
            odometry(0.0, 0.0, f64::NAN),
        ] {
            on_odometry(&s, &bad);
        }
        let s = s.lock().unwrap();
        assert_eq!(s.refused, Refused { scans: 0, odometry: 3, goals: 3 });
        assert_eq!(s.goal, Some([3.0, 2.0]));
        let pose = s.controller.pose();
        assert_eq!((pose.x, pose.y, pose.heading), (1.0, 2.0, 0.0));
    }

    #[test]
    fn a_scan_that_does_not_cover_the_front_is_counted_and_not_used() {
        let s = shared();
        let scan = sensor_msgs::LaserScan {
            angle_min: 0.0,
            angle_increment: 0.01,
            range_min: 0.1,
            range_max: 30.0,
            ranges: vec![1.0; 100],
            ..Default::default()
        };
        on_scan(&s, &scan);
        let s = s.lock().unwrap();
        assert_eq!(s.refused.scans, 1);
        assert_eq!(s.controller.counters().scans, 0);
    }
}
