"""sea_torque_controller node: ``joint_states`` → ``sea_commands`` (J2/J3 SEA motor torques).

Thin shell around :class:`crawler_control.sea_control.SeaTorqueController`. Setpoints come from
the latched ``sea_setpoints`` topic (``setpoint_source: topic``) or from the statics optimiser
for the pipe given by the ``schedule.*`` parameters (``setpoint_source: schedule``; the node
then publishes the scheduled setpoints on ``sea_setpoints`` itself, so they are logged). One
command is published per joint-state sample; a watchdog publishes the zero once when joint
states go silent. A tripped limit latches a fault (torque 0, ``/diagnostics`` ERROR) until the
``~/reset_fault`` service (std_srvs/Trigger) clears it. The hardware defaults (k_s, motor
limits, spring travel, joint torque limit) come from ``config/robot.yaml``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from std_srvs.srv import Trigger

from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.sea_control import (
    SeaConfig,
    SeaGains,
    SeaLimits,
    SeaTorqueController,
    check_setpoint,
    scheduled_setpoints,
)
from crawler_model.config import ROBOT_YAML, RobotParams, load_yaml
from crawler_model.params import ParamSpec
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import Diagnostic, Level, RobotState, SeaCommand, SeaSetpoint
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

SOURCES = ("topic", "schedule")
MODELS = ("freebody", "paper")
#: The controller trips on spring travel a little before the mechanical end stop.
DEFLECTION_TRIP_FRACTION = 0.9


def sea_specs(robot: Mapping[str, Any]) -> tuple[ParamSpec, ...]:
    """The parameter table; hardware defaults from the parsed ``robot.yaml`` ``robot`` mapping."""
    sea, g, lim = robot["sea"], SeaGains(), SeaLimits()
    k_s = float(sea["spring_stiffness_nm_per_rad"])
    d_min, d_max = (float(v) for v in robot["pipe_diameter_range_m"])
    return (
        ParamSpec("stiffness_nm_per_rad", k_s, "SEA spring stiffness k_s, Nm/rad", 0.01, 100.0),
        ParamSpec(
            "deflection_offset_rad",
            [0.0, 0.0],
            "calibrated zero of θ_motor − θ_joint for J2, J3, rad",
            -0.5,
            0.5,
        ),
        ParamSpec("k_p", g.k_p, "proportional gain on the torque error, Nm/Nm", 0.0, 500.0),
        ParamSpec("k_i", g.k_i, "integral gain on the torque error, 1/s", 0.0, 5000.0),
        ParamSpec("k_d", g.k_d, "gain on the torque-rate error, s", 0.0, 10.0),
        ParamSpec("k_ff", g.k_ff, "setpoint feed-forward, Nm/Nm", 0.0, 2.0),
        ParamSpec("i_limit_nm", g.i_limit_nm, "authority of the integral term, Nm", 0.0, 5.0),
        ParamSpec(
            "max_motor_torque_nm",
            float(sea["saturation_torque_nm"]),
            "output saturation: motor torque at the gearbox output, Nm",
            0.001,
            5.0,
        ),
        ParamSpec(
            "max_output_rate_nm_per_s",
            lim.max_output_rate_nm_per_s,
            "output slew limit, Nm/s",
            0.1,
            1e5,
        ),
        ParamSpec(
            "setpoint_rate_nm_per_s",
            k_s * float(sea["no_load_speed_radps"]),
            "setpoint slew limit, Nm/s (default k_s × motor no-load speed: the fastest torque "
            "change the motor can make)",
            0.01,
            1e4,
        ),
        ParamSpec(
            "torque_limit_nm",
            float(robot["springs"]["joint_torque_limit_nm"]),
            "|spring torque| above this trips the latched fault, Nm",
            0.001,
            5.0,
        ),
        ParamSpec(
            "deflection_limit_rad",
            DEFLECTION_TRIP_FRACTION * float(sea["deflection_limit_rad"]),
            "|spring deflection| above this trips the latched fault, rad",
            0.001,
            3.0,
        ),
        ParamSpec(
            "state_timeout_s",
            lim.state_timeout_s,
            "joint_states older than this (or silent this long) → torque 0, s",
            0.001,
            5.0,
            read_only=True,
        ),
        ParamSpec(
            "setpoint_source",
            "topic",
            "topic: setpoints from sea_setpoints; schedule: from the statics optimiser",
            choices=SOURCES,
        ),
        ParamSpec("schedule.diameter_m", 0.075, "scheduled pipe diameter D, m", d_min, d_max),
        ParamSpec("schedule.mu", 0.7, "scheduled friction coefficient μ", 0.05, 2.0),
        ParamSpec(
            "schedule.incline_deg", 90.0, "scheduled incline (90 = vertical), deg", -90.0, 90.0
        ),
        ParamSpec(
            "schedule.roll_deg", 0.0, "scheduled robot roll about the pipe axis, deg", -180.0, 180.0
        ),
        ParamSpec("schedule.margin", 1.0, "factor on the optimal torques (≥ 1)", 1.0, 3.0),
        ParamSpec("schedule.model", "freebody", "statics model", choices=MODELS),
    )


class SeaTorqueControllerNode(ControllerNode):
    """The sea_torque_controller node. Keyword arguments go to :class:`rclpy.node.Node`."""

    def __init__(
        self,
        *,
        node_name: str = "sea_torque_controller",
        robot: RobotParams | None = None,
        **node_kwargs: Any,
    ) -> None:
        self.robot = robot or RobotParams.from_yaml()
        super().__init__(node_name, sea_specs(load_yaml(ROBOT_YAML)["robot"]), **node_kwargs)
        sea_config, scheduled = self.config
        self.core = SeaTorqueController(sea_config)
        t = TOPICS
        cmd, sp = t[Topics.SEA_COMMANDS], t[Topics.SEA_SETPOINTS]
        self._pub = self.create_publisher(cmd.msg_type, cmd.name, cmd.qos)
        self._sp_pub = self.create_publisher(sp.msg_type, sp.name, sp.qos)
        for name, callback in (
            (Topics.JOINT_STATES, self._on_state),
            (Topics.SEA_SETPOINTS, self._on_setpoint),
            (Topics.E_STOP, self._on_e_stop),
        ):
            self.create_subscription(t[name].msg_type, name, callback, t[name].qos)
        self.create_service(Trigger, "~/reset_fault", self._on_reset)
        self._reported_fault: str | None = None
        self.create_timer(sea_config.limits.state_timeout_s / 2.0, self._on_tick)
        self._use_schedule(scheduled)

    def make_config(self, values: dict[str, Any]) -> tuple[SeaConfig, SeaSetpoint | None]:
        offsets = values["deflection_offset_rad"]
        if len(offsets) != 2:
            raise ValueError(f"deflection_offset_rad: expected 2 values, got {len(offsets)}")
        config = SeaConfig(
            values["stiffness_nm_per_rad"],
            (float(offsets[0]), float(offsets[1])),
            SeaGains(*(values[k] for k in ("k_p", "k_i", "k_d", "k_ff", "i_limit_nm"))),
            SeaLimits(
                *(
                    values[k]
                    for k in (
                        "max_motor_torque_nm",
                        "max_output_rate_nm_per_s",
                        "setpoint_rate_nm_per_s",
                        "torque_limit_nm",
                        "deflection_limit_rad",
                        "state_timeout_s",
                    )
                )
            ),
        )
        scheduled = None
        if values["setpoint_source"] == "schedule":
            scheduled = scheduled_setpoints(
                self.robot,
                values["schedule.diameter_m"],
                values["schedule.mu"],
                values["schedule.incline_deg"],
                values["schedule.roll_deg"],
                values["schedule.margin"],
                values["schedule.model"],
            )
            check_setpoint(scheduled, config.limits)
        return config, scheduled

    def apply_config(self, config: tuple[SeaConfig, SeaSetpoint | None]) -> None:
        self.core.reconfigure(config[0])
        self._use_schedule(config[1])

    def diagnostics(self) -> list[Diagnostic]:
        st = self.core.status
        values = {
            "setpoint_source": self.params["setpoint_source"],
            "setpoint_nm": _pair(self.core.setpoint_nm),
            "reference_nm": _pair(st.reference_nm),
            "torque_nm": _pair(st.torque_nm),
            "deflection_rad": _pair(st.deflection_rad),
            "malformed": self.malformed_count,
        }
        if st.fault is not None:
            level, text = Level.ERROR, f"fault latched (torque 0): {st.fault}"
        elif st.safe is not None:
            level, text = Level.WARN, f"safe state (torque 0): {st.safe}"
        else:
            level, text = Level.OK, "tracking"
        return [self.status("torque control", level, text, **values)]

    def shutdown(self) -> None:
        """Zero SEA torque before the node goes away."""
        if self.context.ok():  # after Ctrl-C the context is gone; the bridge watchdog zeroes
            self._publish(SeaCommand.zero())

    # -- callbacks ----------------------------------------------------------------------------
    def _use_schedule(self, scheduled: SeaSetpoint | None) -> None:
        if scheduled is not None:
            self.core.set_setpoint(scheduled)
            self._sp_pub.publish(scheduled.to_msg(max(self.now_s(), 0.0)))
            self.get_logger().info(f"scheduled SEA setpoints {_pair(scheduled.effort)} Nm")

    def _on_state(self, msg: Any) -> None:
        try:
            state = RobotState.from_msg(msg)
        except MalformedMessageError as exc:
            self.reject(Topics.JOINT_STATES, str(exc))
            return
        out = self.core.update(state, self.now_s())
        fault = self.core.fault
        if fault is not None and fault != self._reported_fault:
            self.get_logger().error(f"SEA fault latched, torque 0: {fault}")
            self.publish_diagnostics()
        self._reported_fault = fault
        self._publish(out, state.stamp_s)

    def _on_setpoint(self, msg: Any) -> None:
        if self.params["setpoint_source"] != "topic":
            return  # our own scheduled setpoints, or someone else's while scheduling
        try:
            self.core.set_setpoint(SeaSetpoint.from_msg(msg))
        except ValueError as exc:  # MalformedMessageError or over the torque limit
            self.reject(Topics.SEA_SETPOINTS, str(exc))

    def _on_e_stop(self, msg: Any) -> None:
        self.core.set_e_stop(bool(msg.data))

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        response.success, response.message = self.core.reset_fault()
        return response

    def _on_tick(self) -> None:
        out = self.core.tick(self.now_s())
        if out is not None:
            self.warn("joint_states silent: SEA torque 0")
            self._publish(out)

    def _publish(self, cmd: SeaCommand, stamp_s: float | None = None) -> None:
        """Publish; a command answering a state carries that state's stamp (lockstep)."""
        self._pub.publish(cmd.to_msg(max(self.now_s(), 0.0) if stamp_s is None else stamp_s))


def _pair(values: Any) -> str:
    return f"[{float(values[0]):.4f}, {float(values[1]):.4f}]"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler sea_torque_controller``."""
    return spin_node(lambda: SeaTorqueControllerNode(), argv)
