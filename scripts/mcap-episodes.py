#!/usr/bin/env python3
"""The episodes of an MCAP recording (docs/recording.md) as the JSON lines `trainer maps render
--episodes` draws: start, target, the path of /pose, the outcome and where a crash happened.
Reads with Foxglove's `mcap` package (`.ci/install-mcap-reader.sh` installs it in
~/.cache/rinav/mcap-venv), so it is also a reader of the files independent of the Rust writer.

Usage: mcap-episodes.py RUN.mcap > episodes.jsonl
       trainer maps render --map maze --trajectories episodes.jsonl -o run.png
"""
import json
import sys

from mcap.reader import make_reader

OUTCOMES = ("success", "timeout", "crash")


def episodes(path):
    current = None
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(
                topics=["/episode", "/pose", "/controller"], log_time_order=True):
            data = json.loads(message.data)
            if channel.topic == "/episode":
                if current is not None:
                    yield current
                current = {"start": data["start"], "target": data["target"], "path": [],
                           "outcome": "timeout", "crashes": []}
            elif current is None:
                continue
            elif channel.topic == "/pose":
                p = data["pose"]["position"]
                current["path"].append([p["x"], p["y"]])
            elif data["state"] in OUTCOMES:
                current["outcome"] = data["state"]
                if data["state"] == "crash" and current["path"]:
                    current["crashes"].append(current["path"][-1])
    if current is not None:
        yield current


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    for episode in episodes(sys.argv[1]):
        print(json.dumps(episode))
