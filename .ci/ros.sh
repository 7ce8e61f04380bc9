#!/usr/bin/env bash
# CI stage: `rinav-ros node` against a real ROS 1 master (Debian's python3-ros* packages):
# roscore, `rinav-ros virtual-robot` on tm1 from its first evaluation pair (its scans on
# /base_scan), the node with the default policy (recording MCAP) told that topic by its private
# parameter ~scan_topic, a `rosbag record`, and tests/ros/check_node.py, a rospy
# client that sends the goal and checks that the simulated robot reaches it, that a goal in an
# unknown frame is refused, and that a zero command reaches /cmd_vel within the scan limit and
# one period of the laser going silent. Then the bag is read back with rosbag's Python API.
# Skips, saying so, where the packages cannot be installed; fails on anything else.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

packages=(python3-rosmaster python3-rospy python3-rostopic python3-rosbag python3-roslaunch
          python3-sensor-msgs python3-nav-msgs python3-geometry-msgs python3-std-msgs)
have() { command -v roscore >/dev/null 2>&1 && /usr/bin/python3 -c "import rospy, rosbag, sensor_msgs.msg, nav_msgs.msg, geometry_msgs.msg" 2>/dev/null; }
if ! have; then
    sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo -n"; fi
    if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${packages[@]}"; } >/dev/null 2>&1; then
        echo "SKIP: the ROS stage needs Debian's ${packages[*]}, which cannot be installed here"
        exit 0
    fi
fi

# RINAV_ROS: a rinav-ros binary already built (CI passes the test stage's); else a release build.
ros="${RINAV_ROS:-}"
if [ -z "$ros" ]; then
    cargo build --release -q -p rinav-ros
    ros="$repo/target/release/rinav-ros"
fi
work=$(mktemp -d /tmp/rinav-ros.XXXXXX)
export ROS_MASTER_URI=http://localhost:11411
export ROS_HOME="$work/ros-home"
pids=()
stop_all() {
    for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
    sleep 1
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
}
trap stop_all EXIT

roscore -p 11411 > "$work/roscore.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do rostopic list >/dev/null 2>&1 && break; sleep 0.2; done
rostopic list >/dev/null

"$ros" virtual-robot --map tm1 --scan-topic /base_scan > "$work/robot.json" 2> "$work/robot.log" &
robot=$!
pids+=($robot)
rosparam set /rinav/scan_topic /base_scan
"$ros" node --policy weights/default-int8.postcard --record "$work/ros.mcap" 2> "$work/node.log" &
node=$!
pids+=($node)
rosbag record -q -O "$work/run.bag" /base_scan /odom /cmd_vel /rinav/status > "$work/rosbag.log" 2>&1 &
bag=$!
pids+=($bag)

if ! /usr/bin/python3 tests/ros/check_node.py maps/pairs/tm1.jsonl /base_scan; then
    echo "--- node log"; tail -n 20 "$work/node.log"; echo "--- robot log"; tail -n 5 "$work/robot.log"
    exit 1
fi

# Ctrl-C: the node sends zero commands and closes its recording; rosbag closes the bag.
kill -INT "$bag" "$node"
wait "$node"
wait "$bag" || true
echo "node: $(tail -n 1 "$work/node.log")"
/usr/bin/python3 - "$work/run.bag" <<'PY'
import sys
import rosbag
counts = {}
with rosbag.Bag(sys.argv[1]) as bag:
    for topic, message, _ in bag.read_messages():
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/base_scan":
            assert len(message.ranges) == 1080, len(message.ranges)
print(f"rosbag: {counts}")
for topic in ["/base_scan", "/odom", "/cmd_vel", "/rinav/status"]:
    assert counts.get(topic, 0) > 10, f"{topic}: {counts.get(topic, 0)} messages"
PY
test -s "$work/ros.mcap"
echo "ROS stage: OK ($(stat -c %s "$work/ros.mcap") bytes of MCAP)"
