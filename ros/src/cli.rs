//! The `rinav-ros` command line: [`Cli`], its subcommands and what they run.

use crate::node::{self, NodeConfig};
use crate::params::{ParamError, Params};
use crate::virtual_robot;
use clap::{Parser, Subcommand};
use controller::layers::LayerSelection;
use std::path::PathBuf;

/// The policy's controller on ROS 1 topics, without a ROS installation.
#[derive(Parser)]
#[command(name = "rinav-ros", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// The node: LaserScan and Odometry in, goals from RViz's "2D Nav Goal", Twist on
    /// /cmd_vel every 200 ms (a zero command whenever not driving, and on shutdown), the
    /// controller's state as JSON on the status topic. Ctrl-C stops it. Every topic, the
    /// frame and the layers may also be the node's private parameters (~scan_topic, ~frame,
    /// ~safety_field: false, ...); a topic's or the frame's flag wins over its parameter, and
    /// a layer runs when both --layers and its parameter keep it.
    Node {
        /// The policy: a weights file.
        #[arg(long, default_value = "weights/default-int8.postcard")]
        policy: PathBuf,
        /// The ROS master [default: $ROS_MASTER_URI, else http://localhost:11311].
        #[arg(long)]
        master: Option<String>,
        /// The node's name.
        #[arg(long, default_value = "rinav")]
        name: String,
        /// sensor_msgs/LaserScan in (any beam count and angle range covering the frontal
        /// 180 deg).
        /// [default: /scan]
        #[arg(long)]
        scan_topic: Option<String>,
        /// nav_msgs/Odometry in.
        /// [default: /odom]
        #[arg(long)]
        odom_topic: Option<String>,
        /// geometry_msgs/PoseStamped goals in, in the odometry frame or the robot's.
        /// [default: /move_base_simple/goal]
        #[arg(long)]
        goal_topic: Option<String>,
        /// geometry_msgs/Twist out.
        /// [default: /cmd_vel]
        #[arg(long)]
        cmd_vel_topic: Option<String>,
        /// std_msgs/String (JSON: state, distance to goal, layer actions, stops, counters) out.
        /// [default: /rinav/status]
        #[arg(long)]
        status_topic: Option<String>,
        /// The odometry frame goals are given in.
        /// [default: odom]
        #[arg(long)]
        frame: Option<String>,
        /// The controller's layers. A layer runs when chosen here and its parameter
        /// (~detour, ~escape, ~safety_field, ~rear_limit) is not false.
        #[arg(long, default_value = "all", value_name = "LAYERS", help = controller::layers::selection::HELP)]
        layers: LayerSelection,
        /// Record the run as MCAP (docs/recording.md), in the odometry frame.
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// A simulated Kobuki with a UTM-30LX in a map, in real time: /scan and /odom out,
    /// /cmd_vel in, the truth on /virtual_robot/state. Ctrl-C stops it.
    VirtualRobot {
        /// The map: a built-in name or a map_server YAML file.
        #[arg(long, default_value = "tm1")]
        map: String,
        /// The start pose in the map frame: x, y (m), heading (rad) [default: the start of
        /// the map's first evaluation pair].
        #[arg(long, value_parser = navsim::numbers::parse_numbers::<3>, allow_hyphen_values = true)]
        pose: Option<[f64; 3]>,
        /// The ROS master [default: $ROS_MASTER_URI, else http://localhost:11311].
        #[arg(long)]
        master: Option<String>,
        /// Where the scans go.
        #[arg(long, default_value = "/scan")]
        scan_topic: String,
    },
}

fn master(given: Option<String>) -> String {
    given
        .or_else(|| std::env::var("ROS_MASTER_URI").ok())
        .unwrap_or_else(|| "http://localhost:11311".to_string())
}

async fn ctrl_c() {
    if tokio::signal::ctrl_c().await.is_err() {
        // No signal handler: run until killed.
        std::future::pending::<()>().await;
    }
}

/// Runs the subcommand of `cli` until it ends or Ctrl-C.
pub async fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Node {
            policy,
            master: uri,
            name,
            scan_topic,
            odom_topic,
            goal_topic,
            cmd_vel_topic,
            status_topic,
            frame,
            layers,
            record,
        } => {
            let bytes = std::fs::read(&policy).map_err(|e| format!("{}: {e}", policy.display()))?;
            // The policy borrows its weights for the whole life of the node.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            let policy =
                policy_core::Policy::from_bytes(bytes).map_err(|e| format!("{}: {e}", policy.display()))?;
            let master_uri = master(uri);
            let params = Params::of(&master_uri, &name);
            let topic =
                async |flag: Option<String>, key: &str, default: &str| -> Result<String, ParamError> {
                    Ok(match flag {
                        Some(given) => given,
                        None => params.string(key).await?.unwrap_or_else(|| default.to_string()),
                    })
                };
            // A layer runs when --layers chooses it and its parameter is not false.
            let on = async |chosen: bool, key: &str| -> Result<bool, ParamError> {
                Ok(chosen && params.boolean(key).await? != Some(false))
            };
            let chosen = LayerSelection {
                detour: on(layers.detour, "detour").await?,
                escape: on(layers.escape, "escape").await?,
                field: on(layers.field, "safety_field").await?,
                rear_limit: on(layers.rear_limit, "rear_limit").await?,
            };
            let config = NodeConfig {
                scan_topic: topic(scan_topic, "scan_topic", "/scan").await?,
                odom_topic: topic(odom_topic, "odom_topic", "/odom").await?,
                goal_topic: topic(goal_topic, "goal_topic", "/move_base_simple/goal").await?,
                cmd_vel_topic: topic(cmd_vel_topic, "cmd_vel_topic", "/cmd_vel").await?,
                status_topic: topic(status_topic, "status_topic", "/rinav/status").await?,
                frame: topic(frame, "frame", "odom").await?,
                layers: chosen.config(),
                master_uri,
                name,
                record,
            };
            let refused = node::run(policy, config, ctrl_c()).await?;
            eprintln!(
                "rinav-ros: stopped; refused {} scans, {} odometry messages, {} goals",
                refused.scans, refused.odometry, refused.goals
            );
        }
        Command::VirtualRobot { map, pose, master: uri, scan_topic } => {
            let world = navsim::maps::resolve_world(&map)?;
            let start = match pose {
                Some(pose) => pose,
                None => navsim::pairs::evaluation_set(&map, &world)?
                    .first()
                    .map(|p| p.start)
                    .ok_or_else(|| format!("{map} has no evaluation pairs: give --pose"))?,
            };
            eprintln!("virtual robot: {map} from ({:.2}, {:.2}, {:.2})", start[0], start[1], start[2]);
            let end = virtual_robot::run(world, start, &master(uri), &scan_topic, ctrl_c()).await?;
            println!("{}", serde_json::json!({"pose": end.pose, "crashed": end.crashed}));
        }
    }
    Ok(())
}
