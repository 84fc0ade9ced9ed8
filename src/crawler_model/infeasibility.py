"""Why a statics LP is infeasible (pure): the bisections behind the one-line
"infeasible: needs μ ≥ X or ... ≥ Y Nm" message of `crawler_model.statics`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from crawler_model.config import RobotParams

MU_SEARCH_MAX = 5.0  # the infeasibility diagnosis searches μ up to this (or 2× the given μ)
TORQUE_SEARCH_FACTOR = 1000.0  # ... and torque limits up to this multiple of the given ones
_REL_TOL = 1e-4  # relative bracket width of the bisections


def threshold(feasible: Callable[[float], bool], lo: float, hi: float) -> float | None:
    """Smallest value in (lo, hi] where a monotone `feasible` holds (bisection), else None."""
    if hi <= lo or not feasible(hi):
        return None
    while hi - lo > _REL_TOL * hi:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _ceil3(value: float) -> str:
    return f"{math.ceil(value * 1000.0) / 1000.0:.3f}"


#: One LP attempt of a diagnosis: (μ, traction limit N, joint torque bound Nm) -> feasible.
Attempt = Callable[[float, float, float], bool]


def diagnose(attempt: Attempt, params: RobotParams, mu: float, bound_nm: float) -> str:
    """The one-line "infeasible: needs μ ≥ X or τmax ≥ Y" message (bisection on each knob;
    ``bound_nm`` is the joint torque bound of the failed attempt)."""
    traction, limit = params.traction_limit_n, params.joint_torque_limit_nm
    scale = bound_nm / limit  # the bound as a fraction of the joint torque limit (1/margin)
    mu_cap = max(MU_SEARCH_MAX, 2.0 * mu)
    needed_mu = threshold(lambda m: attempt(m, traction, bound_nm), mu, mu_cap)
    tmax = params.saturation_torque_nm
    drive = threshold(
        lambda t: attempt(mu, replace(params, saturation_torque_nm=t).traction_limit_n, bound_nm),
        tmax,
        tmax * TORQUE_SEARCH_FACTOR,
    )
    needs = [f"μ ≥ {_ceil3(needed_mu)}"] if needed_mu is not None else []
    if drive is not None:
        needs.append(f"drive-motor τmax ≥ {_ceil3(drive)} Nm")
    else:
        joint = threshold(
            lambda t: attempt(mu, traction, t * scale), limit, limit * TORQUE_SEARCH_FACTOR
        )
        if joint is not None:
            needs.append(
                f"joint torque limit ≥ {_ceil3(joint)} Nm (a larger drive-motor τmax does not help)"
            )
    if not needs:
        return f"infeasible: no μ ≤ {mu_cap:g} and no torque limit restores equilibrium"
    return "infeasible: needs " + " or ".join(needs)
