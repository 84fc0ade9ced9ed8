"""roll_alignment node: ``roll_target`` + ``imu`` → ``roll_alignment/cmd_roll``.

Thin shell around :class:`crawler_control.roll_alignment.RollAlignment`. A new target on the
latched ``roll_target`` topic engages it; while aligning, every IMU sample gives one body roll
rate on ``roll_alignment/cmd_roll`` (module_sync lets it replace the teleop roll while fresh);
on done, cancel (service ``roll_alignment/cancel``) or abort one final 0 is published and then
nothing, which hands the roll channel back to teleop. The phase goes out on the latched
``roll_alignment/state`` (``idle``, ``aligning`` on every engage, ``done``, ``cancelled``,
``aborted: <reason>``), so that the route follower knows when a roll is done. While the
bridge's ``e_stop_state`` (the one e-stop latch, latched) says latched, a running alignment is
aborted and new targets are refused (roll holds; publish the target again after the reset).
The service ``roll_alignment/snap`` (std_srvs/Trigger, teleop's ``roll_snap_button``) starts an
alignment to the multiple of ``snap_step_rad`` nearest the roll of the newest IMU sample about
base_link's x axis then (the pipe the robot is in), so an operator's rough roll by stick ends
exactly in a pipe's plane; refused while e-stopped or without a fresh IMU sample.
The parameters are :data:`crawler_control.roll_alignment.ROLL_ALIGNMENT_SPECS`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.roll_alignment import (
    ROLL_ALIGNMENT_SPECS,
    Phase,
    RollAlignment,
    RollAlignmentConfig,
    RollOutput,
)
from crawler_model.params import ParamSpec
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import ImuState
from crawler_msgs_py.names import Services, Topics


class RollAlignmentNode(ControllerNode):
    """The roll_alignment node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "roll_alignment", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.core = RollAlignment(self.config)
        self._pub = self.publisher(Topics.ROLL_COMMAND)
        self._state_pub = self.publisher(Topics.ROLL_STATE)
        self.e_stop = False
        self._imu: ImuState | None = None
        self.subscribe(
            {
                Topics.IMU: self._on_imu,
                Topics.ROLL_TARGET: self._on_target,
                Topics.E_STOP_STATE: self._on_e_stop,
            }
        )
        self.create_service(Trigger, Services.ROLL_CANCEL, self._on_cancel)
        self.create_service(Trigger, Services.ROLL_SNAP, self._on_snap)
        self._reported = Phase.IDLE
        self._state_pub.publish(String(data=Phase.IDLE.value))
        self.start_watchdog(self.config.imu_timeout_s / 2.0, self._emit)

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return ROLL_ALIGNMENT_SPECS

    def make_config(self, values: dict[str, Any]) -> RollAlignmentConfig:
        return RollAlignmentConfig.from_params(values)

    def clock_reset(self) -> None:
        self.core.clock_reset()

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
    def _on_e_stop(self, msg: Any) -> None:
        self.e_stop = bool(msg.data)
        if self.e_stop:
            self._emit(self.core.abort("e-stop latched"))

    def _on_target(self, msg: Float64) -> None:
        if self.e_stop:
            self.reject(
                Topics.ROLL_TARGET, "e-stop latched: publish the target again after the reset"
            )
            return
        try:
            self._engage(float(msg.data))
        except ValueError as exc:
            self.reject(Topics.ROLL_TARGET, str(exc))

    def _engage(self, target_rad: float, why: str = "", axis: np.ndarray | None = None) -> None:
        self.core.engage(target_rad, axis)
        self.get_logger().info(f"aligning roll to {math.degrees(self.core.target_rad):.1f}°{why}")
        self._reported = Phase.ALIGNING
        self._state_pub.publish(String(data=Phase.ALIGNING.value))

    def _on_imu(self, msg: Any) -> None:
        imu = self.accept(Topics.IMU, lambda: ImuState.from_msg(msg))
        if imu is not None:
            self._imu = imu
            self._emit(self.core.update(imu, self.now_s()))

    def _on_snap(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        imu, now = self._imu, self.now_s()
        response.success = False
        if self.e_stop:
            response.message = "e-stop latched: no snap"
        elif imu is None or now - imu.stamp_s > self.config.imu_timeout_s:
            response.message = "no fresh imu sample: no snap"
        else:
            target, roll, axis = self.core.snap_target(imu)
            why = f" (snap from {math.degrees(roll):.1f}°)"
            self._engage(target, why, axis)
            response.success = True
            response.message = f"aligning roll to {math.degrees(target):.1f}°{why}"
        if not response.success:
            self.warn(f"{Services.ROLL_SNAP} refused: {response.message}")
        return response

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
            reason = f": {out.reason}" if out.phase is Phase.ABORTED else ""
            self._state_pub.publish(String(data=out.phase.value + reason))
            if out.phase is Phase.ABORTED:
                self.get_logger().warning(f"roll alignment aborted: {out.reason}")
            elif out.phase is Phase.DONE:
                err = math.degrees(out.error_rad or 0.0)
                self.get_logger().info(f"roll aligned (error {err:.2f}°)")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler roll_alignment``."""
    return spin_node(lambda: RollAlignmentNode(), argv)
