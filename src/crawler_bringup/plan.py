"""The plan of a run (pure): what ``omnicrawler run`` and the launch file derive from the
options, the scenario and ``config/run.yaml`` — the SEA schedule, the load shares, the roll
alignment's pipe axis — as parameter overrides per node."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crawler_model import statics
from crawler_model.config import RobotParams
from crawler_model.design import Pipe, RunConfig, load_run, solve
from crawler_model.scenario import load_scenario

SEA_MODES = ("on", "off")


@dataclass(frozen=True)
class RunOptions:
    """What ``omnicrawler run`` was asked to do (see :func:`add_arguments`)."""

    scenario: str
    speed_mps: float = 0.1
    duration_s: float = 10.0
    backend: str = "sim"
    mode: str = "lockstep"
    rtf: float = 0.0
    rate_hz: float | None = None
    physics_hz: float | None = None
    mu: float | None = None
    gui: bool = False
    sea: str = "on"
    joy_script: Any = None  # a crawler_bringup.joy_script.JoyScript
    roll_target_deg: float | None = None
    log_dir: Path | None = None
    can_log: Path | None = None
    settle_s: float = 0.0


@dataclass(frozen=True)
class RunPlan:
    """What the bringup derives from the options, the scenario and ``config/run.yaml`` (pure).

    ``params``: parameter overrides per node name (on top of the node's YAML);
    ``sea_model`` / ``sea_setpoints_nm``: the schedule (None with ``--sea off``);
    ``load_share``: module_sync's load share (the statics normal forces of the clamping case).
    """

    pipe: Pipe
    params: dict[str, dict[str, Any]]
    sea_model: str | None
    sea_setpoints_nm: tuple[float, float] | None
    load_share: tuple[float, float, float]
    sim_time: bool


def plan_run(opts: RunOptions, config: RunConfig | None = None) -> RunPlan:
    """The plan of a run. ``config`` is the ``run`` section of ``config/run.yaml`` (a
    `RunConfig` or its mapping, validated; default: that file). Raises ValueError for a bad
    ``config``, an infeasible schedule, or ``--sea off`` on the real bus. (The simulated
    robot's springs are the sim backend's: `crawler_model.design`.)"""
    cfg = load_run() if config is None else config
    robot = RobotParams.from_yaml()
    scenario = load_scenario(opts.scenario)
    pipe = Pipe.of(scenario, opts.mu)
    simulated = opts.backend != "can"
    if opts.sea == "off" and not simulated:
        raise ValueError("--sea off swaps the SEAs for springs: simulated backends only")
    springs, schedule = cfg.springs, cfg.sea_schedule
    case = statics.PipeCase(pipe.diameter_m, pipe.mu, pipe.incline_deg, pipe.roll_deg)
    if opts.sea == "on":
        result, sea_model = solve(
            robot, case, schedule.model, schedule.fallback_model, schedule.margin
        )
        setpoints = (float(result.torque_nm[1]), float(result.torque_nm[2]))
        share_case = case
        share_model = sea_model
    else:
        sea_model, setpoints = None, None
        share_case = statics.PipeCase(pipe.diameter_m, springs.mu, pipe.incline_deg, pipe.roll_deg)
        share_model = springs.model
    shared, _ = solve(robot, share_case, share_model, schedule.fallback_model)
    normal = np.asarray(shared.normal_n, dtype=float)
    share = tuple(float(v) for v in (normal / normal.max() if normal.max() > 0 else normal + 1))
    params: dict[str, dict[str, Any]] = {
        "module_sync": {
            "pipe_diameter_m": pipe.diameter_m,
            "load.incline_deg": pipe.incline_deg,
            "load.share": list(share),
        },
        "roll_alignment": {"pipe_axis": list(pipe.axis)},
    }
    if opts.sea == "on":
        params["sea_torque_controller"] = {
            "setpoint_source": "schedule",
            "schedule.diameter_m": pipe.diameter_m,
            "schedule.mu": pipe.mu,
            "schedule.incline_deg": pipe.incline_deg,
            "schedule.roll_deg": pipe.roll_deg,
            "schedule.margin": schedule.margin,
            "schedule.model": sea_model,
        }
    return RunPlan(
        pipe,
        params,
        sea_model,
        setpoints,
        share,  # type: ignore[arg-type]
        simulated,
    )
