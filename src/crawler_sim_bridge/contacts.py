"""The wall contact of each module in one physics step: normal force, contact centre, module
axis and the chassis surface's axial speed there (what a crawler track pushes against)."""

from __future__ import annotations

from dataclasses import dataclass

import pybullet

from crawler_msgs_py.names import MODULES
from crawler_sim_bridge.world import RobotBody

Vector = tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class WallContacts:
    """Per module m1..m3: total wall normal force (N); its normal-force-weighted contact centre
    (world, m; the chassis centre without contact); the chassis axis (unit, forward); the speed
    of the chassis surface at that centre along the axis (m/s)."""

    normal_n: list[float]
    points_m: list[Vector]
    axes: list[Vector]
    ground_speed_mps: list[float]


def _sums(cid: int, body: RobotBody) -> list[list[float]]:
    """Per module [ΣN, ΣN·x, ΣN·y, ΣN·z] over its wall contacts (N, N·m)."""
    acc = [[0.0, 0.0, 0.0, 0.0] for _ in MODULES]
    chassis_of = body.chassis_of
    for cp in pybullet.getContactPoints(bodyA=body.body_id, physicsClientId=cid):
        i = chassis_of.get(cp[3])
        f = cp[9]
        if i is None or f <= 0.0:
            continue
        a, (x, y, z) = acc[i], cp[5]
        a[0] += f
        a[1] += f * x
        a[2] += f * y
        a[3] += f * z
    return acc


def wall_contacts(cid: int, body: RobotBody) -> WallContacts:
    """The modules' wall contacts now (pybullet client ``cid``)."""
    links = pybullet.getLinkStates(
        body.body_id, body.chassis_ids, computeLinkVelocity=1, physicsClientId=cid
    )
    acc = _sums(cid, body)
    ground, axes, points = [], [], []
    for ls, (n, mx, my, mz) in zip(links, acc, strict=True):
        (cx, cy, cz), (x, y, z, w) = ls[0], ls[1]
        axis = (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))
        px, py, pz = (mx / n, my / n, mz / n) if n > 0 else (cx, cy, cz)
        (vx, vy, vz), (wx, wy, wz) = ls[6], ls[7]
        rx, ry, rz = px - cx, py - cy, pz - cz
        # Speed of the chassis surface at the contact centre along the module axis.
        ground.append(
            (vx + wy * rz - wz * ry) * axis[0]
            + (vy + wz * rx - wx * rz) * axis[1]
            + (vz + wx * ry - wy * rx) * axis[2]
        )
        axes.append(axis)
        points.append((px, py, pz))
    return WallContacts([a[0] for a in acc], points, axes, ground)
