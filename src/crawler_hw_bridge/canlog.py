"""Bus logs in python-can's own formats, and their offline decoding.

A run logs every frame (sent and received) with ``log_file: run.asc`` or ``run.blf``
(``can.Logger`` picks the writer by suffix), so ``python -m can.player``, ``can.logconvert`` and
other tools read it. :func:`replay` feeds a log back through the codec.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from crawler_hw_bridge.codec import Codec, Decoded

LOG_SUFFIXES = (".asc", ".blf")


@dataclass(frozen=True)
class LoggedFrame:
    """One frame of a log: the raw message and its decoding (None if the codec rejected it)."""

    message: can.Message
    decoded: Decoded | None


def replay(path: str | Path, codec: Codec | None = None) -> Iterator[LoggedFrame]:
    """Every frame of an .asc/.blf log, decoded with ``codec`` (default: the installed DBC);
    rejected frames are counted in ``codec.stats``.

    Raises:
        ValueError: the suffix is not .asc or .blf. OSError: the file cannot be read.
    """
    path = Path(path)
    if path.suffix.lower() not in LOG_SUFFIXES:
        raise ValueError(f"{path}: expected one of {LOG_SUFFIXES}")
    codec = codec if codec is not None else Codec.from_file()
    for msg in can.LogReader(str(path)):
        decoded = codec.decode(
            msg.arbitration_id,
            msg.data,
            is_extended_id=msg.is_extended_id,
            is_remote_frame=msg.is_remote_frame,
            is_error_frame=msg.is_error_frame,
        )
        yield LoggedFrame(msg, decoded)
