"""Control-loop latency through ROS: bridge state → sea_torque_controller → command back.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=42 .venv/bin/python bench/loop_latency.py

Prints ONE JSON object. For each executor kind (``single``: SingleThreadedExecutor, what
``rclpy.spin`` spins; ``events``: rclpy.experimental.EventsExecutor, what ``omnicrawler run``
and every node's console script — ``ros2 run`` — spin), each placement and each rate (200 Hz,
the boards' SEA loop of robot.yaml control_rates; 500 Hz; 1 kHz; ``--rates``, ``--executors``,
``--placements`` pick a subset):

- ``sea``: the real :class:`~crawler_bridge.node.BridgeNode`, free-running at real time,
  over a state source without physics (joint_states stamped with the wall clock, so the SEA
  controller runs its full control law instead of the stale-data branch), and the real
  :class:`~crawler_control.sea_torque_controller_node.SeaTorqueControllerNode`. Latency = the
  bridge's publication of a state → the bridge receiving the ``sea_commands`` message stamped
  with it (both taken with ``time.perf_counter`` in the bridge's process).
- ``floor``: raw rclpy ping-pong with the same QoS (ping SENSOR, pong COMMAND) and a
  Float64MultiArray of as many doubles as a joint_states message carries (17 joints × 3), a
  timer at the same rate, the same executor kinds.

Placements: ``separate`` — the controller (or the pong) in a child process spawned by this script
(same executor kind, loopback-only DDS, reaped at the end); ``composed`` — both in this process on
one executor. A deadline is missed when the answer to a state has not arrived before the next
state is due (1/rate). ``watchdog_trips``: how often the bridge's command watchdog (its default
``command_timeout_s``) tripped on ``sea_commands`` in the window. ``--busy`` keeps one more
process spinning a busy loop for the whole run (the machine's other core busy). Targets
(reported, never asserted): p50 ≤ 1.3 × floor p50, p99 ≤ 1.5 × floor p99, < 1 % missed
deadlines at 1 kHz; the speed issue's free-run target: 60 s at 200 Hz with the other core busy
(``--rates 200 --executors events --placements separate --window 60 --busy``), zero missed
deadlines, zero watchdog trips, p99 ≤ 1.5 × floor. ``--fifo N`` runs this process and the ones
it spawns (the controller, the pong; not the busy loop) under the real-time policy SCHED_FIFO at
priority N, as ``chrt -f N`` does for a node on the robot (needs CAP_SYS_NICE or an rtprio limit).

``tracking``: the SEA torque-tracking error of a short ``omnicrawler run`` (vertical_glossy, SEAs
scheduled for μ 0.55, the default rates, lockstep: 0.5 s settle then 2.5 s climbing at 0.1 m/s).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

RATES_HZ = (200.0, 500.0, 1000.0)
PLACEMENTS = ("separate", "composed")
EXECUTORS = ("single", "events")
WINDOW_S = 3.0  # measured, per configuration
WARMUP_S = 0.5  # discarded
N_DOUBLES = 51  # joint_states: 17 joints × (position, velocity, effort)


def _executor(kind: str, context: Any) -> Any:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    return (
        EventsExecutor(context=context)
        if kind == "events"
        else SingleThreadedExecutor(context=context)
    )


# ------------------------------------------------------------------------------- the nodes


def _pong(context: Any) -> Any:
    """Echoes every ping (SENSOR QoS in, COMMAND QoS out)."""
    import rclpy
    from std_msgs.msg import Float64MultiArray

    from crawler_msgs_py import qos

    node = rclpy.create_node("pong", context=context)
    pub = node.create_publisher(Float64MultiArray, "bench/pong", qos.COMMAND)
    node.create_subscription(Float64MultiArray, "bench/ping", pub.publish, qos.SENSOR)
    return node


class _Ping:
    """A timer at ``rate_hz`` publishes a ping; the echo's arrival gives the round trip."""

    def __init__(self, context: Any, rate_hz: float) -> None:
        import rclpy
        from std_msgs.msg import Float64MultiArray

        from crawler_msgs_py import qos

        self.node = rclpy.create_node("ping", context=context)
        self.sent: dict[int, float] = {}
        self.rtt: dict[int, float] = {}
        self._seq = 0
        self._msg = Float64MultiArray(data=[0.0] * N_DOUBLES)
        self._pub = self.node.create_publisher(Float64MultiArray, "bench/ping", qos.SENSOR)
        self.node.create_subscription(Float64MultiArray, "bench/pong", self._back, qos.COMMAND)
        self.period_s = 1.0 / rate_hz
        self.active = False
        self.node.create_timer(self.period_s, self._tick)

    def ready(self) -> bool:
        return (
            self.node.count_subscribers("bench/ping") >= 1
            and self.node.count_publishers("bench/pong") >= 1
        )

    def _tick(self) -> None:
        if not self.active:
            return
        self._seq += 1
        self._msg.data[0] = float(self._seq)
        self.sent[self._seq] = time.perf_counter()
        self._pub.publish(self._msg)

    def _back(self, msg: Any) -> None:
        seq = int(msg.data[0])
        if seq in self.sent and seq not in self.rtt:
            self.rtt[seq] = time.perf_counter() - self.sent[seq]

    def destroy(self) -> None:
        self.node.destroy_node()


def _state_source() -> Any:
    """A Backend without physics: the robot braced in the pipe (SEA deflection = a preload),
    time advancing by ``advance``, stamps on the wall clock (epoch s)."""
    from crawler_msgs_py.backend import Backend, BackendSample
    from crawler_msgs_py.messages import RobotCommand, RobotState
    from crawler_msgs_py.names import ALL_JOINTS

    class StateSource(Backend):
        simulated = False

        def __init__(self) -> None:
            self._epoch = time.time()
            self._t = 0.0
            n = len(ALL_JOINTS)
            self._position = np.zeros(n)
            for joint, angle in (("j2", 0.43), ("j3", 0.43)):
                self._position[ALL_JOINTS.index(joint)] = angle
            for motor in ("j2_sea_motor", "j3_sea_motor"):
                self._position[ALL_JOINTS.index(motor)] = 0.43 + 0.25  # 0.25 Nm at k_s 1
            self._zeros = np.zeros(n)

        def start(self) -> None:
            pass

        def stop(self) -> None:
            pass

        def now_s(self) -> float:
            return self._epoch + self._t

        def advance(self, dt_s: float) -> None:
            self._t += dt_s

        def read(self) -> BackendSample:
            return BackendSample(RobotState(self.now_s(), self._position, self._zeros, self._zeros))

        def write(self, command: RobotCommand) -> None:
            pass

    return StateSource()


def _timed_bridge(context: Any, rate_hz: float) -> Any:
    """The real BridgeNode, free-running at real time, timing each state → SEA answer."""
    from rclpy.parameter import Parameter

    from crawler_bridge.node import BridgeNode
    from crawler_msgs_py.names import Topics

    class TimedBridge(BridgeNode):
        def __init__(self) -> None:
            self.sent: dict[float, float] = {}
            self.rtt: dict[float, float] = {}
            self.active = False
            super().__init__(
                _state_source(),
                node_name="bench_bridge",
                context=context,
                paused=True,
                parameter_overrides=[
                    Parameter("publish_rate_hz", value=rate_hz),
                    Parameter("real_time_factor", value=1.0),
                ],
            )

        def _publish_sample(self, sample: Any) -> None:
            super()._publish_sample(sample)
            if self.active:
                self.sent[round(sample.state.stamp_s, 6)] = time.perf_counter()

        def _on_command(self, msg: Any, stream: str, cls: type) -> None:
            now = time.perf_counter()
            if stream == Topics.SEA_COMMANDS:
                stamp = round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 6)
                if stamp in self.sent and stamp not in self.rtt:
                    self.rtt[stamp] = now - self.sent[stamp]
            super()._on_command(msg, stream, cls)

    bridge = TimedBridge()
    bridge.period_s = 1.0 / rate_hz
    return bridge


def _sea_node(context: Any) -> Any:
    from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode

    return SeaTorqueControllerNode(context=context)


# ------------------------------------------------------------------------------- measuring


def _serve(what: str, kind: str) -> int:
    """Child process: the pong or the SEA controller, spun until SIGINT."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = _pong(context) if what == "pong" else _sea_node(context)
    executor = _executor(kind, context)
    executor.add_node(node)
    gc.freeze()  # as a node's main() does once built (crawler_control.node_runtime)
    print("ready", flush=True)
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


class _Child:
    """A spawned ``--serve`` process (loopback-only DDS, this run's domain), reaped on exit."""

    def __init__(self, what: str, kind: str) -> None:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--serve", what, "--executor", kind],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        line = self.proc.stdout.readline() if self.proc.stdout else ""
        if line.strip() != "ready":
            self.close()
            raise RuntimeError(f"--serve {what} did not start")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _watchdog_trips(probe: Any) -> int:
    """The bridge's watchdog trips on ``sea_commands`` so far (0 for the ping)."""
    from crawler_msgs_py.names import Topics

    gate = getattr(probe, "_gate", None)
    return gate.timeouts(Topics.SEA_COMMANDS) if gate is not None else 0


def _stats(sent: dict, rtt: dict, period_s: float) -> dict[str, Any]:
    """Latency percentiles (µs) over the states sent in the window, and missed deadlines."""
    keys = sorted(sent)
    if not keys:
        return {"samples": 0}
    lat = np.array([rtt[k] for k in keys if k in rtt]) * 1e6
    missed = sum(1 for k in keys if k not in rtt or rtt[k] > period_s)
    span = sent[keys[-1]] - sent[keys[0]]
    return {
        "samples": len(keys),
        "achieved_rate_hz": round((len(keys) - 1) / span, 1) if span > 0 else 0.0,
        "p50_us": round(float(np.percentile(lat, 50)), 1) if lat.size else None,
        "p99_us": round(float(np.percentile(lat, 99)), 1) if lat.size else None,
        "max_us": round(float(lat.max()), 1) if lat.size else None,
        "unanswered": len(keys) - int(lat.size),
        "missed_deadline_pct": round(100.0 * missed / len(keys), 2),
    }


def _spin_for(executor: Any, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def _spin_until(executor: Any, condition: Any, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise RuntimeError("discovery timed out")
        executor.spin_once(timeout_sec=0.02)


def measure(
    what: str, placement: str, kind: str, rate_hz: float, window_s: float = WINDOW_S
) -> dict[str, Any]:
    """One configuration: ``what`` is 'floor' or 'sea'."""
    import rclpy

    from crawler_msgs_py.names import Topics

    context = rclpy.Context()
    rclpy.init(context=context)
    executor = _executor(kind, context)
    child = None
    nodes: list[Any] = []
    try:
        if placement == "separate":
            child = _Child("pong" if what == "floor" else "sea", kind)
        elif what == "floor":
            nodes.append(_pong(context))
        else:
            nodes.append(_sea_node(context))
        if what == "floor":
            probe = _Ping(context, rate_hz)
            nodes.append(probe.node)
            ready = probe.ready
        else:
            probe = _timed_bridge(context, rate_hz)
            nodes.append(probe)
            bridge = probe

            def ready() -> bool:
                return (
                    bridge.count_subscribers(Topics.JOINT_STATES) >= 1
                    and bridge.count_publishers(Topics.SEA_COMMANDS) >= 1
                )

        for node in nodes:
            executor.add_node(node)
        _spin_until(executor, ready)
        gc.freeze()  # as a node's main() does once built (crawler_control.node_runtime)
        if what == "floor":
            probe.active = True
        else:
            probe.paused = False
        _spin_for(executor, WARMUP_S)
        probe.sent.clear()
        probe.rtt.clear()
        trips = _watchdog_trips(probe)
        probe.active = True
        _spin_for(executor, window_s)
        probe.active = False
        sent = dict(probe.sent)
        _spin_for(executor, 0.1)  # let the last answers in
        stats = _stats(sent, probe.rtt, probe.period_s)
        if what == "sea":
            stats["watchdog_trips"] = _watchdog_trips(probe) - trips
        return stats
    finally:
        if what == "sea":
            getattr(probe, "shutdown", lambda: None)()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        if child is not None:
            child.close()


def tracking() -> dict[str, Any]:
    """SEA torque tracking through the bringup (lockstep, the default rates)."""
    from crawler_bringup.plan import RunOptions
    from crawler_bringup.run import execute
    from crawler_sim_bridge.stdio import stdout_to_stderr

    with stdout_to_stderr():
        r = execute(
            RunOptions("vertical_glossy", speed_mps=0.1, duration_s=3.0, settle_s=0.5, sea="on")
        ).report
    return {
        "run": "omnicrawler run --scenario vertical_glossy --sea on --settle 0.5 --duration 3",
        "sea_setpoints_nm": r["sea_setpoints_nm"],
        "torque_rms_error_nm": r["torque_rms_error_nm"],
        "climbed_m": r["climbed_m"],
        "loop_rate_hz": r["loop_rate_hz"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--serve", choices=("pong", "sea"), help=argparse.SUPPRESS)
    parser.add_argument("--executor", choices=EXECUTORS, default="single", help=argparse.SUPPRESS)
    parser.add_argument("--window", type=float, default=WINDOW_S, help="s per configuration")
    parser.add_argument("--rates", type=_floats, default=RATES_HZ, help="Hz, comma-separated")
    parser.add_argument("--executors", type=_names(EXECUTORS), default=EXECUTORS)
    parser.add_argument("--placements", type=_names(PLACEMENTS), default=PLACEMENTS)
    parser.add_argument("--busy", action="store_true", help="a busy-loop process meanwhile")
    parser.add_argument("--fifo", type=int, metavar="N", help="SCHED_FIFO priority N (1-99)")
    args = parser.parse_args()
    if args.serve:
        return _serve(args.serve, args.executor)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.busy else None
    if args.fifo is not None:  # after the busy loop started: it keeps the normal policy
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
    try:
        results = _measure_all(args)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    out = {
        "bench": "loop_latency",
        "window_s": args.window,
        "busy_process": args.busy,
        "sched_fifo_priority": args.fifo,
        "machine": {
            "cpus": os.cpu_count(),
            "load_avg_1min": round(os.getloadavg()[0], 2),
            "python": platform.python_version(),
            "rmw": os.environ.get("RMW_IMPLEMENTATION", "default"),
        },
        "targets": "p50 <= 1.3 x floor, p99 <= 1.5 x floor, < 1 % missed deadlines at 1 kHz",
        "latency": results,
        "tracking": tracking(),
    }
    print(json.dumps(out))
    return 0


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def _names(valid: tuple[str, ...]) -> Any:
    def parse(text: str) -> tuple[str, ...]:
        names = tuple(text.split(","))
        if not set(names) <= set(valid):
            raise argparse.ArgumentTypeError(f"choose from {', '.join(valid)}")
        return names

    return parse


def _measure_all(args: argparse.Namespace) -> dict[str, Any]:
    results: dict[str, Any] = {}
    for kind in args.executors:
        for placement in args.placements:
            for rate in args.rates:
                key = f"{kind}/{placement}/{int(rate)}hz"
                floor = measure("floor", placement, kind, rate, args.window)
                sea = measure("sea", placement, kind, rate, args.window)
                ratio = {}
                if floor.get("p50_us") and sea.get("p50_us"):
                    ratio = {
                        "p50_vs_floor": round(sea["p50_us"] / floor["p50_us"], 2),
                        "p99_vs_floor": round(sea["p99_us"] / floor["p99_us"], 2),
                    }
                    ratio["meets_targets"] = (
                        ratio["p50_vs_floor"] <= 1.3
                        and ratio["p99_vs_floor"] <= 1.5
                        and (rate < 1000 or sea["missed_deadline_pct"] < 1.0)
                    )
                results[key] = {"floor": floor, "sea": sea, **ratio}
                print(f"{key}: {results[key]}", file=sys.stderr)
    return results


if __name__ == "__main__":
    sys.exit(main())
