"""Declared, described, range-checked ROS parameters from one table per node.

A node lists its parameters as `crawler_model.params.ParamSpec` rows; :func:`declare` declares
each with a ParameterDescriptor (description with unit, range, read_only) and installs one
set-parameters callback that rejects out-of-range, wrong-type, read-only and choice-violating
values before the node sees them.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable, Container, Iterable, Sequence
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from crawler_model.params import ParamSpec, check_all

__all__ = ["ParamSpec", "check_all", "declare", "parameter_values"]


def _descriptor(spec: ParamSpec):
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


def parameter_values(params: Iterable[Any], names: Container[str]) -> dict[str, Any]:
    """name -> value of the rclpy ``params`` named in ``names``; array parameters (rclpy hands
    them over as ``array.array``) as lists, as the tables speak them."""
    return {
        p.name: list(p.value) if isinstance(p.value, array) else p.value
        for p in params
        if p.name in names
    }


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
        changes = parameter_values(params, table)
        errors = check_all(specs, changes)
        errors += [f"{n}: read-only" for n in changes if table[n].read_only]
        if errors:
            return SetParametersResult(successful=False, reason="; ".join(errors))
        if on_change is not None and changes:
            on_change(changes)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_on_set)
    return values
