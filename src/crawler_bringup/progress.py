"""A one-line progress bar for long runs on a terminal."""

from __future__ import annotations

import sys
from typing import TextIO


class ProgressBar:
    """A one-line progress bar on a terminal (nothing when ``stream`` is not a TTY)."""

    def __init__(self, total: float, stream: TextIO = sys.stderr, width: int = 30) -> None:
        self.total, self.stream, self.width = total, stream, width
        self.enabled = stream.isatty()
        self._shown = -1

    def update(self, done: float, note: str = "") -> None:
        if not self.enabled:
            return
        frac = 1.0 if self.total <= 0 else min(max(done / self.total, 0.0), 1.0)
        cells = round(frac * self.width)
        if cells == self._shown and not note:
            return
        self._shown = cells
        bar = "#" * cells + "." * (self.width - cells)
        self.stream.write(f"\r[{bar}] {frac * 100:5.1f}%  {note}")
        self.stream.flush()

    def finish(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
