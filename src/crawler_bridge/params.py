"""The bridge node's parameters: the loop's (:data:`BRIDGE_SPECS`) and which backend drives
the robot (:data:`BACKEND_SPEC`); docs/interfaces.md, "Node: bridge"."""

from __future__ import annotations

from crawler_bridge.logic import STREAMS
from crawler_model.config import RobotSpec
from crawler_model.params import ParamSpec
from crawler_msgs_py.backend import BACKENDS
from crawler_msgs_py.names import Topics

MODES = ("free_run", "lockstep")

#: Parameters of every bridge but ``publish_rate_hz`` (see `bridge_specs`).
BRIDGE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "mode",
        "free_run",
        "free_run: step at real_time_factor; lockstep: step when the controllers have answered "
        "the last state (lockstep_topics), or after lockstep_timeout_s",
        choices=MODES,
    ),
    ParamSpec(
        "real_time_factor",
        1.0,
        "backend time per wall time when free-running (0 = as fast as possible)",
        lo=0.0,
        hi=1000.0,
    ),
    ParamSpec(
        "command_timeout_s",
        0.2,
        "watchdog: a command stream silent this long (backend time, s) holds its last command",
        lo=0.001,
        hi=60.0,
    ),
    ParamSpec(
        "lockstep_topics",
        [Topics.MODULE_COMMANDS],
        "command topics that must answer each state in lockstep mode",
        choices=STREAMS,
    ),
    ParamSpec(
        "lockstep_timeout_s",
        0.5,
        "lockstep fallback: step anyway after this much wall time without answers, s",
        lo=0.001,
        hi=60.0,
    ),
    ParamSpec(
        "arm_streams",
        list(STREAMS),
        "command topics that must each have sent a valid command before the bridge arms (until "
        "then, and again after an enable, the robot holds)",
        choices=STREAMS,
        read_only=True,
    ),
    ParamSpec(
        "wait_for_controllers",
        True,
        "simulated backends: backend time stands still until the bridge has armed for the first "
        "time (the state is published again every 0.1 s wall for the controllers to answer); "
        "false: time runs and the robot holds on the backend's idle command",
        read_only=True,
    ),
    ParamSpec(
        "diagnostics_rate_hz",
        1.0,
        "/diagnostics publish rate (plus on every level change), Hz (wall time)",
        lo=0.1,
        hi=10.0,
    ),
)

#: The bridge's ``backend`` parameter: which registered backend drives the robot.
BACKEND_SPEC = ParamSpec(
    "backend",
    "sim",
    "which backend drives the robot: " + ", ".join(BACKENDS),
    read_only=True,
    choices=BACKENDS,
)


def bridge_specs(robot: RobotSpec) -> tuple[ParamSpec, ...]:
    """Every bridge's parameters for ``robot``: `BRIDGE_SPECS` and ``publish_rate_hz``, whose
    default is the robot's SEA loop rate (``robot.yaml`` ``control_rates.sea_hz``), so that the
    controllers run at the boards' rate on every backend."""
    rate = ParamSpec(
        "publish_rate_hz",
        robot.control_rates.sea_hz,
        "state publish rate, Hz (default: robot.yaml control_rates.sea_hz, the boards' SEA "
        "loop); each cycle advances the backend by 1/publish_rate_hz s",
        lo=1.0,
        hi=5000.0,
        read_only=True,
    )
    return (rate, *BRIDGE_SPECS)
