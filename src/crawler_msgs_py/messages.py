"""Typed dataclasses of the robot's own streams and their conversion to/from common_interfaces
messages: the measured joints, the module and SEA commands, the body command and the IMU (with
the roll about the pipe axis it gives).

``from_msg`` never trusts its input: wrong lengths, unknown or duplicate names, missing joints
and non-finite numbers raise :class:`MalformedMessageError` with a text that names the field.
Units are SI throughout (rad, rad/s, Nm, m, m/s). The simulation's ground truth is in
:mod:`crawler_msgs_py.ground_truth`, ``/diagnostics`` in :mod:`crawler_msgs_py.diagnostics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from geometry_msgs.msg import Twist
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState

from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.fields import (
    checked,
    finite_array,
    joint_field,
    joint_order,
    put,
    s_to_stamp,
    stamp_to_s,
)
from crawler_msgs_py.names import ALL_JOINTS, MODULE_ACTUATORS, SEA_JOINTS, SEA_MOTORS, Frames


@dataclass(frozen=True)
class RobotState:
    """Every measured joint, in :data:`ALL_JOINTS` order (rad, rad/s, Nm).

    SEA joints j2/j3 carry the spring torque estimate as effort; SEA motors report the
    gearbox-output angle.
    """

    stamp_s: float
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    NAMES: ClassVar[tuple[str, ...]] = ALL_JOINTS

    def __post_init__(self) -> None:
        n = len(self.NAMES)
        for attr in ("position", "velocity", "effort"):
            object.__setattr__(
                self, attr, finite_array(f"RobotState.{attr}", getattr(self, attr), n)
            )

    @classmethod
    def zeros(cls, stamp_s: float = 0.0) -> RobotState:
        n = len(cls.NAMES)
        return cls(stamp_s, np.zeros(n), np.zeros(n), np.zeros(n))

    def index(self, name: str) -> int:
        """Position of ``name`` in the arrays. Raises KeyError for an unknown joint."""
        try:
            return self.NAMES.index(name)
        except ValueError:
            raise KeyError(f"unknown joint {name!r}") from None

    def select(self, names: Sequence[str], attr: str = "position") -> np.ndarray:
        """The values of ``attr`` ('position'|'velocity'|'effort') for ``names``, in that order."""
        arr = getattr(self, attr)
        return np.array([arr[self.index(n)] for n in names])

    def to_msg(self, msg: JointState | None = None) -> JointState:
        """This state as a JointState: a new one, or ``msg`` filled in place (the stamp, names
        and arrays; the rest of it kept) and returned."""
        msg = JointState() if msg is None else msg
        s_to_stamp(self.stamp_s, msg.header.stamp)
        msg.name = list(self.NAMES)
        put(msg.position, self.position)
        put(msg.velocity, self.velocity)
        put(msg.effort, self.effort)
        return msg

    @classmethod
    def from_msg(cls, msg: JointState) -> RobotState:
        what, n = "joint_states", len(cls.NAMES)
        order = joint_order(msg.name, cls.NAMES, what)
        return checked(
            cls,
            stamp_s=stamp_to_s(msg.header.stamp),
            position=joint_field(msg, "position", order, n, what, required=True),
            velocity=joint_field(msg, "velocity", order, n, what, required=True),
            effort=joint_field(msg, "effort", order, n, what, required=True),
        )


@dataclass(frozen=True)
class _JointCommand:
    """A command for a fixed set of actuators, carried as a JointState (ros2_control style).

    ``velocity`` is a setpoint (rad/s), ``effort`` a torque (Nm); subclasses say which of the two
    a message must carry (the other may be sent empty, meaning zero).
    """

    velocity: np.ndarray = field(default=None)  # type: ignore[assignment]
    effort: np.ndarray = field(default=None)  # type: ignore[assignment]
    NAMES: ClassVar[tuple[str, ...]] = ()
    REQUIRED: ClassVar[tuple[str, ...]] = ()
    TOPIC_LABEL: ClassVar[str] = "command"

    def __post_init__(self) -> None:
        n = len(self.NAMES)
        for attr in ("velocity", "effort"):
            value = getattr(self, attr)
            arr = (
                np.zeros(n)
                if value is None
                else finite_array(f"{self.TOPIC_LABEL}.{attr}", value, n)
            )
            object.__setattr__(self, attr, arr)

    @classmethod
    def zero(cls):
        return cls()

    def hold(self):
        """This command as a hold: no motion (velocity 0), its torques kept — a drive's
        feed-forward carrying its share of the weight, an SEA's clamping torque."""
        return type(self)(effort=self.effort)

    def to_msg(self, stamp_s: float = 0.0, msg: JointState | None = None) -> JointState:
        """This command stamped ``stamp_s`` (s) as a JointState: a new one, or ``msg`` filled in
        place (the stamp, names and arrays, ``position`` emptied; the rest kept) and returned."""
        msg = JointState() if msg is None else msg
        s_to_stamp(stamp_s, msg.header.stamp)
        msg.name = list(self.NAMES)
        del msg.position[:]
        put(msg.velocity, self.velocity)
        put(msg.effort, self.effort)
        return msg

    @classmethod
    def from_msg(cls, msg: JointState):
        what, n = cls.TOPIC_LABEL, len(cls.NAMES)
        order = joint_order(msg.name, cls.NAMES, what)
        if len(msg.position):
            raise MalformedMessageError(f"{what}.position: must be empty (not a position command)")
        return checked(
            cls,
            velocity=joint_field(msg, "velocity", order, n, what, "velocity" in cls.REQUIRED),
            effort=joint_field(msg, "effort", order, n, what, "effort" in cls.REQUIRED),
        )


@dataclass(frozen=True)
class ModuleCommand(_JointCommand):
    """Per-module actuator command over :data:`MODULE_ACTUATORS`.

    velocity: sprocket speed of each chain drive and roll speed of each module (rad/s), required;
    effort: torque feed-forward added by the board's velocity loop (Nm), optional.
    """

    NAMES: ClassVar[tuple[str, ...]] = MODULE_ACTUATORS
    REQUIRED: ClassVar[tuple[str, ...]] = ("velocity",)
    TOPIC_LABEL: ClassVar[str] = "module_commands"


@dataclass(frozen=True)
class SeaCommand(_JointCommand):
    """SEA motor command over :data:`SEA_MOTORS`: effort = gearbox-output torque, Nm."""

    NAMES: ClassVar[tuple[str, ...]] = SEA_MOTORS
    REQUIRED: ClassVar[tuple[str, ...]] = ("effort",)
    TOPIC_LABEL: ClassVar[str] = "sea_commands"


@dataclass(frozen=True)
class SeaSetpoint(_JointCommand):
    """Desired SEA joint torque over :data:`SEA_JOINTS`: effort, Nm (+ opens the zig-zag)."""

    NAMES: ClassVar[tuple[str, ...]] = SEA_JOINTS
    REQUIRED: ClassVar[tuple[str, ...]] = ("effort",)
    TOPIC_LABEL: ClassVar[str] = "sea_setpoints"


@dataclass(frozen=True)
class RobotCommand:
    """Everything a backend actuates in one cycle. The safe state of a climbing robot holds
    (:meth:`hold`: no motion, the clamping kept); :meth:`zero` releases everything and is
    only for an explicit disarm."""

    module: ModuleCommand = field(default_factory=ModuleCommand)
    sea: SeaCommand = field(default_factory=SeaCommand)

    @classmethod
    def zero(cls) -> RobotCommand:
        return cls()

    def hold(self) -> RobotCommand:
        """This command as the hold of both streams (see `ModuleCommand.hold`)."""
        return RobotCommand(module=self.module.hold(), sea=self.sea.hold())


@dataclass(frozen=True)
class BodyCommand:
    """Whole-robot motion: crawl speed along the pipe (m/s, + = toward module 1) and roll rate
    about the pipe axis (rad/s). Carried as geometry_msgs/Twist ``linear.x`` / ``angular.x``;
    the other Twist fields must be zero."""

    crawl_speed_mps: float = 0.0
    roll_rate_radps: float = 0.0

    def __post_init__(self) -> None:
        finite_array("cmd_body", (self.crawl_speed_mps, self.roll_rate_radps))

    def to_msg(self) -> Twist:
        msg = Twist()
        msg.linear.x = float(self.crawl_speed_mps)
        msg.angular.x = float(self.roll_rate_radps)
        return msg

    @classmethod
    def from_msg(cls, msg: Twist) -> BodyCommand:
        values = (
            msg.linear.x,
            msg.angular.x,
            msg.linear.y,
            msg.linear.z,
            msg.angular.y,
            msg.angular.z,
        )
        finite_array("cmd_body", values)
        if any(values[2:]):
            raise MalformedMessageError(
                "cmd_body: only linear.x (crawl m/s) and angular.x (roll rad/s) may be non-zero"
            )
        return cls(msg.linear.x, msg.angular.x)


@dataclass(frozen=True)
class ImuState:
    """Body orientation (quaternion x, y, z, w in ``world``), angular velocity (rad/s) and
    linear acceleration (m/s²) of ``imu_link``."""

    stamp_s: float
    orientation: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray

    def __post_init__(self) -> None:
        q = finite_array("imu.orientation", self.orientation, 4)
        norm = math.hypot(*q.tolist())
        if abs(norm - 1.0) > 1e-3:
            raise MalformedMessageError(f"imu.orientation: quaternion norm {norm:.4f} != 1")
        object.__setattr__(self, "orientation", q)
        object.__setattr__(
            self,
            "angular_velocity",
            finite_array("imu.angular_velocity", self.angular_velocity, 3),
        )
        object.__setattr__(
            self,
            "linear_acceleration",
            finite_array("imu.linear_acceleration", self.linear_acceleration, 3),
        )

    def to_msg(self, msg: Imu | None = None) -> Imu:
        """This sample as an Imu: a new one, or ``msg`` filled in place (stamp, frame and the
        three vectors; the covariances kept) and returned."""
        msg = Imu() if msg is None else msg
        s_to_stamp(self.stamp_s, msg.header.stamp)
        msg.header.frame_id = Frames.IMU
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        o.x, o.y, o.z, o.w = self.orientation.tolist()
        w.x, w.y, w.z = self.angular_velocity.tolist()
        a.x, a.y, a.z = self.linear_acceleration.tolist()
        return msg

    @classmethod
    def from_msg(cls, msg: Imu) -> ImuState:
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        return cls(
            stamp_to_s(msg.header.stamp),
            np.array([o.x, o.y, o.z, o.w]),
            np.array([w.x, w.y, w.z]),
            np.array([a.x, a.y, a.z]),
        )


def roll_about_axis(orientation_xyzw: Sequence[float], axis: Sequence[float]) -> float:
    """Roll of ``base_link`` about a pipe axis (unit vector in ``world``), rad in (-π, π].

    Zero when the body's z axis lies in the plane spanned by the pipe axis and world z (or world
    x for a vertical pipe); positive counter-clockwise about ``axis``.
    """
    rot = Rotation.from_quat(orientation_xyzw).as_matrix()
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    up = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ref = up - a * (up @ a)
    ref /= np.linalg.norm(ref)
    body_z = rot[:, 2] - a * (rot[:, 2] @ a)
    return math.atan2(float(np.cross(ref, body_z) @ a), float(ref @ body_z))
