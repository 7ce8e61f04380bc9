#!/usr/bin/python3
"""A rospy client of `rinav-ros node` driving `rinav-ros virtual-robot` (.ci/ros.sh starts the
master, both and a `rosbag record`). It checks that a goal in an unknown frame, a goal with a
NaN coordinate and an odometry pose at infinity are refused, counted and move nothing; sends a
goal and checks that the simulated robot reaches it without a crash; then sends a far goal, silences the laser while the robot drives
and checks that a zero command reaches /cmd_vel within the supervisor's scan limit (400 ms)
plus one control period (200 ms) of the last scan. Prints one line per check; exits non-zero on
a failure.

Usage: check_node.py PAIRS.jsonl SCAN_TOPIC   (the virtual robot starts at the first pair's
start; its target, in the map frame, becomes the goal in the odometry frame, whose origin is
the start; the robot's scans are on SCAN_TOPIC)
"""
import json
import math
import sys
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

SCAN_LIMIT_S = 0.4
PERIOD_S = 0.2
SLACK_S = 0.1  # delivery through the master's TCPROS links on a loaded machine

lock = threading.Lock()
state = {"truth": None, "last_scan": None, "commands": [], "status": None}


def on_truth(message):
    with lock:
        state["truth"] = json.loads(message.data)


def on_scan(_message):
    with lock:
        state["last_scan"] = time.monotonic()


def on_cmd_vel(message):
    with lock:
        state["commands"].append((time.monotonic(), message.linear.x, message.angular.z))


def on_status(message):
    with lock:
        state["status"] = json.loads(message.data)


def wait_for(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not rospy.is_shutdown():
        with lock:
            if predicate():
                return
        time.sleep(0.05)
    with lock:
        print(f"FAIL: {what} within {timeout} s; truth {state['truth']}, status {state['status']}")
    sys.exit(1)


def goal(publisher, x, y, frame="odom"):
    message = PoseStamped()
    message.header.frame_id = frame
    message.header.stamp = rospy.Time.now()
    message.pose.position.x = x
    message.pose.position.y = y
    message.pose.orientation.w = 1.0
    publisher.publish(message)


def main(gx, gy, tx, ty, scan_topic):
    rospy.init_node("check_rinav", anonymous=True)
    rospy.Subscriber("/virtual_robot/state", String, on_truth)
    rospy.Subscriber(scan_topic, LaserScan, on_scan)
    rospy.Subscriber("/cmd_vel", Twist, on_cmd_vel)
    rospy.Subscriber("/rinav/status", String, on_status)
    goals = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
    laser = rospy.Publisher("/virtual_robot/laser", String, queue_size=1, latch=True)
    wait_for(lambda: state["truth"] is not None and state["status"] is not None, 30, "the robot and the node up")
    print("up: the virtual robot's state and the node's status arrive")

    # A goal in a frame the node does not know is refused and moves nothing.
    goal(goals, gx, gy, frame="map")
    wait_for(lambda: state["status"]["refused"]["goals"] >= 1, 5, "a goal in frame map refused")
    print("refused: a goal in frame map")
    # A goal with a coordinate that is not finite, and an odometry pose that is not: refused,
    # counted, and the robot stays where it is.
    goal(goals, float("nan"), gy)
    wait_for(lambda: state["status"]["refused"]["goals"] >= 2, 5, "a goal at x = NaN refused")
    bad = Odometry()
    bad.header.frame_id = "odom"
    bad.pose.pose.position.x = float("inf")
    bad.pose.pose.orientation.w = 1.0
    odometry = rospy.Publisher("/odom", Odometry, queue_size=1)
    wait_for(lambda: odometry.get_num_connections() > 0, 5, "the node subscribed to /odom")
    odometry.publish(bad)
    wait_for(lambda: state["status"]["refused"]["odometry"] >= 1, 5, "an odometry pose at x = inf refused")
    with lock:
        idle = state["status"]["state"] == "idle" and all(c[1:] == (0.0, 0.0) for c in state["commands"])
    if not idle:
        print(f"FAIL: the refused messages moved the robot: status {state['status']}")
        sys.exit(1)
    print("refused: a goal at x = NaN and an odometry pose at x = inf; the robot idle, every command zero")

    goal(goals, gx, gy)
    def reached():
        x, y, _ = state["truth"]["pose"]
        return math.hypot(x - tx, y - ty) < 0.25
    wait_for(reached, 90, "the robot at the target")
    with lock:
        crashed = state["truth"]["crashed"]
        moving = [c for c in state["commands"] if abs(c[1]) > 1e-3 or abs(c[2]) > 1e-3]
    if crashed:
        print("FAIL: the robot crashed on the way")
        sys.exit(1)
    print(f"reached: within 0.25 m of ({tx}, {ty}), no crash, {len(moving)} driving commands")
    wait_for(lambda: state["status"]["state"] == "goal_reached" and state["commands"][-1][1:] == (0.0, 0.0), 5,
             "a zero command at the goal")
    print("stopped: a zero command at the goal")

    # A far goal, then the laser off while driving.
    goal(goals, gx + 50.0, gy)
    wait_for(lambda: state["status"]["state"] == "driving" and abs(state["commands"][-1][1]) + abs(state["commands"][-1][2]) > 1e-3,
             10, "driving again")
    laser.publish(String(data="off"))
    wait_for(lambda: state["truth"]["laser"] is False, 5, "the laser off")
    with lock:
        last_scan = state["last_scan"]
    def stopped_after_silence():
        return any(t > last_scan and v == 0.0 and w == 0.0 for t, v, w in state["commands"])
    wait_for(stopped_after_silence, 3, "a zero command after the laser went silent")
    with lock:
        first_stop = min(t for t, v, w in state["commands"] if t > last_scan and v == 0.0 and w == 0.0)
    delay = first_stop - last_scan
    limit = SCAN_LIMIT_S + PERIOD_S + SLACK_S
    if delay > limit:
        print(f"FAIL: the first zero command came {delay:.3f} s after the last scan (limit {limit:.1f} s)")
        sys.exit(1)
    print(f"silence: a zero command {delay:.3f} s after the last scan (scan limit 0.4 s + one period 0.2 s)")
    laser.publish(String(data="on"))
    print("OK")


if __name__ == "__main__":
    pair = json.loads(open(sys.argv[1]).readline())
    (sx, sy, st), (tx, ty) = pair["start"], pair["target"]
    dx, dy = tx - sx, ty - sy
    gx, gy = math.cos(st) * dx + math.sin(st) * dy, -math.sin(st) * dx + math.cos(st) * dy
    main(gx, gy, tx, ty, sys.argv[2])
