"""teleop node: ``joy`` → ``cmd_body``; the e-stop button and reset combination to the
bridge's latch (``e_stop`` topic, ``reset_e_stop`` service), whose ``e_stop_state`` it follows;
the branch release button to sea_torque_controller's branch release
(``<sea_controller_node>/branch_release``, std_srvs/SetBool: true at the press, false at the end
of driving); the roll snap button to roll_alignment (``roll_alignment/snap`` at the press,
``roll_alignment/cancel`` at the end of driving, std_srvs/Trigger), whose ``roll_alignment/state``
it follows.

Thin shell around :class:`crawler_control.teleop.JoyTeleop` (the rules are documented there).
Teleop publishes nothing at start: a restarted teleop learns a latched e-stop from the bridge's
latched ``e_stop_state``. ``config/teleop.yaml`` (scales, timeout, the SEA node) plus the pad
profile ``config/teleop_xbox.yaml`` or ``config/teleop_ps.yaml`` (axis and button indices); the
parameter defaults (:data:`crawler_control.teleop_config.TELEOP_SPECS`) are the Xbox layout.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.srv import AddDiagnostics
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from crawler_control.asking_client import AskingClient, BranchReleaseClient
from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.teleop import EStopRequest, JoySample, JoyTeleop, TeleopOutput
from crawler_control.teleop_config import TELEOP_SPECS, TeleopConfig
from crawler_model.params import ParamSpec
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import stamp_to_s
from crawler_msgs_py.names import Services, Topics


class TeleopNode(ControllerNode):
    """The teleop node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "teleop", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.core = JoyTeleop(self.config)
        self.last_rejected = ""
        self._cmd_pub = self.publisher(Topics.BODY_COMMAND)
        self._e_stop_pub = self.publisher(Topics.E_STOP)
        self._reset = self.create_client(AddDiagnostics, Services.RESET_E_STOP)
        self._release = BranchReleaseClient(self, self.config.sea_controller_node)
        self._snap = AskingClient(self, Trigger, Services.ROLL_SNAP, "roll snap")
        self._roll_cancel = AskingClient(self, Trigger, Services.ROLL_CANCEL, "roll snap")
        self.subscribe(
            {
                Topics.JOY: self._on_joy,
                Topics.E_STOP_STATE: self._on_e_stop_state,
                Topics.ROLL_STATE: lambda msg: self.core.roll_state(str(msg.data)),
            }
        )
        self._shown_e_stop = False
        self._timer = self.create_timer(self.config.joy_timeout_s / 5.0, self._on_tick)

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return TELEOP_SPECS

    def make_config(self, values: dict[str, Any]) -> TeleopConfig:
        return TeleopConfig.from_params(values)

    def clock_reset(self) -> None:
        self.core.clock_reset()

    def apply_config(self, config: TeleopConfig) -> None:
        self._emit(self.core.reconfigure(config))
        self._timer.cancel()
        self.destroy_timer(self._timer)
        self._timer = self.create_timer(config.joy_timeout_s / 5.0, self._on_tick)

    def diagnostics(self) -> list[Diagnostic]:
        core, now = self.core, self.now_s()
        age = core.joy_age_s(now)
        values = {
            "e_stop": core.e_stop,
            "moving": core.moving,
            "branch_release": "asked" if core.branch_release else "off",
            "roll_snap": "aligning" if core.roll_snap else "off",
            "joy_age_s": "never" if age is None else f"{age:.3f}",
            "rejected": core.rejected_count,
            "last_rejected": self.last_rejected,
        }
        if core.e_stop:
            level, text = Level.WARN, f"e-stop latched ({core.e_stop_reason})"
        elif core.timed_out:
            level, text = Level.WARN, "joystick silent: stopped"
        else:
            level, text = Level.OK, "driving" if core.moving else "idle"
        return [self.status("joystick", level, text, **values)]

    def publish_safe_state(self) -> None:
        """Stop the robot (one zero command) if this node was driving it."""
        self._emit(self.core.stop())

    # -- callbacks ----------------------------------------------------------------------------
    def _on_joy(self, msg: Any) -> None:
        sample = JoySample(stamp_to_s(msg.header.stamp), tuple(msg.axes), tuple(msg.buttons))
        out = self.core.update(sample, self.now_s())
        if out.rejected is not None:
            self.last_rejected = out.rejected
            self.reject(Topics.JOY, out.rejected)
        self._emit(out)

    def _on_e_stop_state(self, msg: Any) -> None:
        self._emit(self.core.bridge_state(bool(msg.data)))

    def _on_tick(self) -> None:
        out = self.core.tick(self.now_s())
        if out.command is not None:
            self.warn(f"joystick silent for > {self.config.joy_timeout_s} s: stopping")
        self._emit(out)

    def _request_reset(self) -> None:
        if not self._reset.service_is_ready():
            self.warn(
                f"the bridge's {Services.RESET_E_STOP} service is not available: still latched"
            )
            return
        who = f"{self.get_fully_qualified_name()} (reset buttons)"
        future = self._reset.call_async(AddDiagnostics.Request(load_namespace=who))
        future.add_done_callback(self._on_reset_answer)

    def _on_reset_answer(self, future: Any) -> None:
        response = future.result()
        if response is None:
            return
        log = self.get_logger()
        (log.info if response.success else log.warning)(f"reset_e_stop: {response.message}")
        self._emit(self.core.reset_answered(response.success))

    def _emit(self, out: TeleopOutput) -> None:
        if out.command is not None:
            self._cmd_pub.publish(out.command.to_msg())
        if out.request is EStopRequest.LATCH:
            self._e_stop_pub.publish(Bool(data=True))
        elif out.request is EStopRequest.WITHDRAW:
            self._e_stop_pub.publish(Bool(data=False))
        elif out.request is EStopRequest.RESET:
            self._request_reset()
        if out.branch_release is not None:
            arm = out.branch_release
            self._release.request(arm, self.core.release_answered if arm else None)
        if out.roll_snap is True:
            self._snap.ask(Trigger.Request(), "ask for", self.core.snap_answered)
        elif out.roll_snap is False:
            self._roll_cancel.end(Trigger.Request(), "cancel")
        if out.e_stop != self._shown_e_stop:
            self._shown_e_stop = out.e_stop
            if out.e_stop:
                self.get_logger().warning(f"e-stop latched: {self.core.e_stop_reason}")
            else:
                self.get_logger().info("e-stop cleared")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler teleop``."""
    return spin_node(lambda: TeleopNode(), argv)
