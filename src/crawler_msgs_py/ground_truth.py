"""Typed dataclasses of the simulation's ground truth and their conversion to/from
common_interfaces messages: the true pose of ``base_link`` and the per-module wall contact.

Sim only. ``from_msg`` never trusts its input: wrong lengths and non-finite numbers raise
:class:`MalformedMessageError` with a text that names the field. Units are SI throughout (m,
m/s, N).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.fields import checked, finite_array, put, s_to_stamp, stamp_to_s
from crawler_msgs_py.names import MODULES, Frames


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
