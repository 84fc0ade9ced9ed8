"""Quasi-static joint-torque optimiser of the OmniCrawler chain in a straight pipe.

Pure numpy + scipy (no rclpy). The paper's problem: find the joint torques τ1..τ4 (Nm) of
minimal Σ|τj| that hold the three-module chain (module 1 – link 1 – module 2 – link 2 –
module 3, joints J1..J4) braced across a pipe of diameter D without slip::

    min Σ|τj|   s.t.   A x = b (equilibrium),   |Fi| ≤ μ Ni,   |Fi| ≤ 2 τmax/(d/2),   |τj| ≤ τJ

solved with HiGHS (`scipy.optimize.linprog`). Fi is the axial wall (crawler) force of module i,
Ni its wall normal force, τJ the joint torque limit (``springs.joint_torque_limit_nm``). By
default every τj is also kept in the preload sense (τj ≥ 0, ``preload_only``), the only sense
a spring with the configured free angles can push. Ties between torque-optimal solutions are
broken toward the least total normal force.

Models (``model=``):

* ``"freebody"`` (default): a consistent planar free-body model, any incline and roll
  (`freebody_system`).
* ``"paper"``: the seven equality rows exactly as printed in the paper, typos included
  (`paper_system`); vertical pipe only.

Frame: x across the pipe toward wall A (x = +D/2, touched by modules 1 and 3; module 2 touches
wall B at x = −D/2), y along the pipe axis toward module 1 (up in a vertical pipe), moments
positive counter-clockwise (about +z = x × y).

Torque sign convention: τj is the moment exerted by the body above joint j on the body below it
(module 1 is the top body; J1 joins module 1/link 1, J2 link 1/module 2, J3 module 2/link 2, J4
link 2/module 3). In this frame positive τj is the preload sense of the paper's springs: J2/J3
open the zig-zag (turn the links toward the horizontal, pressing the modules apart), J1/J4 turn
the end modules' free ends onto wall A. Checked with the LP: in a level pipe every τj > 0
(τ1 = τ4 = the cantilever moment of an end module); in a vertical pipe the free-sign optimum has
τ1 = 0 and τ4 < 0 (the crawler force on wall A already wedges module 3's free end into the
wall), which a spring cannot deliver, hence ``preload_only``.

Stiffness (paper, τi = k (θi − θi_initial)): the wind-up of joint j is θ_link(j) − free_j with
θ_link = (θ1, θ2, θ2, θ1) and free = ``springs.free_angle_deg`` = (90, 0, 0, 90) deg, so
k = τ/Δθ in Nm/deg.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from scipy.optimize import linprog

from crawler_model.config import RobotParams

MODELS: tuple[str, ...] = ("freebody", "paper")
PAPER_TORQUES_NM = (0.2359, 0.3683, 0.2760, 0.1310)  # published, Ø75 mm vertical, μ = 0.7
PAPER_STIFFNESS_NM_PER_DEG = (0.0096, 0.0056, 0.0042, 0.0053)  # published spring table
MU_SEARCH_MAX = 5.0  # the infeasibility diagnosis searches μ up to this (or 2× the given μ)
TORQUE_SEARCH_FACTOR = 1000.0  # ... and torque limits up to this multiple of the given ones
_REL_TOL = 1e-4  # relative bracket width of the bisections
# Among torque-optimal solutions prefer the least total normal force (Nm of objective per N):
# where the chain can jam itself, the normal forces would otherwise be arbitrary.
_NORMAL_TIEBREAK = 1e-6
_N_MODULES = 3
_N_JOINTS = 4


class GeometryError(ValueError):
    """Impossible robot or pipe parameters; the message names the parameter and its valid range."""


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


@dataclass(frozen=True, eq=False)
class Chain:
    """Planar posture of the chain in the pipe (m); frame as in the module docstring.

    ``joints[j]`` is Jj+1 [x, y] on the module axes; ``module_ends[i]`` the [top, bottom] axis
    points of module i+1; ``wall_x[i]`` the x of its wall contact line. The bottom of module 3 is
    at y = 0.
    """

    diameter_m: float
    theta_rad: tuple[float, float]  # θ1, θ2: the paper's link angles from the horizontal
    offset_m: float  # c = (D − d)/2, |x| of the module axes
    span_m: float  # h = sqrt(L² − (2c)²), axial span of a link
    joints: np.ndarray  # (4, 2)
    module_ends: np.ndarray  # (3, 2, 2)
    wall_x: tuple[float, float, float]

    @property
    def theta_deg(self) -> tuple[float, float]:
        """θ1, θ2 in degrees."""
        return (math.degrees(self.theta_rad[0]), math.degrees(self.theta_rad[1]))


def _require(name: str, value: float, ok: bool, valid: str) -> None:
    if not ok:
        raise GeometryError(f"{name} = {value:g}: must be {valid}")


def check_params(params: RobotParams) -> None:
    """Validate the robot parameters the statics use.

    Raises:
        GeometryError: naming the first bad field and its valid range.
    """
    for name in (
        "gravity_mps2",
        "module_length_m",
        "module_diameter_m",
        "link_length_m",
        "saturation_torque_nm",
        "sprocket_radius_m",
        "joint_torque_limit_nm",
        "motors_per_module",
    ):
        value = getattr(params, name)
        _require(name, value, math.isfinite(value) and value > 0, "> 0")
    for name in ("module_mass_kg", "link_mass_kg"):
        value = getattr(params, name)
        _require(name, value, math.isfinite(value) and value >= 0, ">= 0")
    _require("module_count", params.module_count, params.module_count == _N_MODULES, "3")
    _require("link_count", params.link_count, params.link_count == _N_MODULES - 1, "2")


def chain(params: RobotParams, diameter_m: float) -> Chain:
    """The in-pipe posture: θ1 = π − acos((D−d)/L), θ2 = acos((D−d)/L) and the joint positions.

    Raises:
        GeometryError: bad robot parameters, or D outside (d, d + L).
    """
    check_params(params)
    d, length, link = params.module_diameter_m, params.module_length_m, params.link_length_m
    _require(
        "diameter_m",
        diameter_m,
        math.isfinite(diameter_m) and d < diameter_m < d + link,
        f"in (d, d + L) = ({d:g}, {d + link:g}) m "
        f"(module_diameter_m = {d:g} m, link_length_m = {link:g} m)",
    )
    theta2 = math.acos((diameter_m - d) / link)
    c = (diameter_m - d) / 2.0
    h = math.sqrt(link**2 - (2.0 * c) ** 2)
    # J1..J4 from the top: module 1 at +c, module 2 at −c, module 3 at +c.
    joints = np.array(
        [[c, 2 * length + 2 * h], [-c, 2 * length + h], [-c, length + h], [c, length]]
    )
    module_ends = np.array(
        [
            [[c, 3 * length + 2 * h], joints[0]],
            [joints[1], joints[2]],
            [joints[3], [c, 0.0]],
        ]
    )
    wall = diameter_m / 2.0
    return Chain(
        diameter_m=diameter_m,
        theta_rad=(math.pi - theta2, theta2),
        offset_m=c,
        span_m=h,
        joints=joints,
        module_ends=module_ends,
        wall_x=(wall, -wall, wall),
    )


def theta_deg(params: RobotParams, diameter_m: float) -> tuple[float, float]:
    """θ1, θ2 (deg) for pipe diameter ``diameter_m`` (m); 114.6°, 65.4° for Ø75 mm.

    Raises:
        GeometryError: see `chain`.
    """
    return chain(params, diameter_m).theta_deg


def windup_deg(params: RobotParams, diameter_m: float) -> tuple[float, float, float, float]:
    """Spring wind-up Δθj = θ_link(j) − free_angle_deg[j] (deg), θ_link = (θ1, θ2, θ2, θ1).

    Raises:
        GeometryError: see `chain`.
    """
    t1, t2 = theta_deg(params, diameter_m)
    w = [a - f for a, f in zip((t1, t2, t2, t1), params.free_angle_deg, strict=True)]
    return (w[0], w[1], w[2], w[3])


def _nonzero_windup(params: RobotParams, diameter_m: float) -> tuple[float, ...]:
    windup = windup_deg(params, diameter_m)
    for j, w in enumerate(windup):
        _require(f"free_angle_deg[{j}] (wind-up of J{j + 1})", w, abs(w) > 1e-9, "≠ 0 deg")
    return windup


def _check_torques(torques: Sequence[float]) -> list[float]:
    tau = [float(t) for t in torques]
    if len(tau) != _N_JOINTS or not all(math.isfinite(t) for t in tau):
        raise ValueError(f"torques: need 4 finite values in Nm, got {list(torques)}")
    return tau


def stiffness_from_torques(
    params: RobotParams, diameter_m: float, torques: Sequence[float]
) -> tuple[float, float, float, float]:
    """Spring constants kj = τj / Δθj (Nm/deg) from joint torques τ1..τ4 (Nm).

    Raises:
        GeometryError: see `chain`; or a wind-up of 0 (check ``springs.free_angle_deg``).
        ValueError: not four finite torques.
    """
    k = [
        t / w
        for t, w in zip(_check_torques(torques), _nonzero_windup(params, diameter_m), strict=True)
    ]
    return (k[0], k[1], k[2], k[3])


def gravity_xy(params: RobotParams, case: PipeCase) -> tuple[float, float]:
    """In-plane gravity (m/s²): −g (cos α cos φ x̂ + sin α ŷ).

    The out-of-plane part g cos α sin φ is neglected (it would press the chain sideways).
    """
    alpha, phi = math.radians(case.incline_deg), math.radians(case.roll_deg)
    g = params.gravity_mps2
    return (-g * math.cos(alpha) * math.cos(phi), -g * math.sin(alpha))


def freebody_system(
    params: RobotParams, ch: Chain, gravity: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium A x = b of the five bodies (15 rows: Σfx, Σfy, Σmz about the body centre).

    x = [F1..3 (N), N1top, N1bot, N2top, N2bot, N3top, N3bot (N), τ1..4 (Nm),
    R1x, R1y, ..., R4x, R4y (N)]. Fi acts along +y on the wall line x = wall_x[i]; the line
    contact of module i is modelled by its two ends, normal forces ≥ 0 pointing away from the
    wall; Rj is the force of the body above joint j on the body below it (the body above gets −Rj)
    and τj its moment (sign convention in the module docstring). Bodies b0..b4 = module 1, link 1,
    module 2, link 2, module 3; weights act at the body centres.
    """
    n_f, n_n = _N_MODULES, 2 * _N_MODULES
    col_tau = n_f + n_n
    col_r = col_tau + _N_JOINTS
    a = np.zeros((15, col_r + 2 * _N_JOINTS))
    b = np.zeros(15)
    bodies = [ch.module_ends[0], ch.joints[0:2], ch.module_ends[1], ch.joints[2:4]]
    centres = [np.mean(ends, axis=0) for ends in [*bodies, ch.module_ends[2]]]

    def load(body: int, col: int, point: np.ndarray, fx: float, fy: float) -> None:
        rx, ry = point - centres[body]
        a[3 * body : 3 * body + 3, col] += (fx, fy, rx * fy - ry * fx)

    for i in range(_N_MODULES):
        body, wall = 2 * i, ch.wall_x[i]
        top, bottom = ch.module_ends[i]
        load(body, i, np.array([wall, top[1]]), 0.0, 1.0)
        away = -math.copysign(1.0, wall)
        load(body, n_f + 2 * i, np.array([wall, top[1]]), away, 0.0)
        load(body, n_f + 2 * i + 1, np.array([wall, bottom[1]]), away, 0.0)
    for j in range(_N_JOINTS):
        above, below, point = j, j + 1, ch.joints[j]
        a[3 * above + 2, col_tau + j] -= 1.0
        a[3 * below + 2, col_tau + j] += 1.0
        for axis in range(2):
            fx, fy = (1.0, 0.0) if axis == 0 else (0.0, 1.0)
            load(below, col_r + 2 * j + axis, point, fx, fy)
            load(above, col_r + 2 * j + axis, point, -fx, -fy)
    gx, gy = gravity
    for body in range(5):
        mass = params.module_mass_kg if body % 2 == 0 else params.link_mass_kg
        b[3 * body : 3 * body + 2] = (-mass * gx, -mass * gy)
    return a, b


def paper_system(params: RobotParams, ch: Chain) -> tuple[np.ndarray, np.ndarray]:
    """The paper's seven equality rows, exactly as printed; x = [F1..3, N1..3 (N), τ1..4 (Nm)].

    Rows: Σfx: N1 − N2 + N3 = 0; Σfy: F1 + F2 + F3 − 3 wm − 2 wl = 0;
    MJ1: F1 d/2 + N1 l/2 − τ1 = 0;
    MJ2: F1 L cosθ1 + N1 L sinθ1 − wm L cosθ1 − wl L/2 cosθ1 + τ1 − τ2 = 0;
    MJ3: −F2 d/2 + N1 l − N1 l/2 + τ2 − τ3 = 0;
    MJ4: −F1 L cosθ2 + N1 L sinθ2 − F2 L cosθ2 − N2 L sinθ2 + (2 wm + wl) L cosθ2
    + wl L/2 cosθ2 + τ3 − τ4 = 0 and N3 l/2 − F3 d/2 − τ4 = 0 (w = m g; l1 = l2 = l3 = l,
    L1 = L2 = L; θ1, θ2 = link angles from the horizontal).

    Suspected typos (kept here on purpose; derivation in docs/statics.md):

    1. MJ3 uses N1 twice: the moment of module 2's own normal force must be N2·l2/2, not
       N1·l2/2 (N1·l1 is module 1's thrust carried through J2, whose arm is l2; l1 = l2).
    2. MJ2 has the sign of its cosθ1 terms (F1, wm1, wl1) flipped against its N1 term and the
       torque signs of the other rows: it holds with cos(π − θ1) = cosθ2 (link 1 drawn at the
       angle of link 2), so as printed MJ2 and MJ4 give the mirror-image links the same arms.

    With both fixed, the seven rows are exactly the free-body model with one normal force at
    each module's centre (same solution space; test_statics.py checks it). Not typos but
    modelling limits: 3. that centre contact (a line contact can carry its resultant anywhere
    between the module's ends), 4. vertical pipe only, 5. the traction limit printed without
    its left side ("≤ 2τmax/(d/2)") and the one-sided no-slip Fi ≤ μNi; both are applied to |Fi|
    here (the optimum does not change: all Fi come out positive).
    """
    g = params.gravity_mps2
    wm, wl = params.module_mass_kg * g, params.link_mass_kg * g
    d, lm, lk = params.module_diameter_m, params.module_length_m, params.link_length_m  # d, l, L
    c1, s1 = math.cos(ch.theta_rad[0]), math.sin(ch.theta_rad[0])
    c2, s2 = math.cos(ch.theta_rad[1]), math.sin(ch.theta_rad[1])
    f1, f2, f3, n1, n2, n3, t1, t2, t3, t4 = range(10)
    a = np.zeros((7, 10))
    b = np.zeros(7)
    rows: list[tuple[dict[int, float], float]] = [
        ({n1: 1.0, n2: -1.0, n3: 1.0}, 0.0),
        ({f1: 1.0, f2: 1.0, f3: 1.0}, 3 * wm + 2 * wl),
        ({f1: d / 2, n1: lm / 2, t1: -1.0}, 0.0),
        ({f1: lk * c1, n1: lk * s1, t1: 1.0, t2: -1.0}, wm * lk * c1 + wl * lk / 2 * c1),
        ({f2: -d / 2, n1: lm - lm / 2, t2: 1.0, t3: -1.0}, 0.0),
        (
            {f1: -lk * c2, n1: lk * s2, f2: -lk * c2, n2: -lk * s2, t3: 1.0, t4: -1.0},
            -(2 * wm + wl) * lk * c2 - wl * lk / 2 * c2,
        ),
        ({n3: lm / 2, f3: -d / 2, t4: -1.0}, 0.0),
    ]
    for r, (coefficients, rhs) in enumerate(rows):
        for col, value in coefficients.items():
            a[r, col] = value
        b[r] = rhs
    return a, b


@dataclass(frozen=True, eq=False)
class _Program:
    """The LP of one geometry; μ only enters the friction rows ``ub_f + μ ub_n``.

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


def _program(params: RobotParams, case: PipeCase, model: str, preload_only: bool) -> _Program:
    _check_case(case)
    ch = chain(params, case.diameter_m)
    if model == "freebody":
        a, b = freebody_system(params, ch, gravity_xy(params, case))
    elif model == "paper":
        if not math.isclose(case.incline_deg, 90.0):
            raise ValueError(
                f"incline_deg = {case.incline_deg:g}: the paper model is vertical-only (90); "
                "use model='freebody'"
            )
        a, b = paper_system(params, ch)
    else:
        raise ValueError(f"model = {model!r}: must be one of {', '.join(MODELS)}")
    n_react = 2 * _N_JOINTS if model == "freebody" else 0
    n_normal = a.shape[1] - _N_MODULES - _N_JOINTS - n_react
    col_tau = _N_MODULES + n_normal
    a_tau = a[:, col_tau : col_tau + _N_JOINTS]
    lp_a_eq = np.hstack([a[:, :col_tau], a_tau, -a_tau, a[:, col_tau + _N_JOINTS :]])
    n_var = lp_a_eq.shape[1]
    per_module = n_normal // _N_MODULES
    ub_f = np.zeros((2 * _N_MODULES, n_var))
    ub_n = np.zeros_like(ub_f)
    for i in range(_N_MODULES):
        normals = slice(_N_MODULES + per_module * i, _N_MODULES + per_module * (i + 1))
        for r, sign in ((2 * i, 1.0), (2 * i + 1, -1.0)):  # ±Fi − μ ΣNi ≤ 0
            ub_f[r, i] = sign
            ub_n[r, normals] = -1.0
    cost = np.zeros(n_var)
    cost[_N_MODULES:col_tau] = _NORMAL_TIEBREAK
    cost[col_tau : col_tau + 2 * _N_JOINTS] = 1.0
    return _Program(model, ch, preload_only, a, b, n_normal, lp_a_eq, ub_f, ub_n, cost)


def _check_case(case: PipeCase) -> None:
    _require("mu", case.mu, math.isfinite(case.mu) and case.mu > 0, "> 0")
    for name in ("incline_deg", "roll_deg"):
        value = getattr(case, name)
        _require(name, value, math.isfinite(value), "finite")


def check_margin(margin: float) -> None:
    """Raises ValueError unless the torque safety factor is finite and ≥ 1."""
    if not (math.isfinite(margin) and margin >= 1.0):
        raise ValueError(f"margin = {margin:g}: must be >= 1")


def _lp(
    prog: _Program,
    mu: float,
    traction_n: float,
    torque_bound_nm: float,
    fixed_torques: Sequence[float] | None = None,
) -> np.ndarray | None:
    """Optimal public x, or None when infeasible."""
    n_var = prog.lp_a_eq.shape[1]
    col_tau = _N_MODULES + prog.n_normal
    bounds = np.empty((n_var, 2))
    bounds[:, 0], bounds[:, 1] = -np.inf, np.inf
    bounds[:_N_MODULES] = (-traction_n, traction_n)
    bounds[_N_MODULES:col_tau] = (0.0, np.inf)
    split = slice(col_tau, col_tau + 2 * _N_JOINTS)
    if fixed_torques is None:
        bounds[split] = (0.0, torque_bound_nm)
        if prog.preload_only:
            bounds[col_tau + _N_JOINTS : col_tau + 2 * _N_JOINTS, 1] = 0.0
    else:
        tau = np.asarray(fixed_torques, dtype=float)
        fixed = np.concatenate([np.maximum(tau, 0.0), np.maximum(-tau, 0.0)])
        bounds[split, 0] = bounds[split, 1] = fixed
    res = linprog(
        prog.cost,
        A_ub=prog.ub_f + mu * prog.ub_n,
        b_ub=np.zeros(2 * _N_MODULES),
        A_eq=prog.lp_a_eq,
        b_eq=prog.b_eq,
        bounds=bounds,
        method="highs",
    )
    if res.status == 2:
        return None
    if res.status != 0:
        raise RuntimeError(f"HiGHS failed: {res.message}")
    z = res.x
    tau = z[col_tau : col_tau + _N_JOINTS] - z[col_tau + _N_JOINTS : col_tau + 2 * _N_JOINTS]
    return np.concatenate([z[:col_tau], tau, z[col_tau + 2 * _N_JOINTS :]])


def _threshold(feasible: Callable[[float], bool], lo: float, hi: float) -> float | None:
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


def _diagnose(prog: _Program, params: RobotParams, case: PipeCase, margin: float) -> str:
    """The one-line "infeasible: needs μ ≥ X or τmax ≥ Y" message (bisection on each knob)."""
    traction, bound = params.traction_limit_n, params.joint_torque_limit_nm / margin
    mu_cap = max(MU_SEARCH_MAX, 2.0 * case.mu)
    mu = _threshold(lambda m: _lp(prog, m, traction, bound) is not None, case.mu, mu_cap)
    tmax = params.saturation_torque_nm
    drive = _threshold(
        lambda t: (
            _lp(prog, case.mu, replace(params, saturation_torque_nm=t).traction_limit_n, bound)
            is not None
        ),
        tmax,
        tmax * TORQUE_SEARCH_FACTOR,
    )
    needs = [f"μ ≥ {_ceil3(mu)}"] if mu is not None else []
    if drive is not None:
        needs.append(f"drive-motor τmax ≥ {_ceil3(drive)} Nm")
    else:
        limit = params.joint_torque_limit_nm
        joint = _threshold(
            lambda t: _lp(prog, case.mu, traction, t / margin) is not None,
            limit,
            limit * TORQUE_SEARCH_FACTOR,
        )
        if joint is not None:
            needs.append(
                f"joint torque limit ≥ {_ceil3(joint)} Nm (a larger drive-motor τmax does not help)"
            )
    if not needs:
        return f"infeasible: no μ ≤ {mu_cap:g} and no torque limit restores equilibrium"
    return "infeasible: needs " + " or ".join(needs)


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
    prog: _Program, params: RobotParams, case: PipeCase, margin: float, x: np.ndarray
) -> StaticsResult:
    col_tau = _N_MODULES + prog.n_normal
    normals = x[_N_MODULES:col_tau].reshape(_N_MODULES, -1)
    torques = margin * x[col_tau : col_tau + _N_JOINTS]
    freebody = prog.model == "freebody"
    return StaticsResult(
        model=prog.model,
        feasible=True,
        message="ok",
        case=case,
        margin=margin,
        theta_deg=prog.chain.theta_deg,
        windup_deg=windup_deg(params, case.diameter_m),
        friction_n=_floats(x[:_N_MODULES]),
        normal_n=_floats(normals.sum(axis=1)),
        normal_ends_n=_pairs(normals) if freebody else None,
        torque_nm=_floats(torques),
        stiffness_nm_per_deg=stiffness_from_torques(params, case.diameter_m, torques),
        joint_force_n=_pairs(x[col_tau + _N_JOINTS :]) if freebody else None,
        residual=float(np.max(np.abs(prog.a_eq @ x - prog.b_eq))),
        x=_floats(x),
    )


def solve(
    params: RobotParams,
    case: PipeCase,
    model: str = "freebody",
    margin: float = 1.0,
    preload_only: bool = True,
) -> StaticsResult:
    """Minimal-Σ|τ| joint torques that hold the chain in ``case`` (see the module docstring).

    ``margin`` (≥ 1) multiplies the optimal torques: the optimum itself sits on the slip limit.
    The joint torque limit applies to the multiplied torques. ``preload_only`` restricts every
    τj to the preload sense (τj ≥ 0), the only sense a spring with the configured free angles
    can push; False lets the LP pick either sign, as printed in the paper. An infeasible design
    returns ``feasible=False`` and the message "infeasible: needs μ ≥ X or ... ≥ Y Nm".

    Raises:
        GeometryError: impossible robot or pipe parameters (incl. μ ≤ 0).
        ValueError: unknown model, margin < 1, or a non-vertical case for the paper model.
    """
    check_margin(margin)
    prog = _program(params, case, model, preload_only)
    x = _lp(prog, case.mu, params.traction_limit_n, params.joint_torque_limit_nm / margin)
    if x is not None:
        return _result(prog, params, case, margin, x)
    return StaticsResult(
        model=model,
        feasible=False,
        message=_diagnose(prog, params, case, margin),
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
    tau = _check_torques(torques)
    case = PipeCase(diameter_m, 1.0, incline_deg, roll_deg)
    prog = _program(params, case, model, preload_only=False)

    def holds(mu: float) -> bool:
        return _lp(prog, mu, params.traction_limit_n, np.inf, tau) is not None

    return _threshold(holds, 0.0, MU_SEARCH_MAX)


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
) -> Sweep:
    """`solve` at every (D, μ) pair (no infeasibility diagnosis); the equality system is built
    once per diameter.

    Raises:
        GeometryError, ValueError: as `solve`, for any grid point.
    """
    check_margin(margin)
    d_arr, mu_arr = np.asarray(diameters, dtype=float), np.asarray(mus, dtype=float)
    for mu in mu_arr:
        _check_case(PipeCase(math.nan, float(mu), incline_deg, roll_deg))
    shape = (d_arr.size, mu_arr.size)
    friction = np.full((*shape, _N_MODULES), np.nan)
    normal = np.full_like(friction, np.nan)
    torque = np.full((*shape, _N_JOINTS), np.nan)
    bound = params.joint_torque_limit_nm / margin
    for i, diameter in enumerate(d_arr):
        case = PipeCase(float(diameter), 1.0, incline_deg, roll_deg)
        prog = _program(params, case, model, preload_only)
        col_tau = _N_MODULES + prog.n_normal
        for k, mu in enumerate(mu_arr):
            x = _lp(prog, float(mu), params.traction_limit_n, bound)
            if x is not None:
                friction[i, k] = x[:_N_MODULES]
                normal[i, k] = x[_N_MODULES:col_tau].reshape(_N_MODULES, -1).sum(axis=1)
                torque[i, k] = margin * x[col_tau : col_tau + _N_JOINTS]
    windup = np.array([_nonzero_windup(params, float(diameter)) for diameter in d_arr])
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
        stiffness_nm_per_deg=torque / windup.reshape(-1, 1, _N_JOINTS),
    )
