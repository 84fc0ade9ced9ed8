"""Checked conversion of message fields: stamps, float arrays and joint-name order (the
helpers of :mod:`crawler_msgs_py.messages`, :mod:`~crawler_msgs_py.ground_truth` and
:mod:`~crawler_msgs_py.diagnostics`). Errors are :class:`MalformedMessageError` with a text that
names the field."""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable, MutableSequence, Sequence
from typing import TypeVar

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from crawler_msgs_py.errors import MalformedMessageError

T = TypeVar("T")


def stamp_to_s(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def s_to_stamp(t_s: float, stamp: Time | None = None) -> Time:
    """Seconds -> builtin_interfaces/Time, written into ``stamp`` if given (in place; returned).
    Raises MalformedMessageError if t < 0 or not finite."""
    if not math.isfinite(t_s) or t_s < 0.0:
        raise MalformedMessageError(f"stamp: expected a finite time >= 0 s, got {t_s!r}")
    sec = int(t_s)
    nanosec = round((t_s - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    if stamp is None:
        return Time(sec=sec, nanosec=nanosec)
    stamp.sec, stamp.nanosec = sec, nanosec
    return stamp


def finite_array(what: str, values: Iterable[float], size: int | None = None) -> np.ndarray:
    """A new float array of ``values``. Raises MalformedMessageError for a length other than
    ``size`` or a non-finite value, TypeError if ``values`` is not iterable."""
    try:
        arr = np.array(values, dtype=float)
    except TypeError:  # an iterator
        arr = np.array(list(values), dtype=float)
    if arr.ndim == 0:
        raise TypeError(f"{what}: expected an iterable of numbers, got {values!r}")
    if size is not None and arr.shape != (size,):
        raise MalformedMessageError(f"{what}: expected {size} values, got {arr.size}")
    # math.isfinite over the floats: a tenth of np.all(np.isfinite(...)) on a dozen values
    if not all(map(math.isfinite, arr.ravel().tolist())):
        bad = [i for i, v in enumerate(arr) if not math.isfinite(v)]
        raise MalformedMessageError(f"{what}: non-finite value(s) at index {bad}")
    return arr


def checked(cls: type[T], **fields: object) -> T:
    """An instance of the frozen dataclass ``cls`` from ``fields`` its ``from_msg`` has already
    checked, without the ``__post_init__`` that would check them a second time."""
    obj = object.__new__(cls)
    for name, value in fields.items():
        object.__setattr__(obj, name, value)
    return obj


def put(seq: MutableSequence[float], values: np.ndarray) -> None:
    """Overwrite a message's float64 sequence (an ``array.array('d')``) with ``values`` in place."""
    seq[:] = array("d", values.tobytes())


def joint_order(msg_names: Sequence[str], expected: tuple[str, ...], what: str) -> list[int] | None:
    """Index into the message's arrays for each expected name (any order, exactly those names);
    None when the message has exactly ``expected`` in that order (nothing to reorder)."""
    names = list(msg_names)
    if tuple(names) == expected:
        return None
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise MalformedMessageError(f"{what}.name: duplicate joint name(s) {dup}")
    unknown = sorted(set(names) - set(expected))
    if unknown:
        raise MalformedMessageError(
            f"{what}.name: unknown joint name(s) {unknown}; valid: {list(expected)}"
        )
    missing = [n for n in expected if n not in names]
    if missing:
        raise MalformedMessageError(f"{what}.name: missing joint(s) {missing}")
    return [names.index(n) for n in expected]


def joint_field(
    msg: JointState, attr: str, order: list[int] | None, n: int, what: str, required: bool
) -> np.ndarray:
    """The ``n`` values of ``msg.<attr>`` in the expected order (see `joint_order`); zeros if the
    field is empty and not ``required``."""
    values = getattr(msg, attr)
    if not len(values) and not required:
        return np.zeros(n)
    if len(values) != len(msg.name):
        raise MalformedMessageError(
            f"{what}.{attr}: expected {len(msg.name)} values (one per name), got {len(values)}"
        )
    return finite_array(f"{what}.{attr}", values if order is None else [values[i] for i in order])
