"""Parameter schemas (pure): one table of :class:`ParamSpec` rows per node is the single source
of its parameters' defaults, descriptions, ranges and flags (the node's YAML holds the same
defaults). :func:`check_all` validates values against a table, :func:`resolve` fills in the
defaults (a core's ``Config.from_params`` builds on it); `crawler_control.params.declare` puts
a table on an rclpy node.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, description (say the unit), bounds and flags.

    ``lo``/``hi`` bound numbers (inclusive); ``choices`` restricts strings; ``read_only`` refuses
    runtime changes (the value can still be given at start-up).
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None

    def check(self, value: Any) -> str | None:
        """None if ``value`` is acceptable, else the reason (one line)."""
        kind = type(self.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if kind is list or kind is tuple:
            if not isinstance(value, list | tuple):
                return f"{self.name}: expected a list, got {type(value).__name__}"
            items = value
        elif not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            return f"{self.name}: expected {kind.__name__}, got {type(value).__name__}"
        else:
            items = [value]
        for item in items:
            if isinstance(item, float) and not math.isfinite(item):
                return f"{self.name}: {item} is not finite"
            if isinstance(item, int | float) and not isinstance(item, bool):
                if self.lo is not None and item < self.lo:
                    return f"{self.name}: {item} is below the minimum {self.lo}"
                if self.hi is not None and item > self.hi:
                    return f"{self.name}: {item} is above the maximum {self.hi}"
            if self.choices is not None and item not in self.choices:
                return f"{self.name}: {item!r} is not one of {list(self.choices)}"
        return None


def check_all(specs: Iterable[ParamSpec], values: dict[str, Any]) -> list[str]:
    """Reasons why ``values`` (name -> value) are not acceptable; unknown names are reasons too."""
    table = {s.name: s for s in specs}
    errors = []
    for name, value in values.items():
        spec = table.get(name)
        if spec is None:
            errors.append(f"{name}: not a parameter of this node")
        elif (reason := spec.check(value)) is not None:
            errors.append(reason)
    return errors


def defaults(specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """name -> default of every row of ``specs``."""
    return {s.name: s.default for s in specs}


def resolve(specs: Iterable[ParamSpec], values: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The defaults of ``specs`` with ``values`` (name -> value) on top, all checked.

    Raises:
        ValueError: "invalid parameters: ..." naming each bad or unknown parameter.
    """
    specs = tuple(specs)
    out = {**defaults(specs), **(values or {})}
    errors = check_all(specs, out)
    if errors:
        raise ValueError("invalid parameters: " + "; ".join(errors))
    return out


def resolve_own(specs: Iterable[ParamSpec], values: Mapping[str, Any]) -> dict[str, Any]:
    """`resolve` of the ``values`` named in ``specs`` only (a part's parameters taken out of a
    node's whole set; the others are ignored). Raises ValueError as `resolve`."""
    specs = tuple(specs)
    names = {spec.name for spec in specs}
    return resolve(specs, {k: v for k, v in values.items() if k in names})


def from_fields(cls: type[T], values: Mapping[str, Any], prefix: str = "") -> T:
    """The dataclass ``cls`` with each field ``f`` set to ``values[prefix + f]`` (a config whose
    fields are named like its parameters)."""
    return cls(**{f.name: values[prefix + f.name] for f in fields(cls)})  # type: ignore[arg-type]
