"""The transport floor of one lockstep cycle: the bringup's topic graph with empty callbacks.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=42 \
        .venv/bin/python bench/lockstep_floor.py [--variants]

What `omnicrawler run` exchanges per 200 Hz control cycle, with nothing computed: a "bridge"
node publishes the five sample topics (/clock, joint_states, imu, ground_truth/pose,
ground_truth/contacts: the contract's message types, filled from one real SimBackend sample
once, only the stamps change); the subscriptions of the real bringup receive them — /clock by
every node on sim time (rclpy's TimeSource), joint_states and imu by module_sync, odometry,
sea_torque_controller, the recorder (and the commander, roll_alignment); module_sync and
sea_torque_controller answer each joint state with their command message, and the next cycle
starts when both have arrived (the lockstep). One process, one core, each executor kind.

``floor_us_per_cycle`` is the wall time per cycle; ``max_rtf_with_raw`` the real-time factor a
bringup could reach at best if it cost this floor plus the raw physics of ``bench/sim_rtf.py``
(``--raw-us`` per cycle, default: measured here on the same core, five 1 kHz steps and one
read). ``--variants`` adds the EventsExecutor floor without /clock (no node on sim time), without
the recorder and without the commander, to show what each part of the graph costs. Prints one
JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

SCENARIO = "vertical_acrylic"
PHYSICS_HZ = 1000.0
CYCLE_S = 0.005  # the boards' SEA loop, robot.yaml control_rates.sea_hz
WINDOW_S = 3.0

#: node -> topics it subscribes to in the bringup (besides /clock, which every node but the
#: bridge receives through its TimeSource); the two controllers answer joint_states.
SUBSCRIPTIONS = {
    "module_sync": ("joint_states", "imu"),
    "sea_torque_controller": ("joint_states", "imu"),
    "odometry": ("joint_states", "imu"),
    "roll_alignment": ("imu",),
    "teleop": (),
    "run_commander": ("joint_states",),
    "run_recorder": ("joint_states", "imu", "ground_truth/pose", "ground_truth/contacts"),
}
ANSWERS = {"module_sync": "module_commands", "sea_torque_controller": "sea_commands"}


def _sample() -> Any:
    from crawler_sim_bridge.backend import SimBackend

    backend = SimBackend(SCENARIO, physics_hz=PHYSICS_HZ)
    backend.start()
    try:
        backend.write(backend.initial_command())
        backend.advance(CYCLE_S)
        return backend.read()
    finally:
        backend.stop()


def raw_us() -> float:
    """Wall µs per 200 Hz cycle of the raw SimBackend loop (five steps, one read): the raw row
    of ``bench/sim_rtf.py``."""
    import sim_rtf  # bench/ is on the path of a bench script

    return 1e6 * CYCLE_S / sim_rtf.raw(PHYSICS_HZ, 1.0 / CYCLE_S)["rtf"]


def floor(
    kind: str, sample: Any, sim_time: bool = True, leave_out: tuple[str, ...] = ()
) -> dict[str, Any]:
    """Cycles per wall second of the graph on executor ``kind`` ("events" or "single"), its
    nodes on sim time or not, without the nodes ``leave_out``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from crawler_msgs_py.messages import ModuleCommand, SeaCommand, s_to_stamp
    from crawler_msgs_py.names import Topics
    from crawler_msgs_py.topics import TOPICS

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    executor = (EventsExecutor if kind == "events" else SingleThreadedExecutor)(context=context)
    overrides = [Parameter("use_sim_time", value=sim_time)]
    bridge = Node("bridge", context=context)
    msgs = {
        Topics.CLOCK: TOPICS[Topics.CLOCK].msg_type(),
        Topics.JOINT_STATES: sample.state.to_msg(),
        Topics.IMU: sample.imu.to_msg(),
        Topics.GROUND_TRUTH_POSE: sample.pose.to_msg(),
        Topics.GROUND_TRUTH_CONTACTS: sample.contacts.to_msg(),
    }
    pubs = {t: bridge.create_publisher(TOPICS[t].msg_type, t, TOPICS[t].qos) for t in msgs}
    commands = (ModuleCommand.zero(), SeaCommand.zero())
    answers = {ANSWERS[n]: c.to_msg() for n, c in zip(ANSWERS, commands, strict=True)}
    state = {"t": 0.0, "cycles": 0, "waiting": set()}

    def publish_cycle() -> None:
        state["t"] += CYCLE_S
        state["waiting"] = set(answers)
        for topic, msg in msgs.items():
            stamp = msg.clock if topic == Topics.CLOCK else getattr(msg, "header", None)
            if stamp is not None:
                s_to_stamp(state["t"], getattr(stamp, "stamp", stamp))
            pubs[topic].publish(msg)

    def on_answer(topic: str) -> Any:
        def cb(_msg: Any) -> None:
            state["waiting"].discard(topic)
            if not state["waiting"]:
                state["cycles"] += 1
                publish_cycle()

        return cb

    for topic in answers:
        spec = TOPICS[topic]
        bridge.create_subscription(spec.msg_type, topic, on_answer(topic), spec.qos)
    nodes = [bridge]
    graph = {name: topics for name, topics in SUBSCRIPTIONS.items() if name not in leave_out}
    for name, topics in graph.items():
        node = Node(name, context=context, parameter_overrides=overrides)
        answer = ANSWERS.get(name)
        out = None
        if answer is not None:
            out = node.create_publisher(TOPICS[answer].msg_type, answer, TOPICS[answer].qos)
        for topic in topics:
            spec = TOPICS[topic]
            if topic == Topics.JOINT_STATES and out is not None:

                def cb(_msg: Any, _pub: Any = out, _answer: str = answer) -> None:
                    _pub.publish(answers[_answer])
            else:

                def cb(_msg: Any) -> None:
                    pass

            node.create_subscription(spec.msg_type, topic, cb, spec.qos)
        nodes.append(node)
    for node in nodes:
        executor.add_node(node)
    try:
        deadline = time.monotonic() + 5.0  # discovery: every subscription matched
        while time.monotonic() < deadline and any(
            bridge.count_subscribers(t) < sum(t in s for s in graph.values())
            for t in (Topics.JOINT_STATES, Topics.IMU)
        ):
            executor.spin_once(timeout_sec=0.05)
        publish_cycle()
        for _ in range(200):  # warm-up
            executor.spin_once(timeout_sec=0.1)
        c0, start = state["cycles"], time.perf_counter()
        while time.perf_counter() - start < WINDOW_S:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - start
        cycles = state["cycles"] - c0
        return {
            "cycles_per_s": round(cycles / wall, 1),
            "floor_us_per_cycle": round(wall / cycles * 1e6, 1),
        }
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def main() -> int:
    from crawler_sim_bridge.stdio import stdout_to_stderr

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--raw-us", type=float, help="raw physics µs per cycle (default: measured)")
    parser.add_argument("--variants", action="store_true", help="also without /clock, recorder…")
    args = parser.parse_args()
    core = max(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    out: dict[str, Any] = {"pinned_core": core, "load_avg_1min": round(os.getloadavg()[0], 2)}
    with stdout_to_stderr():
        sample = _sample()
        out["raw_us_per_cycle"] = round(args.raw_us or raw_us(), 1)
        for kind in ("events", "single"):
            row = floor(kind, sample)
            budget = row["floor_us_per_cycle"] + out["raw_us_per_cycle"]
            row["max_rtf_with_raw"] = round(1e6 * CYCLE_S / budget, 2)
            out[kind] = row
        if args.variants:
            variants = {
                "events_without_clock": {"sim_time": False},
                "events_without_recorder": {"leave_out": ("run_recorder",)},
                "events_without_commander_teleop": {"leave_out": ("run_commander", "teleop")},
            }
            for name, kwargs in variants.items():
                out[name] = floor("events", sample, **kwargs)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
