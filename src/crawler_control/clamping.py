"""Online SEA clamping scheduler (pure, no rclpy): J2/J3 torque setpoints from the robot's own
state, for the pipe it is in.

Per joint-state sample (:meth:`ClampingScheduler.update`), re-solved every ``period_s``:

* τ1, τ4 = the J1/J4 efforts of ``joint_states`` (the bridge's spring torque estimates);
* pipe diameter D = d + L · mean |sin qj| over J1..J4 (the braced chain's joint angles, see
  `crawler_model.geometry.chain`: every joint bends by asin((D − d)/L)), within the robot's
  ``pipe_diameter_range_m``;
* incline α and roll φ from the IMU orientation only (`pipe_attitude_deg`): ``base_link``'s x
  is the pipe axis toward module 1, its z points to wall A (modules 1 and 3);
* friction: the assumed ``design_mu`` divided by ``margin`` (the friction margin);
* τ2, τ3 = `crawler_model.statics.solve_sea` (J1/J4 given, the grip condition's minimum normal
  force, bounded by ``torque_bound_nm``).

The setpoints hold the measured SEA torques until the first feasible solution, take that at
once and follow later solutions at ``rate_nm_per_s`` at most. While the chain is bent
(`crawler_control.chain_bend`, ``bend.*``: a bend or a branch entry, where the straight-pipe
statics do not hold) they only rise: measured through ``bend_90``, the solutions fell to
0.06 Nm at J3 while module 3 still carried the robot up the bend's vertical end, and it
slipped. An infeasible case keeps the last feasible solution and reports it in
:attr:`ClampingStatus.message`. :meth:`ClampingScheduler.load` gives module_sync the same
solution's incline and load shares.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from crawler_control.chain_bend import BEND_SPECS, BendConfig, BendDetector
from crawler_control.floats import ordered_mean
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec, resolve_own
from crawler_model.statics import (
    MIN_NORMAL_N,
    SEA_HEADROOM,
    PipeCase,
    StaticsResult,
    solve_sea,
)
from crawler_msgs_py.messages import ImuState, RobotState, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS, PASSIVE_JOINTS, SEA_JOINTS

_PASSIVE = [ALL_JOINTS.index(j) for j in PASSIVE_JOINTS]  # J1..J4
_SPRINGS = [ALL_JOINTS.index(j) for j in (PASSIVE_JOINTS[0], PASSIVE_JOINTS[3])]  # J1, J4
_SEAS = [ALL_JOINTS.index(j) for j in SEA_JOINTS]
_TIME_TOL_S = 1e-6  # sample stamps k/rate do not add up exactly to the period
#: Default ``design_mu``: the glossy lining's μ, the least friction the robot is specified to
#: climb on (docs/control.md "Online clamping").
DESIGN_MU = 0.55

#: The online scheduler's parameters (sea_torque_controller and module_sync declare them).
CLAMPING_SPECS = (
    ParamSpec(
        "design_mu",
        DESIGN_MU,
        "online: the friction coefficient the clamping is sized for",
        0.05,
        2.0,
    ),
    ParamSpec(
        "margin", 1.2, "online: friction margin, sized for design_mu / margin (≥ 1)", 1.0, 3.0
    ),
    ParamSpec("online.period_s", 0.04, "online: re-solve period (≤ 0.05: ≥ 20 Hz), s", 0.001, 0.05),
    ParamSpec(
        "online.rate_nm_per_s", 0.5, "online: slew of the setpoint changes, Nm/s", 0.001, 100.0
    ),
    *BEND_SPECS,
)


@dataclass(frozen=True)
class ClampingConfig:
    """``design_mu``: the friction the clamping is sized for; ``margin`` (≥ 1): it is sized for
    design_mu / margin; ``min_normal_n`` (N): the grip condition; ``torque_bound_nm``: largest
    SEA setpoint (Nm); ``rate_nm_per_s``: setpoint slew (Nm/s); ``period_s``: re-solve period
    (s); ``bend``: when the chain counts as bent (the setpoints only rise then). Raises
    ValueError for a value out of range."""

    design_mu: float
    margin: float
    torque_bound_nm: float
    rate_nm_per_s: float
    period_s: float
    bend: BendConfig = field(default_factory=BendConfig)
    min_normal_n: float = MIN_NORMAL_N  # the statics' grip condition, not a node parameter

    @classmethod
    def from_params(cls, values: Mapping[str, Any], torque_limit_nm: float) -> ClampingConfig:
        """From node parameter values (`CLAMPING_SPECS` names; others are ignored); the torque
        bound is `SEA_HEADROOM` × ``torque_limit_nm`` (Nm). Raises ValueError for a bad value."""
        v = resolve_own(CLAMPING_SPECS, values)
        return cls(
            design_mu=v["design_mu"],
            margin=v["margin"],
            torque_bound_nm=SEA_HEADROOM * torque_limit_nm,
            rate_nm_per_s=v["online.rate_nm_per_s"],
            period_s=v["online.period_s"],
            bend=BendConfig.from_params(v),
        )

    def __post_init__(self) -> None:
        for name in ("design_mu", "torque_bound_nm", "rate_nm_per_s", "period_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.margin >= 1.0:
            raise ValueError(f"margin must be >= 1, got {self.margin}")
        if not self.min_normal_n >= 0.0:
            raise ValueError(f"min_normal_n must be >= 0, got {self.min_normal_n}")


@dataclass(frozen=True)
class ClampingStatus:
    """The last solve: its case (estimated D, design μ / margin, incline, roll), the result
    (None before the first feasible one), whether the last attempt was feasible, and why not."""

    case: PipeCase | None
    result: StaticsResult | None
    feasible: bool
    message: str


def world_up_in_body(orientation: Sequence[float]) -> tuple[float, float, float]:
    """World z in body coordinates, (x_b·ẑ, y_b·ẑ, z_b·ẑ): the bottom row of the rotation matrix
    (body → world) of the quaternion (x, y, z, w), normalised first. The closed form of
    ``Rotation.from_quat(q).as_matrix()[2]`` with scipy's operation order (the same floats), at
    a tenth of its cost for one quaternion."""
    x, y, z, w = (float(v) for v in orientation)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return 2.0 * (x * z - y * w), 2.0 * (y * z + x * w), -x * x - y * y + z * z + w * w


def pipe_attitude_deg(imu: ImuState) -> tuple[float, float]:
    """(incline, roll) in deg of the pipe the robot is in, from its IMU orientation alone.

    Incline = asin(x_b · ẑ) (90 = module 1 straight up), roll = atan2(y_b · ẑ, z_b · ẑ) about
    x_b (0 = wall A up, i.e. module 2's wall B at the bottom; the sense of
    `crawler_msgs_py.messages.roll_about_axis`), with x_b, y_b, z_b the body axes in world.
    """
    up_x, up_y, up_z = world_up_in_body(imu.orientation)
    incline = math.degrees(math.asin(min(max(up_x, -1.0), 1.0)))
    return incline, math.degrees(math.atan2(up_y, up_z))


def pipe_diameter_m(robot: RobotParams, state: RobotState) -> float:
    """Pipe diameter (m) from the J1..J4 angles: d + L · mean |sin qj|, clipped to
    ``robot.pipe_diameter_range_m``."""
    pos = state.position.tolist()
    bend = ordered_mean([abs(math.sin(pos[i])) for i in _PASSIVE])
    lo, hi = robot.pipe_diameter_range_m
    return min(max(robot.module_diameter_m + robot.link_length_m * bend, lo), hi)


class ClampingScheduler:
    """``update(state, imu, now_s) -> SeaSetpoint`` per joint-state sample (see module doc)."""

    def __init__(self, robot: RobotParams, config: ClampingConfig) -> None:
        self.robot, self.config = robot, config
        self._target: tuple[float, ...] = (0.0,) * len(SEA_JOINTS)
        self._setpoint: tuple[float, ...] | None = None
        self._out: SeaSetpoint | None = None  # the last update's, while the setpoint stays
        self._out_nm: tuple[float, ...] = ()
        self._last_s: float | None = None
        self._solved_s = -math.inf
        self._bend = BendDetector(config.bend)
        self.status = ClampingStatus(None, None, False, "no solve yet")

    @property
    def bent(self) -> bool:
        """Whether the chain was bent at the last update (the setpoints only rise)."""
        return self._bend.bent

    @property
    def solved_s(self) -> float:
        """Time of the last solve attempt (s; −inf before the first)."""
        return self._solved_s

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): re-solve at the next update and ramp
        from there; the current setpoint stays."""
        self._last_s = None
        self._solved_s = -math.inf

    def reconfigure(self, config: ClampingConfig) -> None:
        """New configuration; re-solves at the next update."""
        self.config = config
        self._bend.config = config.bend
        self._solved_s = -math.inf

    def solve(self, state: RobotState, imu: ImuState) -> ClampingStatus:
        """One solve on these measurements (no rate limit); updates the target on success."""
        c = self.config
        incline, roll = (round(a, 1) for a in pipe_attitude_deg(imu))
        diameter = round(pipe_diameter_m(self.robot, state), 4)  # cached LP per 0.1 mm and 0.1°
        case = PipeCase(diameter, c.design_mu / c.margin, incline, roll)
        springs = state.effort[_SPRINGS].tolist()
        result = solve_sea(
            self.robot,
            case,
            (springs[0], springs[1]),
            c.torque_bound_nm,
            min_normal_n=c.min_normal_n,
            diagnose=False,
        )
        if result.feasible and result.torque_nm is not None:
            self._target = tuple(float(t) for t in result.torque_nm[1:3])
            self.status = ClampingStatus(case, result, True, "ok")
        else:
            message = (
                f"infeasible for D {case.diameter_m * 1000:.1f} mm, μ {case.mu:.3f}, incline "
                f"{incline:.1f}°, roll {roll:.1f}°, J1/J4 {springs[0]:.3f}/{springs[1]:.3f} Nm: "
                "holding the last feasible setpoints"
            )
            self.status = ClampingStatus(case, self.status.result, False, message)
        return self.status

    def update(self, state: RobotState, imu: ImuState, now_s: float) -> SeaSetpoint:
        """The setpoints at ``now_s`` (s), re-solving when ``period_s`` has passed: the first
        feasible solution at once (the SEA loop's own reference slew applies), later changes at
        ``rate_nm_per_s``, only up while the chain is bent. Until the first feasible solve they
        hold the measured SEA torques (the clamping is kept, never dropped)."""
        if self._setpoint is None or self._last_s is None:
            bound = self.config.torque_bound_nm
            measured = tuple(min(max(t, 0.0), bound) for t in state.effort[_SEAS].tolist())
            self._setpoint, self._target, self._last_s = measured, measured, now_s
        if now_s - self._solved_s >= self.config.period_s - _TIME_TOL_S:
            self._solved_s = now_s
            first = self.status.result is None
            if self.solve(state, imu).feasible and first:
                self._setpoint = self._target
        step = self.config.rate_nm_per_s * max(now_s - self._last_s, 0.0)
        down = 0.0 if self._bend.update(state) else -step
        self._last_s = now_s
        setpoint = tuple(
            sp + min(max(t - sp, down), step)
            for sp, t in zip(self._setpoint, self._target, strict=True)
        )
        self._setpoint = setpoint
        if self._out is None or setpoint != self._out_nm:  # the same setpoint: the same message
            self._out, self._out_nm = SeaSetpoint(effort=setpoint), setpoint
        return self._out

    def load(self) -> tuple[float, tuple[float, float, float]] | None:
        """(incline deg, load share per module) of the last feasible solution — module_sync's
        weight feed-forward: the share is the normal forces scaled to a maximum of 1 — or None
        before one."""
        result = self.status.result
        if result is None or result.normal_n is None:
            return None
        normal = [float(n) for n in result.normal_n]
        top = max(normal)
        return result.case.incline_deg, (normal[0] / top, normal[1] / top, normal[2] / top)
