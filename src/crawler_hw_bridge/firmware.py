"""Firmware of one emulated CAN board: the board state machine, its watchdogs, setpoints and
feedback schedule, speaking ``omnicrawler.dbc``::

    BOOT --boot_time_s--> READY --SetState(ENABLE), host heartbeat fresh--> ENABLED
    ENABLED --a command stream fails its E2E check--> HOLD --all valid again--> ENABLED
    ENABLED/HOLD --heartbeat or setpoint watchdog--> FAULT   (latched: heartbeats and
                                                              setpoints do not clear it)
    FAULT --SetState(ENABLE), host heartbeat fresh--> ENABLED   (resumes from the hold)
    ENABLED/HOLD/FAULT --SetState(IDLE)--> READY
    any --EStop(STOP)--> ESTOP --EStop(RELEASE)--> READY

Every cyclic command frame (and SetState) is E2E-checked (`crawler_hw_bridge.e2e`): a stream
that times out (its frames stopped for ``E2EMaxDeltaCounter`` + ½ cycles, the host silent or
bus-off) or delivers a repeated, out-of-sequence frame puts an ENABLED board in HOLD at once;
it returns to ENABLED by itself once each of its command streams has passed
``E2ERecoveryFrames`` checks in a row (the frame that completes it is applied). Only frames
that pass feed the watchdogs, which run on in HOLD and latch moteus-style (fed by the host
heartbeat and by each setpoint frame; ODrive-style, a setpoint stream that stops trips it even
when heartbeats continue). The safe state holds the robot: a board in HOLD, or that leaves
ENABLED for ESTOP or a watchdog FAULT, *holds* — drive and roll velocity loops at zero speed
with their last torque feed-forward, the SEA its last torque setpoint — through HOLD, ESTOP,
FAULT and the READY after an e-stop release, until it recovers from HOLD, SetState(ENABLE) (the
setpoints start from the hold) or SetState(IDLE), the one explicit release (actuators off). A
fault of its own actuators (:meth:`EmulatedBoard.fail`) releases. Feedback values come from a
plant sample; the bus itself is `crawler_hw_bridge.emulator`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_hw_bridge.codec import HOST, Codec, Decoded
from crawler_hw_bridge.e2e import ACCEPTED
from crawler_hw_bridge.enums import (
    HOLDING_FAULTS,
    BoardState,
    ConfigKey,
    EStopAction,
    Fault,
    Request,
)
from crawler_hw_bridge.wiring import IMU_BOARD, IMU_SIGNALS, WIRING, command_signals
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.names import ALL_JOINTS

Frame = tuple[str, dict[str, Any]]  # (kind, values) of the sending board

_JOINT_INDEX = {name: i for i, name in enumerate(ALL_JOINTS)}


def _wrap_pi(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


@dataclass
class Transition:
    """One state change of a board (for tests and diagnostics)."""

    time_s: float
    old: BoardState
    new: BoardState
    reason: str


class EmulatedBoard:
    """One board's firmware: state machine, watchdogs, setpoints and feedback schedule."""

    def __init__(
        self,
        name: str,
        codec: Codec,
        torque_constants: Mapping[str, float],
        now_s: float,
        *,
        boot_time_s: float,
        heartbeat_timeout_s: float,
        setpoint_timeout_s: float,
    ):
        self.name = name
        self.codec = codec
        self.state = BoardState.BOOT
        self.fault = Fault.NONE
        self.boot_done_s = now_s + boot_time_s
        self.config = {
            ConfigKey.HEARTBEAT_TIMEOUT: heartbeat_timeout_s,
            ConfigKey.SETPOINT_TIMEOUT: setpoint_timeout_s,
        }
        self.last_heartbeat_s = -math.inf
        self.rx_errors = 0  # bad frames received (undecodable or failing the E2E check)
        self.holding = False  # outside ENABLED: the actuators hold the last setpoints
        self.e2e = codec.e2e_receiver(name)
        self.transitions: list[Transition] = []
        self._kt = torque_constants
        self._commands = command_signals(name)
        self._setpoints = {
            kind: dict.fromkeys([s for s, _, _ in rows], 0.0)
            for kind, rows in self._commands.items()
        }
        self._setpoint_s = dict.fromkeys(self._commands, -math.inf)
        self._wiring = [w for w in WIRING if w.board == name]
        self._next_tx = {kind: now_s for _, kind, _ in codec.cyclic(name)}
        self._period = {kind: period for _, kind, period in codec.cyclic(name)}

    def _enter(self, state: BoardState, now_s: float, reason: str) -> None:
        if state is not self.state:
            self.transitions.append(Transition(now_s, self.state, state, reason))
            self.state = state
            self._next_tx["Heartbeat"] = now_s  # announce every state change at once

    def _trip(self, fault: Fault, age_s: float, now_s: float) -> Frame:
        self.fault = fault
        held = self.state is BoardState.ENABLED or self.holding
        self.holding = held and fault in HOLDING_FAULTS
        self._enter(BoardState.FAULT, now_s, f"{fault} after {age_s:.3f} s")
        return "FaultReport", {"Code": fault, "Source": "BOARD", "Age": age_s}

    def fail(self, fault: Fault, now_s: float) -> Frame:
        """A fault of the board itself (fault injection): FAULT with ``fault``, released unless
        it is one of `enums.HOLDING_FAULTS`; returns the FaultReport."""
        return self._trip(fault, 0.0, now_s)

    def _hold(self, now_s: float, reason: str) -> None:
        """HOLD: zero speed, the last torques kept."""
        for kind, rows in self._commands.items():
            for signal, _, attr in rows:
                if attr == "velocity":
                    self._setpoints[kind][signal] = 0.0
        self.holding = True
        self._enter(BoardState.HOLD, now_s, reason)

    def _check_streams(self, now_s: float) -> None:
        """ENABLED -> HOLD while a command stream is invalid, HOLD -> ENABLED once all are valid."""
        invalid = self.e2e.reasons(self.name, now_s)
        if invalid and self.state is BoardState.ENABLED:
            self._hold(now_s, "E2E: " + ", ".join(f"{k} {r}" for k, r in invalid.items()))
        elif not invalid and self.state is BoardState.HOLD:
            self.holding = False
            self._enter(BoardState.ENABLED, now_s, "E2E: command frames valid again")

    def receive(self, decoded: Decoded, now_s: float) -> list[Frame]:
        """Handle one frame that decoded for this board (or broadcast); returns replies."""
        kind, values = decoded.kind, decoded.values
        if HOST not in self.codec.message(decoded.board, kind).senders:
            self.rx_errors += 1  # a frame under this board's own id, from another node
            return []
        if decoded.counter is not None:
            accepted = self.e2e.check(self.name, kind, decoded.counter, now_s) in ACCEPTED
            self.rx_errors += not accepted
            self._check_streams(now_s)
            if not accepted:
                return []
        if kind == "EStop":
            if values["Active"] == EStopAction.STOP:
                self.holding = self.holding or self.state is BoardState.ENABLED
                self._enter(BoardState.ESTOP, now_s, "e-stop frame")
            elif self.state is BoardState.ESTOP:
                self.fault = Fault.NONE
                self._enter(BoardState.READY, now_s, "e-stop released")
        elif kind == "Heartbeat":
            self.last_heartbeat_s = now_s
        elif kind == "SetState":
            self._request(Request(values["Request"]), now_s)
        elif kind == "ConfigSet":
            key = ConfigKey(values["Key"])
            self.config[key] = float(values["Value"])
            return [("ConfigAck", {"Key": key, "Value": self.config[key]})]
        elif kind in self._commands:
            self._setpoint_s[kind] = now_s
            if self.state is BoardState.ENABLED:
                self._setpoints[kind].update(values)
        return []

    def _request(self, request: Request, now_s: float) -> None:
        if request is Request.IDLE:
            self.holding = False  # the explicit release, in any state
            if self.state in (BoardState.ENABLED, BoardState.HOLD, BoardState.FAULT):
                self.fault = Fault.NONE
                self._enter(BoardState.READY, now_s, "SetState(IDLE)")
        elif request is Request.ENABLE and self.state in (BoardState.READY, BoardState.FAULT):
            hb_age = now_s - self.last_heartbeat_s
            if hb_age <= self.config[ConfigKey.HEARTBEAT_TIMEOUT]:
                for kind, rows in self._commands.items():  # start from the hold, or from zero
                    held = self._setpoints[kind]
                    for signal, _, attr in rows:
                        if attr == "velocity" or not self.holding:
                            held[signal] = 0.0
                    self._setpoint_s[kind] = now_s
                self.holding = False
                self.fault = Fault.NONE
                self._enter(BoardState.ENABLED, now_s, "SetState(ENABLE)")

    def tick(self, now_s: float) -> list[Frame]:
        """Boot and watchdogs at ``now_s``; returns a FaultReport if a watchdog tripped."""
        if self.state is BoardState.BOOT and now_s >= self.boot_done_s:
            self._enter(BoardState.READY, now_s, "boot complete")
        if self.state not in (BoardState.ENABLED, BoardState.HOLD):
            return []
        hb_age = now_s - self.last_heartbeat_s
        if hb_age > self.config[ConfigKey.HEARTBEAT_TIMEOUT]:
            return [self._trip(Fault.HEARTBEAT_TIMEOUT, hb_age, now_s)]
        sp_age = now_s - min(self._setpoint_s.values(), default=now_s)
        if sp_age > self.config[ConfigKey.SETPOINT_TIMEOUT]:
            return [self._trip(Fault.SETPOINT_TIMEOUT, sp_age, now_s)]
        self._check_streams(now_s)
        return []

    def outputs(self) -> dict[str, dict[str, float]]:
        """joint -> {'velocity': v, 'effort': e} of this board's actuators: the setpoints in
        ENABLED; while holding (HOLD, and ESTOP/FAULT/READY after one), zero velocity and the
        last torques (feed-forward, SEA torque, within the DBC range, i.e. the actuator's
        limit); else zero."""
        out: dict[str, dict[str, float]] = {}
        enabled = self.state is BoardState.ENABLED
        for kind, rows in self._commands.items():
            for signal, joint, attr in rows:
                applied = enabled or (self.holding and attr == "effort")
                value = float(self._setpoints[kind][signal]) if applied else 0.0
                out.setdefault(joint, {"velocity": 0.0, "effort": 0.0})[attr] = value
        return out

    def due_frames(self, now_s: float, sample: BackendSample) -> list[Frame]:
        """Heartbeat and feedback frames whose cycle time has come, from the plant ``sample``."""
        frames = []
        for kind, due in self._next_tx.items():
            if now_s + 1e-9 < due:
                continue
            period = self._period[kind]
            self._next_tx[kind] = due + period if now_s - due < period else now_s + period
            values = self._values(kind, sample)
            if values is not None:
                frames.append((kind, values))
        return frames

    def _values(self, kind: str, sample: BackendSample) -> dict[str, Any] | None:
        if kind == "Heartbeat":
            return {"State": self.state, "Fault": self.fault, "RxErrors": min(self.rx_errors, 255)}
        if self.name == IMU_BOARD and kind in {k for k, _ in IMU_SIGNALS.values()}:
            if sample.imu is None:
                return None
            field_name = next(f for f, (k, _) in IMU_SIGNALS.items() if k == kind)
            signals = IMU_SIGNALS[field_name][1]
            return dict(zip(signals, getattr(sample.imu, field_name).tolist(), strict=True))
        state = sample.state
        values: dict[str, Any] = {}
        for w in self._wiring:
            i = _JOINT_INDEX[w.joint]
            if w.position.kind == kind:
                pos = float(state.position[i])
                values[w.position.signal] = _wrap_pi(pos) if kind == "JointEncoder" else pos
            if w.velocity.kind == kind:
                values[w.velocity.signal] = float(state.velocity[i])
            if w.current is not None and w.current.kind == kind:
                values[w.current.signal] = float(state.effort[i]) / self._kt[w.actuator]
        return values or None
