"""module_sync node: ``cmd_body`` (+ ``roll_alignment/cmd_roll``) and ``joint_states`` →
``module_commands``.

Thin shell around :class:`crawler_control.module_sync.ModuleSync`. One command is published
per joint-state sample (so a lockstep bridge always gets its answer), the safe zero command
included; a watchdog on the node clock publishes the zero once when joint states go silent.
Robot geometry (sprocket radius, module diameter, weight) and the speed limits (the drive and
roll motors' no-load speeds) come from ``config/robot.yaml``.
"""

from __future__ import annotations

import math
from typing import Any

from crawler_control.controller_node import ControllerNode
from crawler_control.module_sync import ModuleSync, ModuleSyncConfig, SlipConfig, SyncGains
from crawler_control.node_runtime import spin_node
from crawler_model.config import ROBOT_YAML, RobotParams, load_yaml
from crawler_model.params import ParamSpec
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import BodyCommand, Diagnostic, Level, ModuleCommand, RobotState
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS


def _gain_specs(prefix: str, what: str) -> tuple[ParamSpec, ...]:
    d = SyncGains()
    return (
        ParamSpec(
            f"{prefix}.k_track",
            d.k_track,
            f"{what}: gain on the common-reference error, 1/s",
            0.0,
            100.0,
        ),
        ParamSpec(
            f"{prefix}.k_couple",
            d.k_couple,
            f"{what}: gain on the lead over the other modules' mean progress, 1/s",
            0.0,
            100.0,
        ),
        ParamSpec(
            f"{prefix}.max_correction_radps",
            d.max_correction_radps,
            f"{what}: cap on the feedback correction, rad/s",
            0.0,
            50.0,
        ),
        ParamSpec(
            f"{prefix}.max_lag_rad",
            d.max_lag_rad,
            f"{what}: the reference stays within this of the mean progress (no wind-up), rad",
            0.01,
            20.0,
        ),
    )


_SLIP = SlipConfig()


def _default(name: str) -> Any:
    return ModuleSyncConfig.__dataclass_fields__[name].default


MODULE_SYNC_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "pipe_diameter_m",
        _default("pipe_diameter_m"),
        "pipe inner diameter D (sets the roll ratio −D/d), m",
        0.06,
        0.2,
    ),
    *_gain_specs("drive", "drive sync"),
    ParamSpec(
        "drive.k_side",
        _default("k_side"),
        "gain holding a module's left/right chains together, 1/s",
        0.0,
        100.0,
    ),
    ParamSpec(
        "drive.k_load",
        _default("k_load"),
        "gain steering the measured drive efforts toward the load shares, rad/s per Nm",
        0.0,
        500.0,
    ),
    *_gain_specs("roll", "roll sync"),
    ParamSpec(
        "slip.effort_ratio",
        _SLIP.effort_ratio,
        "a module whose |effort| is below this × the others' mean has lost traction",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.recover_ratio",
        _SLIP.recover_ratio,
        "a flagged module grips again above this × the others' mean (≥ effort_ratio)",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.min_total_effort_nm",
        _SLIP.min_total_effort_nm,
        "effort verdicts only while the modules together carry at least this, Nm",
        0.0,
        6.0,
    ),
    ParamSpec(
        "slip.overspeed_radps",
        _SLIP.overspeed_radps,
        "a module whose sprockets turn this much faster than the others' mean is slipping, rad/s",
        0.01,
        100.0,
    ),
    ParamSpec(
        "slip.detect_time_s",
        _SLIP.detect_time_s,
        "how long the signature must last to flag a module, s",
        0.0,
        5.0,
    ),
    ParamSpec(
        "slip.recover_time_s",
        _SLIP.recover_time_s,
        "how long a flagged module must look normal to grip again, s",
        0.0,
        5.0,
    ),
    ParamSpec(
        "load.incline_deg",
        90.0,
        "pipe incline for the weight feed-forward (90 = vertical, module 1 up), deg",
        -90.0,
        90.0,
    ),
    ParamSpec(
        "load.feedforward_fraction",
        1.0,
        "fraction of the weight component along the pipe sent as drive effort feed-forward",
        0.0,
        1.5,
    ),
    ParamSpec(
        "load.share",
        list(_default("load_share")),
        "relative load share of modules m1..m3 (renormalised over the gripping ones)",
        0.0,
        10.0,
    ),
    ParamSpec(
        "cmd_timeout_s",
        _default("cmd_timeout_s"),
        "cmd_body older than this counts as zero, s",
        0.01,
        10.0,
    ),
    ParamSpec(
        "state_timeout_s",
        _default("state_timeout_s"),
        "joint_states older than this (or silent this long) → safe zero command, s",
        0.001,
        5.0,
        read_only=True,
    ),
    ParamSpec(
        "roll_override_timeout_s",
        _default("roll_override_timeout_s"),
        "roll_alignment/cmd_roll owns the roll channel while younger than this, s",
        0.01,
        5.0,
    ),
)


class ModuleSyncNode(ControllerNode):
    """The module_sync node. Keyword arguments go to :class:`rclpy.node.Node`."""

    def __init__(
        self,
        *,
        node_name: str = "module_sync",
        robot: RobotParams | None = None,
        **node_kwargs: Any,
    ) -> None:
        self.robot = robot or RobotParams.from_yaml()
        data = load_yaml(ROBOT_YAML)["robot"]
        self._speed_limits = (
            float(data["drive"]["no_load_speed_radps"]),
            float(data["roll"]["no_load_speed_radps"]),
        )
        super().__init__(node_name, MODULE_SYNC_SPECS, **node_kwargs)
        self.core = ModuleSync(self.config)
        t = TOPICS
        self._pub = self.create_publisher(
            t[Topics.MODULE_COMMANDS].msg_type,
            Topics.MODULE_COMMANDS,
            t[Topics.MODULE_COMMANDS].qos,
        )
        for name, callback in (
            (Topics.JOINT_STATES, self._on_state),
            (Topics.BODY_COMMAND, self._on_cmd),
            (Topics.ROLL_COMMAND, self._on_roll),
            (Topics.E_STOP, self._on_e_stop),
        ):
            self.create_subscription(t[name].msg_type, name, callback, t[name].qos)
        self.commands_sent = 0
        self._timer = self.create_timer(self.config.state_timeout_s / 2.0, self._on_tick)

    def make_config(self, values: dict[str, Any]) -> ModuleSyncConfig:
        if values["slip.recover_ratio"] < values["slip.effort_ratio"]:
            raise ValueError("slip.recover_ratio must be >= slip.effort_ratio (hysteresis)")
        r = self.robot
        load = (
            values["load.feedforward_fraction"]
            * r.total_weight_n
            * math.sin(math.radians(values["load.incline_deg"]))
        )

        def gains(prefix: str) -> SyncGains:
            return SyncGains(
                values[f"{prefix}.k_track"],
                values[f"{prefix}.k_couple"],
                values[f"{prefix}.max_correction_radps"],
                values[f"{prefix}.max_lag_rad"],
            )

        share = tuple(values["load.share"])
        return ModuleSyncConfig(
            sprocket_radius_m=r.sprocket_radius_m,
            module_diameter_m=r.module_diameter_m,
            motors_per_module=r.motors_per_module,
            pipe_diameter_m=values["pipe_diameter_m"],
            drive=gains("drive"),
            k_side=values["drive.k_side"],
            k_load=values["drive.k_load"],
            roll=gains("roll"),
            slip=SlipConfig(
                values["slip.effort_ratio"],
                values["slip.recover_ratio"],
                values["slip.min_total_effort_nm"],
                values["slip.overspeed_radps"],
                values["slip.detect_time_s"],
                values["slip.recover_time_s"],
            ),
            max_drive_speed_radps=self._speed_limits[0],
            max_roll_speed_radps=self._speed_limits[1],
            load_n=load,
            load_share=share,  # type: ignore[arg-type]  (length checked by ModuleSyncConfig)
            cmd_timeout_s=values["cmd_timeout_s"],
            state_timeout_s=values["state_timeout_s"],
            roll_override_timeout_s=values["roll_override_timeout_s"],
        )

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
            level, text = Level.WARN, f"safe state: {st.safe_reason}"
        elif not all(st.traction):
            lost = [f"m{i + 1}" for i, a in enumerate(st.traction) if not a]
            level, text = Level.WARN, f"traction lost on {', '.join(lost)}: others carry the load"
        else:
            level, text = Level.OK, "synchronised"
        return [self.status("sync", level, text, **values)]

    def shutdown(self) -> None:
        """Send the safe zero command before the node goes away."""
        if self.context.ok():  # after Ctrl-C the context is gone; the bridge watchdog zeroes
            self._publish(ModuleCommand.zero())

    # -- callbacks ----------------------------------------------------------------------------
    def _on_state(self, msg: Any) -> None:
        try:
            state = RobotState.from_msg(msg)
        except MalformedMessageError as exc:
            self.reject(Topics.JOINT_STATES, str(exc))
            return
        out = self.core.update(state, self.now_s())
        if self.core.status.safe_reason is not None:
            self.warn(f"safe state: {self.core.status.safe_reason}")
        self._publish(out, state.stamp_s)

    def _on_cmd(self, msg: Any) -> None:
        try:
            self.core.set_body_command(BodyCommand.from_msg(msg), self.now_s())
        except MalformedMessageError as exc:
            self.reject(Topics.BODY_COMMAND, str(exc))

    def _on_roll(self, msg: Any) -> None:
        try:
            self.core.set_roll_override(msg.data, self.now_s())
        except ValueError as exc:
            self.reject(Topics.ROLL_COMMAND, str(exc))

    def _on_e_stop(self, msg: Any) -> None:
        self.core.set_e_stop(bool(msg.data))

    def _on_tick(self) -> None:
        out = self.core.tick(self.now_s())
        if out is not None:
            self.warn("joint_states silent: safe zero command")
            self._publish(out)

    def _publish(self, cmd: Any, stamp_s: float | None = None) -> None:
        """Publish; a command answering a state carries that state's stamp (lockstep)."""
        self._pub.publish(cmd.to_msg(max(self.now_s(), 0.0) if stamp_s is None else stamp_s))
        self.commands_sent += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler module_sync``."""
    return spin_node(lambda: ModuleSyncNode(), argv)
