"""The simulated pipe as RViz markers: translucent wall cylinders and the centre line, in the
``odom`` frame (pure numpy; `crawler_sim_bridge.plugin` turns them into a
visualization_msgs/MarkerArray on ``pipe_markers``).

The sim knows the pipe in ``world``. ``odom`` has the axes of ``world`` and its origin where
``base_link`` started (REP-105, docs/interfaces.md "Frames"), so a point p of the pipe is at
p − p₀ in ``odom``, p₀ being the robot's start position. Drawing the pipe in ``odom`` shows it
in RViz beside the odometry's robot without a ``world`` → ``odom`` transform on /tf (which
needs tf2_msgs); the odometry's drift then shows as the robot leaving the pipe's axis.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crawler_model.pipes import PipePath

#: Wall pieces per taper (each drawn with its mean diameter).
TAPER_PIECES = 8
WALL_RGBA = (0.60, 0.62, 0.66, 0.25)
AXIS_RGBA = (0.20, 0.75, 0.30, 0.9)
AXIS_WIDTH_M = 0.003
_MIN_PIECE_M = 1e-6

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class PipeMarker:
    """One marker: a ``cylinder`` (pose, scale = diameter, diameter, length) or a
    ``line_strip`` (``points``, scale x = line width); positions in m, orientation a unit
    quaternion (x, y, z, w), colour RGBA in 0..1."""

    ns: str
    id: int
    kind: str
    position: Vec3
    orientation: tuple[float, float, float, float]
    scale: Vec3
    rgba: tuple[float, float, float, float]
    points: tuple[Vec3, ...] = ()


def z_to(direction: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) turning +z onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    w = 1.0 + float(z @ direction)
    if w < 1e-9:  # opposite: half a turn about x
        return (1.0, 0.0, 0.0, 0.0)
    axis = np.cross(z, direction)
    q = np.array([axis[0], axis[1], axis[2], w])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def pipe_markers(
    paths: Sequence[PipePath], origin_m: Sequence[float], bend_segment_deg: float
) -> list[PipeMarker]:
    """The wall (one cylinder per straight piece, per ``bend_segment_deg`` of a bend and per
    1/`TAPER_PIECES` of a taper; inner diameter) and the centre line of each path, in a frame
    whose origin is ``origin_m`` in ``world`` (m) with ``world``'s axes.

    Namespaces ``<path name>/wall`` and ``<path name>/axis``; ids count from 0 per namespace.
    """
    origin = np.asarray(origin_m, dtype=float)
    out: list[PipeMarker] = []
    for path in paths:
        marks = {station.s_m for station in path.stations(bend_segment_deg)}
        for seg in path.segments:
            if seg.diameter_m != seg.end_diameter_m:
                marks.update(
                    seg.s0_m + seg.length_m * k / TAPER_PIECES for k in range(1, TAPER_PIECES)
                )
        # (centre, tangent, ring normal, radius) at each cut
        cuts = [path.frame_at(s) for s in sorted(marks)]
        wall = f"{path.name}/wall"
        for (a, *_, ra), (b, *_, rb) in itertools.pairwise(cuts):
            chord = b - a
            length = float(np.linalg.norm(chord))
            if length < _MIN_PIECE_M:  # the same cut twice (rounding of the marks)
                continue
            diameter = ra + rb
            out.append(
                PipeMarker(
                    wall,
                    sum(m.ns == wall for m in out),
                    "cylinder",
                    _vec((a + b) / 2.0 - origin),
                    z_to(chord / length),
                    (diameter, diameter, length),
                    WALL_RGBA,
                )
            )
        axis = tuple(_vec(c[0] - origin) for c in cuts)
        out.append(
            PipeMarker(
                f"{path.name}/axis",
                0,
                "line_strip",
                (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0, 1.0),
                (AXIS_WIDTH_M, 0.0, 0.0),
                AXIS_RGBA,
                axis,
            )
        )
    return out
