"""The building blocks of the typed configuration files (pydantic v2, pure).

Each YAML file of ``config/`` has one model next to its loader: ``robot.yaml`` in
`crawler_model.config`, ``scenarios/*.yaml`` in `crawler_model.scenario`, ``run.yaml`` in
`crawler_model.design`, joy scripts in `crawler_bringup.joy_script`. They derive from
:class:`Section` (unknown keys are errors, values are frozen) and use the number types below,
which take numbers and numeric strings (PyYAML reads ``2.0e4`` as a string: YAML 1.1 wants
``2.0e+4``) but no booleans. :func:`parse` validates data against a
model and turns a pydantic error into one ValueError that names the file and every bad field,
e.g. ``scenarios/x.yaml: scenario.robot.axial_position_m: Input should be a valid number (got
'far')``.
"""

from __future__ import annotations

from typing import Annotated, Any, TypeVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    return value


_Number = BeforeValidator(_not_bool)
Finite = Annotated[float, _Number, Field(allow_inf_nan=False)]
Positive = Annotated[float, _Number, Field(allow_inf_nan=False, gt=0.0)]
NonNegative = Annotated[float, _Number, Field(allow_inf_nan=False, ge=0.0)]
Count = Annotated[int, _Number, Field(gt=0)]
Flag = Annotated[bool, Field(strict=True)]
Text = Annotated[str, Field(strict=True)]
Vector3 = tuple[Finite, Finite, Finite]


class Section(BaseModel):
    """A mapping of a configuration file: every key declared, no others, immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


M = TypeVar("M", bound=BaseModel)


def _dotted(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if part != "[key]":  # pydantic's marker of a bad mapping key (the key is named before)
            out += f"[{part}]" if isinstance(part, int) else f".{part}" if out else str(part)
    return out


def _reasons(exc: ValidationError) -> list[str]:
    reasons: list[str] = []
    unknown: dict[tuple[int | str, ...], list[str]] = {}  # parent -> its unknown keys
    for error in exc.errors(include_url=False):
        loc = tuple(error["loc"])
        if error["type"] == "extra_forbidden":
            unknown.setdefault(loc[:-1], []).append(str(loc[-1]))
            continue
        where = _dotted(loc)
        if error["type"] == "missing":
            too_few = bool(loc) and isinstance(loc[-1], int)  # a short list
            reasons.append(
                f"{where}: missing (too few values)" if too_few else f"missing key {where}"
            )
            continue
        message = error["msg"].removeprefix("Value error, ")
        value = error.get("input")
        if error["type"] != "value_error" and not isinstance(value, dict | list | tuple):
            message += f" (got {value!r})"
        reasons.append(f"{where}: {message}" if where else message)
    for loc, keys in unknown.items():
        reasons.append(f"{_dotted(loc) or 'top level'}: unknown keys {sorted(keys)}")
    return reasons


def parse(model: type[M], data: Any, source: str, error: type[ValueError] = ValueError) -> M:
    """``data`` (parsed YAML, or already a ``model``) validated as ``model``.

    Raises:
        error: one message with a ``<source>: <field>: <reason>`` part per bad field, joined
            by "; " (``<source>: missing key <field>`` for an absent one).
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error("; ".join(f"{source}: {r}" for r in _reasons(exc))) from None
