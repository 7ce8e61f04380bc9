//! `rinav-ros`: the firmware's controller as a ROS 1 node, and a virtual robot for it.
//!
//! - [`msgs`]: the ROS 1 messages spoken (`sensor_msgs/LaserScan`, `nav_msgs/Odometry`,
//!   `geometry_msgs/PoseStamped` and `Twist`, `std_msgs/String`), generated from `msg/`;
//! - [`params`]: the node's private parameters (`~scan_topic`, ...) on the parameter server;
//! - [`scan`]: any `LaserScan` mapped onto the 1080 beams of the UTM-30LX layout the policy
//!   and the safety field read;
//! - [`node`]: the node: scans, odometry and goals in, `/cmd_vel` and a status out, the
//!   controller of the firmware (its layers and defaults) in between;
//! - [`virtual_robot`]: the simulator behind ROS topics: `/scan` and `/odom` out, `/cmd_vel`
//!   in, for trying the node (and testing it) without a robot;
//! - [`cli`]: the command line, a thin layer over the above.

/// The generated message types, by package (`msgs::sensor_msgs::LaserScan`, ...).
#[allow(clippy::all, missing_docs, non_snake_case, non_camel_case_types, unused)]
pub mod msgs {
    include!(concat!(env!("OUT_DIR"), "/messages.rs"));
}

pub mod cli;
pub mod node;
pub mod params;
pub mod scan;
pub mod virtual_robot;

#[cfg(test)]
mod tests {
    use super::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
    use roslibrust::RosMessageType;

    #[test]
    fn the_generated_messages_have_ros_noetic_s_md5_sums() {
        // ROS 1 refuses a connection whose MD5 differs; these are the `_md5sum`s of the
        // messages of Debian's python3-sensor-msgs, -nav-msgs, -geometry-msgs and -std-msgs
        // (ROS Noetic's common_msgs 1.13, std_msgs 0.5).
        for (name, md5, expected) in [
            (
                "sensor_msgs/LaserScan",
                sensor_msgs::LaserScan::DESCRIPTION.md5sum,
                "90c7ef2dc6895d81024acba2ac42f369",
            ),
            ("nav_msgs/Odometry", nav_msgs::Odometry::DESCRIPTION.md5sum, "cd5e73d190d741a2f92e81eda573aca7"),
            (
                "geometry_msgs/PoseStamped",
                geometry_msgs::PoseStamped::DESCRIPTION.md5sum,
                "d3812c3cbc69362b77dc0b19b345f8f5",
            ),
            (
                "geometry_msgs/Twist",
                geometry_msgs::Twist::DESCRIPTION.md5sum,
                "9f195f881246fdfa2798d1d3eebca84a",
            ),
            ("std_msgs/String", std_msgs::String::DESCRIPTION.md5sum, "992ce8a1687cec8c8bd883ec73ca41d1"),
        ] {
            assert_eq!(md5, expected, "{name}");
        }
    }
}
