"""The robot as ``config/run.yaml`` builds it for a pipe (pure): the spring design of the
passive joints and the statics solutions the SEA schedule and the load shares come from.

One source for `omnicrawler run`, the launch plan and a bridge started by hand, so that the
robot of a launched stack is the robot of the bringup. :class:`RunFile` is the typed model of
``run.yaml``; :func:`load_run` reads and validates it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from crawler_model import geometry, statics
from crawler_model.config import RobotParams, load_yaml, resolve_config
from crawler_model.scenario import Scenario
from crawler_model.schemas import Finite, Positive, Section, parse
from crawler_msgs_py.names import PASSIVE_JOINTS, SEA_JOINTS

RUN_YAML = "run.yaml"
StaticsModel = Literal[statics.MODELS]  # type: ignore[valid-type]
Margin = Annotated[Finite, Field(ge=1.0)]


class SpringDesign(Section):
    """``run.springs``: the statics case (model, μ, margin ≥ 1 on the torques) the torsion
    springs are designed for, in a vertical pipe of the robot's design diameter."""

    model: StaticsModel
    mu: Positive
    margin: Margin


class SeaSchedule(Section):
    """``run.sea_schedule``: how the SEA setpoints are scheduled for the scenario's pipe:
    statics model, margin ≥ 1, and the model used where ``model`` does not apply."""

    model: StaticsModel
    margin: Margin
    fallback_model: StaticsModel


class SeaOnline(Section):
    """``run.sea_online``: the online SEA setpoints of ``omnicrawler run`` (sea_torque_controller
    ``setpoint_source: online``): the friction they are sized for and the friction margin ≥ 1
    (sized for design_mu / margin)."""

    design_mu: Positive
    margin: Margin


class RunConfig(Section):
    """``run``: how ``omnicrawler run`` builds the robot and schedules the controllers."""

    springs: SpringDesign
    sea_schedule: SeaSchedule
    sea_online: SeaOnline


class RunFile(Section):
    """The typed model of ``run.yaml``."""

    run: RunConfig


def load_run(path: str | Path = RUN_YAML) -> RunConfig:
    """The ``run`` section of ``run.yaml`` (in `crawler_model.config.config_dir`, or a path).

    Raises:
        FileNotFoundError: the file is missing.
        ValueError: a missing, unknown or bad key (the message names the file and the key).
    """
    return parse(RunFile, load_yaml(path), str(resolve_config(path))).run


@dataclass(frozen=True)
class Pipe:
    """The pipe at the robot's start (from the scenario): diameter (m), friction, incline
    (deg, 90 = vertical), robot roll (deg) and the unit axis toward the robot's front."""

    diameter_m: float
    mu: float
    incline_deg: float
    roll_deg: float
    axis: tuple[float, float, float]

    @classmethod
    def of(cls, scenario: Scenario, mu: float | None = None) -> Pipe:
        """From a scenario; ``mu`` replaces its friction."""
        _, tangent, _, _ = scenario.main.frame_at(scenario.start_s_m)
        axis = tuple(float(v) for v in np.asarray(tangent) / np.linalg.norm(tangent))
        incline = math.degrees(math.asin(float(np.clip(axis[2], -1.0, 1.0))))
        return cls(
            scenario.start_diameter_m,
            float(scenario.mu if mu is None else mu),
            round(incline, 9),
            scenario.roll_deg,
            axis,  # type: ignore[arg-type]
        )


def solve(
    params: RobotParams, case: statics.PipeCase, model: str, fallback: str, margin: float = 1.0
) -> tuple[statics.StaticsResult, str]:
    """The statics optimum with ``model``, or with ``fallback`` where ``model`` does not apply
    (the paper model is vertical-only), and the model used. Raises ValueError if infeasible."""
    try:
        result = statics.solve(params, case, model=model, margin=margin)
    except ValueError:
        model = fallback
        result = statics.solve(params, case, model=model, margin=margin)
    if not result.feasible or result.torque_nm is None:
        raise ValueError(
            f"statics ({model}) for D = {case.diameter_m} m, μ = {case.mu}, incline "
            f"{case.incline_deg:g}°: {result.message}"
        )
    return result, model


def spring_joints(
    params: RobotParams, spec: SpringDesign, diameter_m: float
) -> dict[str, dict[str, float]]:
    """SimBackend ``joints`` overrides for torsion springs designed as ``spec`` in a vertical
    pipe of the robot's design diameter, with the paper's stiffness k = τ/Δθ, wound up by the
    wind-up of a pipe of ``diameter_m`` (m). Raises ValueError for an infeasible design case."""
    case = statics.PipeCase(params.design_pipe_diameter_m, spec.mu, 90.0, 0.0)
    result, _ = solve(params, case, spec.model, spec.model, spec.margin)
    k_deg = np.abs(
        np.array(result.torque_nm) / np.array(geometry.windup_deg(params, case.diameter_m))
    )
    preload = k_deg * np.array(geometry.windup_deg(params, diameter_m))
    return {
        j: {"preload_nm": float(t), "stiffness_nm_per_rad": float(math.degrees(k))}
        for j, t, k in zip(PASSIVE_JOINTS, preload, k_deg, strict=True)
    }


def spring_torques_nm(
    params: RobotParams, run: RunConfig, scenario: Scenario
) -> tuple[float, float]:
    """J1, J4 torques (Nm) of the robot's springs braced in the scenario's start pipe: the run's
    spring design (`spring_joints`), or the scenario's ``preload_from`` statics case. Raises
    ValueError for an infeasible design case."""
    if scenario.preload_from is None:
        joints = spring_joints(params, run.springs, scenario.start_diameter_m)
        return joints[PASSIVE_JOINTS[0]]["preload_nm"], joints[PASSIVE_JOINTS[3]]["preload_nm"]
    kind, mu, margin = scenario.preload_from
    pipe = Pipe.of(scenario)
    case = statics.PipeCase(pipe.diameter_m, mu, pipe.incline_deg, pipe.roll_deg)
    torques = solve(params, case, kind, "freebody", margin)[0].torque_nm
    assert torques is not None  # solve raised otherwise
    return torques[0], torques[3]


def clamping_case(
    params: RobotParams,
    pipe: Pipe,
    springs_nm: tuple[float, float],
    design_mu: float,
    margin: float,
) -> statics.StaticsResult:
    """The online SEA clamping of the design case: `crawler_model.statics.solve_sea` for the
    pipe's geometry at friction design_mu / margin with J1/J4 at ``springs_nm`` (Nm) and the
    SEAs within `statics.SEA_HEADROOM` × the joint torque limit. Raises ValueError
    "infeasible: ..." (the model's reason) where no SEA torque holds the robot."""
    case = statics.PipeCase(pipe.diameter_m, design_mu / margin, pipe.incline_deg, pipe.roll_deg)
    torque_bound_nm = statics.SEA_HEADROOM * params.joint_torque_limit_nm
    result = statics.solve_sea(params, case, springs_nm, torque_bound_nm)
    if not result.feasible:
        raise ValueError(
            f"{result.message} (SEAs J2/J3 ≤ {torque_bound_nm:g} Nm, J1/J4 springs "
            f"{springs_nm[0]:.3f}/{springs_nm[1]:.3f} Nm; D = {pipe.diameter_m} m, design "
            f"μ {design_mu:g} / margin {margin:g}, incline {pipe.incline_deg:g}°)"
        )
    return result


def plant_joints(
    params: RobotParams, run: RunConfig, scenario: Scenario, sea: str
) -> dict[str, dict[str, Any]]:
    """SimBackend ``joints`` overrides of the simulated robot: the run's spring design (unless
    the scenario sets its own preloads); with ``sea='on'`` J2/J3 start at the online clamping of
    the design case (`clamping_case` at ``run.sea_online``, as if their torque loop had been
    running; the springs' preload where that case is infeasible, which ``omnicrawler run``
    refuses), with ``sea='off'`` they are passive springs. Raises ValueError (see
    `spring_joints`)."""
    joints: dict[str, dict[str, Any]] = {}
    if scenario.preload_from is None:
        joints = spring_joints(params, run.springs, scenario.start_diameter_m)
    if sea == "on":
        online = run.sea_online
        try:
            clamp = clamping_case(
                params,
                Pipe.of(scenario),
                spring_torques_nm(params, run, scenario),
                online.design_mu,
                online.margin,
            ).torque_nm
        except ValueError:
            clamp = None
        for k, j in enumerate(SEA_JOINTS if clamp is not None else ()):
            joints[j] = {**joints.get(j, {}), "preload_nm": clamp[1 + k]}
    else:
        for j in SEA_JOINTS:
            joints[j] = {**joints.get(j, {}), "mode": "spring"}
    return joints
