"""module_sync node: ``cmd_body`` (+ ``roll_alignment/cmd_roll``) and ``joint_states`` →
``module_commands``.

Thin shell around :class:`crawler_control.module_sync.ModuleSync`. One command is published
per joint-state sample (so a lockstep bridge always gets its answer), the hold included
(zero speed, the drives' weight feed-forward kept); a watchdog on the node clock publishes the
hold once when joint states go silent. It holds while the bridge's ``e_stop_state`` (the one
e-stop latch, latched topic: a restarted node learns it) says latched.
Robot geometry (sprocket radius, module diameter, weight) and the speed limits (the drive and
roll motors' no-load speeds) come from ``config/robot.yaml``; the parameters are
:data:`crawler_control.module_sync_config.MODULE_SYNC_SPECS`, ``load.source`` and the online
clamping's `crawler_control.clamping.CLAMPING_SPECS`. With ``load.source: online`` the weight
feed-forward's incline and the load shares come from the same online clamping solution as the
sea_torque_controller's setpoints (the same pure core on the same ``joint_states`` and ``imu``,
the same ``design_mu`` / ``margin``), after every re-solve; ``load.incline_deg`` and
``load.share`` are then only the start values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from crawler_control.chain_bend import BEND_SPECS
from crawler_control.clamping import CLAMPING_SPECS, ClampingConfig, ClampingScheduler
from crawler_control.controller_node import ControllerNode
from crawler_control.module_sync import ModuleSync
from crawler_control.module_sync_config import (
    MODULE_SYNC_SPECS,
    ModuleSyncConfig,
    weight_feedforward_n,
)
from crawler_control.node_runtime import spin_node
from crawler_model.params import ParamSpec
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import BodyCommand, ImuState, ModuleCommand, RobotState
from crawler_msgs_py.names import Topics

LOAD_SOURCES = ("params", "online")
LOAD_SOURCE = ParamSpec(
    "load.source",
    "online",
    "params: load.incline_deg / load.share; online: from the online clamping solution "
    "(joint_states, imu, design_mu / margin), as sea_torque_controller's setpoints",
    choices=LOAD_SOURCES,
)
#: The node's parameter table: the core's, ``load.source`` and the online clamping's.
NODE_SPECS = (*MODULE_SYNC_SPECS, LOAD_SOURCE, *CLAMPING_SPECS)
_SYNC_NAMES = frozenset(spec.name for spec in (*MODULE_SYNC_SPECS, *BEND_SPECS))


class ModuleSyncNode(ControllerNode):
    """The module_sync node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "module_sync", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        sync_config, clamping = self.config
        self.core = ModuleSync(sync_config)
        self.clamping = ClampingScheduler(self.robot, clamping)
        self._imu: ImuState | None = None
        self._pub = self.publisher(Topics.MODULE_COMMANDS)
        self.subscribe(
            {
                Topics.JOINT_STATES: self._on_state,
                Topics.BODY_COMMAND: self._on_cmd,
                Topics.ROLL_COMMAND: self._on_roll,
                Topics.E_STOP_STATE: self._on_e_stop,
                Topics.IMU: self._on_imu,
            }
        )
        self.commands_sent = 0
        self.start_watchdog(
            sync_config.state_timeout_s / 2.0,
            self._publish,
            "joint_states silent: holding",
        )

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return NODE_SPECS

    def make_config(self, values: dict[str, Any]) -> tuple[ModuleSyncConfig, ClampingConfig]:
        sync = {k: v for k, v in values.items() if k in _SYNC_NAMES}
        return (
            ModuleSyncConfig.from_params(sync, self.robot),
            ClampingConfig.from_params(values, self.robot.joint_torque_limit_nm),
        )

    def clock_reset(self) -> None:
        self.core.clock_reset()
        self.clamping.clock_reset()

    def apply_config(self, config: tuple[ModuleSyncConfig, ClampingConfig]) -> None:
        self.core.reconfigure(config[0])
        self.clamping.reconfigure(config[1])

    def diagnostics(self) -> list[Diagnostic]:
        st = self.core.status
        values = {
            "traction": ",".join("grip" if a else "LOST" for a in st.traction),
            "roll_owner": st.roll_owner,
            "drive_spread_rad": f"{st.drive_spread_rad:.4f}",
            "roll_spread_rad": f"{st.roll_spread_rad:.4f}",
            "chain": "bent" if st.bent else "straight",
            "chain_bend_deg": f"{math.degrees(st.chain_bend_rad):.1f}",
            "malformed": self.malformed_count,
            "commands_sent": self.commands_sent,
        }
        if st.safe_reason is not None:
            level, text = Level.WARN, f"holding: {st.safe_reason}"
        elif self.core.command_lost(self.now_s()):
            timeout = self.core.config.cmd_timeout_s
            level, text = (
                Level.WARN,
                f"cmd_body silent > {timeout:g} s while moving: stopped, holding",
            )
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
        if self.params["load.source"] == "online" and self._imu is not None:
            self._online_load(state, self._imu)
        out = self.core.update(state, self.now_s())
        if self.core.status.safe_reason is not None:
            self.warn(f"holding: {self.core.status.safe_reason}")
        self._publish(out, state.stamp_s)

    def _online_load(self, state: RobotState, imu: ImuState) -> None:
        """The feed-forward incline and the shares of the online clamping solution."""
        solved = self.clamping.solved_s
        self.clamping.update(state, imu, self.now_s())
        load = self.clamping.load()
        if load is not None and self.clamping.solved_s != solved:
            incline, share = load
            fraction = self.params["load.feedforward_fraction"]
            self.core.set_load(weight_feedforward_n(self.robot, fraction, incline), share)

    def _on_imu(self, msg: Any) -> None:
        imu = self.accept(Topics.IMU, lambda: ImuState.from_msg(msg))
        if imu is not None:
            self._imu = imu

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
