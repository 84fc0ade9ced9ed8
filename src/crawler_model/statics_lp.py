"""The linear program of `crawler_model.statics` (pure numpy + scipy, no rclpy): a straight
pipe case (`PipeCase`), the LP of its geometry (`linear_program`, `LinearProgram`: equilibrium
rows of `crawler_model.equilibrium`, friction, motor and joint-torque rows) and its optimum
(`LinearProgram.optimum`, HiGHS). `crawler_model.statics` solves and reports it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from scipy.optimize import linprog

from crawler_model.config import RobotParams
from crawler_model.equilibrium import freebody_system, paper_system
from crawler_model.geometry import N_JOINTS, N_MODULES, Chain, chain, require

MODELS: tuple[str, ...] = ("freebody", "paper")
# Among torque-optimal solutions prefer the least total normal force (Nm of objective per N):
# where the chain can jam itself, the normal forces would otherwise be arbitrary.
_NORMAL_TIEBREAK = 1e-6
#: Grip condition: the least wall normal force each module must keep (N, `solve`/`solve_sea`).
MIN_NORMAL_N = 0.5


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
