"""How tests start the package's console scripts (wherever the package is installed) and stop
the processes they spawned."""

import os
import signal
import subprocess
import sys
from pathlib import Path


def executable(name: str, module: str) -> list[str]:
    """The command line of console script ``name``: beside this interpreter (a pip or venv
    install), in ``lib/omnicrawler`` of an ament prefix (a colcon install, as ``ros2 run`` finds
    it), else ``python -m module``."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates = [Path(sys.executable).with_name(name)]
    candidates += [Path(p) / "lib" / "omnicrawler" / name for p in prefixes]
    for candidate in candidates:
        if candidate.is_file():
            return [str(candidate)]
    return [sys.executable, "-m", module]


def interrupt(child, timeout_s: float = 15.0) -> tuple[bytes, bytes]:
    """Ctrl-C a spawned ROS process and reap it (killed if it ignores SIGINT); (stdout, stderr)."""
    child.send_signal(signal.SIGINT)
    try:
        out, err = child.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        child.kill()
        out, err = child.communicate()
    return out or b"", err or b""
