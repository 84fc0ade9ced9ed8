"""Typed dataclasses of the contract and their conversion to/from common_interfaces messages.

``from_msg`` never trusts its input: wrong lengths, unknown or duplicate names, missing joints
and non-finite numbers raise :class:`MalformedMessageError` with a text that names the field.
Units are SI throughout (rad, rad/s, Nm, m, m/s, N).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import IntEnum
from typing import ClassVar

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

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
from crawler_msgs_py.names import (
    ALL_JOINTS,
    MODULE_ACTUATORS,
    MODULES,
    SEA_JOINTS,
    SEA_MOTORS,
    Frames,
)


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


@dataclass(frozen=True)
class GroundTruthPose:
    """True pose of ``base_link`` in ``world`` (sim only): position (m), quaternion x, y, z, w."""

    stamp_s: float
    position: np.ndarray
    orientation: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "position", finite_array("ground_truth/pose.position", self.position, 3)
        )
        object.__setattr__(
            self, "orientation", finite_array("ground_truth/pose.orientation", self.orientation, 4)
        )

    def to_msg(self, msg: PoseStamped | None = None) -> PoseStamped:
        """This pose as a PoseStamped: a new one, or ``msg`` filled in place and returned."""
        msg = PoseStamped() if msg is None else msg
        s_to_stamp(self.stamp_s, msg.header.stamp)
        msg.header.frame_id = Frames.WORLD
        p, q = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = self.position.tolist()
        q.x, q.y, q.z, q.w = self.orientation.tolist()
        return msg

    @classmethod
    def from_msg(cls, msg: PoseStamped) -> GroundTruthPose:
        p, q = msg.pose.position, msg.pose.orientation
        return cls(
            stamp_to_s(msg.header.stamp), np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])
        )


@dataclass(frozen=True)
class ContactTruth:
    """Per-module wall contact (sim only), each in module order m1..m3.

    axial_position_m: displacement of base_link along the pipe axis since start (m, + forward);
    normal_force_n: total wall normal force on the module (N, ≥ 0);
    traction_force_n: axial force the crawler exerts on the wall's reaction (N, + = forward);
    slip_velocity_mps: track speed minus ground speed along the axis (m/s).
    """

    axial_position_m: float
    normal_force_n: np.ndarray
    traction_force_n: np.ndarray
    slip_velocity_mps: np.ndarray
    FIELDS: ClassVar[tuple[str, ...]] = ("normal_force_n", "traction_force_n", "slip_velocity_mps")

    def __post_init__(self) -> None:
        finite_array("ground_truth/contacts.axial_position_m", (self.axial_position_m,))
        for f in self.FIELDS:
            object.__setattr__(
                self, f, finite_array(f"ground_truth/contacts.{f}", getattr(self, f), len(MODULES))
            )

    def to_msg(self, msg: Float64MultiArray | None = None) -> Float64MultiArray:
        """Layout: data[0] = axial_position_m, then a module × field block (row-major). A new
        message, or ``msg`` filled in place and returned."""
        msg = Float64MultiArray() if msg is None else msg
        n, k = len(MODULES), len(self.FIELDS)
        msg.layout.data_offset = 1
        msg.layout.dim = [
            MultiArrayDimension(label="module", size=n, stride=n * k),
            MultiArrayDimension(label=",".join(self.FIELDS), size=k, stride=k),
        ]
        block = np.column_stack([getattr(self, f) for f in self.FIELDS])
        put(msg.data, np.concatenate(((self.axial_position_m,), block.ravel())))
        return msg

    @classmethod
    def from_msg(cls, msg: Float64MultiArray) -> ContactTruth:
        n, k = len(MODULES), len(cls.FIELDS)
        if len(msg.data) != 1 + n * k:
            raise MalformedMessageError(
                f"ground_truth/contacts.data: expected {1 + n * k} values, got {len(msg.data)}"
            )
        data = finite_array("ground_truth/contacts.data", msg.data)
        block = data[1:].reshape(n, k)
        return checked(
            cls,
            axial_position_m=float(data[0]),
            **{f: block[:, i].copy() for i, f in enumerate(cls.FIELDS)},
        )


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Diagnostic:
    """One component's health, e.g. ``omnicrawler/sim_bridge: watchdog``."""

    name: str
    level: Level
    message: str
    values: dict[str, str] = field(default_factory=dict)
    hardware_id: str = ""

    def to_msg(self) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(self.level)]),
            name=self.name,
            message=self.message,
            hardware_id=self.hardware_id,
            values=[KeyValue(key=k, value=str(v)) for k, v in self.values.items()],
        )

    @classmethod
    def from_msg(cls, msg: DiagnosticStatus) -> Diagnostic:
        raw = msg.level[0] if isinstance(msg.level, bytes | bytearray) else int(msg.level)
        try:
            level = Level(raw)
        except ValueError:
            raise MalformedMessageError(
                f"diagnostics.level: {raw} is not one of {[int(v) for v in Level]}"
            ) from None
        return cls(
            msg.name, level, msg.message, {kv.key: kv.value for kv in msg.values}, msg.hardware_id
        )


def namespace_prefix(namespace: str) -> str:
    """What names a diagnostic of a node in ``namespace`` (absolute) begin with on the shared
    ``/diagnostics``: ``""`` at the root, ``"robot1/"`` under ``/robot1``."""
    inner = namespace.strip("/")
    return f"{inner}/" if inner else ""


def diagnostic_array(
    stamp_s: float, entries: Iterable[Diagnostic], namespace: str = "/"
) -> DiagnosticArray:
    """Pack diagnostics for ``/diagnostics``, each name under :func:`namespace_prefix`, so that
    robots in other namespaces sharing the topic stay apart."""
    msg = DiagnosticArray()
    msg.header.stamp = s_to_stamp(stamp_s)
    prefix = namespace_prefix(namespace)
    msg.status = [replace(e, name=prefix + e.name).to_msg() for e in entries]
    return msg
