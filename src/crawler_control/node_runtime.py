"""Run an rclpy node as an executable: clean start, clean SIGINT exit, no traceback."""

from __future__ import annotations

import gc
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException

#: How long a RuntimeError out of spin waits for a Ctrl-C shutdown to show, s.
_SHUTDOWN_RACE_S = 0.5


def _shut_down_within(timeout_s: float) -> bool:
    """True once rclpy's default context is shut down, waiting at most ``timeout_s`` s."""
    deadline = time.monotonic() + timeout_s
    while rclpy.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def spin_node(make_node: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """rclpy.init, build the node, spin until SIGINT/shutdown, then tear down. Returns 0.

    A node may define ``shutdown()`` to put its actuators in the safe state; it runs before the
    node is destroyed, also on Ctrl-C. A ValueError while building the node (bad parameters) is
    printed as one line and gives exit code 2; any other error while building it (a backend
    that cannot start) one line and exit code 1; Ctrl-C while building it exits quietly with 0.
    """
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    try:
        node = make_node()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C while starting up
        rclpy.try_shutdown()
        return 0
    except Exception as exc:
        if not rclpy.ok():  # Ctrl-C shut the context down under the constructor
            return 0
        print(f"error: {exc or type(exc).__name__}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    # What exists now (numpy, scipy, the node) lives as long as the process: out of the
    # collector's sight, so that the collections at exit do not walk it (~0.4 s less per exit).
    gc.freeze()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # Ctrl-C can shut the context down while the executor is taking a message; rclpy then
        # raises a RuntimeError from the take instead of ExternalShutdownException — sometimes
        # before its signal thread has marked the context shut down.
        if not _shut_down_within(_SHUTDOWN_RACE_S):
            raise
    finally:
        # Ctrl-C in a terminal reaches a launched node twice (the terminal's process group and
        # launch forwarding it); the second must not cut the safe state and teardown short.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        getattr(node, "shutdown", lambda: None)()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
