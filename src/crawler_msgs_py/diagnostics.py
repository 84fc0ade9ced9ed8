"""The contract's ``/diagnostics`` entries: the status levels, one component's health
(:class:`Diagnostic`, to/from diagnostic_msgs/DiagnosticStatus) and the DiagnosticArray that
packs them under a node's namespace.

``Diagnostic.from_msg`` raises :class:`MalformedMessageError` for an unknown level.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from enum import IntEnum

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.fields import s_to_stamp


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Diagnostic:
    """One component's health, e.g. ``omnicrawler/sim_bridge: watchdog``."""

    name: str
    level: Level
    message: str
    values: dict[str, str] = field(default_factory=dict)
    hardware_id: str = ""

    def to_msg(self) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(self.level)]),
            name=self.name,
            message=self.message,
            hardware_id=self.hardware_id,
            values=[KeyValue(key=k, value=str(v)) for k, v in self.values.items()],
        )

    @classmethod
    def from_msg(cls, msg: DiagnosticStatus) -> Diagnostic:
        raw = msg.level[0] if isinstance(msg.level, bytes | bytearray) else int(msg.level)
        try:
            level = Level(raw)
        except ValueError:
            raise MalformedMessageError(
                f"diagnostics.level: {raw} is not one of {[int(v) for v in Level]}"
            ) from None
        return cls(
            msg.name, level, msg.message, {kv.key: kv.value for kv in msg.values}, msg.hardware_id
        )


def namespace_prefix(namespace: str) -> str:
    """What names a diagnostic of a node in ``namespace`` (absolute) begin with on the shared
    ``/diagnostics``: ``""`` at the root, ``"robot1/"`` under ``/robot1``."""
    inner = namespace.strip("/")
    return f"{inner}/" if inner else ""


def diagnostic_array(
    stamp_s: float, entries: Iterable[Diagnostic], namespace: str = "/"
) -> DiagnosticArray:
    """Pack diagnostics for ``/diagnostics``, each name under :func:`namespace_prefix`, so that
    robots in other namespaces sharing the topic stay apart."""
    msg = DiagnosticArray()
    msg.header.stamp = s_to_stamp(stamp_s)
    prefix = namespace_prefix(namespace)
    msg.status = [replace(e, name=prefix + e.name).to_msg() for e in entries]
    return msg
