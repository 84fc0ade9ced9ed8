"""The fault campaign's multi-process rows (``bench/faults.py``): the bridge (sim, free-running
at real time) and the controllers as separate processes, each on its YAML plus the parameters
``omnicrawler run`` plans for the pipe (as the launch file starts them), on a ROS domain of
their own; a probe in this process climbs them at 0.1 m/s (``cmd_body``) and records ground
truth and ``/diagnostics``. module_sync is stalled (SIGSTOP … SIGCONT) or killed (SIGKILL, then
started again). Also a second ``omnicrawler run`` on the domain of a first. Every process
spawned here is reaped (SIGINT, then SIGKILL after 10 s)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor

from crawler_bringup.domain import run_domain
from crawler_bringup.fault_campaign import (
    FAULT_AT_S,
    HOLD_S,
    RECOVER_S,
    SCENARIO,
    SPEED_MPS,
    FaultRow,
    Outcome,
    detection,
    make_row,
    moved_mm,
    status,
)
from crawler_bringup.plan import RunOptions, plan_run
from crawler_model.config import config_dir
from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import BodyCommand, stamp_to_s
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

STALLS_S = (0.3, 1.0, 3.0)
STALLED = "module_sync"
#: node → its YAMLs under config/
NODES = {
    "teleop": ("teleop.yaml", "teleop_xbox.yaml"),
    "module_sync": ("module_sync.yaml",),
    "roll_alignment": ("roll_alignment.yaml",),
    "sea_torque_controller": ("sea_torque_controller.yaml",),
}
START_TIMEOUT_S = 90.0  # wall: the processes start and the sim reaches the fault


def _command(name: str) -> list[str]:
    """A console script beside this interpreter, else its module."""
    script = Path(sys.executable).with_name(name)
    if script.is_file():
        return [str(script)]
    module = "crawler_bringup.cli" if name == "omnicrawler" else None
    if module is None:
        raise FileNotFoundError(f"console script {name} not installed beside {sys.executable}")
    return [sys.executable, "-m", module]


def _reap(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGCONT)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class ProcessStack:
    """The bridge and the four controllers as processes on ``domain_id``, and the probe."""

    def __init__(self, domain_id: int, physics_hz: float) -> None:
        self.env = os.environ | {
            "ROS_DOMAIN_ID": str(domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        }
        self.tmp = Path(tempfile.mkdtemp(prefix="faults_"))
        self.plan = plan_run(RunOptions(SCENARIO))
        self.procs: dict[str, subprocess.Popen] = {}
        self.clock_s = 0.0
        self.series: tuple[list[float], list[float]] = ([], [])
        self.diags: list[tuple[float, list[Diagnostic]]] = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("fault_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        for topic, callback in (
            (Topics.CLOCK, self._on_clock),
            (Topics.GROUND_TRUTH_CONTACTS, self._on_contacts),
            (Topics.DIAGNOSTICS, self._on_diag),
        ):
            spec = TOPICS[topic]
            self.node.create_subscription(spec.msg_type, spec.name, callback, spec.qos)
        spec = TOPICS[Topics.BODY_COMMAND]
        climb = self.node.create_publisher(spec.msg_type, spec.name, spec.qos)
        self.node.create_timer(0.05, lambda: climb.publish(BodyCommand(SPEED_MPS).to_msg()))
        bridge = {"scenario": SCENARIO, "physics_hz": physics_hz, "publish_rate_hz": physics_hz}
        self.start("bridge", ("bridge.yaml",), bridge)
        for name, files in NODES.items():
            self.start(name, files, {"use_sim_time": True})

    def _on_clock(self, msg: Any) -> None:
        self.clock_s = stamp_to_s(msg.clock)

    def _on_contacts(self, msg: Any) -> None:
        self.series[0].append(self.clock_s)
        self.series[1].append(ContactTruth.from_msg(msg).axial_position_m)

    def _on_diag(self, msg: Any) -> None:
        entries = [Diagnostic.from_msg(s) for s in msg.status]
        if any(d.name.startswith("omnicrawler/bridge") for d in entries):
            self.diags.append((stamp_to_s(msg.header.stamp), entries))

    def start(self, name: str, files: tuple[str, ...], extra: dict[str, Any]) -> None:
        """Start node ``name`` with its YAMLs, the plan's parameters and ``extra``."""
        values = dict(self.plan.params.get(name, {})) | extra
        values = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
        own = self.tmp / f"{name}.yaml"
        own.write_text(yaml.safe_dump({f"/**/{name}": {"ros__parameters": values}}))
        args = [*_command(name), "--ros-args"]
        for f in (*(str(config_dir() / f) for f in files), str(own)):
            args += ["--params-file", f]
        log = open(self.tmp / f"{name}.log", "ab")  # noqa: SIM115 (the child's, closed with it)
        self.procs[name] = subprocess.Popen(
            args, env=self.env, stdout=log, stderr=subprocess.STDOUT
        )
        log.close()

    def spin_wall(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, t_s: float, timeout_s: float = START_TIMEOUT_S) -> None:
        """Spin until backend time reaches ``t_s``. Raises RuntimeError on timeout."""
        deadline = time.monotonic() + timeout_s
        while self.clock_s < t_s:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the stack did not reach {t_s} s (logs in {self.tmp})")
            self.executor.spin_once(timeout_sec=0.01)

    def signal(self, name: str, sig: int) -> None:
        os.kill(self.procs[name].pid, sig)

    def row(self, fault: str, o: Outcome, **kwargs: Any) -> FaultRow:
        return make_row(fault, "sim", *self.series, o, **kwargs)

    def close(self) -> None:
        for proc in self.procs.values():
            _reap(proc)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _stack_row(physics_hz: float, inject: Any) -> FaultRow:
    with run_domain({}) as (domain_id, _picked):
        stack = ProcessStack(domain_id, physics_hz)
        try:
            stack.spin_until(FAULT_AT_S)
            return inject(stack)
        finally:
            stack.close()


def _stall(stack: ProcessStack, seconds: float) -> FaultRow:
    t0 = stack.clock_s
    stack.signal(STALLED, signal.SIGSTOP)
    stack.spin_wall(seconds)
    stack.signal(STALLED, signal.SIGCONT)
    end = stack.clock_s
    stack.spin_wall(RECOVER_S + 0.5)
    detect, message = detection(stack.diags, status("bridge: watchdog"), t0)
    o = Outcome(t0, detect, message, end, (end + 0.5, stack.clock_s))
    note = f"stalled {round(end - t0, 2)} s of backend time" if detect is None else ""
    return stack.row(f"process stall {seconds:g} s ({STALLED})", o, note=note)


def stalls(physics_hz: float) -> list[FaultRow]:
    """module_sync's process stopped for each of STALLS_S (wall), then continued."""
    return [_stack_row(physics_hz, lambda st, s=s: _stall(st, s)) for s in STALLS_S]


def _kill(stack: ProcessStack) -> FaultRow:
    t0 = stack.clock_s
    stack.signal(STALLED, signal.SIGKILL)
    stack.procs[STALLED].wait()
    stack.spin_wall(HOLD_S)
    end = stack.clock_s
    stack.start(STALLED, NODES[STALLED], {"use_sim_time": True})
    restarted = None
    deadline = time.monotonic() + 30.0
    while restarted is None and time.monotonic() < deadline:
        stack.spin_wall(0.1)
        restarted = next(
            (t for t, e in stack.diags if t > end and _fresh(e, Topics.MODULE_COMMANDS)), None
        )
    if restarted is not None:
        stack.spin_wall(RECOVER_S + 0.5)
    detect, message = detection(stack.diags, status("bridge: watchdog"), t0)
    window = None if restarted is None else (restarted + 0.5, stack.clock_s)
    o = Outcome(t0, detect, message, end, window)
    note = "not commanding again within 30 s"
    if window is not None:
        moved = moved_mm(*stack.series, *window)
        note = (
            f"restarted; commanding again {restarted - end:.1f} s later, then {moved:g} mm "
            f"in {window[1] - window[0]:.2f} s"
        )
    return stack.row(f"node kill ({STALLED}, SIGKILL)", o, recovered_as="after restart", note=note)


def _fresh(entries: list[Diagnostic], stream: str) -> bool:
    watchdog = next((d for d in entries if d.name.endswith("bridge: watchdog")), None)
    return watchdog is not None and watchdog.values.get(f"{stream}.status") == "active"


def kill(physics_hz: float) -> FaultRow:
    """module_sync SIGKILLed mid-climb, held HOLD_S, then started again."""
    return _stack_row(physics_hz, _kill)


# --- a second run on the domain of a first ------------------------------------------------------

CONFLICT = "another robot or run publishes on ROS_DOMAIN_ID"
RUN_S = 8.0
SECOND_AFTER_S = 4.5  # wall, after the first started: it is climbing by then


def _run(args: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [*_command("omnicrawler"), "run", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen, timeout_s: float = 180.0) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _reap(proc)
        out, err = proc.communicate()
    return proc.returncode, out, err


def concurrent_run(physics_hz: float) -> FaultRow:
    """``omnicrawler run`` (RUN_S at 0.1 m/s), a second one on its domain SECOND_AFTER_S later:
    the second must be refused (exit 1, one line), the first climb as one alone does."""
    hz = str(physics_hz)
    args = ["--duration", str(RUN_S), "--json", "--physics-hz", hz, "--rate", hz]
    with run_domain({}) as (domain_id, _picked):
        env = os.environ | {
            "ROS_DOMAIN_ID": str(domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        }
        alone = _finish(_run(args, env))
        first = _run(args, env)
        time.sleep(SECOND_AFTER_S)
        second = _run(args, env)
        results = [_finish(first), _finish(second)]
    (code1, _out1, err1), (code2, _out2, err2) = results
    refused = code2 == 1 and CONFLICT in err2 and "Traceback" not in err2
    lines = [x for x in err2.splitlines() if x.startswith("omnicrawler run:")]
    climbed = [
        json.loads(out)["climbed_m"] if code == 0 else None for code, out, _ in (alone, results[0])
    ]
    drift = None if None in climbed else round(1000.0 * abs(climbed[1] - climbed[0]), 2)
    note = (
        f"second: exit {code2}, {len(lines)} error line(s); first: exit {code1}, climbed "
        f"{climbed[1]} m (alone {climbed[0]} m): drift = the difference"
    )
    if code1 != 0:
        note += f"; first: {err1.strip().splitlines()[-1] if err1.strip() else ''}"
    return FaultRow(
        "concurrent run (same ROS_DOMAIN_ID)",
        "sim",
        refused,
        None,
        "second run refused before publishing" if refused else (lines[-1] if lines else ""),
        drift,
        "yes (first never disturbed)" if code1 == 0 and refused else "no",
        note,
        holds=False,
    )
