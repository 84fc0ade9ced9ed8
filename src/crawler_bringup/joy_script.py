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
``reset`` (every button of ``reset_e_stop_buttons``), ``branch`` (``branch_release_button``),
``snap`` (``roll_snap_button``); axes ``crawl`` (``axis_linear.x``) and
``roll`` (``axis_angular.roll``). Before the first step and after the script's last step the
state of the nearest step holds (the last step holds until the run ends).

:class:`JoyScriptFile` is the typed model of the format; :func:`load_joy_script` parses and
validates a file; :meth:`JoyScript.bind` resolves the roles against a
:class:`~crawler_control.teleop_config.TeleopConfig`; :class:`JoyPlayer` says when a message is
due.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import AfterValidator, Field, PlainValidator, model_validator

from crawler_control.teleop_config import UNUSED, TeleopConfig
from crawler_model.config import read_yaml
from crawler_model.schemas import Finite, Flag, Section, parse

BUTTON_ROLES = ("deadman", "turbo", "e_stop", "reset", "branch", "snap")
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


def _key(roles: tuple[str, ...]) -> PlainValidator:
    """A role name of ``roles`` or an index 0.._MAX_INDEX."""

    def check(value: Any) -> str | int:
        if isinstance(value, int) and not isinstance(value, bool):
            if not 0 <= value <= _MAX_INDEX:
                raise ValueError(f"index {value} outside 0..{_MAX_INDEX}")
            return value
        if isinstance(value, str) and value in roles:
            return value
        raise ValueError(f"{value!r} is neither a role {list(roles)} nor an index")

    return PlainValidator(check)


def _axis_value(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not -1 <= value <= 1:
        raise ValueError(f"expected a value in [-1, 1], got {value!r}")
    return float(value)


def _time(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < math.inf:
        raise ValueError(f"expected a time >= 0 s, got {value!r}")
    return float(value)


class StepSpec(Section):
    """``joy_script.steps[i]``: from ``t_s`` (s) on, these axes and held buttons, or silence."""

    t_s: Annotated[float, PlainValidator(_time)]
    axes: dict[
        Annotated[str | int, _key(AXIS_ROLES)], Annotated[float, PlainValidator(_axis_value)]
    ] = Field(default_factory=dict)
    buttons: tuple[Annotated[str | int, _key(BUTTON_ROLES)], ...] = ()
    silent: Flag = False

    @model_validator(mode="after")
    def _silence_is_empty(self) -> StepSpec:
        if self.silent and (self.axes or self.buttons):
            raise ValueError("a silent step has no axes or buttons")
        return self


def _steps(steps: tuple[StepSpec, ...]) -> tuple[StepSpec, ...]:
    if not steps:
        raise ValueError("expected a non-empty list of steps")
    times = [s.t_s for s in steps]
    if any(b <= a for a, b in itertools.pairwise(times)):
        raise ValueError("t_s must increase strictly")
    return steps


class ScriptSpec(Section):
    """``joy_script``: the message rate (Hz of sim time) and the steps in time order."""

    rate_hz: Annotated[Finite, Field(ge=1.0, le=1000.0)] = 50.0
    steps: Annotated[tuple[StepSpec, ...], AfterValidator(_steps)]


class JoyScriptFile(Section):
    """The typed model of a joy script file."""

    joy_script: ScriptSpec


@dataclass(frozen=True)
class JoyScript:
    """A parsed script: message rate (Hz of sim time) and steps in time order."""

    rate_hz: float
    steps: tuple[JoyStep, ...]
    source: str = "<script>"

    @classmethod
    def from_dict(cls, data: Any, source: str = "<script>") -> JoyScript:
        """From the parsed file (validated as :class:`JoyScriptFile`). Raises JoyScriptError
        for a missing, unknown or bad field (the message names ``source`` and the field)."""
        spec = parse(JoyScriptFile, data, source, JoyScriptError).joy_script
        steps = tuple(
            JoyStep(s.t_s, tuple(s.axes.items()), s.buttons, s.silent) for s in spec.steps
        )
        return cls(spec.rate_hz, steps, source)

    def bind(self, config: TeleopConfig) -> tuple[BoundStep, ...]:
        """The steps as Joy arrays for this teleop mapping (arrays long enough for every index
        the mapping or the script uses). Raises JoyScriptError for a role the mapping leaves
        unused (-1)."""
        buttons_of: dict[str, tuple[int, ...]] = {
            "deadman": (config.enable_button,),
            "turbo": (config.enable_turbo_button,),
            "e_stop": (config.e_stop_button,),
            "reset": config.reset_combo,
            "branch": (config.branch_release_button,),
            "snap": (config.roll_snap_button,),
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
        data = read_yaml(p)  # JSON is YAML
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
