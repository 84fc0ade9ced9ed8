"""Simulation speed, raw and through ROS, at the robot's control schedule; prints one JSON object.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=42 .venv/bin/python bench/sim_rtf.py

The full robot in ``vertical_acrylic``, pinned to one core, physics at 1 kHz; the control rate
is the boards' SEA loop (robot.yaml ``control_rates.sea_hz``, 200 Hz: five physics steps per
cycle) or, for comparison, every physics step (1 kHz, the default before the shared schedule):

- ``raw``: the SimBackend loop write → advance(1 cycle) → read, no ROS;
- ``bridge``: the sim bridge alone free-running as fast as possible (real_time_factor 0),
  publishing every topic each cycle (/clock, joint_states, imu, both ground truth topics;
  /diagnostics at 1 Hz) on the EventsExecutor, nobody answering;
- ``lockstep``: the full ``omnicrawler run`` bringup (bridge, teleop, module_sync,
  roll_alignment, sea_torque_controller, odometry, commander, recorder on one EventsExecutor),
  every state answered before the next step, climbing at 0.1 m/s.

steps_per_s are physics steps per wall second, rtf sim time per wall time (median of ROUNDS
interleaved runs of WINDOW_S sim or wall seconds); ``vs_raw`` is over the raw loop read at the
same rate. Targets (reported, not asserted): the bringup in lockstep >= 4 x real time and
>= 0.5 x raw at the control schedule.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from typing import Any

SCENARIO = "vertical_acrylic"
WINDOW_S = 1.5  # wall time per measurement
ROUNDS = 3  # interleaved repeats; the median is reported


def _pin_one_core() -> int | None:
    """Run this process (and the DDS threads it starts later) on one core."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = max(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def _rates(steps: float, sim_s: float, wall_s: float) -> dict[str, float]:
    return {"steps_per_s": round(steps / wall_s, 1), "rtf": round(sim_s / wall_s, 3)}


def raw(physics_hz: float, control_hz: float) -> dict[str, float]:
    from crawler_sim_bridge.backend import SimBackend

    backend = SimBackend(SCENARIO, physics_hz=physics_hz)
    backend.start()
    try:
        command = backend.initial_command()
        dt = 1.0 / control_hz
        cycles, start = 0, time.perf_counter()
        while time.perf_counter() - start < WINDOW_S:
            backend.write(command)
            backend.advance(dt)
            backend.read()
            cycles += 1
        wall = time.perf_counter() - start
        return _rates(cycles * dt * physics_hz, cycles * dt, wall)
    finally:
        backend.stop()


def _executor(kind: str, context: Any) -> Any:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    return (
        EventsExecutor(context=context)
        if kind == "events"
        else SingleThreadedExecutor(context=context)
    )


def bridge(physics_hz: float, publish_hz: float, executor_kind: str) -> dict[str, float]:
    import rclpy
    from rclpy.parameter import Parameter

    from crawler_bridge.node import BridgeNode

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    executor = _executor(executor_kind, context)
    overrides = {
        "physics_hz": physics_hz,
        "publish_rate_hz": publish_hz,
        "real_time_factor": 0.0,
        "scenario": SCENARIO,
        "wait_for_controllers": False,  # nobody answers: time runs, the robot held
    }
    node = BridgeNode(
        context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
        paused=True,
    )
    executor.add_node(node)
    try:
        sim0, start = node.now_s(), time.perf_counter()
        node.paused = False
        while time.perf_counter() - start < WINDOW_S:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - start
        sim = node.now_s() - sim0
        return _rates(sim * physics_hz, sim, wall) | {"cycles_per_s": round(node.cycles / wall, 1)}
    finally:
        node.shutdown()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def lockstep(physics_hz: float, control_hz: float) -> dict[str, Any]:
    from crawler_bringup.plan import RunOptions
    from crawler_bringup.run import execute

    opts = RunOptions(
        SCENARIO, 0.1, WINDOW_S, "sim", "lockstep", 0.0, control_hz, physics_hz, None, False
    )
    report = execute(opts).report
    rtf = report["real_time_factor"]
    return {
        "steps_per_s": round(rtf * physics_hz, 1),
        "rtf": rtf,
        "executor": report["executor"],
        "stalls": report["lockstep_stalls"],
    }


def main() -> None:
    from crawler_model.config import load_robot_file
    from crawler_sim_bridge.stdio import stdout_to_stderr

    physics_hz, control_hz = 1000.0, load_robot_file().robot.control_rates.sea_hz
    out: dict[str, Any] = {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "pinned_core": _pin_one_core(),
        "scenario": SCENARIO,
        "window_s": WINDOW_S,
        "rounds": ROUNDS,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "physics_hz": physics_hz,
    }
    with stdout_to_stderr():  # pybullet prints on stdout: keep it for the JSON
        for hz in (control_hz, physics_hz):
            out[f"control_{int(hz)}hz"] = _row(physics_hz, hz)
    print(json.dumps(out))


def _median(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run with the median steps/s (a whole row, so its fields stay consistent)."""
    return sorted(runs, key=lambda r: r["steps_per_s"])[len(runs) // 2]


def _row(physics_hz: float, control_hz: float) -> dict[str, Any]:
    """Variants measured in interleaved rounds (other load on the machine hits all alike)."""
    variants: dict[str, Any] = {
        "raw": lambda: raw(physics_hz, control_hz),
        "bridge": lambda: bridge(physics_hz, control_hz, "events"),
        "lockstep": lambda: lockstep(physics_hz, control_hz),
    }
    runs: dict[str, list] = {name: [] for name in variants}
    for _ in range(ROUNDS):
        for name, measure in variants.items():
            runs[name].append(measure())
    row = {name: _median(r) for name, r in runs.items()}
    base = row["raw"]["steps_per_s"]
    for name in variants:
        if name != "raw":
            row[name]["vs_raw"] = round(row[name]["steps_per_s"] / base, 3)
    return row


if __name__ == "__main__":
    sys.exit(main())
