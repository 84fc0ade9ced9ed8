"""The fault campaign (issue 10): each fault injected into the running stack climbing
``vertical_glossy`` at 0.1 m/s (μ 0.55, SEAs clamping online), at 2 s of backend time; one row
each — detected on ``/diagnostics`` (after how long), the safe state the bridge and boards
report, the robot's ground-truth drift, recovered (``crawler_bringup.fault_campaign``).

In one process (``crawler_bringup.compose.Bringup``, lockstep): command silence per stream
(a controller taken off the executor, put back), NaN/short messages, a rogue e-stop clear, and
on ``can-emulated`` a 0.5 s bus-off, board silence, garbage and replayed frames (a second
python-can ``virtual`` bus on the emulator's channel). In separate processes
(``fault_stack.py``): process stalls of module_sync (SIGSTOP/SIGCONT), its SIGKILL and restart,
and a second ``omnicrawler run`` on the domain of a first. Every row on a ROS domain of its own.
Prints one JSON list of rows on stdout and the markdown table on stderr.

    python bench/faults.py [--only NAME ...] [--fast] [--physics-hz 240]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import can
import numpy as np
import rclpy
from diagnostic_msgs.srv import AddDiagnostics
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from crawler_bringup.compose import Bringup
from crawler_bringup.domain import run_domain
from crawler_bringup.fault_campaign import (
    FAULT_AT_S,
    HOLD_S,
    RECOVER_S,
    SCENARIO,
    SPEED_MPS,
    FaultRow,
    Outcome,
    Predicate,
    detection,
    hold_drift_mm,
    last_status,
    make_row,
    markdown,
    status,
)
from crawler_bringup.plan import RunOptions, plan_run
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import BodyCommand, ModuleCommand, SeaCommand
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.topics import TOPICS
from crawler_sim_bridge.stdio import stdout_to_stderr

SETTLE_S = 0.2
CAN_FAULT_S = 0.5  # bus-off, board silence, garbage and replay last this long


class Stage:
    """A one-process bringup climbing ``SCENARIO`` on ``backend`` on a domain of its own, with a
    probe recording ``/diagnostics`` (backend time of each array, its statuses)."""

    def __init__(self, backend: str, physics_hz: float, domain_id: int) -> None:
        rate = {"physics_hz": physics_hz, "rate_hz": physics_hz}
        opts = RunOptions(SCENARIO, SPEED_MPS, backend=backend, settle_s=SETTLE_S, **rate)
        self.b = Bringup(opts, plan_run(opts), domain_id)
        self.diags: list[tuple[float, list[Diagnostic]]] = []
        self.probe = self.node("fault_probe")
        spec = TOPICS[Topics.DIAGNOSTICS]
        self.probe.create_subscription(spec.msg_type, spec.name, self._on_diag, spec.qos)
        if not self.b.wait_for_discovery():
            raise RuntimeError("the bringup's nodes did not discover each other")

    def _on_diag(self, msg: Any) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.diags.append((stamp, [Diagnostic.from_msg(s) for s in msg.status]))

    def node(self, name: str) -> Any:
        return self.b.add(rclpy.create_node(name, context=self.b.context))

    def publisher(self, node: Any, topic: str) -> Any:
        spec = TOPICS[topic]
        pub = node.create_publisher(spec.msg_type, spec.name, spec.qos)
        deadline = time.monotonic() + 5.0
        while not pub.get_subscription_count() and time.monotonic() < deadline:
            self.b.executor.spin_once(timeout_sec=0.01)
        return pub

    def run(self, seconds: float) -> None:
        self.b.run(seconds, lambda _t: None)

    def now(self) -> float:
        return self.b.bridge.now_s()

    def series(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.b.monitor.t_s), np.array(self.b.monitor.axial_m)

    def detection(self, pred: Predicate, t0_s: float) -> tuple[float | None, str]:
        return detection(self.diags, pred, t0_s)

    def last(self, suffix: str) -> Diagnostic | None:
        return last_status(self.diags, suffix)

    def call(self, srv_type: Any, name: str, request: Any) -> Any:
        client = self.probe.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=5.0):
            raise RuntimeError(f"no {name} service")
        future = client.call_async(request)
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            self.b.executor.spin_once(timeout_sec=0.01)
        return future.result()

    def close(self) -> None:
        self.b.close()


@contextlib.contextmanager
def stage(backend: str, physics_hz: float) -> Iterator[Stage]:
    with run_domain({}) as (domain_id, _picked):
        made = Stage(backend, physics_hz, domain_id)
        try:
            yield made
        finally:
            made.close()


def row(s: Stage, fault: str, o: Outcome, **kwargs: Any) -> FaultRow:
    t, x = s.series()
    return make_row(fault, s.b.opts.backend, t, x, o, **kwargs)


# --- one process, sim ---------------------------------------------------------------------------

_SILENCED = {
    Topics.MODULE_COMMANDS: ("module_sync", status("bridge: watchdog")),
    Topics.SEA_COMMANDS: ("sea", status("bridge: watchdog")),
    Topics.BODY_COMMAND: ("commander", status("module_sync: sync")),
}


def silence(stream: str, physics_hz: float) -> FaultRow:
    """The publisher of ``stream`` taken off the executor for HOLD_S (its process silent,
    not dead: nothing published on the way out), then back."""
    attr, pred = _SILENCED[stream]
    with stage("sim", physics_hz) as s:
        s.run(FAULT_AT_S)
        node = getattr(s.b, attr)
        t0 = s.now()
        s.b.executor.remove_node(node)
        s.run(HOLD_S)
        end = s.now()
        s.b.executor.add_node(node)
        s.run(RECOVER_S)
        detect, message = s.detection(pred, t0)
        o = Outcome(t0, detect, message, end, (end + 0.5, s.now()))
        holds = stream != Topics.SEA_COMMANDS
        note = ""
        if not holds:
            note = "the SEAs hold their last torque, the drives climb on: drift = off the path"
        if stream == Topics.BODY_COMMAND:  # module_sync zeroes a stale cmd_body and warns
            timeout = s.b.module_sync.params["cmd_timeout_s"]
            t, x = s.series()
            after = hold_drift_mm(t, x, t0 + timeout + 0.1, end)
            note = (
                f"module_sync zeroes cmd_body older than cmd_timeout_s {timeout} s and holds "
                f"(drift {after} mm from then)"
            )
        return row(s, f"command silence: {stream}", o, note=note, holds=holds)


def _bad_messages() -> dict[str, list[Any]]:
    """Per input topic, malformed messages: NaN values and arrays one short."""
    nan_module = ModuleCommand.zero().to_msg()
    nan_module.velocity = [math.nan] * len(nan_module.name)
    short_module = ModuleCommand.zero().to_msg()
    short_module.name, short_module.velocity = short_module.name[:-1], short_module.velocity[:-1]
    short_module.effort = short_module.effort[:-1]
    nan_sea = SeaCommand.zero().to_msg()
    nan_sea.effort = [math.nan] * len(nan_sea.name)
    nan_body = BodyCommand(SPEED_MPS).to_msg()
    nan_body.linear.x = math.nan
    return {
        Topics.MODULE_COMMANDS: [nan_module, short_module],
        Topics.SEA_COMMANDS: [nan_sea],
        Topics.BODY_COMMAND: [nan_body],
        Topics.JOY: [Joy(axes=[math.nan] * 8, buttons=[0] * 11), Joy(axes=[0.0], buttons=[])],
    }


#: The inputs of the NaN / short rows: the bridge's command streams, the controllers' inputs.
BRIDGE_INPUTS = (Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS)
CONTROLLER_INPUTS = (Topics.BODY_COMMAND, Topics.JOY)


def _counted(d: Diagnostic) -> bool:
    """module_sync's or teleop's status counts a rejected message."""
    key = {"module_sync: sync": "malformed", "teleop: joystick": "rejected"}
    return any(d.name.endswith(n) and d.values.get(k, "0") != "0" for n, k in key.items())


def malformed(physics_hz: float, topics: tuple[str, ...] = BRIDGE_INPUTS) -> FaultRow:
    """NaN and short messages on ``topics`` at 20 Hz (wall) for HOLD_S of backend time; every
    one must be rejected and counted (the bridge's inputs or module_sync's and teleop's
    statuses), the climb unaffected."""
    with stage("sim", physics_hz) as s:
        s.run(FAULT_AT_S)
        rogue = s.node("rogue")
        bad = {k: v for k, v in _bad_messages().items() if k in topics}
        pubs = {topic: s.publisher(rogue, topic) for topic in bad}

        def send() -> None:
            for topic, msgs in bad.items():
                for msg in msgs:
                    pubs[topic].publish(msg)

        t0 = s.now()
        timer = rogue.create_timer(0.05, send)
        s.run(HOLD_S)
        rogue.destroy_timer(timer)
        end = s.now()
        s.run(RECOVER_S)
        on_bridge = topics == BRIDGE_INPUTS
        detect, message = s.detection(status("bridge: inputs") if on_bridge else _counted, t0)
        if not on_bridge and detect is not None:
            message = "counted on the controllers' statuses, level unchanged"
        inputs, sync, teleop, loop, watchdog = (
            s.last(n)
            for n in ("bridge: inputs", "sync", "teleop: joystick", "bridge: loop", "watchdog")
        )
        counts = {
            "module_commands": inputs.values.get("module_commands.malformed") if inputs else None,
            "sea_commands": inputs.values.get("sea_commands.malformed") if inputs else None,
            "cmd_body at module_sync": sync.values.get("malformed") if sync else None,
            "joy at teleop": teleop.values.get("rejected") if teleop else None,
        }
        shown = list(counts.items())[:2] if on_bridge else list(counts.items())[2:]
        note = "rejected and counted: " + ", ".join(f"{k} {v}" for k, v in shown)
        if loop and watchdog:
            note += (
                f"; lockstep stalls {loop.values.get('lockstep_stalls')}, watchdog trips "
                f"{watchdog.values.get('module_commands.timeouts')} / "
                f"{watchdog.values.get('sea_commands.timeouts')}"
            )
        o = Outcome(t0, detect, message, end, (end, s.now()))
        name = f"NaN / short messages on {', '.join(topics)}"
        return row(s, name, o, safe_state=f"ignored ({message})", note=note, holds=False)


def rogue_clear(physics_hz: float) -> FaultRow:
    """An operator's ``true`` on ``e_stop`` mid-climb; then a rogue node's ``false`` on it and
    a rogue ``cmd_body`` of 0.1 m/s at 20 Hz for HOLD_S; then a named ``reset_e_stop``."""
    with stage("sim", physics_hz) as s:
        s.run(FAULT_AT_S)
        operator, rogue = s.node("operator"), s.node("rogue")
        latch = s.publisher(operator, Topics.E_STOP)
        clear, drive = s.publisher(rogue, Topics.E_STOP), s.publisher(rogue, Topics.BODY_COMMAND)
        t0 = s.now()
        latch.publish(Bool(data=True))
        s.run(0.3)
        clear.publish(Bool(data=False))
        timer = rogue.create_timer(0.05, lambda: drive.publish(BodyCommand(SPEED_MPS).to_msg()))
        s.run(HOLD_S)
        rogue.destroy_timer(timer)
        end = s.now()
        safety = s.last("bridge: safety")
        reset = s.call(
            AddDiagnostics, Services.RESET_E_STOP, AddDiagnostics.Request(load_namespace="campaign")
        )
        s.run(RECOVER_S)
        detect, message = s.detection(status("bridge: safety", Level.ERROR), t0)
        refused = safety.values.get("refused_clears") if safety else None
        note = f"refused clears {refused}; rogue cmd_body during the latch; reset: {reset.message}"
        o = Outcome(t0, detect, message, end, (end + 0.5, s.now()))
        return row(s, "rogue e-stop clear", o, recovered_as="after reset", note=note)


# --- one process, can-emulated ------------------------------------------------------------------


class BusTap:
    """A second node on the emulated bus, acting at every emulator step (backend time):
    ``actions`` get the time; frames it hears are kept while ``recording``."""

    def __init__(self, backend: Any) -> None:
        self.backend, self.emulator = backend, backend.emulator
        self.bus = can.Bus(interface="virtual", channel=self.emulator.channel)
        self.actions: list[Callable[[float], None]] = []
        self.recording = False
        self.heard: list[tuple[float, can.Message]] = []
        self._step = self.emulator.step
        self.emulator.step = self._on_step

    def _on_step(self, dt_s: float, hold_plant: bool = False) -> None:
        now = self.backend.now_s()
        while (msg := self.bus.recv(0.0)) is not None:
            if self.recording:
                self.heard.append((now, msg))
        for action in self.actions:
            action(now)
        self._step(dt_s, hold_plant)

    def close(self) -> None:
        self.emulator.step = self._step
        self.bus.shutdown()


def _board_states(backend: Any) -> str:
    states = sorted({f"{b.state.name}" for b in backend.emulator.boards.values()})
    return "boards " + "/".join(states)


def can_fault(kind: str, physics_hz: float) -> FaultRow:
    """On ``can-emulated``: ``bus_off`` (the host's controller, CAN_FAULT_S), ``silence`` (board
    M2 off the bus for CAN_FAULT_S), ``garbage`` (random payloads of random length on the DBC's
    ids, 3 frames per 5 ms, for CAN_FAULT_S) or ``replay`` (CAN_FAULT_S of every frame recorded
    1 s earlier, sent again at their pace). Faults that latch the boards' watchdog FAULT are
    recovered through the bridge's ``enable`` service."""
    with stage("can-emulated", physics_hz) as s:
        backend = s.b.bridge.backend
        tap = BusTap(backend)
        try:
            if kind == "replay":
                s.run(FAULT_AT_S - 1.0)
                tap.recording = True
                s.run(CAN_FAULT_S)
                tap.recording = False
                s.run(1.0 - CAN_FAULT_S)
            else:
                s.run(FAULT_AT_S)
            t0 = s.now()
            pred, inject, note = _can_injection(kind, tap, t0)
            inject()
            s.run(CAN_FAULT_S)
            tap.actions.clear()
            if kind == "silence":
                backend.emulator.drop_board("M2", False)
            s.run(HOLD_S - CAN_FAULT_S)
            end = s.now()
            states = _board_states(backend)
            lost = [n for n, link in backend.can.boards.items() if link.lost]
            recovered_as = "yes"
            if lost:
                s.call(SetBool, Services.ENABLE, SetBool.Request(data=True))
                recovered_as = "after re-enable"
                note = "; ".join(
                    filter(None, [note, f"lost (held until re-enabled): {', '.join(lost)}"])
                )
            s.run(RECOVER_S)
            detect, message = s.detection(pred, t0)
            # held until the re-enable, or until the fault ended (it resumes by itself)
            fault_end = end if lost else t0 + CAN_FAULT_S
            o = Outcome(t0, detect, message, fault_end, (end + 0.5, s.now()))
            safe = f"{message}; {states}" if message else states
            holds = kind != "garbage"  # garbage is rejected: the robot climbs on
            if not holds:
                note = "; ".join(filter(None, [note, "rejected: climbs on; drift = off the path"]))
            return row(
                s,
                _CAN_NAMES[kind],
                o,
                safe_state=safe,
                recovered_as=recovered_as,
                note=note,
                holds=holds,
            )
        finally:
            tap.close()


_CAN_NAMES = {
    "bus_off": f"CAN bus-off {CAN_FAULT_S} s",
    "silence": f"board silence (M2, {CAN_FAULT_S} s)",
    "garbage": f"garbage frames ({CAN_FAULT_S} s)",
    "replay": f"stale / replayed frames ({CAN_FAULT_S} s, recorded 1 s before)",
}


def _can_injection(kind: str, tap: BusTap, t0: float) -> tuple[Predicate, Callable[[], None], str]:
    """(the detecting status, the injection, a note) of a CAN fault."""
    emulator = tap.emulator
    if kind == "bus_off":
        return status("can: bus", Level.ERROR), lambda: emulator.force_bus_off(CAN_FAULT_S), ""
    if kind == "silence":
        return status("can: board M2"), lambda: emulator.drop_board("M2"), ""
    if kind == "garbage":
        rng = np.random.default_rng(10)
        ids = sorted({m.frame_id for m in tap.backend.can.codec.db.messages})

        def garbage(_now: float) -> None:
            for _ in range(3):
                data = rng.integers(0, 256, size=int(rng.integers(0, 9)), dtype=np.uint8)
                tap.bus.send(can.Message(arbitration_id=int(rng.choice(ids)), data=bytes(data)))

        return _bad_frames(), lambda: tap.actions.append(garbage), "seeded random, 600 frames/s"
    recorded = [(t - tap.heard[0][0], m) for t, m in tap.heard]
    sent = [0]

    def replay(now: float) -> None:
        while sent[0] < len(recorded) and recorded[sent[0]][0] <= now - t0:
            tap.bus.send(recorded[sent[0]][1])
            sent[0] += 1

    return _bad_frames(), lambda: tap.actions.append(replay), f"{len(recorded)} frames replayed"


def _bad_frames() -> Predicate:
    """The host's protocol counters or a board's invalid frames, reported."""
    return lambda d: (
        d.level >= Level.WARN
        and (d.name.endswith("can: protocol") or d.name.startswith("omnicrawler/can: board"))
    )


# --- the campaign -------------------------------------------------------------------------------


def _rows() -> dict[str, tuple[bool, Callable[[float], FaultRow | list[FaultRow]]]]:
    """name → (fast, run(physics_hz))."""
    import fault_stack  # beside this file: the multi-process rows

    return {
        "silence_module_commands": (True, lambda hz: silence(Topics.MODULE_COMMANDS, hz)),
        "silence_sea_commands": (False, lambda hz: silence(Topics.SEA_COMMANDS, hz)),
        "silence_cmd_body": (False, lambda hz: silence(Topics.BODY_COMMAND, hz)),
        "stall": (False, fault_stack.stalls),
        "kill": (False, fault_stack.kill),
        "bus_off": (True, lambda hz: can_fault("bus_off", hz)),
        "board_silence": (False, lambda hz: can_fault("silence", hz)),
        "garbage": (False, lambda hz: can_fault("garbage", hz)),
        "replay": (False, lambda hz: can_fault("replay", hz)),
        "malformed_bridge": (False, malformed),
        "malformed_controllers": (True, lambda hz: malformed(hz, CONTROLLER_INPUTS)),
        "rogue_clear": (True, rogue_clear),
        "concurrent_run": (False, fault_stack.concurrent_run),
    }


def campaign(names: list[str] | None, fast: bool, physics_hz: float) -> list[FaultRow]:
    """The rows named (all, or the fast ones), in the table's order."""
    out: list[FaultRow] = []
    for name, (is_fast, run) in _rows().items():
        if (names and name not in names) or (fast and not is_fast):
            continue
        made = run(physics_hz)
        out += made if isinstance(made, list) else [made]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    names = list(_rows())
    parser.add_argument("--only", nargs="+", choices=names, help="run these rows only")
    parser.add_argument("--fast", action="store_true", help="the fast rows only (the test's)")
    parser.add_argument("--physics-hz", type=float, default=240.0, help="physics and state rate")
    parser.add_argument("--markdown", action="store_true", help="the table on stdout instead")
    args = parser.parse_args()
    with stdout_to_stderr():
        rows = campaign(args.only, args.fast, args.physics_hz)
    table = markdown(rows)
    if args.markdown:
        print(table)
    else:
        print(json.dumps([r.to_dict() for r in rows]))
        print(table, file=sys.stderr)


if __name__ == "__main__":
    main()
