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
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.optimize import linprog

from crawler_model import infeasibility
from crawler_model.config import RobotParams
from crawler_model.equilibrium import freebody_system, paper_system
from crawler_model.geometry import (
    N_JOINTS,
    N_MODULES,
    Chain,
    chain,
    check_torques,
    require,
    stiffness_from_torques,
    windup_deg,
)
from crawler_model.infeasibility import MU_SEARCH_MAX, threshold

MODELS: tuple[str, ...] = ("freebody", "paper")
PAPER_TORQUES_NM = (0.2359, 0.3683, 0.2760, 0.1310)  # published, Ø75 mm vertical, μ = 0.7
PAPER_STIFFNESS_NM_PER_DEG = (0.0096, 0.0056, 0.0042, 0.0053)  # published spring table
# Among torque-optimal solutions prefer the least total normal force (Nm of objective per N):
# where the chain can jam itself, the normal forces would otherwise be arbitrary.
_NORMAL_TIEBREAK = 1e-6
#: Grip condition: the least wall normal force each module must keep (N, `solve`/`solve_sea`).
MIN_NORMAL_N = 0.5
#: SEA setpoints stay below this fraction of the joint torque limit (room for the torque loop's
#: overshoot below the fault trip at the limit).
SEA_HEADROOM = 0.9


@dataclass(frozen=True)
class PipeCase:
    """A straight pipe: diameter (m), friction coefficient, incline and robot roll (deg).

    ``incline_deg`` 90 = vertical (module 1 on top), 0 = horizontal; ``roll_deg`` is the robot's
    roll about the pipe axis, 0 = module 2's wall B at the bottom of a sloped pipe.
    """

    diameter_m: float
    mu: float
    incline_deg: float = 90.0
    roll_deg: float = 0.0


def gravity_xy(params: RobotParams, case: PipeCase) -> tuple[float, float]:
    """In-plane gravity (m/s²): −g (cos α cos φ x̂ + sin α ŷ).

    The out-of-plane part g cos α sin φ is neglected (it would press the chain sideways).
    """
    alpha, phi = math.radians(case.incline_deg), math.radians(case.roll_deg)
    g = params.gravity_mps2
    return (-g * math.cos(alpha) * math.cos(phi), -g * math.sin(alpha))


def check_case(case: PipeCase) -> None:
    """Validate the case's friction and angles (the diameter is checked by `chain`).

    Raises:
        GeometryError: μ ≤ 0 or not finite, or a non-finite angle.
    """
    require("mu", case.mu, math.isfinite(case.mu) and case.mu > 0, "> 0")
    for name in ("incline_deg", "roll_deg"):
        value = getattr(case, name)
        require(name, value, math.isfinite(value), "finite")


def check_margin(margin: float) -> None:
    """Raises ValueError unless the torque safety factor is finite and ≥ 1."""
    if not (math.isfinite(margin) and margin >= 1.0):
        raise ValueError(f"margin = {margin:g}: must be >= 1")


@dataclass(frozen=True, eq=False)
class LinearProgram:
    """The LP of one geometry (`linear_program`); μ only enters the friction rows
    ``ub_f + μ ub_n``.

    LP variables: [F (3), N (n_normal), τ+ (4), τ− (4), R (rest)], τ = τ+ − τ−; the public
    x of `freebody_system`/`paper_system` drops the split.
    """

    model: str
    chain: Chain
    preload_only: bool
    a_eq: np.ndarray
    b_eq: np.ndarray
    n_normal: int
    lp_a_eq: np.ndarray
    ub_f: np.ndarray
    ub_n: np.ndarray
    cost: np.ndarray
    axial_gravity: float

    def traction_bounds(self, traction_n: float, grip: bool) -> tuple[float, float]:
        """Bounds of each Fi (N): ±``traction_n``; with ``grip`` only in the sense that
        carries the axial weight (no crawler pushes against it: opposed crawler forces that
        jam the chain are not what velocity-synchronised drives deliver)."""
        if grip and self.axial_gravity < 0.0:
            return 0.0, traction_n
        if grip and self.axial_gravity > 0.0:
            return -traction_n, 0.0
        return -traction_n, traction_n

    @property
    def col_tau(self) -> int:
        """Index of τ1 in the public x (after F1..3 and the normal forces)."""
        return N_MODULES + self.n_normal

    def optimum(
        self,
        mu: float,
        traction_n: float,
        torque_bound_nm: float,
        fixed_torques: Sequence[float | None] | None = None,
        min_normal_n: float = 0.0,
    ) -> np.ndarray | None:
        """The optimal public x at friction ``mu``, or None when infeasible.

        ``traction_n`` bounds each |Fi| (N), ``torque_bound_nm`` each free |τj| (Nm);
        ``fixed_torques`` (τ1..τ4, Nm, None = free) fixes those torques. ``min_normal_n`` > 0
        is the grip condition: every module keeps ΣNi ≥ it (N) and no crawler force opposes
        the axial weight (`traction_bounds`).

        Raises:
            RuntimeError: HiGHS failed other than by infeasibility.
        """
        n_var = self.lp_a_eq.shape[1]
        col_tau = self.col_tau
        bounds = np.empty((n_var, 2))
        bounds[:, 0], bounds[:, 1] = -np.inf, np.inf
        bounds[:N_MODULES] = self.traction_bounds(traction_n, min_normal_n > 0.0)
        bounds[N_MODULES:col_tau] = (0.0, np.inf)
        bounds[col_tau : col_tau + 2 * N_JOINTS] = (0.0, torque_bound_nm)
        if self.preload_only:
            bounds[col_tau + N_JOINTS : col_tau + 2 * N_JOINTS, 1] = 0.0
        for j, tau in enumerate(fixed_torques or ()):
            if tau is not None:
                bounds[col_tau + j] = max(tau, 0.0)
                bounds[col_tau + N_JOINTS + j] = max(-tau, 0.0)
        res = linprog(
            self.cost,
            A_ub=np.vstack([self.ub_f + mu * self.ub_n, self.ub_n[::2]]),
            b_ub=np.concatenate([np.zeros(2 * N_MODULES), np.full(N_MODULES, -min_normal_n)]),
            A_eq=self.lp_a_eq,
            b_eq=self.b_eq,
            bounds=bounds,
            method="highs",
        )
        if res.status == 2:
            return None
        if res.status != 0:
            raise RuntimeError(f"HiGHS failed: {res.message}")
        z = res.x
        tau = z[col_tau : col_tau + N_JOINTS] - z[col_tau + N_JOINTS : col_tau + 2 * N_JOINTS]
        return np.concatenate([z[:col_tau], tau, z[col_tau + 2 * N_JOINTS :]])


def linear_program(
    params: RobotParams, case: PipeCase, model: str, preload_only: bool
) -> LinearProgram:
    """The LP of ``case``'s geometry with ``model``'s equilibrium rows (``case.mu`` unused);
    the last `PROGRAM_CACHE` geometries are kept (an online scheduler re-solves the same pipe).

    Raises:
        GeometryError: see `chain` and `check_case`.
        ValueError: unknown model, or a non-vertical case for the paper model.
    """
    check_case(case)
    return _program(params, replace(case, mu=1.0), model, preload_only)


PROGRAM_CACHE = 64


@lru_cache(maxsize=PROGRAM_CACHE)
def _program(params: RobotParams, case: PipeCase, model: str, preload_only: bool) -> LinearProgram:
    ch = chain(params, case.diameter_m)
    gravity = gravity_xy(params, case)
    if model == "freebody":
        a, b = freebody_system(params, ch, gravity)
    elif model == "paper":
        if not math.isclose(case.incline_deg, 90.0):
            raise ValueError(
                f"incline_deg = {case.incline_deg:g}: the paper model is vertical-only (90); "
                "use model='freebody'"
            )
        a, b = paper_system(params, ch)
    else:
        raise ValueError(f"model = {model!r}: must be one of {', '.join(MODELS)}")
    n_react = 2 * N_JOINTS if model == "freebody" else 0
    n_normal = a.shape[1] - N_MODULES - N_JOINTS - n_react
    col_tau = N_MODULES + n_normal
    a_tau = a[:, col_tau : col_tau + N_JOINTS]
    lp_a_eq = np.hstack([a[:, :col_tau], a_tau, -a_tau, a[:, col_tau + N_JOINTS :]])
    n_var = lp_a_eq.shape[1]
    per_module = n_normal // N_MODULES
    ub_f = np.zeros((2 * N_MODULES, n_var))
    ub_n = np.zeros_like(ub_f)
    for i in range(N_MODULES):
        normals = slice(N_MODULES + per_module * i, N_MODULES + per_module * (i + 1))
        for r, sign in ((2 * i, 1.0), (2 * i + 1, -1.0)):  # ±Fi − μ ΣNi ≤ 0
            ub_f[r, i] = sign
            ub_n[r, normals] = -1.0
    cost = np.zeros(n_var)
    cost[N_MODULES:col_tau] = _NORMAL_TIEBREAK
    cost[col_tau : col_tau + 2 * N_JOINTS] = 1.0
    axial = gravity[1] if abs(gravity[1]) > 1e-9 else 0.0
    for array in (a, b, lp_a_eq, ub_f, ub_n, cost):
        array.flags.writeable = False  # shared by the cache
    return LinearProgram(model, ch, preload_only, a, b, n_normal, lp_a_eq, ub_f, ub_n, cost, axial)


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
