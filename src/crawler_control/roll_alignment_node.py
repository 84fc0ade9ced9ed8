"""roll_alignment node: ``roll_target`` + ``imu`` → ``roll_alignment/cmd_roll``.

Thin shell around :class:`crawler_control.roll_alignment.RollAlignment`. A new target on the
latched ``roll_target`` topic engages it; while aligning, every IMU sample gives one body roll
rate on ``roll_alignment/cmd_roll`` (module_sync lets it replace the teleop roll while fresh);
on done, cancel (service ``roll_alignment/cancel``) or abort one final 0 is published and then
nothing, which hands the roll channel back to teleop.
"""

from __future__ import annotations

import math
from typing import Any

from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.roll_alignment import Phase, RollAlignment, RollAlignmentConfig, RollOutput
from crawler_model.params import ParamSpec
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import Diagnostic, ImuState, Level
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.topics import TOPICS

_D = RollAlignmentConfig()
ROLL_ALIGNMENT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "pipe_axis",
        list(_D.pipe_axis),
        "pipe axis in world, pointing toward the robot's front (normalised; not all zero)",
        -1.0,
        1.0,
    ),
    ParamSpec("k_p", _D.k_p, "proportional gain: body roll rate per roll error, 1/s", 0.0, 20.0),
    ParamSpec("k_i", _D.k_i, "integral gain (only within integral_zone_rad), 1/s²", 0.0, 20.0),
    ParamSpec(
        "integral_zone_rad",
        _D.integral_zone_rad,
        "the integral acts only while |error| is below this, rad",
        0.0,
        math.pi,
    ),
    ParamSpec("max_rate_radps", _D.max_rate_radps, "body roll rate limit, rad/s", 0.01, 2.4),
    ParamSpec(
        "max_accel_radps2",
        _D.max_accel_radps2,
        "limit on the growth of the commanded roll rate, rad/s²",
        0.01,
        50.0,
    ),
    ParamSpec(
        "tolerance_rad", _D.tolerance_rad, "done when |error| stays below this, rad", 0.001, 0.1
    ),
    ParamSpec(
        "settle_rate_radps",
        _D.settle_rate_radps,
        "… and the measured roll rate stays below this, rad/s",
        0.001,
        1.0,
    ),
    ParamSpec("settle_time_s", _D.settle_time_s, "… for this long, s", 0.0, 5.0),
    ParamSpec(
        "imu_timeout_s",
        _D.imu_timeout_s,
        "an IMU sample this old, or silence this long, aborts the alignment, s",
        0.001,
        5.0,
        read_only=True,
    ),
    ParamSpec("timeout_s", _D.timeout_s, "an alignment not done after this aborts, s", 0.1, 600.0),
)


class RollAlignmentNode(ControllerNode):
    """The roll_alignment node. Keyword arguments go to :class:`rclpy.node.Node`."""

    def __init__(self, *, node_name: str = "roll_alignment", **node_kwargs: Any) -> None:
        super().__init__(node_name, ROLL_ALIGNMENT_SPECS, **node_kwargs)
        self.core = RollAlignment(self.config)
        cmd, imu, target = (
            TOPICS[t] for t in (Topics.ROLL_COMMAND, Topics.IMU, Topics.ROLL_TARGET)
        )
        self._pub = self.create_publisher(cmd.msg_type, cmd.name, cmd.qos)
        self.create_subscription(imu.msg_type, imu.name, self._on_imu, imu.qos)
        self.create_subscription(target.msg_type, target.name, self._on_target, target.qos)
        self.create_service(Trigger, Services.ROLL_CANCEL, self._on_cancel)
        self._reported = Phase.IDLE
        self.create_timer(self.config.imu_timeout_s / 2.0, self._on_tick)

    def make_config(self, values: dict[str, Any]) -> RollAlignmentConfig:
        axis = values["pipe_axis"]
        if len(axis) != 3:
            raise ValueError(f"pipe_axis: expected 3 values, got {len(axis)}")
        return RollAlignmentConfig(
            pipe_axis=(float(axis[0]), float(axis[1]), float(axis[2])),
            **{k: values[k] for k in (s.name for s in ROLL_ALIGNMENT_SPECS) if k != "pipe_axis"},
        )

    def apply_config(self, config: RollAlignmentConfig) -> None:
        self.core.config = config

    def diagnostics(self) -> list[Diagnostic]:
        core = self.core
        error = core.error_rad
        values = {
            "phase": core.phase.value,
            "target_deg": "none"
            if core.target_rad is None
            else f"{math.degrees(core.target_rad):.2f}",
            "error_deg": "none" if error is None else f"{math.degrees(error):.2f}",
            "malformed": self.malformed_count,
        }
        if core.phase is Phase.ABORTED:
            return [self.status("alignment", Level.WARN, f"aborted: {core.reason}", **values)]
        return [self.status("alignment", Level.OK, core.phase.value, **values)]

    # -- callbacks ----------------------------------------------------------------------------
    def _on_target(self, msg: Float64) -> None:
        try:
            self.core.engage(float(msg.data))
        except ValueError as exc:
            self.reject(Topics.ROLL_TARGET, str(exc))
            return
        self.get_logger().info(f"aligning roll to {math.degrees(self.core.target_rad):.1f}°")

    def _on_imu(self, msg: Any) -> None:
        try:
            imu = ImuState.from_msg(msg)
        except MalformedMessageError as exc:
            self.reject(Topics.IMU, str(exc))
            return
        self._emit(self.core.update(imu, self.now_s()))

    def _on_tick(self) -> None:
        out = self.core.tick(self.now_s())
        if out is not None:
            self._emit(out)

    def _on_cancel(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        response.success = self.core.cancel()
        response.message = "cancelled" if response.success else "no alignment running"
        if response.success:
            self._emit(self.core.tick(self.now_s()))
        return response

    def _emit(self, out: RollOutput | None) -> None:
        if out is None:
            return
        if out.rate_radps is not None:
            self._pub.publish(Float64(data=float(out.rate_radps)))
        if out.phase is not self._reported:
            self._reported = out.phase
            if out.phase is Phase.ABORTED:
                self.get_logger().warning(f"roll alignment aborted: {out.reason}")
            elif out.phase is Phase.DONE:
                err = math.degrees(out.error_rad or 0.0)
                self.get_logger().info(f"roll aligned (error {err:.2f}°)")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler roll_alignment``."""
    return spin_node(lambda: RollAlignmentNode(), argv)
