"""Roll alignment: turn the whole robot about the pipe axis to a target angle (pure, no rclpy).

The measured roll is the IMU orientation's roll about the pipe axis
(:func:`crawler_msgs_py.messages.roll_about_axis`), the output a body roll rate (rad/s about
base_link +x) that module_sync turns into synchronised roll-joint rates. The plant is close to
an integrator (body roll rate ≈ commanded rate behind the roll motors' velocity loops), so the
law is PI with limits:

    e = wrap(target − roll),   u = k_p e + k_i ∫e   (the integral only within integral_zone_rad)
    |u| ≤ max_rate_radps; |u| may grow by at most max_accel_radps2 · dt per step, shrink at once

Shrinking at once means the braking is never slowed by the acceleration limit, so a P-dominated
loop on an integrator does not overshoot. Done when |e| ≤ tolerance_rad and the measured roll
rate stays below settle_rate_radps for settle_time_s.

Ownership: while ALIGNING every step returns a rate (the node publishes it and module_sync lets
it replace the teleop roll); on done, cancel or abort one final 0 is returned and then None, so
the override goes stale and teleop owns the roll channel again.

:data:`ROLL_ALIGNMENT_SPECS` is the roll_alignment node's parameter table (its defaults are those
of ``config/roll_alignment.yaml``); :meth:`RollAlignmentConfig.from_params` builds the
configuration from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from crawler_model.params import ParamSpec, from_fields, resolve
from crawler_msgs_py.messages import ImuState, roll_about_axis

ROLL_ALIGNMENT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "pipe_axis",
        [0.0, 0.0, 0.0],
        "pipe axis in world, toward the robot's front (normalised); all zero: measured, "
        "base_link's x axis (IMU) at the first sample of each alignment",
        -1.0,
        1.0,
    ),
    ParamSpec("k_p", 1.5, "proportional gain: body roll rate per roll error, 1/s", 0.0, 20.0),
    ParamSpec("k_i", 0.3, "integral gain (only within integral_zone_rad), 1/s²", 0.0, 20.0),
    ParamSpec(
        "integral_zone_rad",
        0.0873,
        "the integral acts only while |error| is below this, rad",
        0.0,
        math.pi,
    ),
    ParamSpec("max_rate_radps", 0.4, "body roll rate limit, rad/s", 0.01, 2.4),
    ParamSpec(
        "max_accel_radps2",
        1.0,
        "limit on the growth of the commanded roll rate, rad/s²",
        0.01,
        50.0,
    ),
    ParamSpec("tolerance_rad", 0.01745, "done when |error| stays below this, rad", 0.001, 0.1),
    ParamSpec(
        "settle_rate_radps",
        0.01745,
        "… and the measured roll rate stays below this, rad/s",
        0.001,
        1.0,
    ),
    ParamSpec("settle_time_s", 0.3, "… for this long, s", 0.0, 5.0),
    ParamSpec(
        "imu_timeout_s",
        0.1,
        "an IMU sample this old, or silence this long, aborts the alignment, s",
        0.001,
        5.0,
        read_only=True,
    ),
    ParamSpec("timeout_s", 30.0, "an alignment not done after this aborts, s", 0.1, 600.0),
    ParamSpec(
        "snap_step_rad",
        math.pi / 2.0,
        "the snap service aligns to the nearest multiple of this, rad",
        0.01,
        math.pi,
    ),
)


def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped into (−π, π]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


class Phase(Enum):
    IDLE = "idle"
    ALIGNING = "aligning"
    DONE = "done"
    CANCELLED = "cancelled"
    ABORTED = "aborted"


@dataclass(frozen=True)
class RollAlignmentConfig:
    """Gains (1/s, 1/s²), limits (rad, rad/s, rad/s², s) and the pipe axis (a vector in
    ``world``, toward the robot's front; zero: measured per alignment); the fields are the
    parameters of :data:`ROLL_ALIGNMENT_SPECS`. Build it with :meth:`from_params`. Raises
    ValueError for a non-positive limit."""

    pipe_axis: tuple[float, float, float]
    k_p: float
    k_i: float
    integral_zone_rad: float
    max_rate_radps: float
    max_accel_radps2: float
    tolerance_rad: float
    settle_rate_radps: float
    settle_time_s: float
    imu_timeout_s: float
    timeout_s: float
    snap_step_rad: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> RollAlignmentConfig:
        """From roll_alignment parameter values (:data:`ROLL_ALIGNMENT_SPECS` names; the others
        take their defaults). Raises ValueError for an unknown or bad value, e.g. a
        ``pipe_axis`` that is not 3 values."""
        v = resolve(ROLL_ALIGNMENT_SPECS, values)
        axis = v["pipe_axis"]
        if len(axis) != 3:
            raise ValueError(f"pipe_axis: expected 3 values, got {len(axis)}")
        v["pipe_axis"] = (float(axis[0]), float(axis[1]), float(axis[2]))
        return from_fields(cls, v)

    def __post_init__(self) -> None:
        if len(self.pipe_axis) != 3:
            raise ValueError(f"pipe_axis must be a 3-vector, got {self.pipe_axis}")
        positive = (
            "max_rate_radps",
            "max_accel_radps2",
            "tolerance_rad",
            "imu_timeout_s",
            "snap_step_rad",
        )
        for name in (*positive, "timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")

    @property
    def axis(self) -> np.ndarray | None:
        """The configured pipe axis (unit), or None: measured per alignment."""
        a = np.asarray(self.pipe_axis, dtype=float)
        norm = np.linalg.norm(a)
        return None if norm < 1e-9 else a / norm


@dataclass(frozen=True)
class RollOutput:
    """rate_radps: body roll rate to publish (None = publish nothing, teleop owns roll);
    phase; error_rad: target − measured roll (None before the first IMU sample); reason: why
    the alignment ended when it was aborted."""

    rate_radps: float | None
    phase: Phase
    error_rad: float | None = None
    reason: str = ""


class RollAlignment:
    """Roll-angle controller: ``engage(target)``, then ``update(imu, now_s)`` per IMU sample."""

    def __init__(self, config: RollAlignmentConfig) -> None:
        self.config = config
        self.phase = Phase.IDLE
        self.target_rad: float | None = None
        self.reason = ""
        self._integral = 0.0
        self._rate = 0.0
        self._settled_s = 0.0
        self._start_s: float | None = None
        self._output = 0.0
        self._last_stamp: float | None = None
        self._final_zero = False
        self._error: float | None = None
        self._axis: np.ndarray | None = None  # the axis of this alignment (world, unit)

    @property
    def error_rad(self) -> float | None:
        """Target − measured roll at the last IMU sample of this alignment (None before)."""
        return self._error

    def engage(self, target_rad: float, axis: np.ndarray | None = None) -> None:
        """Start aligning to ``target_rad`` (wrapped) about ``axis`` (world, unit; None: the
        configured or measured one). ``timeout_s`` counts from the first IMU sample after this
        (before it nothing is published). Raises ValueError if the target is not finite.
        """
        if not math.isfinite(target_rad):
            raise ValueError(f"roll target must be finite, got {target_rad}")
        self.target_rad = wrap_angle(target_rad)
        self.phase, self.reason = Phase.ALIGNING, ""
        self._integral = self._rate = self._settled_s = 0.0
        self._start_s = None
        self._output = 0.0
        self._last_stamp = None
        self._final_zero = False
        self._error = None
        self._axis = axis

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): an alignment under way starts again
        toward its target (its timeout counted anew); otherwise only the last stamp is
        forgotten."""
        if self.phase is Phase.ALIGNING and self.target_rad is not None:
            self.engage(self.target_rad, self._axis)
        self._last_stamp = None

    def cancel(self) -> bool:
        """Stop an alignment; True if one was running."""
        if self.phase is not Phase.ALIGNING:
            return False
        self._finish(Phase.CANCELLED, "cancelled")
        return True

    def abort(self, reason: str) -> RollOutput | None:
        """Abort a running alignment (e.g. on an e-stop): its final 0 (then nothing, the roll
        channel handed back); None if none was running."""
        if self.phase is not Phase.ALIGNING:
            return None
        return self._abort(reason)

    def snap_target(self, imu: ImuState) -> tuple[float, float, np.ndarray]:
        """(the multiple of ``snap_step_rad`` nearest the roll, rad; that roll, rad; the axis,
        world, unit) about base_link's x axis in ``imu``: the pipe the robot is in now, whatever
        ``pipe_axis`` says (a run sets the start pipe's, and a bend leaves it behind)."""
        axis = Rotation.from_quat(imu.orientation).apply([1.0, 0.0, 0.0])
        roll = roll_about_axis(imu.orientation, axis)
        step = self.config.snap_step_rad
        return wrap_angle(step * round(roll / step)), roll, axis

    def measure(self, imu: ImuState) -> tuple[float, float, float]:
        """(roll about the pipe axis rad, its rate rad/s, sign of body x along the axis)."""
        rot = Rotation.from_quat(imu.orientation)
        if self._axis is None:  # the measured axis: base_link x when the alignment starts
            configured = self.config.axis
            self._axis = rot.apply([1.0, 0.0, 0.0]) if configured is None else configured
        axis = self._axis
        rate = float(rot.apply(imu.angular_velocity) @ axis)  # Imu angular velocity: body frame
        along = float(rot.apply([1.0, 0.0, 0.0]) @ axis)
        return roll_about_axis(imu.orientation, axis), rate, along

    def update(self, imu: ImuState, now_s: float) -> RollOutput:
        """One step on an IMU sample received at ``now_s`` (node clock, s)."""
        c = self.config
        if self.phase is not Phase.ALIGNING:
            return self._idle_output()
        if now_s - imu.stamp_s > c.imu_timeout_s:
            return self._abort(f"imu stale ({now_s - imu.stamp_s:.3f} s old)")
        if self._last_stamp is not None and imu.stamp_s <= self._last_stamp:
            return RollOutput(self._output, self.phase, self._error)
        dt = 0.0 if self._last_stamp is None else imu.stamp_s - self._last_stamp
        self._last_stamp = imu.stamp_s
        if self._start_s is None:
            self._start_s = now_s
        roll, rate, along = self.measure(imu)
        if abs(along) < math.cos(math.radians(45.0)):
            return self._abort(f"base_link x is {math.degrees(math.acos(along)):.0f}° off the axis")
        error = wrap_angle(self.target_rad - roll)
        self._error = error
        if now_s - self._start_s > c.timeout_s:
            return self._abort(f"not aligned within timeout_s = {c.timeout_s} s")
        if abs(error) <= c.tolerance_rad and abs(rate) <= c.settle_rate_radps:
            self._settled_s += dt
            if self._settled_s >= c.settle_time_s:
                self._finish(Phase.DONE, "")
                return self._idle_output()
        else:
            self._settled_s = 0.0
        if abs(error) < c.integral_zone_rad:
            self._integral += error * dt
        else:
            self._integral = 0.0
        u = c.k_p * error + c.k_i * self._integral
        u = float(np.clip(u, -c.max_rate_radps, c.max_rate_radps))
        if abs(u) > abs(self._rate):  # accelerate gently, brake at once
            step = c.max_accel_radps2 * dt
            u = float(np.clip(u, self._rate - step, self._rate + step))
        self._rate = u
        # the output is about base_link +x; the law works about the pipe axis
        self._output = u if along > 0.0 else -u
        return RollOutput(self._output, self.phase, error)

    def tick(self, now_s: float) -> RollOutput | None:
        """Watchdog between IMU samples: aborts on IMU silence, delivers a pending final 0."""
        c = self.config
        if self.phase is Phase.ALIGNING and self._start_s is not None:
            if now_s - self._last_stamp > c.imu_timeout_s:
                return self._abort("imu silent")
            if now_s - self._start_s > c.timeout_s:
                return self._abort(f"not aligned within timeout_s = {c.timeout_s} s")
        if self._final_zero:
            return self._idle_output()
        return None

    def _finish(self, phase: Phase, reason: str) -> None:
        self.phase, self.reason = phase, reason
        self._rate = self._output = 0.0
        self._final_zero = True

    def _abort(self, reason: str) -> RollOutput:
        self._finish(Phase.ABORTED, reason)
        return self._idle_output()

    def _idle_output(self) -> RollOutput:
        rate = 0.0 if self._final_zero else None
        self._final_zero = False
        return RollOutput(rate, self.phase, self._error, self.reason)
