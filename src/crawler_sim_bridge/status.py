"""The simulation's own statuses on /diagnostics (the actuators' are `actuation`'s): physics
(clock, steps, scenario) and pipe (whether the robot is still inside)."""

from __future__ import annotations

from collections.abc import Sequence

from crawler_msgs_py.diagnostics import Diagnostic, Level

DIAG_PREFIX = "omnicrawler/sim_backend"


def physics_status(
    scenario: str, now_s: float, steps: int, physics_hz: float, mu: float
) -> Diagnostic:
    """``physics``: running ``scenario`` at sim time ``now_s`` (s) after ``steps`` steps of
    ``physics_hz`` (Hz), friction coefficient ``mu``."""
    values = {
        "scenario": scenario,
        "sim_time_s": f"{now_s:.3f}",
        "steps": str(steps),
        "physics_hz": f"{physics_hz:g}",
        "mu": f"{mu:g}",
    }
    return Diagnostic(f"{DIAG_PREFIX}: physics", Level.OK, "running", values)


def pipe_status(left_pipe_s: float | None, inside: Sequence[bool] | None) -> Diagnostic:
    """``pipe``: an error once the whole robot left the pipe at sim time ``left_pipe_s`` (s) or
    while a module is outside; ``inside``: per module, its centre lies inside a pipe (read only
    when ``left_pipe_s`` is None)."""
    if left_pipe_s is not None:
        message = f"robot left the pipe (all out at {left_pipe_s:.2f} s: physics stopped, frozen)"
    else:
        assert inside is not None
        message = "inside the pipe" if all(inside) else "robot left the pipe"
    values = {} if left_pipe_s is None else {"left_at_s": f"{left_pipe_s:.3f}"}
    level = Level.OK if message == "inside the pipe" else Level.ERROR
    return Diagnostic(f"{DIAG_PREFIX}: pipe", level, message, values)
