"""module_sync node: ``cmd_body`` (+ ``roll_alignment/cmd_roll``) and ``joint_states`` →
``module_commands``.

Thin shell around :class:`crawler_control.module_sync.ModuleSync`. One command is published
per joint-state sample (so a lockstep bridge always gets its answer), the hold included
(zero speed, the drives' weight feed-forward kept); a watchdog on the node clock publishes the
hold once when joint states go silent.
Robot geometry (sprocket radius, module diameter, weight) and the speed limits (the drive and
roll motors' no-load speeds) come from ``config/robot.yaml``; the parameters are
:data:`crawler_control.module_sync.MODULE_SYNC_SPECS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from crawler_control.controller_node import ControllerNode
from crawler_control.module_sync import MODULE_SYNC_SPECS, ModuleSync, ModuleSyncConfig
from crawler_control.node_runtime import spin_node
from crawler_model.params import ParamSpec
from crawler_msgs_py.messages import BodyCommand, Diagnostic, Level, ModuleCommand, RobotState
from crawler_msgs_py.names import Topics


class ModuleSyncNode(ControllerNode):
    """The module_sync node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "module_sync", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.core = ModuleSync(self.config)
        self._pub = self.publisher(Topics.MODULE_COMMANDS)
        self.subscribe(
            {
                Topics.JOINT_STATES: self._on_state,
                Topics.BODY_COMMAND: self._on_cmd,
                Topics.ROLL_COMMAND: self._on_roll,
                Topics.E_STOP: self._on_e_stop,
            }
        )
        self.commands_sent = 0
        self.start_watchdog(
            self.config.state_timeout_s / 2.0,
            self._publish,
            "joint_states silent: holding",
        )

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return MODULE_SYNC_SPECS

    def make_config(self, values: dict[str, Any]) -> ModuleSyncConfig:
        return ModuleSyncConfig.from_params(values, self.robot)

    def apply_config(self, config: ModuleSyncConfig) -> None:
        self.core.reconfigure(config)

    def diagnostics(self) -> list[Diagnostic]:
        st = self.core.status
        values = {
            "traction": ",".join("grip" if a else "LOST" for a in st.traction),
            "roll_owner": st.roll_owner,
            "drive_spread_rad": f"{st.drive_spread_rad:.4f}",
            "roll_spread_rad": f"{st.roll_spread_rad:.4f}",
            "malformed": self.malformed_count,
            "commands_sent": self.commands_sent,
        }
        if st.safe_reason is not None:
            level, text = Level.WARN, f"holding: {st.safe_reason}"
        elif not all(st.traction):
            lost = [f"m{i + 1}" for i, a in enumerate(st.traction) if not a]
            level, text = Level.WARN, f"traction lost on {', '.join(lost)}: others carry the load"
        else:
            level, text = Level.OK, "synchronised"
        return [self.status("sync", level, text, **values)]

    def publish_safe_state(self) -> None:
        """The hold: zero speed, the weight feed-forward kept (the bridge keeps it)."""
        self._publish(self.core.hold("node shut down"))

    # -- callbacks ----------------------------------------------------------------------------
    def _on_state(self, msg: Any) -> None:
        state = self.accept(Topics.JOINT_STATES, lambda: RobotState.from_msg(msg))
        if state is None:
            return
        out = self.core.update(state, self.now_s())
        if self.core.status.safe_reason is not None:
            self.warn(f"holding: {self.core.status.safe_reason}")
        self._publish(out, state.stamp_s)

    def _on_cmd(self, msg: Any) -> None:
        self.accept(
            Topics.BODY_COMMAND,
            lambda: self.core.set_body_command(BodyCommand.from_msg(msg), self.now_s()),
        )

    def _on_roll(self, msg: Any) -> None:
        self.accept(
            Topics.ROLL_COMMAND, lambda: self.core.set_roll_override(msg.data, self.now_s())
        )

    def _on_e_stop(self, msg: Any) -> None:
        self.core.set_e_stop(bool(msg.data))

    def _publish(self, cmd: ModuleCommand, stamp_s: float | None = None) -> None:
        self.publish_command(self._pub, cmd, stamp_s)
        self.commands_sent += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler module_sync``."""
    return spin_node(lambda: ModuleSyncNode(), argv)
