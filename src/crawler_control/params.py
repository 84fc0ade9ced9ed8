"""Declared, described, range-checked ROS parameters from one table per node.

A node lists its parameters as :class:`ParamSpec` rows; :func:`declare` declares each with a
ParameterDescriptor (description with unit, range, read_only) and installs one set-parameters
callback that rejects out-of-range, wrong-type, read-only and choice-violating values before
the node sees them. :func:`check` is pure and unit-tested without rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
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


def _descriptor(spec: ParamSpec):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = f"one of {list(spec.choices)}"
    scalar = (
        spec.default[0] if isinstance(spec.default, list | tuple) and spec.default else spec.default
    )
    if spec.lo is not None and spec.hi is not None and not isinstance(scalar, bool):
        if isinstance(scalar, int):
            desc.integer_range = [
                IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=0)
            ]
        elif isinstance(scalar, float):
            desc.floating_point_range = [
                FloatingPointRange(from_value=spec.lo, to_value=spec.hi, step=0.0)
            ]
    return desc


def declare(
    node: Any,
    specs: Sequence[ParamSpec],
    on_change: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on an rclpy node and return their start-up values.

    Start-up values that fail :meth:`ParamSpec.check` raise ValueError (the node must not start
    with a bad configuration). Runtime changes are validated as a batch; ``on_change`` receives
    the accepted name -> value dict after validation.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, _descriptor(spec)).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ValueError(f"invalid parameters: {spec.name}: {exc}") from None
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        values[spec.name] = value
    errors = check_all(specs, values)
    if errors:
        raise ValueError("invalid parameters: " + "; ".join(errors))
    table = {s.name: s for s in specs}

    def _on_set(params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in table}
        errors = check_all(specs, changes)
        errors += [f"{n}: read-only" for n in changes if table[n].read_only]
        if errors:
            return SetParametersResult(successful=False, reason="; ".join(errors))
        if on_change is not None and changes:
            on_change(changes)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_on_set)
    return values
