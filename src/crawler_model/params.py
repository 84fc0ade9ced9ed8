"""Parameter schemas (pure): one table of :class:`ParamSpec` rows per node is the single source
of its parameters' defaults, descriptions, ranges and flags. :func:`check_all` validates values
against a table; `crawler_control.params.declare` puts a table on an rclpy node.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any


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
