"""The arguments of ``launch/crawler.launch.py`` and what they resolve to (pure: no launch, no
rclpy, so the checks are tested on a pip-only install).

:func:`launch_arguments` is the table the launch file declares (``--show-args``);
:func:`resolve_launch` checks the values given and turns them into :class:`LaunchSettings`;
:func:`optional_tools` decides which of the joystick driver, robot_state_publisher and RViz
start, given which ROS packages are installed.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crawler_hw_bridge.config import CAN_SPECS
from crawler_model.params import ParamSpec
from crawler_msgs_py.backend import BACKENDS
from crawler_msgs_py.names import Topics

#: The bridge's CAN parameters that the launch file passes on (``backend:=can``).
CAN_ARGUMENTS: tuple[str, ...] = ("interface", "channel", "bitrate")
#: launch argument -> (ROS package, executable) of the optional tools.
TOOLS: dict[str, tuple[str, str]] = {
    "joy": ("joy", "joy_node"),
    "robot_state_publisher": ("robot_state_publisher", "robot_state_publisher"),
    "rviz": ("rviz2", "rviz2"),
}
#: The topics config/omnicrawler.rviz shows (absolute there: see `rviz_remappings`).
RVIZ_TOPICS: tuple[str, ...] = (Topics.ROBOT_DESCRIPTION, Topics.ODOM, Topics.PIPE_MARKERS)
_BOOL = ("true", "false")
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_NAMESPACE = re.compile(rf"^/?({_NAME}(/{_NAME})*)?/?$")
_SIMULATED = ("sim", "can-emulated")
#: Linux's highest SCHED_FIFO priority.
REALTIME_PRIORITY_MAX = 99


@dataclass(frozen=True)
class LaunchArgument:
    """One ``name:=value`` of the launch file: default, description, allowed values."""

    name: str
    default: str
    description: str
    choices: tuple[str, ...] | None = None


def pad_profiles(config: Path) -> tuple[str, ...]:
    """The pad profiles shipped in ``config``: the ``teleop_<pad>.yaml`` files, by name."""
    return tuple(sorted(p.stem for p in config.glob("teleop_*.yaml")))


def _can_spec(name: str) -> ParamSpec:
    return next(s for s in CAN_SPECS if s.name == name)


def launch_arguments(pads: Sequence[str]) -> tuple[LaunchArgument, ...]:
    """The launch file's arguments; ``pads`` are the shipped pad profiles (`pad_profiles`)."""
    can = {name: _can_spec(name) for name in CAN_ARGUMENTS}
    return (
        LaunchArgument(
            "backend",
            "sim",
            "sim (pybullet), can (the robot's CAN bus) or can-emulated (the CAN driver against "
            "emulated boards driving the pybullet robot)",
            BACKENDS,
        ),
        LaunchArgument(
            "scenario",
            "vertical_acrylic",
            "pipe: a name from config/scenarios/ or a scenario YAML (sim: the world; on the "
            "robot: the pipe being climbed, for the derived SEA/load parameters)",
        ),
        LaunchArgument(
            "namespace",
            "",
            "ROS namespace of every node and topic (e.g. robot1; '' = none); /clock, "
            "/diagnostics and /tf stay global",
        ),
        LaunchArgument(
            "use_sim_time",
            "auto",
            "controllers on the bridge's /clock: auto = true for sim and can-emulated, false "
            "for can",
            ("auto", *_BOOL),
        ),
        LaunchArgument(
            "gui", "false", "open the pybullet GUI (sim backends; needs DISPLAY)", _BOOL
        ),
        LaunchArgument(
            "sea",
            "on",
            "on: J2/J3 SEAs under sea_torque_controller; off: the spring-only robot (sim)",
            ("on", "off"),
        ),
        LaunchArgument(
            "pad", "teleop_xbox", "joystick profile: config/<pad>.yaml for teleop", tuple(pads)
        ),
        *(
            LaunchArgument(
                name, str(spec.default), f"can: bridge parameter {name}: {spec.description}"
            )
            for name, spec in can.items()
        ),
        LaunchArgument(
            "joy",
            "false",
            "start joy_node (package joy) in the namespace, publishing the joy topic teleop "
            "reads; skipped with one line if joy is not installed",
            _BOOL,
        ),
        LaunchArgument(
            "rviz",
            "false",
            "start rviz2 with config/omnicrawler.rviz; skipped with one line if rviz2 is not "
            "installed",
            _BOOL,
        ),
        LaunchArgument(
            "realtime_priority",
            "0",
            "0 = the normal scheduler; 1..99: the bridge and the controllers under SCHED_FIFO "
            "at this priority (chrt -f; needs CAP_SYS_NICE or an rtprio limit)",
        ),
    )


@dataclass(frozen=True)
class LaunchSettings:
    """The checked arguments. ``bridge_can`` holds the CAN parameters for the bridge (empty
    unless ``backend`` is can); ``notes`` are lines to log (arguments that do not apply)."""

    backend: str
    scenario: str
    namespace: str
    use_sim_time: bool
    gui: bool
    sea: str
    pad: str
    joy: bool
    rviz: bool
    bridge_can: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    realtime_priority: int = 0

    @property
    def prefix(self) -> str | None:
        """The command prefix of the bridge and the controllers (None: none)."""
        return f"chrt -f {self.realtime_priority}" if self.realtime_priority else None


def resolve_launch(values: Mapping[str, str], pads: Sequence[str]) -> LaunchSettings:
    """Check the argument ``values`` (name -> text, every argument of `launch_arguments`).

    Raises:
        ValueError: a value is not allowed (one line naming the argument and what is allowed).
    """
    table = {a.name: a for a in launch_arguments(pads)}
    for name, arg in table.items():
        if arg.choices is not None and values[name] not in arg.choices:
            raise ValueError(f"{name}:={values[name]!r}: expected one of {list(arg.choices)}")
    namespace = values["namespace"]
    if not _NAMESPACE.match(namespace):
        raise ValueError(
            f"namespace:={namespace!r}: expected names of letters, digits and _ joined by / "
            "(not starting with a digit)"
        )
    backend = values["backend"]
    simulated = backend in _SIMULATED
    notes = []
    sim_time = values["use_sim_time"]
    use_sim_time = simulated if sim_time == "auto" else sim_time == "true"
    if use_sim_time != simulated:
        clock = "publishes /clock" if simulated else "publishes no /clock"
        notes.append(
            f"use_sim_time:={sim_time} with backend:={backend}, whose bridge {clock}: the "
            "controllers will reject its stamps or wait for a clock"
        )
    gui = values["gui"] == "true"
    if gui and not simulated:
        notes.append("gui:=true ignored: backend:=can has no simulation")
    bridge_can: dict[str, Any] = {}
    for name in CAN_ARGUMENTS:
        spec = _can_spec(name)
        text = values[name]
        try:
            value = type(spec.default)(text)
        except ValueError:
            raise ValueError(f"{name}:={text!r}: expected {type(spec.default).__name__}") from None
        if (reason := spec.check(value)) is not None:
            raise ValueError(f"{name}:={text!r}: {reason}")
        if backend == "can":
            bridge_can[name] = value
        elif text != str(spec.default):
            notes.append(
                f"{name}:={text} ignored: backend:={backend} has its own virtual bus"
                if backend == "can-emulated"
                else f"{name}:={text} ignored: no CAN bus"
            )
    text = values["realtime_priority"]
    if not (text.isdigit() and 0 <= int(text) <= REALTIME_PRIORITY_MAX):
        raise ValueError(
            f"realtime_priority:={text!r}: expected 0 (off) or a SCHED_FIFO priority 1 … "
            f"{REALTIME_PRIORITY_MAX}"
        )
    return LaunchSettings(
        backend=backend,
        scenario=values["scenario"],
        namespace=namespace.strip("/"),
        use_sim_time=use_sim_time,
        gui=gui,
        sea=values["sea"],
        pad=values["pad"],
        joy=values["joy"] == "true",
        rviz=values["rviz"] == "true",
        bridge_can=bridge_can,
        notes=tuple(notes),
        realtime_priority=int(text),
    )


def optional_tools(
    settings: LaunchSettings, installed: Callable[[str], bool]
) -> tuple[list[str], list[str]]:
    """(the tools of `TOOLS` to start, one line per tool wanted but not installed).

    robot_state_publisher is always wanted (it turns ``joint_states`` into /tf for RViz);
    ``installed(package)`` says whether a ROS package is installed.
    """
    wanted = ["robot_state_publisher"]
    wanted += [tool for tool, on in (("joy", settings.joy), ("rviz", settings.rviz)) if on]
    start, missing = [], []
    for tool in wanted:
        package, executable = TOOLS[tool]
        if installed(package):
            start.append(tool)
        else:
            apt = "ros-jazzy-" + package.replace("_", "-")
            missing.append(
                f"{executable} not started: ROS package {package} is not installed ({apt})"
            )
    return start, missing


def clock_remappings(namespace: str) -> list[tuple[str, str]]:
    """Under ``namespace`` (normalised; '' = none) each simulated robot is its own clock: every
    node reads, and the sim bridge publishes, ``/<namespace>/clock`` (as ``omnicrawler run
    --namespace``), so that two robots can share a domain."""
    return [("/clock", f"/{namespace}/clock")] if namespace else []


def rviz_remappings(namespace: str) -> list[tuple[str, str]]:
    """Remappings that move the absolute topics of config/omnicrawler.rviz into ``namespace``
    (normalised, as in `LaunchSettings`; '' = none)."""
    return [(f"/{t}", f"/{namespace}/{t}") for t in RVIZ_TOPICS] if namespace else []
