"""The teleop node's configuration (pure): :data:`TELEOP_SPECS`, its parameter table, and
:class:`TeleopConfig`, the checked mapping the core (:mod:`crawler_control.teleop`) runs on.

The table's defaults (the Xbox layout of ``config/teleop.yaml`` + ``config/teleop_xbox.yaml``)
are the only defaults of the mapping. Index ``-1`` means "unused" for every axis and button
except the deadman, which is mandatory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_control.sea_release import SEA_CONTROLLER_NODE
from crawler_model.params import ParamSpec, resolve

UNUSED = -1
_MAX_BUTTON = 63
_MAX_AXIS = 31

TELEOP_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("enable_button", 4, "deadman button index; held = motion allowed", 0, _MAX_BUTTON),
    ParamSpec(
        "enable_turbo_button",
        5,
        "button index that selects the turbo scales while the deadman is held (-1 = unused)",
        -1,
        _MAX_BUTTON,
    ),
    ParamSpec("axis_linear.x", 1, "axis index of the crawl speed (-1 = unused)", -1, _MAX_AXIS),
    ParamSpec("scale_linear.x", 0.05, "crawl speed at full stick, m/s", -0.5, 0.5),
    ParamSpec("scale_linear_turbo.x", 0.1, "crawl speed at full stick with turbo, m/s", -0.5, 0.5),
    ParamSpec(
        "axis_angular.roll",
        3,
        "axis index of the roll rate about the pipe axis (-1 = unused)",
        -1,
        _MAX_AXIS,
    ),
    ParamSpec("scale_angular.roll", 0.3, "roll rate at full stick, rad/s", -2.0, 2.0),
    ParamSpec(
        "scale_angular_turbo.roll", 0.6, "roll rate at full stick with turbo, rad/s", -2.0, 2.0
    ),
    ParamSpec(
        "e_stop_button", 1, "button index that latches the e-stop (-1 = unused)", -1, _MAX_BUTTON
    ),
    ParamSpec(
        "reset_e_stop_buttons",
        [6, 7],
        "button indices that clear the e-stop when all are freshly pressed together "
        "(-1 entries are ignored; all -1 = reset by service only)",
        -1,
        _MAX_BUTTON,
    ),
    ParamSpec(
        "branch_release_button",
        0,
        "button index whose press, with the deadman held, arms the SEAs' branch release for a "
        "swept side branch; the end of driving ends it (-1 = unused)",
        -1,
        _MAX_BUTTON,
    ),
    ParamSpec(
        "roll_snap_button",
        2,
        "button index whose press, with the deadman held, has roll_alignment finish the roll at "
        "the nearest multiple of its snap_step_rad (90°); the end of driving cancels it "
        "(-1 = unused)",
        -1,
        _MAX_BUTTON,
    ),
    ParamSpec(
        "joy_timeout_s",
        0.5,
        "joystick silence that stops the robot, and the largest |clock - Joy stamp| accepted, s",
        0.05,
        5.0,
    ),
    SEA_CONTROLLER_NODE,
)


@dataclass(frozen=True)
class TeleopConfig:
    """Mapping and safety settings: indices into Joy axes/buttons, scales at full stick (m/s,
    rad/s), joystick timeout (s), the SEA controller's node name. Build it with
    :meth:`from_params` (the defaults are :data:`TELEOP_SPECS`').

    Raises ValueError on construction if an index is below -1, the deadman is unused, the
    reset combination contains the e-stop button, the branch release or roll snap button is one
    of the other buttons, or ``joy_timeout_s`` is not positive.
    """

    enable_button: int
    enable_turbo_button: int
    axis_linear_x: int
    scale_linear_x: float
    scale_linear_turbo_x: float
    axis_angular_roll: int
    scale_angular_roll: float
    scale_angular_turbo_roll: float
    e_stop_button: int
    reset_e_stop_buttons: tuple[int, ...]
    joy_timeout_s: float
    branch_release_button: int
    roll_snap_button: int
    sea_controller_node: str

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> TeleopConfig:
        """From teleop parameter values (:data:`TELEOP_SPECS` names; the others take their
        defaults). Raises ValueError for an unknown, bad or inconsistent value."""
        v = resolve(TELEOP_SPECS, values)
        return cls(
            enable_button=v["enable_button"],
            enable_turbo_button=v["enable_turbo_button"],
            axis_linear_x=v["axis_linear.x"],
            scale_linear_x=v["scale_linear.x"],
            scale_linear_turbo_x=v["scale_linear_turbo.x"],
            axis_angular_roll=v["axis_angular.roll"],
            scale_angular_roll=v["scale_angular.roll"],
            scale_angular_turbo_roll=v["scale_angular_turbo.roll"],
            e_stop_button=v["e_stop_button"],
            reset_e_stop_buttons=tuple(v["reset_e_stop_buttons"]),
            joy_timeout_s=v["joy_timeout_s"],
            branch_release_button=v["branch_release_button"],
            roll_snap_button=v["roll_snap_button"],
            sea_controller_node=v["sea_controller_node"],
        )

    def __post_init__(self) -> None:
        if self.enable_button < 0:
            raise ValueError("enable_button: the deadman is mandatory (index >= 0)")
        indices = (
            self.enable_turbo_button,
            self.axis_linear_x,
            self.axis_angular_roll,
            self.e_stop_button,
            self.branch_release_button,
            self.roll_snap_button,
            *self.reset_e_stop_buttons,
        )
        if any(i < UNUSED for i in indices):
            raise ValueError("indices must be >= -1 (-1 = unused)")
        if self.e_stop_button != UNUSED and self.e_stop_button in self.reset_e_stop_buttons:
            raise ValueError("reset_e_stop_buttons must not contain the e-stop button")
        others = [
            self.enable_button,
            self.enable_turbo_button,
            self.e_stop_button,
            *self.reset_e_stop_buttons,
        ]
        for name in ("branch_release_button", "roll_snap_button"):
            button = getattr(self, name)
            if button != UNUSED and button in others:
                raise ValueError(
                    f"{name} must not be the deadman, turbo, e-stop, a reset button or the "
                    "other of branch_release_button / roll_snap_button"
                )
            others.append(button)
        if not (self.joy_timeout_s > 0.0 and math.isfinite(self.joy_timeout_s)):
            raise ValueError(f"joy_timeout_s must be > 0, got {self.joy_timeout_s}")
        scales = (
            self.scale_linear_x,
            self.scale_linear_turbo_x,
            self.scale_angular_roll,
            self.scale_angular_turbo_roll,
        )
        if not all(math.isfinite(s) for s in scales):
            raise ValueError("scales must be finite")

    @property
    def reset_combo(self) -> tuple[int, ...]:
        """The reset buttons in use (empty = button reset disabled)."""
        return tuple(b for b in self.reset_e_stop_buttons if b != UNUSED)

    @property
    def axes_needed(self) -> int:
        """Minimum length of Joy.axes for this mapping."""
        return max(self.axis_linear_x, self.axis_angular_roll) + 1

    @property
    def buttons_needed(self) -> int:
        """Minimum length of Joy.buttons for this mapping."""
        buttons = (
            self.enable_turbo_button,
            self.e_stop_button,
            self.branch_release_button,
            self.roll_snap_button,
        )
        return max(self.enable_button, *buttons, *self.reset_combo) + 1
