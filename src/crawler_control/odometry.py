"""Odometry along the pipe (pure, no rclpy): drive encoders + IMU → the distance along the
pipe and the dead-reckoned pose of ``base_link`` in ``odom`` (REP-105).

Per joint-state sample (:meth:`PipeOdometry.update`, with the newest IMU sample):

* **Track travel per module**: the mean sprocket angle increment of its two chains × the
  sprocket radius (robot.yaml), + toward module 1. Position increments, not rates: their sum
  is exact whatever the sample rate, and a gap in the samples loses nothing.
* **The pipe's direction** in ``base_link``: module 2's axis (x), unless the chain shows module
  2 tilted in a straight pipe. From the J1..J4 angles and robot.yaml's module length l and link
  length L (in ``base_link``'s x–z plane J2 is at (l/2, 0), link 1 leaves it at j2 toward +z,
  module 1 at j1 + j2; J3, link 2 and module 3 mirrored): where modules 1 and 3 are parallel
  (j1 + j2 = −(j3 + j4)), both lie on wall A of a straight stretch and the line through their
  centres runs along the axis. That line is taken, blended back to x as the two modules'
  directions differ by up to `STRAIGHT_RAD` (5°): in a bend the modules are not parallel and
  the line is a chord of a chain longer than the bend (measured: 35 mm of position error
  through ``bend_90`` instead of 8 mm). After ``bend_90`` module 2 sat 10° off the horizontal
  run's axis, its x climbing 0.18 m per metre; the line held the pose level.
* **Tilt**: in a straight stretch a module tilted by α to the axis (module 2 sat 10° off it
  after ``bend_90``) runs its track over the wall at cos α of the chain's axial speed, so its
  track travel counts 1 / cos α (`axial_cos`; module_sync commands it the same way).
* **Curvature**: a module's track runs on the wall, D/2 off the pipe axis along ``base_link``'s
  z (modules 1 and 3 at +z, module 2 at −z). While the body turns about its y axis (a bend in
  the zig-zag plane) the wall on the inside of the bend is shorter than the axis: the contact
  moves at v + ω_y z_i, so each module's axial travel is its track travel − z_i Δθ_y, with Δθ_y
  the body rotation between the samples (IMU orientation) and D the pipe diameter from the
  joint angles (`crawler_control.clamping.pipe_diameter_m`). Over a whole bend the correction
  is z_i × the bend angle, whatever the timing of the modules' entry.
* **Which modules grip** (slip-aware): the modules are tied to one axial position by the links,
  so every gripping module reports the same (corrected) track speed. A module whose speed
  (encoder rates, corrected like the travel) differs from the modules' median by more than
  ``slip.speed_tolerance_mps`` on a sample is slipping (spinning on the wall, lifted off at a
  junction, stalled and dragged) and left out of that sample. The median module is always kept,
  so one slipping module never takes the others with it; two modules slipping alike outvote
  the third (not detected). module_sync's traction flags are not on a topic, and its effort
  verdict (a module carrying little load) says nothing about whether its encoder measures the
  robot's travel.
* **Distance**: the weighted mean of the kept modules' axial travels, weights 1, 2, 1: module 2
  (at −z) counts as much as modules 1 and 3 (at +z) together, so in a bend the curvature terms
  cancel between the walls even where the contact geometry makes the correction above
  approximate.
* **Pose**: the pipe-axis point abreast of ``base_link`` advances by the distance increment
  along the pipe's direction (the mean of its directions in ``odom`` at the two samples, through
  the IMU orientation); ``base_link`` is that point minus (D − d)/2 along ``base_link``'s z
  (module 2's axis lies that far off the pipe axis), so a roll about the pipe axis carries it
  round the axis. The orientation is the IMU's. ``odom`` has the IMU's (world's) axes and its
  origin at ``base_link``'s first position.
* **Covariance**: σ of the distance = ``sigma.distance_fraction`` × the travel while all modules
  grip + ``sigma.slip_fraction`` × the travel while one was left out; along the pipe direction
  the position has that σ, across it ``sigma.orientation_rad`` × the path length (heading
  error). Orientation σ ``sigma.orientation_rad``; twist σ ``sigma.speed_mps`` and
  ``sigma.angular_velocity_radps``.

Not seen: the whole robot sliding with its tracks standing or turning alike (all encoders
agree); that is an IMU matter (`crawler_control.slip_clamping` detects it to clamp harder).
Without a fresh IMU sample (``imu_timeout_s``) the pose advances along the last heading and
no curvature correction is made.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from crawler_control.chain_bend import chain_bend_rad
from crawler_control.clamping import pipe_diameter_m
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec, resolve
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS, MODULES, PASSIVE_JOINTS
from crawler_msgs_py.odometry import OdometryState

_LEFT = [ALL_JOINTS.index(f"{m}_drive_left") for m in MODULES]
_RIGHT = [ALL_JOINTS.index(f"{m}_drive_right") for m in MODULES]
_JOINTS = [ALL_JOINTS.index(j) for j in PASSIVE_JOINTS]
_SIDES = list(zip(_LEFT, _RIGHT, strict=True))
#: The side of each module's wall contact along base_link's z, in units of D/2.
_WALL_SIDE = (1.0, -1.0, 1.0)
#: Weights of the modules in the distance (module 2 as much as modules 1 and 3 together).
_WEIGHTS = (1.0, 2.0, 1.0)

ODOMETRY_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "publish_rate_hz",
        50.0,
        "rate of odom, odom/distance and the TF (every joint-state sample is integrated), Hz",
        0.1,
        1000.0,
    ),
    ParamSpec(
        "slip.speed_tolerance_mps",
        0.02,
        "a module whose track speed differs from the modules' median by more than this is "
        "left out of that sample (slipping), m/s",
        0.001,
        1.0,
    ),
    ParamSpec(
        "sigma.distance_fraction",
        0.02,
        "1σ of the distance per metre travelled while all modules grip",
        0.0,
        1.0,
    ),
    ParamSpec(
        "sigma.slip_fraction",
        0.1,
        "1σ of the distance per metre travelled while a module is left out",
        0.0,
        1.0,
    ),
    ParamSpec(
        "sigma.orientation_rad",
        0.01,
        "1σ of the IMU orientation (and of the heading, for the position across it), rad",
        0.0,
        1.0,
    ),
    ParamSpec("sigma.speed_mps", 0.005, "1σ of each linear velocity component, m/s", 0.0, 1.0),
    ParamSpec(
        "sigma.angular_velocity_radps",
        0.01,
        "1σ of each angular velocity component, rad/s",
        0.0,
        10.0,
    ),
    ParamSpec(
        "imu_timeout_s",
        0.1,
        "an IMU sample older than this (against the joint-state stamp) is not used: the pose "
        "advances along the last heading, s",
        0.001,
        5.0,
        read_only=True,
    ),
)


@dataclass(frozen=True)
class OdometryConfig:
    """The `ODOMETRY_SPECS` values (see the module doc); build it with :meth:`from_params`."""

    publish_rate_hz: float
    speed_tolerance_mps: float
    distance_fraction: float
    slip_fraction: float
    orientation_rad: float
    speed_mps: float
    angular_velocity_radps: float
    imu_timeout_s: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> OdometryConfig:
        """From odometry parameter values (defaults for the missing ones). Raises ValueError
        for an unknown or bad value."""
        v = resolve(ODOMETRY_SPECS, values)
        return cls(
            publish_rate_hz=v["publish_rate_hz"],
            speed_tolerance_mps=v["slip.speed_tolerance_mps"],
            distance_fraction=v["sigma.distance_fraction"],
            slip_fraction=v["sigma.slip_fraction"],
            orientation_rad=v["sigma.orientation_rad"],
            speed_mps=v["sigma.speed_mps"],
            angular_velocity_radps=v["sigma.angular_velocity_radps"],
            imu_timeout_s=v["imu_timeout_s"],
        )


@dataclass(frozen=True)
class OdometryEstimate:
    """What the odometry knows after a sample at ``stamp_s``: ``distance_m`` (signed, along the
    pipe since the start, + toward module 1), ``travelled_m`` (path length),
    ``slip_travelled_m`` (path length while a module was left out), ``position_m`` (base_link in
    odom), ``orientation`` (quaternion x, y, z, w: the IMU's), ``speed_mps`` (along the pipe),
    ``angular_velocity_radps`` (the IMU's, in base_link), ``gripping`` (the modules trusted on
    the sample, m1..m3) and ``imu_fresh`` (an IMU sample within ``imu_timeout_s``)."""

    stamp_s: float
    distance_m: float
    travelled_m: float
    slip_travelled_m: float
    position_m: np.ndarray
    orientation: np.ndarray
    speed_mps: float
    angular_velocity_radps: np.ndarray
    gripping: tuple[bool, bool, bool]
    imu_fresh: bool


#: Modules 1 and 3 this far from parallel: the chain is in a bend, base_link's x is the pipe's
#: direction (between 0 and this, blended from the line through modules 1 and 3).
STRAIGHT_RAD = math.radians(5.0)


class ChainLengths(Protocol):
    """The chain's lengths, m: `RobotParams`, module_sync's config."""

    module_length_m: float
    link_length_m: float


def chain_axis(chain: ChainLengths, state: RobotState) -> tuple[np.ndarray, list[float]]:
    """From the J1..J4 angles of ``state`` (see the module doc): the pipe's direction in
    ``base_link`` (unit, + toward module 1; the line through modules 1 and 3, blended back to
    x as they go `STRAIGHT_RAD` out of parallel), and per module the cos of its angle to that
    axis — a module's track runs over the wall at this fraction of the chain's axial speed
    (blended to 1 the same way: in a bend the line is no axis)."""
    trust = 1.0 - abs(chain_bend_rad(state)) / STRAIGHT_RAD
    if trust <= 0.0:
        return np.array([1.0, 0.0, 0.0]), [1.0, 1.0, 1.0]
    half, link = 0.5 * chain.module_length_m, chain.link_length_m
    j1, j2, j3, j4 = state.position[_JOINTS].tolist()
    front = (
        half + link * math.cos(j2) + half * math.cos(j1 + j2),
        link * math.sin(j2) + half * math.sin(j1 + j2),
    )
    rear = (
        -half - link * math.cos(j3) - half * math.cos(j3 + j4),
        link * math.sin(j3) + half * math.sin(j3 + j4),
    )
    axis = math.atan2(front[1] - rear[1], front[0] - rear[0])
    tilt = trust * axis
    tilts = ((j1 + j2) - axis, -axis, -(j3 + j4) - axis)
    return (
        np.array([math.cos(tilt), 0.0, math.sin(tilt)]),
        [1.0 - trust * (1.0 - math.cos(a)) for a in tilts],
    )


def pipe_direction(chain: ChainLengths, state: RobotState) -> np.ndarray:
    """The pipe's direction in ``base_link`` (`chain_axis`)."""
    return chain_axis(chain, state)[0]


def axial_cos(chain: ChainLengths, state: RobotState) -> list[float]:
    """Per module, the cos of its angle to the pipe axis (`chain_axis`)."""
    return chain_axis(chain, state)[1]


def _matrix(q: Sequence[float]) -> np.ndarray:
    """The rotation matrix (body → world) of the quaternion ``q`` (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _dot(w: Sequence[float], v: Sequence[float]) -> float:
    """w · v of three, in numpy's order (exactly ``np.dot`` for the small-integer weights)."""
    return w[0] * v[0] + w[1] * v[1] + w[2] * v[2]


def _turn_y(q0: Sequence[float], q1: Sequence[float]) -> float:
    """The rotation from orientation ``q0`` to ``q1`` about ``q0``'s body y axis, rad (the y
    component of the rotation vector of q0⁻¹ q1)."""
    ax, ay, az, aw = -q0[0], -q0[1], -q0[2], q0[3]
    bx, by, bz, bw = q1
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    return float(y * (2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0))


class PipeOdometry:
    """``update(state, imu) -> OdometryEstimate`` per joint-state sample, :meth:`odometry` for
    the newest one as the contract's pose and twist with covariances (see module doc)."""

    def __init__(self, robot: RobotParams, config: OdometryConfig) -> None:
        self.robot, self.config = robot, config
        self._distance_m = self._travelled_m = self._slip_m = 0.0
        self._position_m = np.zeros(3)
        self._axis_m: np.ndarray | None = None  # the pipe axis point abreast of base_link, odom
        self._heading: np.ndarray | None = None  # the pipe direction in odom at the last sample
        self._direction = np.array([1.0, 0.0, 0.0])  # ... in base_link
        self._track_m: list[float] | None = None  # the modules' track travel at the last sample
        self._q: list[float] | None = None  # body orientation at the last sample (x, y, z, w)
        self._last: OdometryEstimate | None = None

    @property
    def last(self) -> OdometryEstimate | None:
        """The newest estimate (None before the first sample)."""
        return self._last

    def update(self, state: RobotState, imu: ImuState | None) -> OdometryEstimate:
        """Integrate one joint-state sample; ``imu`` is the newest IMU sample (None: none yet).
        A sample not newer than the last returns the last estimate."""
        last = self._last
        if last is not None and state.stamp_s <= last.stamp_s:
            return last
        # plain floats for the per-module values (numpy's per-call cost dominates on three)
        c, half_r = self.config, 0.5 * self.robot.sprocket_radius_m
        pos, vel = state.position.tolist(), state.velocity.tolist()
        track = [half_r * (pos[i] + pos[j]) for i, j in _SIDES]
        fresh = imu is not None and abs(state.stamp_s - imu.stamp_s) <= c.imu_timeout_s
        q = imu.orientation.tolist() if imu is not None and fresh else self._q
        omega = imu.angular_velocity if imu is not None and fresh else np.zeros(3)
        diameter = pipe_diameter_m(self.robot, state)
        wall = [0.5 * diameter * side for side in _WALL_SIDE]
        direction, cos = chain_axis(self.robot, state)
        omega_y = float(omega[1])
        speed = [
            half_r * (vel[i] + vel[j]) / k - omega_y * z
            for (i, j), z, k in zip(_SIDES, wall, cos, strict=True)
        ]
        median = sorted(speed)[1]
        gripping = [abs(v - median) <= c.speed_tolerance_mps for v in speed]
        w = [weight if grip else 0.0 for weight, grip in zip(_WEIGHTS, gripping, strict=True)]
        w_sum = w[0] + w[1] + w[2]
        step = 0.0
        if self._track_m is not None:
            turn = _turn_y(self._q, q) if q is not None and self._q is not None else 0.0
            moved = [
                (t - t0) / k - turn * z
                for t, t0, z, k in zip(track, self._track_m, wall, cos, strict=True)
            ]
            step = _dot(w, moved) / w_sum
        if q is not None:
            rot = _matrix(q)
            heading = rot @ direction
            offset = 0.5 * (diameter - self.robot.module_diameter_m) * rot[:, 2]
            if self._axis_m is None:
                self._axis_m = self._position_m + offset
            mean = heading + (self._heading if self._heading is not None else heading)
            self._axis_m = self._axis_m + step * mean / np.linalg.norm(mean)
            self._position_m = self._axis_m - offset
            self._heading = heading
        self._distance_m += step
        self._travelled_m += abs(step)
        if not all(gripping):
            self._slip_m += abs(step)
        self._track_m, self._q, self._direction = track, q, direction
        self._last = OdometryEstimate(
            state.stamp_s,
            self._distance_m,
            self._travelled_m,
            self._slip_m,
            self._position_m,
            np.array([0.0, 0.0, 0.0, 1.0]) if q is None else np.array(q, dtype=float),
            _dot(w, speed) / w_sum,
            np.array(omega, dtype=float),
            (gripping[0], gripping[1], gripping[2]),
            fresh,
        )
        return self._last

    def odometry(self) -> OdometryState:
        """The newest estimate as ``odom`` → ``base_link`` pose and twist with covariances.
        Raises ValueError before the first sample."""
        est, c = self._last, self.config
        if est is None:
            raise ValueError("no joint-state sample yet")
        along = self._heading if self._heading is not None else np.array([1.0, 0.0, 0.0])
        gripped = est.travelled_m - est.slip_travelled_m
        sigma_s = c.distance_fraction * gripped + c.slip_fraction * est.slip_travelled_m
        sigma_across = c.orientation_rad * est.travelled_m
        outer = np.outer(along, along)
        pose = np.zeros((6, 6))
        pose[:3, :3] = sigma_s**2 * outer + sigma_across**2 * (np.eye(3) - outer)
        pose[3:, 3:] = c.orientation_rad**2 * np.eye(3)
        twist = np.diag([c.speed_mps**2] * 3 + [c.angular_velocity_radps**2] * 3)
        velocity = est.speed_mps * self._direction
        return OdometryState(
            est.stamp_s,
            est.position_m,
            est.orientation,
            velocity,
            est.angular_velocity_radps,
            pose,
            twist,
        )
