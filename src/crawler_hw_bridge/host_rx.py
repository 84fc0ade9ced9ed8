"""What the host takes in from the boards (pure: no bus, no clock): the E2E check of their
protected frames (`crawler_hw_bridge.e2e`), a plausibility check of the positions, the newest
accepted value of every signal, and the contract's measurements made of them
(docs/can_protocol.md, "How the host maps frames to the contract").

The 4-bit counter cannot tell a replayed frame whose counter happens to be the next one from
the genuine frame; so a position frame is also refused (IMPLAUSIBLE) if a position moved further
than its joint's fastest plausible speed — the DBC maximum of its velocity signal — allows in
the frames since the reference: (d + 1) cycles for a frame d counts ahead (one cycle of jitter),
plus one count. A stale frame replayed from seconds ago cannot pass; the genuine frame that
follows a lucky one is REPEATED, so the board is held either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from crawler_hw_bridge.codec import HOST, Codec, Decoded
from crawler_hw_bridge.e2e import E2EStatus
from crawler_hw_bridge.wiring import (
    IMU_BOARD,
    IMU_SIGNALS,
    SPRING_JOINT_BOARDS,
    WIRING,
    torque_constants,
)
from crawler_model.config import RobotSpec
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS, SEA_JOINTS

SpringModel = tuple[Sequence[float], Sequence[float], Sequence[float]]
_JOINT_INDEX = {n: i for i, n in enumerate(ALL_JOINTS)}


@dataclass(frozen=True)
class _PositionLimit:
    signal: str
    step_per_cycle: float  # fastest plausible speed × cycle time, rad
    tolerance: float  # one count, rad
    wraps: bool  # an absolute angle in ±π


def _position_limits(codec: Codec) -> dict[tuple[str, str], list[_PositionLimit]]:
    limits: dict[tuple[str, str], list[_PositionLimit]] = {}
    for w in WIRING:
        key = (w.board, w.position.kind)
        cycle_s = codec.cycle_time_s(*key)
        if not codec.protected(*key) or cycle_s is None:
            continue
        speed = max(map(abs, codec.signal_range(w.board, w.velocity.kind, w.velocity.signal)))
        sig = codec.message(*key).get_signal_by_name(w.position.signal)
        wraps = float(sig.maximum) <= math.pi + 1e-9
        limits.setdefault(key, []).append(
            _PositionLimit(w.position.signal, speed * cycle_s, abs(sig.scale), wraps)
        )
    return limits


class Feedback:
    """The boards' frames as the host accepts them.

    Args:
        codec: the protocol (its DBC says which frames are protected).
        robot: the ``robot`` section of robot.yaml: torque constants, SEA spring stiffness.
        sea_zero_offset_rad: J2, J3 motor minus joint angle at zero spring torque, rad.
        spring_model: J1/J4 spring ``(stiffness Nm/rad, preload Nm, reference rad)``, two
            values each, for their torque estimate τ = preload − k (q − reference).
    """

    def __init__(
        self,
        codec: Codec,
        robot: RobotSpec,
        sea_zero_offset_rad: Sequence[float],
        spring_model: SpringModel,
    ) -> None:
        self.e2e = codec.e2e_receiver(HOST)
        self._values: dict[tuple[str, str, str], float] = {}  # (board, kind, signal) -> value
        self._limits = _position_limits(codec)
        self._kt = torque_constants(robot)
        self._sea_k = robot.sea.spring_stiffness_nm_per_rad
        self._sea_zero = np.asarray(sea_zero_offset_rad, dtype=float)
        self._spring = tuple(np.asarray(v, dtype=float) for v in spring_model)

    def check(self, decoded: Decoded, now_s: float) -> E2EStatus | None:
        """The E2E (and position plausibility) check of one board frame received at ``now_s``;
        None if its kind is not protected."""
        if decoded.counter is None:
            return None
        key = (decoded.board, decoded.kind)
        limits = self._limits.get(key)
        plausible = None if limits is None else self._plausibility(decoded, limits)
        return self.e2e.check(*key, decoded.counter, now_s, plausible)

    def _plausibility(
        self, decoded: Decoded, limits: list[_PositionLimit]
    ) -> Callable[[int], bool]:
        def plausible(delta: int) -> bool:
            for limit in limits:
                old = self._values.get((decoded.board, decoded.kind, limit.signal))
                if old is None:
                    continue
                step = float(decoded.values[limit.signal]) - old
                if limit.wraps:
                    step = math.remainder(step, 2.0 * math.pi)
                if abs(step) > limit.step_per_cycle * (delta + 1) + limit.tolerance:
                    return False
            return True

        return plausible

    def store(self, decoded: Decoded) -> None:
        """Keep the values of an accepted measurement frame."""
        for signal, value in decoded.values.items():
            self._values[(decoded.board, decoded.kind, signal)] = float(value)

    def value(self, board: str, kind: str, signal: str) -> float:
        """The newest accepted value (0 before the first)."""
        return self._values.get((board, kind, signal), 0.0)

    def sample(self, stamp_s: float) -> BackendSample:
        """The contract's measurements from the newest accepted values (a board whose frames
        stopped or are rejected keeps its last ones)."""
        n = len(ALL_JOINTS)
        pos, vel, eff = np.zeros(n), np.zeros(n), np.zeros(n)
        for w in WIRING:
            i = _JOINT_INDEX[w.joint]
            pos[i] = self.value(w.board, w.position.kind, w.position.signal)
            vel[i] = self.value(w.board, w.velocity.kind, w.velocity.signal)
            if w.current is not None:
                current = self.value(w.board, w.current.kind, w.current.signal)
                eff[i] = self._kt[w.actuator] * current
        for k, joint in enumerate(SEA_JOINTS):
            i, m = _JOINT_INDEX[joint], _JOINT_INDEX[f"{joint}_sea_motor"]
            eff[i] = self._sea_k * (pos[m] - pos[i] - self._sea_zero[k])
        stiffness, preload, reference = self._spring
        for k, joint in enumerate(SPRING_JOINT_BOARDS):
            i = _JOINT_INDEX[joint]
            eff[i] = preload[k] - stiffness[k] * (pos[i] - reference[k])
        return BackendSample(RobotState(stamp_s, pos, vel, eff), imu=self.imu(stamp_s))

    def imu(self, stamp_s: float) -> ImuState | None:
        """The IMU sample of the newest accepted IMU frames, once all three have arrived."""
        parts = {}
        for attr, (kind, signals) in IMU_SIGNALS.items():
            keys = [(IMU_BOARD, kind, s) for s in signals]
            if not all(k in self._values for k in keys):
                return None
            parts[attr] = np.array([self._values[k] for k in keys])
        q = parts["orientation"]
        norm = float(np.linalg.norm(q))
        if norm < 0.5:  # not a rotation: the board sent no valid quaternion yet
            return None
        return ImuState(stamp_s, q / norm, parts["angular_velocity"], parts["linear_acceleration"])
