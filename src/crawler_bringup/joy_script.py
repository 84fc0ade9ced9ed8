"""Joy scripts: a timed joystick session for ``omnicrawler run --joy-script`` (pure, no rclpy).

A script is a YAML (or JSON) file::

    joy_script:
      rate_hz: 50              # Joy messages per second of sim time (a joystick driver's rate)
      steps:                   # each step holds from its t_s until the next step's t_s
        - t_s: 0.0
          buttons: [deadman]   # the buttons held: roles or indices; all others released
        - t_s: 0.5
          buttons: [deadman, turbo]
          axes: {crawl: 1.0}   # axis values in [-1, 1] by role or index; all others 0
        - t_s: 2.5             # everything released
        - t_s: 4.0
          silent: true         # no messages at all (the joystick went quiet)

Roles name the teleop mapping, so a script works with any pad profile: buttons ``deadman``
(``enable_button``), ``turbo`` (``enable_turbo_button``), ``e_stop`` (``e_stop_button``),
``reset`` (every button of ``reset_e_stop_buttons``); axes ``crawl`` (``axis_linear.x``) and
``roll`` (``axis_angular.roll``). Before the first step and after the script's last step the
state of the nearest step holds (the last step holds until the run ends).

:func:`load_joy_script` parses and validates a file; :meth:`JoyScript.bind` resolves the roles
against a :class:`~crawler_control.teleop.TeleopConfig`; :class:`JoyPlayer` says when a message
is due.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from crawler_control.teleop import UNUSED, TeleopConfig

BUTTON_ROLES = ("deadman", "turbo", "e_stop", "reset")
AXIS_ROLES = ("crawl", "roll")
_MAX_INDEX = 63


class JoyScriptError(ValueError):
    """A joy script that cannot be read or used; the message names the file and the field."""


@dataclass(frozen=True)
class JoyStep:
    """From ``t_s`` on: these axes (role or index -> value) and held buttons, or silence."""

    t_s: float
    axes: tuple[tuple[str | int, float], ...] = ()
    buttons: tuple[str | int, ...] = ()
    silent: bool = False


@dataclass(frozen=True)
class BoundStep:
    """A step with indices resolved: full Joy axes and buttons arrays (None = silent)."""

    t_s: float
    axes: tuple[float, ...] | None
    buttons: tuple[int, ...] | None


def _key(value: Any, roles: tuple[str, ...], what: str) -> str | int:
    if isinstance(value, bool):
        raise JoyScriptError(f"{what}: {value!r} is neither a role {list(roles)} nor an index")
    if isinstance(value, int):
        if not 0 <= value <= _MAX_INDEX:
            raise JoyScriptError(f"{what}: index {value} outside 0..{_MAX_INDEX}")
        return value
    if isinstance(value, str) and value in roles:
        return value
    raise JoyScriptError(f"{what}: {value!r} is neither a role {list(roles)} nor an index")


def _step(data: Any, what: str) -> JoyStep:
    if not isinstance(data, Mapping):
        raise JoyScriptError(f"{what}: expected a mapping, got {type(data).__name__}")
    unknown = set(data) - {"t_s", "axes", "buttons", "silent"}
    if unknown:
        raise JoyScriptError(f"{what}: unknown keys {sorted(unknown)}")
    t = data.get("t_s")
    if isinstance(t, bool) or not isinstance(t, int | float) or not (math.isfinite(t) and t >= 0):
        raise JoyScriptError(f"{what}.t_s: expected a time >= 0 s, got {t!r}")
    axes_in = data.get("axes", {}) or {}
    if not isinstance(axes_in, Mapping):
        raise JoyScriptError(f"{what}.axes: expected a mapping of role/index to value")
    axes = []
    for key, value in axes_in.items():
        name = _key(key, AXIS_ROLES, f"{what}.axes")
        if isinstance(value, bool) or not isinstance(value, int | float) or not -1 <= value <= 1:
            raise JoyScriptError(f"{what}.axes.{key}: expected a value in [-1, 1], got {value!r}")
        axes.append((name, float(value)))
    buttons_in = data.get("buttons", []) or []
    if not isinstance(buttons_in, list):
        raise JoyScriptError(f"{what}.buttons: expected a list of held buttons")
    buttons = tuple(_key(b, BUTTON_ROLES, f"{what}.buttons") for b in buttons_in)
    silent = data.get("silent", False)
    if not isinstance(silent, bool):
        raise JoyScriptError(f"{what}.silent: expected true or false")
    if silent and (axes or buttons):
        raise JoyScriptError(f"{what}: a silent step has no axes or buttons")
    return JoyStep(float(t), tuple(axes), buttons, silent)


@dataclass(frozen=True)
class JoyScript:
    """A parsed script: message rate (Hz of sim time) and steps in time order."""

    rate_hz: float
    steps: tuple[JoyStep, ...]
    source: str = "<script>"

    @classmethod
    def from_dict(cls, data: Any, source: str = "<script>") -> JoyScript:
        """Raises JoyScriptError for a missing or bad field (the message names it)."""
        top = data.get("joy_script") if isinstance(data, Mapping) else None
        if not isinstance(top, Mapping):
            raise JoyScriptError(f"{source}: expected a top-level 'joy_script' mapping")
        rate = top.get("rate_hz", 50.0)
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not 1 <= rate <= 1000:
            raise JoyScriptError(f"{source}: joy_script.rate_hz: expected 1..1000 Hz, got {rate!r}")
        raw = top.get("steps")
        if not isinstance(raw, list) or not raw:
            raise JoyScriptError(f"{source}: joy_script.steps: expected a non-empty list")
        steps = tuple(_step(s, f"{source}: joy_script.steps[{i}]") for i, s in enumerate(raw))
        times = [s.t_s for s in steps]
        if times != sorted(times) or len(set(times)) != len(times):
            raise JoyScriptError(f"{source}: joy_script.steps: t_s must increase strictly")
        return cls(float(rate), steps, source)

    def bind(self, config: TeleopConfig) -> tuple[BoundStep, ...]:
        """The steps as Joy arrays for this teleop mapping (arrays long enough for every index
        the mapping or the script uses). Raises JoyScriptError for a role the mapping leaves
        unused (-1)."""
        buttons_of: dict[str, tuple[int, ...]] = {
            "deadman": (config.enable_button,),
            "turbo": (config.enable_turbo_button,),
            "e_stop": (config.e_stop_button,),
            "reset": config.reset_combo,
        }
        axis_of = {"crawl": config.axis_linear_x, "roll": config.axis_angular_roll}

        def buttons(step: JoyStep) -> list[int]:
            out = []
            for b in step.buttons:
                idx = (b,) if isinstance(b, int) else buttons_of[b]
                if not idx or UNUSED in idx:
                    raise JoyScriptError(f"{self.source}: button role {b!r} is unused in this pad")
                out.extend(idx)
            return out

        def axes(step: JoyStep) -> list[tuple[int, float]]:
            out = []
            for a, value in step.axes:
                idx = a if isinstance(a, int) else axis_of[a]
                if idx == UNUSED:
                    raise JoyScriptError(f"{self.source}: axis role {a!r} is unused in this pad")
                out.append((idx, value))
            return out

        resolved = [(s, buttons(s), axes(s)) for s in self.steps]
        n_buttons = max([config.buttons_needed] + [b + 1 for _, bs, _ in resolved for b in bs])
        n_axes = max([config.axes_needed] + [i + 1 for _, _, ax in resolved for i, _ in ax])
        out = []
        for step, held, ax in resolved:
            if step.silent:
                out.append(BoundStep(step.t_s, None, None))
                continue
            axes_arr = [0.0] * n_axes
            for i, v in ax:
                axes_arr[i] = v
            buttons_arr = [0] * n_buttons
            for b in held:
                buttons_arr[b] = 1
            out.append(BoundStep(step.t_s, tuple(axes_arr), tuple(buttons_arr)))
        return tuple(out)


def load_joy_script(path: str | Path) -> JoyScript:
    """Read a joy script (``.yaml``/``.yml``/``.json``). Raises JoyScriptError."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
        data = json.loads(text) if p.suffix == ".json" else yaml.safe_load(text)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise JoyScriptError(f"{p}: cannot read joy script: {exc}") from None
    return JoyScript.from_dict(data, str(p))


class JoyPlayer:
    """Which Joy message is due: one every 1/rate_hz of script time while not silent.

    ``due(t_s)`` is asked with increasing times (s since the script started); it returns the
    (axes, buttons) to publish now, stamped ``t_s``, or None.
    """

    def __init__(self, steps: tuple[BoundStep, ...], rate_hz: float) -> None:
        self.steps, self.period_s = steps, 1.0 / rate_hz
        self._next_s = 0.0
        self._i = 0

    def due(self, t_s: float) -> tuple[tuple[float, ...], tuple[int, ...]] | None:
        if t_s < self._next_s - 1e-9:
            return None
        while self._next_s <= t_s + 1e-9:  # one message, however many periods were missed
            self._next_s += self.period_s
        while self._i + 1 < len(self.steps) and self.steps[self._i + 1].t_s <= t_s + 1e-9:
            self._i += 1
        step = self.steps[self._i]
        if step.axes is None or step.buttons is None:
            return None
        return step.axes, step.buttons
