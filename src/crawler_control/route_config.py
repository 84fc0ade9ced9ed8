"""The route follower's configuration (pure): :data:`ROUTE_FOLLOWER_SPECS`, the route_follower
node's parameter table (its defaults are those of ``config/route_follower.yaml``), and
:class:`RouteFollowerConfig`, the checked values the core (:mod:`crawler_control.route_follower`)
runs on."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_control.sea_release import SEA_CONTROLLER_NODE
from crawler_model.params import ParamSpec, from_fields, resolve

ROUTE_FOLLOWER_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "route_file",
        "",
        "route YAML: a path or a name from config/routes/ ('' = none; read at the next start)",
    ),
    ParamSpec("cruise_speed_mps", 0.1, "crawl speed on straights, m/s", 0.005, 0.3),
    ParamSpec(
        "approach_speed_mps", 0.03, "crawl speed within slow_down_m of a stop, m/s", 0.002, 0.3
    ),
    ParamSpec(
        "traverse_speed_mps", 0.05, "crawl speed through bends and junctions, m/s", 0.005, 0.3
    ),
    ParamSpec("slow_down_m", 0.08, "approach speed from this far before a stop point, m", 0.0, 2.0),
    ParamSpec(
        "stop_before_bend_m",
        0.35,
        "stop this far (base_link) before a segment that rolls, m (the front module still in "
        "the straight)",
        0.0,
        2.0,
    ),
    ParamSpec("stop_speed_mps", 0.005, "stopped: |speed| below this, m/s", 0.0001, 0.1),
    ParamSpec("stop_settle_s", 0.3, "… for this long, s", 0.0, 10.0),
    ParamSpec(
        "bend_detect_deg",
        25.0,
        "on a straight, the pipe axis this far off the straight's start axis = a bend where "
        "none was expected, deg",
        1.0,
        90.0,
    ),
    ParamSpec(
        "bend_done_tolerance_deg",
        15.0,
        "a bend (or turning junction) is done when the axis turned its angle minus this, deg",
        0.5,
        45.0,
    ),
    ParamSpec(
        "bend_overturn_deg",
        25.0,
        "turning more than the planned angle plus this fails, deg",
        1.0,
        90.0,
    ),
    ParamSpec(
        "axis_settle_m",
        0.15,
        "after a turn, the next straight's start axis is taken over this distance, m (module 2 "
        "settles in the new run)",
        0.0,
        2.0,
    ),
    ParamSpec(
        "length_tolerance_m",
        0.1,
        "a bend or junction not done this far past its planned end fails, m (plus the ratio)",
        0.0,
        5.0,
    ),
    ParamSpec(
        "length_tolerance_ratio",
        0.3,
        "… plus this fraction of its planned length (and of the stop before it)",
        0.0,
        5.0,
    ),
    ParamSpec("align_timeout_s", 40.0, "roll alignment not done within this fails, s", 0.1, 600.0),
    ParamSpec(
        "measurement_timeout_s",
        0.5,
        "no odometry sample for this long while the route runs fails (the hold), s",
        0.01,
        10.0,
    ),
    ParamSpec(
        "clock_reset_s",
        1.0,
        "a stamp this much older than the last is a clock reset (a running route fails), s",
        0.001,
        100.0,
    ),
    ParamSpec("progress_rate_hz", 10.0, "rate of route_follower/progress, Hz", 0.1, 100.0),
    ParamSpec(
        "branch_release",
        True,
        "arm the SEAs' branch release (<sea_controller_node>/branch_release) at the stop before "
        "a junction that turns",
    ),
    ParamSpec(
        "release_after_m",
        0.3,
        "end the branch release this far past the junction's planned end (once it is done), m",
        0.0,
        5.0,
    ),
    ParamSpec(
        "roll_alignment_node",
        "roll_alignment",
        "the roll_alignment node whose pipe_axis is set before each roll (relative name)",
        read_only=True,
    ),
    SEA_CONTROLLER_NODE,
)


@dataclass(frozen=True)
class RouteFollowerConfig:
    """The `ROUTE_FOLLOWER_SPECS` values (m, m/s, s, deg as named). Build with
    :meth:`from_params`. Raises ValueError for inconsistent speeds."""

    route_file: str
    cruise_speed_mps: float
    approach_speed_mps: float
    traverse_speed_mps: float
    slow_down_m: float
    stop_before_bend_m: float
    stop_speed_mps: float
    stop_settle_s: float
    bend_detect_deg: float
    bend_done_tolerance_deg: float
    bend_overturn_deg: float
    axis_settle_m: float
    length_tolerance_m: float
    length_tolerance_ratio: float
    align_timeout_s: float
    measurement_timeout_s: float
    clock_reset_s: float
    progress_rate_hz: float
    branch_release: bool
    release_after_m: float
    roll_alignment_node: str
    sea_controller_node: str

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> RouteFollowerConfig:
        """From route_follower parameter values (defaults for the missing ones). Raises
        ValueError for an unknown or bad value."""
        return from_fields(cls, resolve(ROUTE_FOLLOWER_SPECS, values))

    def __post_init__(self) -> None:
        if self.approach_speed_mps > self.cruise_speed_mps:
            raise ValueError("approach_speed_mps must not exceed cruise_speed_mps")
        if not self.roll_alignment_node:
            raise ValueError("roll_alignment_node must name a node")
        if not self.sea_controller_node:
            raise ValueError("sea_controller_node must name a node")
