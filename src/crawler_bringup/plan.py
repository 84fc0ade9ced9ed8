"""The plan of a run (pure): what ``omnicrawler run`` and the launch file derive from the
options, the scenario and ``config/run.yaml`` — the online SEA clamping (and its design-case
check), the load shares, the roll alignment's pipe axis — as parameter overrides per node."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crawler_model import statics
from crawler_model.config import RobotParams
from crawler_model.design import (
    Pipe,
    RunConfig,
    clamping_case,
    load_run,
    solve,
    spring_torques_nm,
)
from crawler_model.scenario import load_scenario

SEA_MODES = ("on", "off")


class InfeasibleError(ValueError):
    """No J2/J3 torque within the SEA limit holds the robot in the design case; the message
    starts with "infeasible:" and gives the model's reason."""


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
    design_mu: float | None = None  # None: run.yaml's sea_online.design_mu
    namespace: str = "/"  # every node and topic of the run under it (absolute, e.g. /robot1)
    route: Any = None  # a crawler_model.route.Route: the route follower drives instead of --speed


@dataclass(frozen=True)
class RunPlan:
    """What the bringup derives from the options, the scenario and ``config/run.yaml`` (pure).

    ``params``: parameter overrides per node name (on top of the node's YAML);
    ``sea_model`` / ``sea_setpoints_nm``: the statics model and the J2/J3 clamping of the
    design case (the online setpoints' start; None with ``--sea off``);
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
    ``config`` or ``--sea off`` on the real bus, and `InfeasibleError` where no J2/J3 torque
    within the SEA limit holds the design case (the scenario's pipe at design_mu / margin with
    the robot's J1/J4 springs). (The simulated robot's springs are the sim backend's:
    `crawler_model.design`.)"""
    cfg = load_run() if config is None else config
    robot = RobotParams.from_yaml()
    scenario = load_scenario(opts.scenario)
    pipe = Pipe.of(scenario, opts.mu)
    simulated = opts.backend != "can"
    if opts.sea == "off" and not simulated:
        raise ValueError("--sea off swaps the SEAs for springs: simulated backends only")
    springs, online = cfg.springs, cfg.sea_online
    design_mu = online.design_mu if opts.design_mu is None else opts.design_mu
    if opts.sea == "on":
        try:
            shared = clamping_case(
                robot,
                pipe,
                spring_torques_nm(robot, cfg, scenario),
                design_mu,
                online.margin,
            )
        except ValueError as exc:
            raise InfeasibleError(str(exc)) from None
        sea_model: str | None = shared.model
        torques = shared.torque_nm or (0.0,) * 4
        setpoints: tuple[float, float] | None = (float(torques[1]), float(torques[2]))
    else:
        sea_model, setpoints = None, None
        share_case = statics.PipeCase(pipe.diameter_m, springs.mu, pipe.incline_deg, pipe.roll_deg)
        shared, _ = solve(robot, share_case, springs.model, cfg.sea_schedule.fallback_model)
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
    if opts.route is not None and opts.route.source is not None:
        params["route_follower"] = {"route_file": str(opts.route.source)}
    if opts.sea == "on":
        clamp = {"design_mu": design_mu, "margin": online.margin}
        params["sea_torque_controller"] = {"setpoint_source": "online", **clamp}
        params["module_sync"].update({"load.source": "online", **clamp})
    return RunPlan(
        pipe,
        params,
        sea_model,
        setpoints,
        share,  # type: ignore[arg-type]
        simulated,
    )
