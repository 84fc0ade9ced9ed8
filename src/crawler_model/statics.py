"""Quasi-static joint-torque optimiser of the OmniCrawler chain in a straight pipe.

Pure numpy + scipy (no rclpy). The paper's problem: find the joint torques τ1..τ4 (Nm) of
minimal Σ|τj| that hold the three-module chain (module 1 – link 1 – module 2 – link 2 –
module 3, joints J1..J4) braced across a pipe of diameter D without slip::

    min Σ|τj|   s.t.   A x = b (equilibrium),   |Fi| ≤ μ Ni,   |Fi| ≤ 2 τmax/(d/2),   |τj| ≤ τJ

solved with HiGHS (`scipy.optimize.linprog`). Fi is the axial wall (crawler) force of module i,
Ni its wall normal force, τJ the joint torque limit (``springs.joint_torque_limit_nm``). By
default every τj is also kept in the preload sense (τj ≥ 0, ``preload_only``), the only sense
a spring with the configured free angles can push. Ties between torque-optimal solutions are
broken toward the least total normal force. The grip condition (``min_normal_n``, default
`MIN_NORMAL_N`) keeps every module on the wall with at least that normal force and no crawler
pushing against the axial weight, so a zero-torque jam is no solution. `solve_sea` takes τ1, τ4
as given (the J1/J4 springs' actual torques) and optimises only the SEA torques τ2, τ3.

The posture and the frame are `crawler_model.geometry`'s; A x = b is one of the models of
`crawler_model.equilibrium` (``model=``): ``"freebody"`` (default; any incline and roll) or
``"paper"`` (the rows as printed; vertical pipe only). Checked with the LP: in a level pipe
every τj > 0 (τ1 = τ4 = the cantilever moment of an end module); in a vertical pipe the
free-sign optimum has τ1 = 0 and τ4 < 0 (the crawler force on wall A already wedges module 3's
free end into the wall), which a spring cannot deliver, hence ``preload_only``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from crawler_model import infeasibility
from crawler_model.config import RobotParams
from crawler_model.geometry import (
    N_JOINTS,
    N_MODULES,
    check_torques,
    stiffness_from_torques,
    windup_deg,
)
from crawler_model.infeasibility import MU_SEARCH_MAX, threshold
from crawler_model.statics_lp import (
    MIN_NORMAL_N,
    LinearProgram,
    PipeCase,
    linear_program,
)
from crawler_model.statics_lp import MODELS as MODELS  # the solver's public names

PAPER_TORQUES_NM = (0.2359, 0.3683, 0.2760, 0.1310)  # published, Ø75 mm vertical, μ = 0.7
PAPER_STIFFNESS_NM_PER_DEG = (0.0096, 0.0056, 0.0042, 0.0053)  # published spring table
#: SEA setpoints stay below this fraction of the joint torque limit (room for the torque loop's
#: overshoot below the fault trip at the limit).
SEA_HEADROOM = 0.9


def check_margin(margin: float) -> None:
    """Raises ValueError unless the torque safety factor is finite and ≥ 1."""
    if not (math.isfinite(margin) and margin >= 1.0):
        raise ValueError(f"margin = {margin:g}: must be >= 1")


@dataclass(frozen=True)
class StaticsResult:
    """Outcome of `solve`. Forces in N, torques in Nm, angles in deg, stiffness in Nm/deg.

    ``torque_nm`` and ``stiffness_nm_per_deg`` include the margin; the forces, ``x`` (the public
    LP vector of the model's system, see `freebody_system`/`paper_system`) and ``residual``
    (max |A x − b|) belong to the LP optimum, where the chain is on the slip limit.
    ``normal_ends_n`` ((top, bottom) per module) and ``joint_force_n`` ((Rx, Ry) of J1..J4) are
    only given by the free-body model. Infeasible results carry None in place of the numbers.
    """

    model: str
    feasible: bool
    message: str
    case: PipeCase
    margin: float
    theta_deg: tuple[float, float]
    windup_deg: tuple[float, float, float, float]
    friction_n: tuple[float, ...] | None = None
    normal_n: tuple[float, ...] | None = None
    normal_ends_n: tuple[tuple[float, float], ...] | None = None
    torque_nm: tuple[float, ...] | None = None
    stiffness_nm_per_deg: tuple[float, ...] | None = None
    joint_force_n: tuple[tuple[float, float], ...] | None = None
    residual: float | None = None
    x: tuple[float, ...] | None = None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the case's fields flattened to the top level)."""
        out = asdict(self)
        out.update(out.pop("case"))
        return out


def _pairs(values: np.ndarray) -> tuple[tuple[float, float], ...]:
    return tuple((float(p[0]) + 0.0, float(p[1]) + 0.0) for p in values.reshape(-1, 2))


def _floats(values: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) + 0.0 for v in values)  # + 0.0 turns the LP's −0.0 into 0.0


def _result(
    prog: LinearProgram, params: RobotParams, case: PipeCase, margin: float, x: np.ndarray
) -> StaticsResult:
    col_tau = prog.col_tau
    normals = x[N_MODULES:col_tau].reshape(N_MODULES, -1)
    torques = margin * x[col_tau : col_tau + N_JOINTS]
    freebody = prog.model == "freebody"
    return StaticsResult(
        model=prog.model,
        feasible=True,
        message="ok",
        case=case,
        margin=margin,
        theta_deg=prog.chain.theta_deg,
        windup_deg=windup_deg(params, case.diameter_m),
        friction_n=_floats(x[:N_MODULES]),
        normal_n=_floats(normals.sum(axis=1)),
        normal_ends_n=_pairs(normals) if freebody else None,
        torque_nm=_floats(torques),
        stiffness_nm_per_deg=stiffness_from_torques(params, case.diameter_m, torques),
        joint_force_n=_pairs(x[col_tau + N_JOINTS :]) if freebody else None,
        residual=float(np.max(np.abs(prog.a_eq @ x - prog.b_eq))),
        x=_floats(x),
    )


def solve(
    params: RobotParams,
    case: PipeCase,
    model: str = "freebody",
    margin: float = 1.0,
    preload_only: bool = True,
    min_normal_n: float = MIN_NORMAL_N,
) -> StaticsResult:
    """Minimal-Σ|τ| joint torques that hold the chain in ``case`` (see the module docstring).

    ``margin`` (≥ 1) multiplies the optimal torques: the optimum itself sits on the slip limit.
    The joint torque limit applies to the multiplied torques. ``preload_only`` restricts every
    τj to the preload sense (τj ≥ 0), the only sense a spring with the configured free angles
    can push; False lets the LP pick either sign, as printed in the paper. ``min_normal_n``
    (N, default `MIN_NORMAL_N`) is the grip condition (`LinearProgram.optimum`): every module
    keeps at least this normal force and no crawler pushes against the axial weight, so a
    chain jammed by opposed crawler forces at zero torque is no solution; 0 drops it. An
    infeasible design returns ``feasible=False`` and the message "infeasible: needs μ ≥ X or
    ... ≥ Y Nm".

    Raises:
        GeometryError: impossible robot or pipe parameters (incl. μ ≤ 0).
        ValueError: unknown model, margin < 1, a negative ``min_normal_n``, or a non-vertical
            case for the paper model.
    """
    check_margin(margin)
    return _solve(
        params,
        case,
        model,
        preload_only,
        params.joint_torque_limit_nm / margin,
        margin,
        None,
        min_normal_n,
        diagnose=True,
    )


def solve_sea(
    params: RobotParams,
    case: PipeCase,
    spring_torques_nm: tuple[float, float],
    torque_bound_nm: float,
    model: str = "freebody",
    min_normal_n: float = MIN_NORMAL_N,
    diagnose: bool = True,
) -> StaticsResult:
    """Minimal τ2 + τ3 (SEAs, 0 ≤ τ ≤ ``torque_bound_nm``) that hold the chain in ``case``
    with J1/J4 at the GIVEN spring torques ``spring_torques_nm`` (τ1, τ4, Nm), under the grip
    condition ``min_normal_n`` (see `solve`). ``torque_nm`` reports all four torques (τ1, τ4
    as given). Infeasible: ``feasible=False`` with the "infeasible: needs ..." message, or
    with ``diagnose=False`` (fast, for an online scheduler) just "infeasible".

    Raises:
        GeometryError: impossible robot or pipe parameters, or non-finite spring torques.
        ValueError: unknown model, a bound ≤ 0, a negative ``min_normal_n``, or a non-vertical
            case for the paper model.
    """
    tau1, tau4 = check_torques([spring_torques_nm[0], 0.0, 0.0, spring_torques_nm[1]])[::3]
    if not (math.isfinite(torque_bound_nm) and torque_bound_nm > 0.0):
        raise ValueError(f"torque_bound_nm = {torque_bound_nm:g}: must be > 0")
    return _solve(
        params,
        case,
        model,
        True,
        torque_bound_nm,
        1.0,
        (tau1, None, None, tau4),
        min_normal_n,
        diagnose,
    )


#: Solutions kept by `_solve`: an online scheduler re-solving unchanged (quantised) measurements,
#: or two controllers of one process solving the same case, take the stored result (a frozen
#: StaticsResult) instead of another LP.
SOLVE_CACHE = 256


@lru_cache(maxsize=SOLVE_CACHE)
def _solve(
    params: RobotParams,
    case: PipeCase,
    model: str,
    preload_only: bool,
    bound_nm: float,
    margin: float,
    fixed: tuple[float | None, ...] | None,
    min_normal_n: float,
    diagnose: bool,
) -> StaticsResult:
    if not (math.isfinite(min_normal_n) and min_normal_n >= 0.0):
        raise ValueError(f"min_normal_n = {min_normal_n:g}: must be >= 0")
    prog = linear_program(params, case, model, preload_only)

    def attempt(mu: float, traction: float, bound: float) -> np.ndarray | None:
        return prog.optimum(mu, traction, bound, fixed, min_normal_n)

    x = attempt(case.mu, params.traction_limit_n, bound_nm)
    if x is not None:
        return _result(prog, params, case, margin, x)
    message = "infeasible"
    if diagnose:
        message = infeasibility.diagnose(
            lambda *a: attempt(*a) is not None, params, case.mu, bound_nm
        )
    return StaticsResult(
        model=model,
        feasible=False,
        message=message,
        case=case,
        margin=margin,
        theta_deg=prog.chain.theta_deg,
        windup_deg=windup_deg(params, case.diameter_m),
    )


def holding_mu(
    params: RobotParams,
    diameter_m: float,
    torques: Sequence[float],
    model: str = "freebody",
    incline_deg: float = 90.0,
    roll_deg: float = 0.0,
) -> float | None:
    """Smallest μ (bisection, ≤ `MU_SEARCH_MAX`) at which the given joint torques τ1..τ4 (Nm)
    hold the chain without slip for some force split; None if they admit no equilibrium of the
    model at any such μ (e.g. they violate its equations).

    Raises:
        GeometryError, ValueError: as `solve`, or not four finite torques.
    """
    tau = check_torques(torques)
    case = PipeCase(diameter_m, 1.0, incline_deg, roll_deg)
    prog = linear_program(params, case, model, preload_only=False)

    def holds(mu: float) -> bool:
        return prog.optimum(mu, params.traction_limit_n, np.inf, tau) is not None

    return threshold(holds, 0.0, MU_SEARCH_MAX)


def clear_solve_cache() -> None:
    """Forget the stored solutions (benchmarks time cold solves; the LP matrices stay cached)."""
    _solve.cache_clear()
