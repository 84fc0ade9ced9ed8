"""Joystick → body command mapping with deadman, turbo, silence timeout and a latching e-stop.

Pure (no rclpy). :class:`JoyTeleop` takes validated joystick samples and the current time and
returns what to publish. Rules:

* the deadman (``enable_button``) must be held for any motion; turbo
  (``enable_turbo_button``) only changes the scales while the deadman is held;
* releasing the deadman publishes exactly one zero command, then nothing (so another source
  may command the robot);
* joystick silence longer than ``joy_timeout_s`` while moving publishes one zero command;
* samples that are malformed (too few axes/buttons for the configured indices, NaN/inf),
  repeated or out of order (stamp not newer than the last accepted one) or stale (stamp more
  than ``joy_timeout_s`` away from the clock) are rejected with a reason and never refresh the
  silence timer;
* the e-stop button latches the e-stop on its press; only :meth:`JoyTeleop.reset_e_stop` (the
  ``reset_e_stop`` service, or a fresh press of the whole reset-button combination) clears it,
  and after a reset the deadman must be released once before motion resumes.

Index ``-1`` means "unused" for every axis and button except the deadman, which is mandatory.

:data:`TELEOP_SPECS` is the teleop node's parameter table: its defaults (the Xbox layout of
``config/teleop.yaml`` + ``config/teleop_xbox.yaml``) are the only defaults of the mapping, and
:meth:`TeleopConfig.from_params` builds the configuration from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_model.params import ParamSpec, resolve
from crawler_msgs_py.messages import BodyCommand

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
        "joy_timeout_s",
        0.5,
        "joystick silence that stops the robot, and the largest |clock - Joy stamp| accepted, s",
        0.05,
        5.0,
    ),
)


@dataclass(frozen=True)
class TeleopConfig:
    """Mapping and safety settings: indices into Joy axes/buttons, scales at full stick (m/s,
    rad/s), joystick timeout (s). Build it with :meth:`from_params` (the defaults are
    :data:`TELEOP_SPECS`').

    Raises ValueError on construction if an index is below -1, the deadman is unused, the
    reset combination contains the e-stop button, or ``joy_timeout_s`` is not positive.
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
        )

    def __post_init__(self) -> None:
        if self.enable_button < 0:
            raise ValueError("enable_button: the deadman is mandatory (index >= 0)")
        indices = (
            self.enable_turbo_button,
            self.axis_linear_x,
            self.axis_angular_roll,
            self.e_stop_button,
            *self.reset_e_stop_buttons,
        )
        if any(i < UNUSED for i in indices):
            raise ValueError("indices must be >= -1 (-1 = unused)")
        if self.e_stop_button != UNUSED and self.e_stop_button in self.reset_e_stop_buttons:
            raise ValueError("reset_e_stop_buttons must not contain the e-stop button")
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
        return (
            max(self.enable_button, self.enable_turbo_button, self.e_stop_button, *self.reset_combo)
            + 1
        )


@dataclass(frozen=True)
class JoySample:
    """One sensor_msgs/Joy: header stamp (s), axes (-1..1) and buttons (non-zero = pressed)."""

    stamp_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]


@dataclass(frozen=True)
class TeleopOutput:
    """What the node publishes after one step.

    command: a body command to publish now, or None (publish nothing);
    e_stop: the latched e-stop state (publish on change);
    rejected: why the input sample was rejected, or None.
    """

    command: BodyCommand | None
    e_stop: bool
    rejected: str | None = None


@dataclass
class _State:
    last_stamp_s: float = -math.inf
    last_accept_s: float | None = None
    moving: bool = False
    e_stop: bool = False
    e_stop_reason: str = ""
    rearm_needed: bool = False
    e_stop_pressed: bool = False
    combo_pressed: bool = False
    timed_out: bool = False
    rejected_count: int = 0


class JoyTeleop:
    """Joystick teleoperation core (see the module docstring for the rules)."""

    def __init__(self, config: TeleopConfig) -> None:
        self.config = config
        self._s = _State()

    # -- inspection -------------------------------------------------------------------------
    @property
    def e_stop(self) -> bool:
        """True while the e-stop is latched."""
        return self._s.e_stop

    @property
    def e_stop_reason(self) -> str:
        """Why the e-stop was latched ("" when clear)."""
        return self._s.e_stop_reason

    @property
    def moving(self) -> bool:
        """True while non-zero commands are being sent (deadman held, fresh joystick)."""
        return self._s.moving

    @property
    def timed_out(self) -> bool:
        """True after joystick silence stopped the robot, until the next accepted sample."""
        return self._s.timed_out

    @property
    def rejected_count(self) -> int:
        """Number of rejected samples since start."""
        return self._s.rejected_count

    def joy_age_s(self, now_s: float) -> float | None:
        """Seconds since the last accepted sample (None if none yet)."""
        last = self._s.last_accept_s
        return None if last is None else now_s - last

    # -- configuration ----------------------------------------------------------------------
    def reconfigure(self, config: TeleopConfig) -> TeleopOutput:
        """Swap the mapping; stops any motion (one zero command if moving)."""
        self.config = config
        return self.stop()

    def stop(self) -> TeleopOutput:
        """Stop driving: one zero command if moving, else nothing."""
        return TeleopOutput(self._stop(), self._s.e_stop)

    # -- steps ------------------------------------------------------------------------------
    def validate(self, joy: JoySample, now_s: float) -> str | None:
        """None if ``joy`` is acceptable now, else the reason."""
        cfg = self.config
        if len(joy.axes) < cfg.axes_needed:
            return f"joy.axes: {len(joy.axes)} axes, the mapping needs {cfg.axes_needed}"
        if len(joy.buttons) < cfg.buttons_needed:
            return (
                f"joy.buttons: {len(joy.buttons)} buttons, the mapping needs {cfg.buttons_needed}"
            )
        bad = [i for i, a in enumerate(joy.axes) if not math.isfinite(a)]
        if bad:
            return f"joy.axes: non-finite value(s) at index {bad}"
        if not math.isfinite(joy.stamp_s):
            return "joy.header.stamp: not finite"
        if joy.stamp_s <= self._s.last_stamp_s:
            return (
                f"joy.header.stamp: {joy.stamp_s:.3f} s is not newer than the last accepted "
                f"{self._s.last_stamp_s:.3f} s (repeated or out of order)"
            )
        if abs(now_s - joy.stamp_s) > cfg.joy_timeout_s:
            return (
                f"joy.header.stamp: {joy.stamp_s:.3f} s is {now_s - joy.stamp_s:+.3f} s from the "
                f"clock (stale; limit joy_timeout_s = {cfg.joy_timeout_s} s)"
            )
        return None

    def update(self, joy: JoySample, now_s: float) -> TeleopOutput:
        """Process one joystick sample received at ``now_s`` (s, node clock)."""
        reason = self.validate(joy, now_s)
        s, cfg = self._s, self.config
        if reason is not None:
            s.rejected_count += 1
            return TeleopOutput(None, s.e_stop, reason)
        s.last_stamp_s = joy.stamp_s
        s.last_accept_s = now_s
        s.timed_out = False

        def pressed(i: int) -> bool:
            return i != UNUSED and joy.buttons[i] != 0

        e_stop_pressed = pressed(cfg.e_stop_button)
        combo = cfg.reset_combo
        combo_pressed = bool(combo) and all(pressed(b) for b in combo)
        if e_stop_pressed and not s.e_stop_pressed:
            self._latch("e-stop button")
        combo_edge = combo_pressed and not s.combo_pressed
        s.e_stop_pressed, s.combo_pressed = e_stop_pressed, combo_pressed
        if combo_edge and s.e_stop:
            self.reset_e_stop()

        deadman = pressed(cfg.enable_button)
        if s.rearm_needed and not deadman:
            s.rearm_needed = False
        if s.e_stop or s.rearm_needed or not deadman:
            return TeleopOutput(self._stop(), s.e_stop)
        turbo = pressed(cfg.enable_turbo_button)
        lin = cfg.scale_linear_turbo_x if turbo else cfg.scale_linear_x
        rot = cfg.scale_angular_turbo_roll if turbo else cfg.scale_angular_roll

        def axis(i: int) -> float:
            return 0.0 if i == UNUSED else float(joy.axes[i])

        s.moving = True
        return TeleopOutput(
            BodyCommand(lin * axis(cfg.axis_linear_x), rot * axis(cfg.axis_angular_roll)),
            s.e_stop,
        )

    def tick(self, now_s: float) -> TeleopOutput:
        """Periodic check: joystick silence longer than ``joy_timeout_s`` stops the robot."""
        s = self._s
        last = s.last_accept_s
        if s.moving and last is not None and now_s - last > self.config.joy_timeout_s:
            s.timed_out = True
            return TeleopOutput(self._stop(), s.e_stop)
        return TeleopOutput(None, s.e_stop)

    def latch_e_stop(self, reason: str) -> TeleopOutput:
        """Latch the e-stop (idempotent); one zero command if moving."""
        self._latch(reason)
        return TeleopOutput(self._stop(), self._s.e_stop)

    def reset_e_stop(self) -> tuple[bool, str]:
        """Clear a latched e-stop. Returns (success, message).

        Refused while the e-stop button is still held. Motion resumes only after the deadman
        has been released once.
        """
        s = self._s
        if not s.e_stop:
            return True, "e-stop was not latched"
        if s.e_stop_pressed:
            return False, "e-stop button still pressed; release it first"
        s.e_stop, s.e_stop_reason, s.rearm_needed = False, "", True
        return True, "e-stop cleared; release the deadman before driving"

    def _latch(self, reason: str) -> None:
        if not self._s.e_stop:
            self._s.e_stop, self._s.e_stop_reason = True, reason

    def _stop(self) -> BodyCommand | None:
        if not self._s.moving:
            return None
        self._s.moving = False
        return BodyCommand()
