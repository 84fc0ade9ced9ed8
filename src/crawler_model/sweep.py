"""Grids of statics optima: the torques of `crawler_model.statics.solve` over a (D, μ) grid.

Pure numpy + scipy (no rclpy): the statics LP, built once per diameter and solved at every μ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from crawler_model.config import RobotParams
from crawler_model.geometry import N_JOINTS, N_MODULES, nonzero_windup_deg
from crawler_model.statics import check_margin
from crawler_model.statics_lp import MIN_NORMAL_N, PipeCase, check_case, linear_program


@dataclass(frozen=True, eq=False)
class Sweep:
    """`sweep` output over a (D, μ) grid; arrays [iD, iμ, ...], NaN where infeasible."""

    model: str
    incline_deg: float
    roll_deg: float
    margin: float
    diameters_m: np.ndarray  # (nD,)
    mus: np.ndarray  # (nμ,)
    feasible: np.ndarray  # (nD, nμ) bool
    friction_n: np.ndarray  # (nD, nμ, 3)
    normal_n: np.ndarray  # (nD, nμ, 3)
    torque_nm: np.ndarray  # (nD, nμ, 4), margin included
    stiffness_nm_per_deg: np.ndarray  # (nD, nμ, 4)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN → None)."""

        def clean(v: np.ndarray) -> Any:
            return np.where(np.isnan(v), None, v).tolist() if v.dtype.kind == "f" else v.tolist()

        return {
            "model": self.model,
            "incline_deg": self.incline_deg,
            "roll_deg": self.roll_deg,
            "margin": self.margin,
            **{
                k: clean(getattr(self, k))
                for k in (
                    "diameters_m",
                    "mus",
                    "feasible",
                    "friction_n",
                    "normal_n",
                    "torque_nm",
                    "stiffness_nm_per_deg",
                )
            },
        }


def sweep(
    params: RobotParams,
    diameters: Sequence[float],
    mus: Sequence[float],
    model: str = "freebody",
    incline_deg: float = 90.0,
    roll_deg: float = 0.0,
    margin: float = 1.0,
    preload_only: bool = True,
    min_normal_n: float = MIN_NORMAL_N,
) -> Sweep:
    """`crawler_model.statics.solve` at every (D, μ) pair (no infeasibility diagnosis), with
    its grip condition ``min_normal_n`` (N); the equality system is built once per diameter.
    Diameters in m.

    Raises:
        GeometryError, ValueError: as `solve`, for any grid point.
    """
    check_margin(margin)
    d_arr, mu_arr = np.asarray(diameters, dtype=float), np.asarray(mus, dtype=float)
    for mu in mu_arr:
        check_case(PipeCase(math.nan, float(mu), incline_deg, roll_deg))
    shape = (d_arr.size, mu_arr.size)
    friction = np.full((*shape, N_MODULES), np.nan)
    normal = np.full_like(friction, np.nan)
    torque = np.full((*shape, N_JOINTS), np.nan)
    bound = params.joint_torque_limit_nm / margin
    for i, diameter in enumerate(d_arr):
        case = PipeCase(float(diameter), 1.0, incline_deg, roll_deg)
        prog = linear_program(params, case, model, preload_only)
        col_tau = prog.col_tau
        for k, mu in enumerate(mu_arr):
            x = prog.optimum(float(mu), params.traction_limit_n, bound, None, min_normal_n)
            if x is not None:
                friction[i, k] = x[:N_MODULES]
                normal[i, k] = x[N_MODULES:col_tau].reshape(N_MODULES, -1).sum(axis=1)
                torque[i, k] = margin * x[col_tau : col_tau + N_JOINTS]
    windup = np.array([nonzero_windup_deg(params, float(diameter)) for diameter in d_arr])
    return Sweep(
        model=model,
        incline_deg=incline_deg,
        roll_deg=roll_deg,
        margin=margin,
        diameters_m=d_arr,
        mus=mu_arr,
        feasible=~np.isnan(torque[..., 0]),
        friction_n=friction,
        normal_n=normal,
        torque_nm=torque,
        stiffness_nm_per_deg=torque / windup.reshape(-1, 1, N_JOINTS),
    )
