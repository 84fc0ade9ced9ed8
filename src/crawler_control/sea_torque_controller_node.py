"""sea_torque_controller node: ``joint_states`` → ``sea_commands`` (J2/J3 SEA motor torques).

Thin shell around :class:`crawler_control.sea_control.SeaTorqueController`. Setpoints come from
the latched ``sea_setpoints`` topic (``setpoint_source: topic``), from the statics optimiser
for the pipe given by the ``schedule.*`` parameters (``setpoint_source: schedule``), or online
from the robot's joint states and ``imu`` (``setpoint_source: online``,
:class:`crawler_control.clamping.ClampingScheduler`: J1/J4 spring torques, joint angles, IMU
incline and roll, ``design_mu`` / ``margin``), boosted while the tracks slip
(:class:`crawler_control.slip_clamping.SlipClamping`, ``slip.*``). With schedule and online the
node publishes its setpoints on ``sea_setpoints`` itself (online: after every re-solve), so
they are logged. One command is published per joint-state sample; a watchdog publishes the
hold (the last torque command: the SEAs keep clamping) once when joint states go silent, and
the hold while the bridge's ``e_stop_state`` (the one e-stop latch, latched) says latched. A
tripped limit latches a fault (holding, ``/diagnostics`` ERROR) until the
``~/reset_fault`` service (std_srvs/Trigger) clears it. The parameters are
:func:`crawler_control.sea_config.sea_specs`; their hardware defaults (k_s, motor limits,
spring travel, joint torque limit) come from ``config/robot.yaml``.

``~/branch_release`` (std_srvs/SetBool; online only): true arms
:class:`crawler_control.sea_release.BranchRelease` for a swept side branch (the route follower
calls it when its route takes one): the SEAs hold ``release.hold_nm``, then 0 Nm once module 1
turns into the entry (j1 + j2 ≥ ``release.trigger_deg``) until modules 1 and 2 are in the branch
(j1 + j2, past ``release.end_after_deg``, below ``release.end_deg``); refused, and ended, beyond
``release.max_incline_deg`` of IMU incline. False, an e-stop, a fault or a clock reset end it
(back to the online clamping).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from std_srvs.srv import SetBool, Trigger

from crawler_control.clamping import ClampingConfig, ClampingScheduler, pipe_attitude_deg
from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.sea_config import SeaConfig, check_setpoint, sea_specs
from crawler_control.sea_control import SeaTorqueController
from crawler_control.sea_release import BranchRelease, ReleaseConfig
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_control.slip_clamping import SlipBoostConfig, SlipClamping
from crawler_model.params import ParamSpec
from crawler_model.statics import SEA_HEADROOM
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import ImuState, RobotState, SeaCommand, SeaSetpoint
from crawler_msgs_py.names import Topics


class SeaTorqueControllerNode(ControllerNode):
    """The sea_torque_controller node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "sea_torque_controller", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        sea_config, scheduled, clamping, slip, release = self.config
        self.core = SeaTorqueController(sea_config)
        self.clamping = ClampingScheduler(self.robot, clamping)
        self.slip = SlipClamping(self.robot, slip)
        self.release = BranchRelease(release)
        self._imu: ImuState | None = None
        self._published_solve_s: float | None = None
        self._pub = self.publisher(Topics.SEA_COMMANDS)
        self._sp_pub = self.publisher(Topics.SEA_SETPOINTS)
        self.subscribe(
            {
                Topics.JOINT_STATES: self._on_state,
                Topics.SEA_SETPOINTS: self._on_setpoint,
                Topics.E_STOP_STATE: self._on_e_stop,
                Topics.IMU: self._on_imu,
            }
        )
        self.create_service(Trigger, "~/reset_fault", self._on_reset)
        self.create_service(SetBool, "~/branch_release", self._on_release)
        self._reported_fault: str | None = None
        self._commanded = False
        self.start_watchdog(
            sea_config.limits.state_timeout_s / 2.0,
            self._publish,
            "joint_states silent: holding the SEA torque",
        )
        self._use_schedule(scheduled)

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return sea_specs(self.robot)

    def make_config(
        self, values: dict[str, Any]
    ) -> tuple[SeaConfig, SeaSetpoint | None, ClampingConfig, SlipBoostConfig, ReleaseConfig]:
        config = SeaConfig.from_params(values, self.robot)
        clamping = ClampingConfig.from_params(values, config.limits.torque_limit_nm)
        slip = SlipBoostConfig.from_params(values)
        release = ReleaseConfig.from_params(values)
        check_setpoint(SeaSetpoint(effort=release.hold_nm), config.limits)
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
        return config, scheduled, clamping, slip, release

    def clock_reset(self) -> None:
        self.core.clock_reset()
        self.clamping.clock_reset()
        self.slip.clock_reset()
        self._end_release("clock reset")

    def apply_config(
        self,
        config: tuple[
            SeaConfig, SeaSetpoint | None, ClampingConfig, SlipBoostConfig, ReleaseConfig
        ],
    ) -> None:
        self.core.reconfigure(config[0])
        self.clamping.reconfigure(config[2])
        self.slip.reconfigure(config[3])
        self.release.config = config[4]
        self._use_schedule(config[1])

    def diagnostics(self) -> list[Diagnostic]:
        st = self.core.status
        values = {
            "setpoint_source": self.params["setpoint_source"],
            "setpoint_nm": _pair(self.core.setpoint_nm),
            "reference_nm": _pair(st.reference_nm),
            "torque_nm": _pair(st.torque_nm),
            "deflection_rad": _pair(st.deflection_rad),
            "branch_release": self.release.phase,
            "malformed": self.malformed_count,
        }
        if st.fault is not None:
            level, text = Level.ERROR, f"fault latched (holding): {st.fault}"
        elif st.safe is not None:
            level, text = Level.WARN, f"holding: {st.safe}"
        else:
            level, text = Level.OK, "tracking"
        out = [self.status("torque control", level, text, **values)]
        if self.params["setpoint_source"] == "online":
            cl = self.clamping.status
            case = cl.case
            extra = (
                {}
                if case is None
                else {
                    "diameter_m": f"{case.diameter_m:.4f}",
                    "mu": f"{case.mu:.3f}",
                    "incline_deg": f"{case.incline_deg:.1f}",
                    "roll_deg": f"{case.roll_deg:.1f}",
                }
            )
            sl = self.slip
            extra |= {
                "slip_boost": f"{sl.boost:.2f}",
                "slip_peak_boost": f"{sl.peak_boost:.2f}",
                "slip_residual_mps": f"{sl.residual_mps:.3f}",
                "chain": "bent: setpoints only rise" if self.clamping.bent else "straight",
            }
            level, text = (Level.OK, cl.message) if cl.feasible else (Level.WARN, cl.message)
            if sl.boosting:
                state = "slipping" if sl.slipping else "slip stopped"
                text = f"{state}: clamping boosted x{sl.boost:.2f} ({cl.message})"
                level = Level.WARN
            out.append(self.status("online clamping", level, text, **extra))
        return out

    def publish_safe_state(self) -> None:
        """The hold: the last torque command (the bridge keeps it; the SEAs keep clamping).
        Nothing if this node never commanded (the bridge holds what it has)."""
        if self._commanded:
            self._publish(self.core.hold("node shut down"))

    # -- callbacks ----------------------------------------------------------------------------
    def _use_schedule(self, scheduled: SeaSetpoint | None) -> None:
        if scheduled is not None:
            self.core.set_setpoint(scheduled)
            self._sp_pub.publish(scheduled.to_msg(max(self.now_s(), 0.0)))
            self.get_logger().info(f"scheduled SEA setpoints {_pair(scheduled.effort)} Nm")

    def _on_state(self, msg: Any) -> None:
        state = self.accept(Topics.JOINT_STATES, lambda: RobotState.from_msg(msg))
        if state is None:
            return
        if self.params["setpoint_source"] == "online" and self._imu is not None:
            self._clamp(state, self._imu)
        out = self.core.update(state, self.now_s())
        fault = self.core.fault
        if fault is not None:
            self._end_release("SEA fault")
        if fault is not None and fault != self._reported_fault:
            self.get_logger().error(f"SEA fault latched, holding the last torque: {fault}")
            self.publish_diagnostics()
        self._reported_fault = fault
        self._publish(out, state.stamp_s)

    def _on_setpoint(self, msg: Any) -> None:
        if self.params["setpoint_source"] != "topic":
            return  # our own scheduled/online setpoints, or someone else's meanwhile
        # malformed or over the torque limit: rejected
        self.accept(Topics.SEA_SETPOINTS, lambda: self.core.set_setpoint(SeaSetpoint.from_msg(msg)))

    def _clamp(self, state: RobotState, imu: ImuState) -> None:
        """Online setpoints on this sample; published (and a new infeasibility logged) after
        each re-solve."""
        was_feasible = self.clamping.status.feasible
        scheduled = self.clamping.update(state, imu, self.now_s())
        was_boosting = self.slip.boosting
        setpoint = self.slip.update(state, scheduled, self._boost_bound_nm())
        phase = self.release.phase
        released = self.release.update(state, pipe_attitude_deg(imu)[0])
        if self.release.phase != phase:
            self.get_logger().warn(
                f"branch release: {self.release.phase}"
                + (f" ({self.release.ended})" if not self.release.armed else "")
            )
            self.publish_diagnostics()
        self.core.set_setpoint(setpoint if released is None else released)
        if self.slip.boosting != was_boosting:
            self.get_logger().warn(
                f"slip: clamping boosted x{self.slip.boost:.2f}"
                if self.slip.boosting
                else "slip: clamping back on the online schedule (peak boost "
                f"x{self.slip.peak_boost:.2f})"
            )
            self.publish_diagnostics()
        solved = self.clamping.solved_s
        if solved == self._published_solve_s:
            return
        self._published_solve_s = solved
        self._sp_pub.publish(setpoint.to_msg(state.stamp_s))
        status = self.clamping.status
        if was_feasible and not status.feasible:
            self.get_logger().warn(f"online SEA clamping {status.message}")

    def _boost_bound_nm(self) -> float:
        """Largest boosted setpoint: the scheduler's torque bound, and the same headroom below
        the deflection trip (k_s × deflection_limit_rad)."""
        sea = self.core.config
        deflection = SEA_HEADROOM * sea.stiffness_nm_per_rad * sea.limits.deflection_limit_rad
        return min(self.clamping.config.torque_bound_nm, deflection)

    def _on_imu(self, msg: Any) -> None:
        imu = self.accept(Topics.IMU, lambda: ImuState.from_msg(msg))
        if imu is not None:
            self._imu = imu
            self.slip.imu(imu)

    def _on_e_stop(self, msg: Any) -> None:
        self.core.set_e_stop(bool(msg.data))
        if msg.data:
            self._end_release("e-stop")

    def _on_release(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        if not request.data:
            response.success, response.message = self.release.disarm("disarmed by request")
        elif self.params["setpoint_source"] != "online":
            response.success, response.message = False, "refused: setpoint_source is not online"
        else:
            incline = None if self._imu is None else pipe_attitude_deg(self._imu)[0]
            response.success, response.message = self.release.arm(incline)
        self.get_logger().info(f"branch release: {response.message}")
        self.publish_diagnostics()
        return response

    def _end_release(self, reason: str) -> None:
        ended, message = self.release.disarm(reason)
        if ended:
            self.get_logger().warn(f"branch release: {message}")

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        response.success, response.message = self.core.reset_fault()
        return response

    def _publish(self, cmd: SeaCommand, stamp_s: float | None = None) -> None:
        self.publish_command(self._pub, cmd, stamp_s)
        self._commanded = True


def _pair(values: Any) -> str:
    return f"[{float(values[0]):.4f}, {float(values[1]):.4f}]"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler sea_torque_controller``."""
    return spin_node(lambda: SeaTorqueControllerNode(), argv)
