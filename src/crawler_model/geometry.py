"""The chain's posture braced in a straight pipe, and the springs' wind-up it sets.

Pure numpy (no rclpy). The three-module chain (module 1 – link 1 – module 2 – link 2 –
module 3, joints J1..J4) lies in one plane across a pipe of diameter D.

Frame: x across the pipe toward wall A (x = +D/2, touched by modules 1 and 3; module 2 touches
wall B at x = −D/2), y along the pipe axis toward module 1 (up in a vertical pipe), moments
positive counter-clockwise (about +z = x × y).

Stiffness (paper, τi = k (θi − θi_initial)): the wind-up of joint j is θ_link(j) − free_j with
θ_link = (θ1, θ2, θ2, θ1) and free = ``springs.free_angle_deg`` = (90, 0, 0, 90) deg, so
k = τ/Δθ in Nm/deg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crawler_model.config import RobotParams

N_MODULES = 3
N_JOINTS = 4


class GeometryError(ValueError):
    """Impossible robot or pipe parameters; the message names the parameter and its valid range."""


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


def require(name: str, value: float, ok: bool, valid: str) -> None:
    """Raises GeometryError "``name`` = ``value``: must be ``valid``" unless ``ok``."""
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
        require(name, value, math.isfinite(value) and value > 0, "> 0")
    for name in ("module_mass_kg", "link_mass_kg"):
        value = getattr(params, name)
        require(name, value, math.isfinite(value) and value >= 0, ">= 0")
    require("module_count", params.module_count, params.module_count == N_MODULES, "3")
    require("link_count", params.link_count, params.link_count == N_MODULES - 1, "2")


def chain(params: RobotParams, diameter_m: float) -> Chain:
    """The in-pipe posture: θ1 = π − acos((D−d)/L), θ2 = acos((D−d)/L) and the joint positions.

    Raises:
        GeometryError: bad robot parameters, or D outside (d, d + L).
    """
    check_params(params)
    d, length, link = params.module_diameter_m, params.module_length_m, params.link_length_m
    require(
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


def nonzero_windup_deg(params: RobotParams, diameter_m: float) -> tuple[float, ...]:
    """`windup_deg`, for dividing a torque by it (deg).

    Raises:
        GeometryError: see `chain`; or a wind-up of 0 (check ``springs.free_angle_deg``).
    """
    windup = windup_deg(params, diameter_m)
    for j, w in enumerate(windup):
        require(f"free_angle_deg[{j}] (wind-up of J{j + 1})", w, abs(w) > 1e-9, "≠ 0 deg")
    return windup


def check_torques(torques: Sequence[float]) -> list[float]:
    """Joint torques τ1..τ4 (Nm) as floats.

    Raises:
        ValueError: not four finite values.
    """
    tau = [float(t) for t in torques]
    if len(tau) != N_JOINTS or not all(math.isfinite(t) for t in tau):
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
        for t, w in zip(check_torques(torques), nonzero_windup_deg(params, diameter_m), strict=True)
    ]
    return (k[0], k[1], k[2], k[3])
