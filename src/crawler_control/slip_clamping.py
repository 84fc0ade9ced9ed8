"""Slip-adaptive clamping (pure, no rclpy): raise the online SEA setpoints while the tracks slip.

The robot never knows the pipe's μ; the online schedule (`crawler_control.clamping`) is sized for
an assumed ``design_mu``. :class:`SlipClamping` detects slip from the robot's own sensors and
boosts the schedule toward the SEA torque bound while it lasts (docs/control.md "Slip-adaptive
clamping"):

* **Body speed** along the pipe axis from the IMU: the specific force along ``base_link``'s x
  minus gravity's component (g · x_b·ẑ, the orientation gives x_b·ẑ), integrated
  (:meth:`SlipClamping.imu`, per IMU sample with its own stamps) in a complementary filter that
  leaks toward the encoder speed with ``slip.leak_time_s``: v̂' = a_x − g x_b·ẑ + (v_enc − v̂)/T.
  The leak removes the integrator's drift (accelerometer bias) but passes every change of speed
  the encoders do not see.
* **Track speed**: the mean sprocket rate of the six drives × the sprocket radius (+ toward
  module 1, like ``base_link``'s x).
* **Slip**: for ``slip.detect_time_s``, the body moves downhill (−x_b·ẑ) faster than
  ``slip.speed_threshold_mps``, faster than its tracks by that much, and the integrated
  difference s (leaking with ``slip.leak_time_s``) is more than ``slip.distance_m`` downhill;
  not within ``slip.start_delay_s`` of the first sample. A robot that slides with its tracks
  (drives holding or climbing, weight larger than the grip) moves down while its encoders do
  not. Requiring the body itself to go downhill keeps the IMU's lag behind a step of the track
  speed (start of a climb) from counting; tracks spinning under a body that does not fall are
  module_sync's traction monitor's business.
* **Boost** b ≥ 1 on the schedule's setpoints, clipped to the caller's bound: raised at
  ``slip.boost_rate_per_s`` up to ``slip.max_boost`` while slip is detected, held for
  ``slip.hold_s`` after the last detection, then lowered back to 1 at ``slip.relax_rate_per_s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_control.clamping import world_up_in_body
from crawler_control.floats import ordered_mean
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec, from_fields, resolve_own
from crawler_msgs_py.messages import ImuState, RobotState, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS

_DRIVES = [ALL_JOINTS.index(j) for j in DRIVE_JOINTS]

#: The slip adaptation's parameters (sea_torque_controller declares them).
SLIP_SPECS = (
    ParamSpec("slip.enabled", True, "online: boost the clamping while the tracks slip"),
    ParamSpec(
        "slip.speed_threshold_mps",
        0.03,
        "slip: |IMU body speed − encoder track speed| above this is slip, m/s",
        0.001,
        1.0,
    ),
    ParamSpec("slip.detect_time_s", 0.03, "slip: for at least this long, s", 0.0, 1.0),
    ParamSpec(
        "slip.start_delay_s",
        0.1,
        "slip: no detection this long after the first sample (the start-up transient), s",
        0.0,
        10.0,
    ),
    ParamSpec(
        "slip.distance_m",
        0.003,
        "slip: and the integrated speed difference (leaking with slip.leak_time_s) downhill "
        "beyond this, m",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.leak_time_s",
        0.5,
        "slip: the IMU speed estimate leaks toward the encoder speed with this time constant, s",
        0.05,
        100.0,
    ),
    ParamSpec("slip.max_boost", 2.0, "slip: largest factor on the online setpoints", 1.0, 10.0),
    ParamSpec(
        "slip.boost_rate_per_s", 10.0, "slip: rise of the boost while slipping, 1/s", 0.01, 100.0
    ),
    ParamSpec("slip.hold_s", 2.0, "slip: boost held after the last slip, s", 0.0, 60.0),
    ParamSpec(
        "slip.relax_rate_per_s",
        0.1,
        "slip: fall of the boost back to 1 afterwards, 1/s",
        0.001,
        100.0,
    ),
)


@dataclass(frozen=True)
class SlipBoostConfig:
    """The `SLIP_SPECS` values (see the module doc), named like the parameters without their
    ``slip.`` prefix; no defaults of its own. Raises ValueError for a value out of range."""

    enabled: bool
    speed_threshold_mps: float
    detect_time_s: float
    start_delay_s: float
    distance_m: float
    leak_time_s: float
    max_boost: float
    boost_rate_per_s: float
    hold_s: float
    relax_rate_per_s: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> SlipBoostConfig:
        """From node parameter values (`SLIP_SPECS` names, defaults for the missing ones;
        others are ignored)."""
        v = resolve_own(SLIP_SPECS, values)
        return from_fields(cls, v, "slip.")

    def __post_init__(self) -> None:
        for name in (
            "speed_threshold_mps",
            "leak_time_s",
            "boost_rate_per_s",
            "relax_rate_per_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("detect_time_s", "start_delay_s", "distance_m", "hold_s"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.max_boost >= 1.0:
            raise ValueError(f"max_boost must be >= 1, got {self.max_boost}")


class SlipClamping:
    """:meth:`imu` per IMU sample, :meth:`update` per joint-state sample (see module doc)."""

    def __init__(self, robot: RobotParams, config: SlipBoostConfig) -> None:
        self.robot, self.config = robot, config
        self.boost = 1.0
        self.peak_boost = 1.0  # the largest boost so far
        self.residual_mps = 0.0
        self.slip_m = 0.0  # the integrated residual (leaking with leak_time_s), m
        self.slipping = False
        self._v_imu: float | None = None
        self._v_enc = 0.0
        self._up_x = 1.0  # x_b · ẑ of the last IMU sample (> 0: module 1 up)
        self._imu_s: float | None = None
        self._last_s: float | None = None
        self._first_s: float | None = None
        self._slip_since: float | None = None
        self._last_slip_s = -math.inf

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): the speed estimate starts again from
        the next samples; the boost relaxes from where it is."""
        self._v_imu = None
        self._imu_s = self._last_s = self._first_s = self._slip_since = None
        self._last_slip_s = -math.inf

    def reconfigure(self, config: SlipBoostConfig) -> None:
        """New configuration (the estimate and the boost are kept)."""
        self.config = config
        if not config.enabled:
            self.boost, self.slipping = 1.0, False

    @property
    def boosting(self) -> bool:
        """Whether the setpoints are raised now."""
        return self.boost > 1.0 + 1e-6

    def imu(self, imu: ImuState) -> None:
        """Integrate one IMU sample into the body speed estimate."""
        if self._imu_s is None or self._v_imu is None:
            self._imu_s, self._v_imu = imu.stamp_s, self._v_enc
            return
        dt = imu.stamp_s - self._imu_s
        if not 0.0 < dt < 0.5:  # repeated, out of order or after a long gap: restart
            self._imu_s, self._v_imu = imu.stamp_s, self._v_enc
            return
        self._imu_s = imu.stamp_s
        up_x = self._up_x = world_up_in_body(imu.orientation)[0]  # x_b · ẑ
        accel = float(imu.linear_acceleration[0]) - self.robot.gravity_mps2 * up_x
        leak = (self._v_enc - self._v_imu) / self.config.leak_time_s
        self._v_imu += (accel + leak) * dt

    def update(self, state: RobotState, schedule: SeaSetpoint, bound_nm: float) -> SeaSetpoint:
        """The schedule's setpoints times the boost (clipped to ``bound_nm``) at ``state``'s
        stamp, after the detection on this sample."""
        c, now = self.config, state.stamp_s
        vel = state.velocity.tolist()
        self._v_enc = ordered_mean([vel[i] for i in _DRIVES]) * self.robot.sprocket_radius_m
        dt = 0.0 if self._last_s is None else max(now - self._last_s, 0.0)
        self._last_s = now
        self._first_s = now if self._first_s is None else self._first_s
        self.residual_mps = 0.0 if self._v_imu is None else self._v_imu - self._v_enc
        self.slip_m += (self.residual_mps - self.slip_m / c.leak_time_s) * dt
        if not c.enabled:
            self._slip_since, self.slipping, self.boost = None, False, 1.0
            return schedule
        down = -1.0 if self._up_x >= 0.0 else 1.0  # downhill along x_b
        body = 0.0 if self._v_imu is None else self._v_imu * down
        lag, moved = self.residual_mps * down, self.slip_m * down
        thr = c.speed_threshold_mps
        started = now - self._first_s >= c.start_delay_s
        if started and body > thr and lag > thr and moved > c.distance_m:
            self._slip_since = now if self._slip_since is None else self._slip_since
        else:
            self._slip_since = None
        self.slipping = self._slip_since is not None and now - self._slip_since >= c.detect_time_s
        if self.slipping:
            self._last_slip_s = now
            self.boost = min(self.boost + c.boost_rate_per_s * dt, c.max_boost)
            self.peak_boost = max(self.peak_boost, self.boost)
        elif now - self._last_slip_s > c.hold_s:
            self.boost = max(self.boost - c.relax_rate_per_s * dt, 1.0)
        if self.boost == 1.0:  # max(min(τ · 1, bound), τ) is τ
            return schedule
        scheduled = schedule.effort.tolist()
        return SeaSetpoint(effort=[max(min(t * self.boost, bound_nm), t) for t in scheduled])
