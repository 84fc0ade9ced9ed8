"""The two equilibrium models of the braced chain: equality systems A x = b over the wall forces,
normal forces and joint torques.

Pure numpy (no rclpy); frame and posture in `crawler_model.geometry`.

* `freebody_system`: a consistent planar free-body model, any incline and roll.
* `paper_system`: the seven equality rows exactly as printed in the paper, typos included;
  vertical pipe only.

Torque sign convention: τj is the moment exerted by the body above joint j on the body below it
(module 1 is the top body; J1 joins module 1/link 1, J2 link 1/module 2, J3 module 2/link 2, J4
link 2/module 3). In this frame positive τj is the preload sense of the paper's springs: J2/J3
open the zig-zag (turn the links toward the horizontal, pressing the modules apart), J1/J4 turn
the end modules' free ends onto wall A.
"""

from __future__ import annotations

import math

import numpy as np

from crawler_model.config import RobotParams
from crawler_model.geometry import N_JOINTS, N_MODULES, Chain


def freebody_system(
    params: RobotParams, ch: Chain, gravity: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium A x = b of the five bodies (15 rows: Σfx, Σfy, Σmz about the body centre).

    x = [F1..3 (N), N1top, N1bot, N2top, N2bot, N3top, N3bot (N), τ1..4 (Nm),
    R1x, R1y, ..., R4x, R4y (N)]. Fi acts along +y on the wall line x = wall_x[i]; the line
    contact of module i is modelled by its two ends, normal forces ≥ 0 pointing away from the
    wall; Rj is the force of the body above joint j on the body below it (the body above gets −Rj)
    and τj its moment (sign convention in the module docstring). Bodies b0..b4 = module 1, link 1,
    module 2, link 2, module 3; weights act at the body centres. ``gravity``: in-plane (gx, gy),
    m/s².
    """
    n_f, n_n = N_MODULES, 2 * N_MODULES
    col_tau = n_f + n_n
    col_r = col_tau + N_JOINTS
    a = np.zeros((15, col_r + 2 * N_JOINTS))
    b = np.zeros(15)
    bodies = [ch.module_ends[0], ch.joints[0:2], ch.module_ends[1], ch.joints[2:4]]
    centres = [np.mean(ends, axis=0) for ends in [*bodies, ch.module_ends[2]]]

    def load(body: int, col: int, point: np.ndarray, fx: float, fy: float) -> None:
        rx, ry = point - centres[body]
        a[3 * body : 3 * body + 3, col] += (fx, fy, rx * fy - ry * fx)

    for i in range(N_MODULES):
        body, wall = 2 * i, ch.wall_x[i]
        top, bottom = ch.module_ends[i]
        load(body, i, np.array([wall, top[1]]), 0.0, 1.0)
        away = -math.copysign(1.0, wall)
        load(body, n_f + 2 * i, np.array([wall, top[1]]), away, 0.0)
        load(body, n_f + 2 * i + 1, np.array([wall, bottom[1]]), away, 0.0)
    for j in range(N_JOINTS):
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
    by `crawler_model.statics` (the optimum does not change: all Fi come out positive).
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
