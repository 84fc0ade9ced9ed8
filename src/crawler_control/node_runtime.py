"""Run an rclpy node as an executable: clean start, clean SIGINT exit, no traceback."""

from __future__ import annotations

import gc
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

#: How long a RuntimeError out of spin waits for a Ctrl-C shutdown to show, s.
_SHUTDOWN_RACE_S = 0.5
#: Longest single wait of the spin loop, s (how late a shutdown it missed is noticed at worst).
_SPIN_WAIT_S = 0.5


def make_executor(context: Any = None) -> tuple[Any, str]:
    """The executor that measures best (bench/loop_latency.py) and its name: the EventsExecutor
    where this rclpy has it, else the SingleThreadedExecutor. ``context`` None: the default."""
    try:
        from rclpy.experimental import EventsExecutor  # experimental: absent in some builds

        return EventsExecutor(context=context), "EventsExecutor"
    except (ImportError, AttributeError, RuntimeError, TypeError):
        return SingleThreadedExecutor(context=context), "SingleThreadedExecutor"


def _try_shutdown() -> None:
    """rclpy.try_shutdown, which races rclpy's SIGINT thread: that thread may shut the context
    down between try_shutdown's check and its own shutdown (an RCLError, a RuntimeError)."""
    try:
        rclpy.try_shutdown()
    except RuntimeError:
        if rclpy.ok():
            raise


def _shut_down_within(timeout_s: float) -> bool:
    """True once rclpy's default context is shut down, waiting at most ``timeout_s`` s."""
    deadline = time.monotonic() + timeout_s
    while rclpy.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def spin_node(make_node: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """rclpy.init, build the node, spin it on `make_executor`'s executor until SIGINT/SIGTERM or
    shutdown, then tear down. Returns 0.

    A node may define ``shutdown()`` to put its actuators in the safe state; it runs before the
    node is destroyed, also on Ctrl-C. A ValueError while building the node (bad parameters) is
    printed as one line and gives exit code 2; any other error while building it (a backend
    that cannot start) one line and exit code 1; Ctrl-C while building it exits quietly with 0.
    """
    building = [True]

    def on_sigint(_signum: int, _frame: Any) -> None:
        # rclpy's own SIGINT handler, chained in front of this one, shuts the context down (its
        # signal thread), which ends the spin. A KeyboardInterrupt in the spin would land in
        # whichever callback runs next (the EventsExecutor logs it as that callback's error),
        # or cut the safe state short on the second SIGINT of a terminal Ctrl-C.
        if building:  # a slow start: stop it, once
            building.clear()
            raise KeyboardInterrupt

    # Before rclpy.init, which chains its handler in front of this one (a later signal.signal
    # would take rclpy's out of the process).
    signal.signal(signal.SIGINT, on_sigint)
    try:
        return _build_and_spin(make_node, argv, building)
    except KeyboardInterrupt:  # Ctrl-C while starting up
        _try_shutdown()
        return 0
    finally:
        # At exit Python puts the default SIGINT handler back: a second Ctrl-C then (a terminal
        # sends one, launch forwards another) would kill the process.
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _build_and_spin(
    make_node: Callable[[], Any], argv: Sequence[str] | None, building: list
) -> int:
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    try:
        node = make_node()
        building.clear()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        _try_shutdown()
        return 2
    except ExternalShutdownException:  # Ctrl-C while starting up
        _try_shutdown()
        return 0
    except Exception as exc:
        if not rclpy.ok():  # Ctrl-C shut the context down under the constructor
            return 0
        print(f"error: {exc or type(exc).__name__}", file=sys.stderr)
        _try_shutdown()
        return 1
    executor, _name = make_executor()
    # What exists now (numpy, scipy, the node) lives as long as the process: out of the
    # collector's sight, so that the collections at exit do not walk it (~0.4 s less per exit).
    gc.freeze()
    try:
        executor.add_node(node)
        # Bounded waits: the EventsExecutor's spin() never returns once the context is shut
        # down (rclpy 7.1.6, Jazzy); spin_once raises ExternalShutdownException then.
        while rclpy.ok():
            executor.spin_once(timeout_sec=_SPIN_WAIT_S)
    except ExternalShutdownException:
        pass
    except RuntimeError:
        # Ctrl-C can shut the context down while the executor is taking a message; rclpy then
        # raises a RuntimeError from the take instead of ExternalShutdownException — sometimes
        # before its signal thread has marked the context shut down.
        if not _shut_down_within(_SHUTDOWN_RACE_S):
            raise
    finally:
        getattr(node, "shutdown", lambda: None)()
        executor.shutdown()
        node.destroy_node()
        _try_shutdown()
    return 0
