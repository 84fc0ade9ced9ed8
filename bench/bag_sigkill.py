"""What of a telemetry bag survives a SIGKILL of ``omnicrawler run --log``: for each kill, a
real run (a subprocess, on this process's ROS domain) is killed after ``--kill-after-s`` of
sim time as seen on ``joint_states`` by a watcher here; the bag is then opened with rosbags as
the kill left it, and the newest recorded joint state is compared with the newest the watcher
had seen (sim time; the run steps at most at real time with ``--rtf 1``). Prints one JSON
object.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=42 python bench/bag_sigkill.py \
        [--kills 5] [--kill-after-s 3] [--rtf 1] [--physics-hz 1000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader

from crawler_msgs_py.messages import stamp_to_s
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS


def one_kill(bag: Path, kill_after_s: float, rtf: str, physics_hz: float) -> dict[str, float]:
    context = rclpy.Context()
    rclpy.init(context=context)
    spec = TOPICS[Topics.JOINT_STATES]
    seen = [0.0]
    node = rclpy.create_node("bag_sigkill_watcher", context=context)
    node.create_subscription(
        spec.msg_type, spec.name, lambda m: seen.append(stamp_to_s(m.header.stamp)), spec.qos
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    rate = ["--physics-hz", str(physics_hz), "--rate", str(physics_hz)]
    argv = [sys.executable, "-m", "crawler_bringup.cli", "run", "--duration", "600"]
    child = subprocess.Popen(
        [*argv, "--rtf", rtf, "--log", str(bag), *rate],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while seen[-1] <= 0.0 and child.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        stepping = time.monotonic()
        while seen[-1] < kill_after_s and child.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        stepping = time.monotonic() - stepping
        child.kill()
        child.wait()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    start = time.monotonic()
    with Reader(bag) as reader:
        stamps = [t / 1e9 for c, t, _ in reader.messages() if c.topic == Topics.JOINT_STATES]
        total = reader.message_count
    return {
        "newest_seen_s": round(max(seen), 4),
        "newest_in_bag_s": round(max(stamps), 4),
        "lost_s": round(max(seen) - max(stamps), 4),
        "real_time_factor": round(max(seen) / stepping, 3),
        "joint_states_in_bag": len(stamps),
        "messages_in_metadata": total,
        "read_s": round(time.monotonic() - start, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=5)
    parser.add_argument("--kill-after-s", type=float, default=3.0)
    parser.add_argument("--rtf", default="1")
    parser.add_argument("--physics-hz", type=float, default=1000.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        kills = [
            one_kill(Path(tmp) / f"bag{k}", args.kill_after_s, args.rtf, args.physics_hz)
            for k in range(args.kills)
        ]
    lost = [k["lost_s"] for k in kills]
    print(
        json.dumps(
            {
                "kill_after_s": args.kill_after_s,
                "rtf": args.rtf,
                "physics_hz": args.physics_hz,
                "lost_s_max": max(lost),
                "lost_s_mean": round(sum(lost) / len(lost), 4),
                "kills": kills,
            }
        )
    )


if __name__ == "__main__":
    main()
