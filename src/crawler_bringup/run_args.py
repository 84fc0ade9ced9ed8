"""The command line of ``omnicrawler run`` (:mod:`crawler_bringup.run`): its arguments, each
number with its range (a node schema's where the option sets a parameter) and each output path
checked before anything runs (:mod:`crawler_bringup.arguments`), and the `RunOptions` they
give."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.validate_namespace import InvalidNamespaceException, validate_namespace

from crawler_bridge.params import BRIDGE_SPECS, bridge_specs
from crawler_bridge.registry import load_plugin
from crawler_bringup.arguments import PLOT_SUFFIXES, new_directory, number, output_file
from crawler_bringup.errors import UsageError
from crawler_bringup.joy_script import JoyScriptError, load_joy_script
from crawler_bringup.plan import SEA_MODES, RunOptions
from crawler_control.clamping import CLAMPING_SPECS
from crawler_model.config import RobotParams, load_robot_file
from crawler_model.params import ParamSpec
from crawler_model.route import RouteError, load_route
from crawler_model.scenario import ScenarioError, load_scenario
from crawler_msgs_py.backend import BACKENDS
from crawler_sim_bridge.stdio import stdout_to_stderr

MAX_DURATION_S = 86_400.0  # sim time of one run (and of --settle), s
SIMULATED = ("sim", "can-emulated")  # the backends with a pybullet plant


def _usage(message: str) -> UsageError:
    return UsageError(f"omnicrawler run: error: {message}")


def _scenario(text: str) -> str:
    """A scenario name or YAML path, validated by loading it (the sim's scenario format)."""

    try:
        scenario = load_scenario(text)
    except ScenarioError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return str(scenario.source) if scenario.source and Path(text).is_file() else text


_time = number(0.0, MAX_DURATION_S, "s")


def _spec(specs: tuple[ParamSpec, ...], name: str) -> ParamSpec:
    return next(s for s in specs if s.name == name)


def _spec_range(spec: ParamSpec, unit: str) -> Callable[[str], float]:
    """The range of a node parameter's schema."""
    assert spec.lo is not None and spec.hi is not None
    return number(spec.lo, spec.hi, unit)


def _sim_range(name: str, unit: str) -> Callable[[str], float]:
    """The range of a parameter of the sim backend (its schema is loaded when it is given)."""

    def parse(text: str) -> float:
        try:
            with stdout_to_stderr():  # pybullet prints on import; stdout may be --json's
                specs = load_plugin("sim").specs
        except ImportError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return _spec_range(_spec(specs, name), unit)(text)

    return parse


def _speed(text: str) -> float:
    """A crawl speed within the drives' no-load speed at the track, m/s."""
    robot = RobotParams.from_yaml()
    top = round(robot.drive_no_load_speed_radps * robot.sprocket_radius_m, 6)
    return number(-top, top, "m/s (the drives' no-load speed)")(text)


def _rate(text: str) -> float:
    """A state publish rate within the bridge's range, Hz."""
    spec = _spec(bridge_specs(load_robot_file().robot), "publish_rate_hz")
    return _spec_range(spec, "Hz")(text)


_rtf_range = _spec_range(_spec(BRIDGE_SPECS, "real_time_factor"), "(or max)")


def _rtf(text: str) -> float:
    return 0.0 if text == "max" else _rtf_range(text)


def _joy_script(text: str) -> Any:

    try:
        return load_joy_script(text)
    except JoyScriptError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _namespace(text: str) -> str:
    """A ROS namespace, made absolute (``robot1`` -> ``/robot1``)."""
    namespace = "/" + text.strip().lstrip("/")
    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as exc:
        raise argparse.ArgumentTypeError(str(exc).splitlines()[0]) from None
    return namespace


def _route(text: str) -> Any:
    try:
        return load_route(text)
    except RouteError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``omnicrawler run`` (errors go through ``parser.error``: one line, exit 2)."""
    parser.add_argument(
        "--scenario",
        type=_scenario,
        default="vertical_acrylic",
        help="a name from config/scenarios/ or a path to a scenario YAML (%(default)s)",
    )
    parser.add_argument(
        "--speed",
        type=_speed,
        default=0.1,
        help="crawl speed sent on cmd_body, m/s (+ = toward module 1; %(default)s)",
    )
    parser.add_argument("--duration", type=_time, default=10.0, help="sim time, s (%(default)s)")
    parser.add_argument(
        "--settle",
        type=_time,
        default=0.0,
        metavar="S",
        help="hold this long (sim time) before crawling at --speed, s (%(default)s)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default="sim", help="(%(default)s)")
    parser.add_argument(
        "--sea",
        choices=SEA_MODES,
        default="on",
        help="on: SEA torque control at J2/J3, scheduled for the pipe; off: passive springs "
        "instead (the paper's spring-only robot; simulated backends only) (%(default)s)",
    )
    parser.add_argument(
        "--joy-script",
        type=_joy_script,
        metavar="FILE",
        help="replay this joy script through teleop instead of crawling at --speed",
    )
    parser.add_argument(
        "--route",
        type=_route,
        metavar="FILE",
        help="follow this route (config/routes/, route_follower) instead of crawling at --speed; "
        "the run ends when it is done",
    )
    parser.add_argument(
        "--roll-target-deg",
        type=number(-180.0, 180.0, "deg"),
        metavar="DEG",
        help="align the roll about the pipe axis to this angle (roll_alignment), deg",
    )
    parser.add_argument(
        "--mode",
        choices=("lockstep", "free_run"),
        default="lockstep",
        help="lockstep (deterministic, default) or free-running at --rtf",
    )
    parser.add_argument(
        "--rtf", type=_rtf, default=0.0, help="real-time factor, 'max' or 0 = as fast as possible"
    )
    parser.add_argument(
        "--rate",
        type=_rate,
        help="state publish / control rate, Hz (the bridge's default: robot.yaml "
        "control_rates.sea_hz)",
    )
    parser.add_argument(
        "--physics-hz", type=_sim_range("physics_hz", "Hz"), help="physics rate, Hz (sim)"
    )
    parser.add_argument(
        "--mu",
        type=number(0.0, 2.0, lo_open=True),
        help="override the pipe's true friction (sim; not the SEAs')",
    )
    parser.add_argument(
        "--design-mu",
        type=_spec_range(_spec(CLAMPING_SPECS, "design_mu"), ""),
        metavar="MU",
        help="friction the SEA clamping is sized for (default: config/run.yaml sea_online)",
    )
    parser.add_argument("--gui", action="store_true", help="open the pybullet GUI (sim)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument(
        "--plot", type=output_file(PLOT_SUFFIXES), metavar="PNG", help="write the climb plot here"
    )
    parser.add_argument(
        "--log",
        type=new_directory,
        metavar="DIR",
        help="record the contract topics to a rosbag2 bag (MCAP) in this new directory",
    )
    parser.add_argument(
        "--can-log",
        type=output_file(),
        metavar="FILE",
        help="log every CAN frame (.asc or .blf; can and can-emulated backends)",
    )
    parser.add_argument(
        "--namespace",
        type=_namespace,
        default="/",
        metavar="NS",
        help="run every node, topic and the sim clock under this ROS namespace, e.g. robot1: "
        "several robots on one ROS_DOMAIN_ID (%(default)s)",
    )


def options_from_args(args: argparse.Namespace) -> RunOptions:
    """The options of a parsed ``omnicrawler run`` command line."""
    return RunOptions(
        args.scenario,
        args.speed,
        args.duration,
        args.backend,
        args.mode,
        args.rtf,
        args.rate,
        args.physics_hz,
        args.mu,
        args.gui,
        args.sea,
        args.joy_script,
        args.roll_target_deg,
        args.log,
        args.can_log,
        args.settle,
        args.design_mu,
        args.namespace,
        route=args.route,
    )


def check_backend_options(args: argparse.Namespace) -> None:
    """Refuse options the chosen backend does not use, and options that exclude each other
    (UsageError, one line)."""
    if args.route is not None:
        others = (("--joy-script", args.joy_script), ("--roll-target-deg", args.roll_target_deg))
        given = [o for o, v in others if v is not None]
        if given:
            raise _usage(f"--route: the route follower drives and rolls: not with {given[0]}")
    if args.can_log is not None and args.backend not in ("can", "can-emulated"):
        raise _usage("--can-log: needs --backend can or can-emulated")
    if args.backend not in SIMULATED:
        given = [o for o, v in (("--physics-hz", args.physics_hz), ("--mu", args.mu)) if v]
        if given:
            raise _usage(f"{', '.join(given)}: simulated backends only: sim, can-emulated")
