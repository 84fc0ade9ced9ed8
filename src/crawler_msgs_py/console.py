"""Console-script entry points that are quiet on Ctrl-C from their first line.

Importing a node or the CLI (rclpy, numpy, scipy, pybullet) takes 0.6–1 s; a SIGINT in that
window raised KeyboardInterrupt inside some import and printed a traceback (numpy's even turns
it into an ImportError). Each package's ``console`` module names its own entry points and starts
them through :func:`run_main`.
"""

from __future__ import annotations

import gc
import importlib
import signal
from typing import Any


def run_main(module: str, interrupted_code: int) -> int:
    """Import ``module`` and return its ``main()``. A SIGINT while it imports is only noted (the
    import is never cut in half) and then ends the command with ``interrupted_code``, before it
    has started anything."""
    interrupted = []

    def note(_signum: int, _frame: Any) -> None:
        interrupted.append(True)

    previous = signal.signal(signal.SIGINT, note)
    try:
        main = importlib.import_module(module).main
    finally:
        signal.signal(signal.SIGINT, previous)
    if interrupted:
        return interrupted_code
    # What the import made (numpy, scipy, rclpy, the command's modules) lives as long as the
    # process: out of the collector's sight, so that its full collections, and the last one at
    # exit, do not walk it (0.15–0.3 s less per `omnicrawler run`).
    gc.freeze()
    return main()
