"""How each of J1..J4 is simulated: mode, start preload and stiffness, resolved from the robot
model, the scenario's start pipe and per-joint overrides (no pybullet)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from crawler_model import geometry, statics
from crawler_model.scenario import Scenario
from crawler_msgs_py.names import PASSIVE_JOINTS
from crawler_sim_bridge.errors import SimError
from crawler_sim_bridge.model import SimModel

JOINT_MODES = ("spring", "sea")
_JOINT_IDX = {name: i for i, name in enumerate(PASSIVE_JOINTS)}


@dataclass(frozen=True)
class JointSetup:
    """How one of J1..J4 is simulated.

    mode: "spring" (passive torsion spring) or "sea" (J2/J3 only: gearmotor + spring k_s);
    preload_nm: torque at the in-pipe start angle (the preload sense is positive);
    stiffness_nm_per_rad: spring rate (ignored for "sea", whose spring is ``sea.spring_...``).
    """

    mode: str
    preload_nm: float
    stiffness_nm_per_rad: float


def _start_incline_deg(scenario: Scenario) -> float:
    tangent = scenario.main.frame_at(scenario.start_s_m)[1]
    return math.degrees(math.asin(float(np.clip(tangent[2], -1.0, 1.0))))


def resolve_joints(
    model: SimModel,
    scenario: Scenario,
    overrides: Mapping[str, Mapping[str, Any]],
    preload_from: tuple[str, float, float] | None,
) -> tuple[JointSetup, ...]:
    """The set-up of J1..J4 in the scenario's start pipe.

    Defaults: J2/J3 "sea", J1/J4 "spring"; with ``preload_from`` = (statics model, μ, margin)
    the torques of `crawler_model.statics.solve` for the start pipe (stiffness τ/Δθ), else the
    paper's stiffness (``springs.stiffness_nm_per_deg``) wound by the geometric wind-up.
    ``overrides``: per joint name, any of mode / preload_nm (Nm) / stiffness_nm_per_rad.

    Raises:
        ValueError: an unknown joint or key, a bad mode, a non-finite preload or a negative
            stiffness (the message names it).
        SimError: ``preload_from`` has no feasible statics solution.
    """
    params = model.robot
    diameter_m = scenario.start_diameter_m
    windup = np.array(geometry.windup_deg(params, diameter_m))
    if preload_from is None:
        k_deg = np.array(model.springs.stiffness_nm_per_deg)
        torque = k_deg * windup
    else:
        kind, mu_star, margin = preload_from
        case = statics.PipeCase(
            diameter_m, float(mu_star), _start_incline_deg(scenario), scenario.roll_deg
        )
        result = statics.solve(params, case, model=kind, margin=float(margin))
        if not result.feasible or result.torque_nm is None:
            raise SimError(f"preload_from={preload_from}: {result.message}")
        torque = np.array(result.torque_nm)
        k_deg = np.abs(torque / windup)
    setups = []
    for name in PASSIVE_JOINTS:
        j = _JOINT_IDX[name]
        entry = dict(overrides.get(name, {}))
        unknown = set(entry) - {"mode", "preload_nm", "stiffness_nm_per_rad"}
        if unknown:
            raise ValueError(f"joints[{name!r}]: unknown keys {sorted(unknown)}")
        mode = entry.get("mode", "sea" if name in ("j2", "j3") else "spring")
        if mode not in JOINT_MODES or (mode == "sea" and name not in ("j2", "j3")):
            valid = JOINT_MODES if name in ("j2", "j3") else ("spring",)
            raise ValueError(f"joints[{name!r}].mode = {mode!r}: valid {list(valid)}")
        setup = JointSetup(
            mode,
            float(entry.get("preload_nm", torque[j])),
            float(entry.get("stiffness_nm_per_rad", math.degrees(1.0) * k_deg[j])),
        )
        if not (
            math.isfinite(setup.preload_nm)
            and math.isfinite(setup.stiffness_nm_per_rad)
            and setup.stiffness_nm_per_rad >= 0
        ):
            raise ValueError(f"joints[{name!r}]: preload must be finite, stiffness >= 0")
        setups.append(setup)
    unknown = set(overrides) - set(PASSIVE_JOINTS)
    if unknown:
        raise ValueError(f"joints: unknown joint(s) {sorted(unknown)}; valid {PASSIVE_JOINTS}")
    return tuple(setups)


def sea_hold_effort_nm(setup: Sequence[JointSetup]) -> np.ndarray:
    """SEA motor efforts (j2_sea_motor, j3_sea_motor) that hold the start preload of ``setup``
    (J1..J4), Nm; 0 for a J2/J3 simulated as a plain spring."""
    return np.array([s.preload_nm if s.mode == "sea" else 0.0 for s in setup[1:3]])
