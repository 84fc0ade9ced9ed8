"""Joystick → body command mapping with deadman, turbo, silence timeout and a latching e-stop.

Pure (no rclpy). :class:`JoyTeleop` takes validated joystick samples and the current time and
returns what to publish. Rules:

* the deadman (``enable_button``) must be held for any motion; turbo
  (``enable_turbo_button``) only changes the scales while the deadman is held;
* releasing the deadman publishes exactly one zero command, then nothing (so another source
  may command the robot);
* joystick silence longer than ``joy_timeout_s`` while moving publishes one zero command;
* samples that are malformed (too few axes/buttons for the configured indices, NaN/inf, an
  axis outside [-1, 1] by more than :data:`AXIS_TOLERANCE`, a button other than 0 or 1),
  repeated or out of order (stamp not newer than the last accepted one) or stale (stamp more
  than ``joy_timeout_s`` away from the clock) are rejected with a reason and never refresh the
  silence timer;
* the e-stop is the bridge's latch (the one authority); teleop follows its state
  (:meth:`JoyTeleop.bridge_state`, from ``e_stop_state``). The e-stop button's press latches it
  at once here (no motion from this sample on) and asks the bridge to latch
  (:attr:`EStopRequest.LATCH`: ``true`` on ``e_stop``); until the bridge reports it latched the
  request stands, whatever older state arrives. A fresh press of the whole reset-button
  combination (not while the e-stop button is held) asks the bridge to clear it
  (:attr:`EStopRequest.RESET`: its ``reset_e_stop`` service); once the bridge has answered
  that reset, teleop withdraws its own request (:attr:`EStopRequest.WITHDRAW`: ``false`` on
  ``e_stop``, which clears nothing; until then a restarted bridge latches again from the
  request). When the bridge reports the e-stop cleared (by anyone's reset) the deadman must be
  released once before motion resumes. Teleop never asks for anything at start: a restarted
  teleop learns a latched e-stop from the bridge.

Index ``-1`` means "unused" for every axis and button except the deadman, which is mandatory.

:data:`TELEOP_SPECS` is the teleop node's parameter table: its defaults (the Xbox layout of
``config/teleop.yaml`` + ``config/teleop_xbox.yaml``) are the only defaults of the mapping, and
:meth:`TeleopConfig.from_params` builds the configuration from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from crawler_model.params import ParamSpec, resolve
from crawler_msgs_py.messages import BodyCommand

UNUSED = -1
_MAX_BUTTON = 63
_MAX_AXIS = 31
#: Joy axes may exceed [-1, 1] by this much (rounding in drivers); used clipped to [-1, 1].
AXIS_TOLERANCE = 1e-3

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
    """One sensor_msgs/Joy: header stamp (s), axes (-1..1) and buttons (1 = pressed, 0 not)."""

    stamp_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]


class EStopRequest(StrEnum):
    """What teleop asks of the bridge's e-stop latch."""

    LATCH = "latch"  # publish true on e_stop
    WITHDRAW = "withdraw"  # publish false on e_stop: teleop's own request is over (clears nothing)
    RESET = "reset"  # call the bridge's reset_e_stop service


@dataclass(frozen=True)
class TeleopOutput:
    """What the node publishes after one step.

    command: a body command to publish now, or None (publish nothing);
    e_stop: the e-stop as teleop sees it (the bridge's latch, or its own request pending);
    rejected: why the input sample was rejected, or None;
    request: what to ask of the bridge's latch now, or None.
    """

    command: BodyCommand | None
    e_stop: bool
    rejected: str | None = None
    request: EStopRequest | None = None


@dataclass
class _State:
    last_stamp_s: float = -math.inf
    last_accept_s: float | None = None
    moving: bool = False
    requested: bool = False  # teleop latched, the bridge has not reported it latched yet
    bridge_latched: bool = False  # the bridge's latch, as last reported
    announced: bool = False  # teleop's request (true) stands on e_stop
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

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): forget the old clock's stamps, so the
        new clock's Joy messages are accepted; the e-stop state stays."""
        self._s.last_stamp_s = -math.inf
        self._s.last_accept_s = None

    # -- inspection -------------------------------------------------------------------------
    @property
    def e_stop(self) -> bool:
        """True while the bridge reports the e-stop latched or teleop's own latch request is
        pending."""
        return self._s.requested or self._s.bridge_latched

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
        return TeleopOutput(self._stop(), self.e_stop)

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
        bad = [i for i, a in enumerate(joy.axes) if abs(a) > 1.0 + AXIS_TOLERANCE]
        if bad:
            return f"joy.axes: value(s) outside [-1, 1] at index {bad}"
        bad = [i for i, b in enumerate(joy.buttons) if b not in (0, 1)]
        if bad:
            return f"joy.buttons: value(s) other than 0 or 1 at index {bad}"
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
            return TeleopOutput(None, self.e_stop, reason)
        s.last_stamp_s = joy.stamp_s
        s.last_accept_s = now_s
        s.timed_out = False

        def pressed(i: int) -> bool:
            return i != UNUSED and joy.buttons[i] == 1

        request = None
        e_stop_pressed = pressed(cfg.e_stop_button)
        combo = cfg.reset_combo
        combo_pressed = bool(combo) and all(pressed(b) for b in combo)
        if e_stop_pressed and not s.e_stop_pressed:
            request = self._latch("e-stop button")
        combo_edge = combo_pressed and not s.combo_pressed
        s.e_stop_pressed, s.combo_pressed = e_stop_pressed, combo_pressed
        if combo_edge and self.e_stop and not e_stop_pressed:
            request = EStopRequest.RESET

        deadman = pressed(cfg.enable_button)
        if s.rearm_needed and not deadman:
            s.rearm_needed = False
        if self.e_stop or s.rearm_needed or not deadman:
            return TeleopOutput(self._stop(), self.e_stop, request=request)
        turbo = pressed(cfg.enable_turbo_button)
        lin = cfg.scale_linear_turbo_x if turbo else cfg.scale_linear_x
        rot = cfg.scale_angular_turbo_roll if turbo else cfg.scale_angular_roll

        def axis(i: int) -> float:
            return 0.0 if i == UNUSED else min(max(float(joy.axes[i]), -1.0), 1.0)

        s.moving = True
        return TeleopOutput(
            BodyCommand(lin * axis(cfg.axis_linear_x), rot * axis(cfg.axis_angular_roll)),
            self.e_stop,
            request=request,
        )

    def tick(self, now_s: float) -> TeleopOutput:
        """Periodic check: joystick silence longer than ``joy_timeout_s`` stops the robot."""
        s = self._s
        last = s.last_accept_s
        if s.moving and last is not None and now_s - last > self.config.joy_timeout_s:
            s.timed_out = True
            return TeleopOutput(self._stop(), self.e_stop)
        return TeleopOutput(None, self.e_stop)

    def bridge_state(self, latched: bool) -> TeleopOutput:
        """The bridge reported its latch (``e_stop_state``). Latched: teleop follows it (its own
        request is answered; one zero command if moving). Cleared: the deadman must be released
        once before motion resumes; a clear reported while teleop's request is pending is older
        than the request and changes nothing."""
        s, was = self._s, self.e_stop
        s.bridge_latched = latched
        if latched:
            s.requested = False
            s.e_stop_reason = s.e_stop_reason or "latched at the bridge"
        self._cleared(was)
        return TeleopOutput(self._stop() if self.e_stop else None, self.e_stop)

    def reset_answered(self, success: bool) -> TeleopOutput:
        """The bridge answered teleop's reset request. On success teleop's own request is over:
        withdrawn (``false`` on ``e_stop``; until then a bridge restarted meanwhile latches
        again from it), and the bridge's state decides from now on."""
        s, was = self._s, self.e_stop
        request = None
        if success:
            s.requested = False
            if s.announced:
                s.announced, request = False, EStopRequest.WITHDRAW
        self._cleared(was)
        return TeleopOutput(None, self.e_stop, request=request)

    def _cleared(self, was: bool) -> None:
        """After a change from latched (``was``) to clear: the deadman must be released once."""
        if was and not self.e_stop:
            self._s.e_stop_reason, self._s.rearm_needed = "", True

    def _latch(self, reason: str) -> EStopRequest:
        s = self._s
        if not self.e_stop:
            s.e_stop_reason = reason
        s.requested = not s.bridge_latched
        s.announced = True
        return EStopRequest.LATCH

    def _stop(self) -> BodyCommand | None:
        if not self._s.moving:
            return None
        self._s.moving = False
        return BodyCommand()
