"""The odometry of the contract: ``base_link`` in ``odom`` (REP-105) as nav_msgs/Odometry.

``odom`` has the axes of ``world`` (the IMU's reference: z up) and its origin where
``base_link`` was when the odometry started; it is continuous (no jumps) and drifts with the
distance travelled. The distance along the pipe, the number an inspection needs, goes on its
own topic (``odom/distance``, std_msgs/Float64): no field of nav_msgs/Odometry holds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry

from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.fields import finite_array, s_to_stamp, stamp_to_s
from crawler_msgs_py.names import Frames


@dataclass(frozen=True)
class OdometryState:
    """Pose of ``base_link`` in ``odom`` (position m, quaternion x, y, z, w) and its twist in
    ``base_link`` (linear m/s, angular rad/s), each with a 6×6 covariance (x, y, z, rotation
    about x, y, z; m², rad², (m/s)², (rad/s)²). Raises MalformedMessageError for wrong sizes,
    non-finite values or a quaternion that is not of unit norm."""

    stamp_s: float
    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    pose_covariance: np.ndarray
    twist_covariance: np.ndarray

    def __post_init__(self) -> None:
        sizes = {
            "position": 3,
            "orientation": 4,
            "linear_velocity": 3,
            "angular_velocity": 3,
            "pose_covariance": 36,
            "twist_covariance": 36,
        }
        for attr, size in sizes.items():
            values = np.asarray(getattr(self, attr), dtype=float).ravel()
            arr = finite_array(f"odom.{attr}", values, size)
            object.__setattr__(self, attr, arr.reshape(6, 6) if size == 36 else arr)
        norm = float(np.linalg.norm(self.orientation))
        if abs(norm - 1.0) > 1e-3:
            raise MalformedMessageError(f"odom.orientation: quaternion norm {norm:.4f} != 1")

    def to_msg(self) -> Odometry:
        msg = Odometry()
        msg.header.stamp = s_to_stamp(self.stamp_s)
        msg.header.frame_id = Frames.ODOM
        msg.child_frame_id = Frames.BASE
        pose, twist = msg.pose, msg.twist
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.y, p.z = map(float, self.position)
        q.x, q.y, q.z, q.w = map(float, self.orientation)
        v, w = twist.twist.linear, twist.twist.angular
        v.x, v.y, v.z = map(float, self.linear_velocity)
        w.x, w.y, w.z = map(float, self.angular_velocity)
        pose.covariance = self.pose_covariance.ravel().tolist()
        twist.covariance = self.twist_covariance.ravel().tolist()
        return msg

    @classmethod
    def from_msg(cls, msg: Odometry) -> OdometryState:
        """Raises MalformedMessageError also for frames other than ``odom`` → ``base_link``."""
        if (msg.header.frame_id, msg.child_frame_id) != (Frames.ODOM, Frames.BASE):
            raise MalformedMessageError(
                f"odom: frames {msg.header.frame_id!r} -> {msg.child_frame_id!r}, expected "
                f"{Frames.ODOM!r} -> {Frames.BASE!r}"
            )
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        return cls(
            stamp_to_s(msg.header.stamp),
            np.array([p.x, p.y, p.z]),
            np.array([q.x, q.y, q.z, q.w]),
            np.array([v.x, v.y, v.z]),
            np.array([w.x, w.y, w.z]),
            np.asarray(msg.pose.covariance, dtype=float),
            np.asarray(msg.twist.covariance, dtype=float),
        )

    def to_transform(self) -> TransformStamped:
        """The ``odom`` → ``base_link`` transform of this pose (for ``/tf``)."""
        tf = TransformStamped()
        tf.header.stamp = s_to_stamp(self.stamp_s)
        tf.header.frame_id = Frames.ODOM
        tf.child_frame_id = Frames.BASE
        t, r = tf.transform.translation, tf.transform.rotation
        t.x, t.y, t.z = map(float, self.position)
        r.x, r.y, r.z, r.w = map(float, self.orientation)
        return tf
