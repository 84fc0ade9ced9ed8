"""odometry node: ``joint_states`` + ``imu`` → ``odom`` (nav_msgs/Odometry, ``odom`` →
``base_link``), ``odom/distance`` and, where tf2_msgs is installed, the same transform on
``/tf``.

Thin shell around :class:`crawler_control.odometry.PipeOdometry`: every joint-state sample is
integrated with the IMU sample of its cycle — it waits for an IMU sample stamped at least as
late, at most until the next joint-state sample, so the result does not depend on which of the
two arrives first —; the outputs go out on the first sample and then at ``publish_rate_hz`` (by
the samples' stamps), stamped like the sample. The sprocket radius and the geometry come from
``config/robot.yaml``; the parameters are :data:`crawler_control.odometry.ODOMETRY_SPECS`. The
node commands nothing, so it has no safe state of its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.odometry import ODOMETRY_SPECS, OdometryConfig, PipeOdometry
from crawler_model.params import ParamSpec
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import MODULES, Topics

try:  # optional: TF needs tf2_msgs, which the pip-only ROS wheels may lack
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None

#: tf2's own QoS for ``/tf`` (tf2_ros.TransformBroadcaster).
TF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Stamps within this of the next publishing time count as due (they pass through integer ns).
_STAMP_TOLERANCE_S = 1e-6


class OdometryNode(ControllerNode):
    """The odometry node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "odometry", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.core = PipeOdometry(self.robot, self.config)
        self.published = 0
        self._imu: ImuState | None = None
        self._pending: RobotState | None = None  # a sample waiting for the IMU of its cycle
        self._next_s = -math.inf
        self._odom_pub = self.publisher(Topics.ODOM)
        self._distance_pub = self.publisher(Topics.ODOM_DISTANCE)
        self._tf_pub = None
        if TFMessage is None:
            self.get_logger().info("tf2_msgs is not installed: no odom → base_link on /tf")
        else:
            self._tf_pub = self.create_publisher(TFMessage, Topics.TF, TF_QOS)
        self.subscribe({Topics.JOINT_STATES: self._on_state, Topics.IMU: self._on_imu})

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return ODOMETRY_SPECS

    def make_config(self, values: dict[str, Any]) -> OdometryConfig:
        return OdometryConfig.from_params(values)

    def clock_reset(self) -> None:
        """A restarted simulation is a new run: the odometry starts again at zero."""
        self.core = PipeOdometry(self.robot, self.config)

    def apply_config(self, config: OdometryConfig) -> None:
        self.core.config = config

    def diagnostics(self) -> list[Diagnostic]:
        est = self.core.last
        if est is None:
            return [self.status("odometry", Level.WARN, "waiting for joint_states")]
        values = {
            "distance_m": f"{est.distance_m:.4f}",
            "travelled_m": f"{est.travelled_m:.4f}",
            "slip_travelled_m": f"{est.slip_travelled_m:.4f}",
            "trusted": ",".join("grip" if g else "slip" for g in est.gripping),
            "tf": "on" if self._tf_pub is not None else "off (no tf2_msgs)",
            "malformed": self.malformed_count,
            "published": self.published,
        }
        if not est.imu_fresh:
            text = "no fresh IMU sample: pose along the last heading"
            return [self.status("odometry", Level.WARN, text, **values)]
        if not all(est.gripping):
            left_out = [m for m, g in zip(MODULES, est.gripping, strict=True) if not g]
            text = f"tracking; {', '.join(left_out)} left out (slipping)"
            return [self.status("odometry", Level.OK, text, **values)]
        return [self.status("odometry", Level.OK, "tracking", **values)]

    # -- callbacks ----------------------------------------------------------------------------
    def _on_imu(self, msg: Any) -> None:
        imu = self.accept(Topics.IMU, lambda: ImuState.from_msg(msg))
        if imu is None:
            return
        self._imu, pending = imu, self._pending
        if pending is not None and imu.stamp_s >= pending.stamp_s:
            self._pending = None
            self._integrate(pending)

    def _on_state(self, msg: Any) -> None:
        state = self.accept(Topics.JOINT_STATES, lambda: RobotState.from_msg(msg))
        if state is None:
            return
        if self._pending is not None:  # the IMU sample of its cycle never came
            pending, self._pending = self._pending, None
            self._integrate(pending)
        if self._imu is not None and self._imu.stamp_s >= state.stamp_s:
            self._integrate(state)
        else:
            self._pending = state

    def _integrate(self, state: RobotState) -> None:
        est = self.core.update(state, self._imu)
        if state.stamp_s < self._next_s - _STAMP_TOLERANCE_S:
            return
        period = 1.0 / self.config.publish_rate_hz
        due = self._next_s + period  # on a grid (the samples need not divide the period) ...
        self._next_s = due if due > state.stamp_s else state.stamp_s + period  # ... but no burst
        odom = self.core.odometry()
        self._odom_pub.publish(odom.to_msg())
        self._distance_pub.publish(Float64(data=float(est.distance_m)))
        if self._tf_pub is not None:
            self._tf_pub.publish(TFMessage(transforms=[odom.to_transform()]))
        self.published += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler odometry``."""
    return spin_node(lambda: OdometryNode(), argv)
