#!/usr/bin/env python3
"""Reads an MCAP recording with the `mcap` package (Foxglove's Python reader, independent of the
Rust writer) and checks it against what the simulator did, given as JSON by the Rust test
`tests/tests/recording.rs`:

    {"period_ns": 200000000, "episodes": [{"poses": [[x, y, heading], ...],
      "first_scan": [r or null, ...], "steps": N}, ...]}

Prints one line per check and exits non-zero on the first failure.
Usage: check_recording.py FILE.mcap EXPECTED.json
"""
import json
import math
import sys
from collections import Counter

from mcap.reader import make_reader

SCHEMAS = {
    "/map": "foxglove.Grid",
    "/tf": "foxglove.FrameTransforms",
    "/scan": "foxglove.LaserScan",
    "/pose": "foxglove.PoseInFrame",
    "/target": "foxglove.PoseInFrame",
    "/command/policy": "rinav.Command",
    "/command/sent": "rinav.Command",
    "/controller": "rinav.Controller",
    "/episode": "rinav.Episode",
}


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def main(path, expected_path):
    expected = json.load(open(expected_path))
    episodes = expected["episodes"]
    period_ns = expected["period_ns"]
    messages = {topic: [] for topic in SCHEMAS}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.topic not in SCHEMAS:
                fail(f"unexpected topic {channel.topic}")
            if schema.name != SCHEMAS[channel.topic] or schema.encoding != "jsonschema":
                fail(f"{channel.topic}: schema {schema.name} ({schema.encoding})")
            if channel.message_encoding != "json":
                fail(f"{channel.topic}: message encoding {channel.message_encoding}")
            json.loads(schema.data)  # every schema is JSON
            messages[channel.topic].append((message.log_time, json.loads(message.data)))
    counts = Counter({topic: len(m) for topic, m in messages.items()})
    # Every step of every episode, and the period that ends it.
    periods = sum(e["steps"] + 1 for e in episodes)
    for topic in ["/tf", "/scan", "/pose", "/target", "/command/sent", "/controller"]:
        if counts[topic] != periods:
            fail(f"{topic}: {counts[topic]} messages, {periods} periods")
    for topic in ["/map", "/episode"]:
        if counts[topic] != len(episodes):
            fail(f"{topic}: {counts[topic]} messages, {len(episodes)} episodes")
    if counts["/command/policy"] != sum(e["steps"] for e in episodes):
        fail(f"/command/policy: {counts['/command/policy']} messages")
    print(f"counts: {dict(counts)}")

    scans = messages["/scan"]
    poses = messages["/pose"]
    starts = [t for t, _ in messages["/episode"]]
    offset = 0
    for k, episode in enumerate(episodes):
        n = episode["steps"] + 1
        times = [t for t, _ in scans[offset:offset + n]]
        if times[0] != starts[k]:
            fail(f"episode {k}: first scan at {times[0]}, episode start at {starts[k]}")
        steps = {b - a for a, b in zip(times, times[1:])}
        if steps and steps != {period_ns}:
            fail(f"episode {k}: periods of {sorted(steps)} ns")
        if k > 0 and starts[k] <= scans[offset - 1][0]:
            fail(f"episode {k} starts before episode {k - 1} ends")
        for i, (pose_expected, (_, pose)) in enumerate(zip(episode["poses"], poses[offset:offset + n])):
            p = pose["pose"]
            heading = 2.0 * math.atan2(p["orientation"]["z"], p["orientation"]["w"])
            got = [p["position"]["x"], p["position"]["y"]]
            if max(abs(a - b) for a, b in zip(got, pose_expected[:2])) > 1e-9:
                fail(f"episode {k} period {i}: pose {got}, simulator {pose_expected}")
            turn = (heading - pose_expected[2] + math.pi) % (2 * math.pi) - math.pi
            if abs(turn) > 1e-9:
                fail(f"episode {k} period {i}: heading {heading}, simulator {pose_expected[2]}")
        first = scans[offset][1]
        if len(first["ranges"]) != len(episode["first_scan"]):
            fail(f"episode {k}: {len(first['ranges'])} ranges, simulator {len(episode['first_scan'])}")
        for i, (r, e) in enumerate(zip(first["ranges"], episode["first_scan"])):
            if (r is None) != (e is None) or (r is not None and abs(r - e) > 1e-6):
                fail(f"episode {k}: range {i} is {r}, simulator {e}")
        offset += n
    print(f"times: {len(episodes)} episodes, periods of {period_ns} ns, in order")
    print(f"poses and first scans: as the simulator's ({len(episode['first_scan'])} ranges)")
    print("OK")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
