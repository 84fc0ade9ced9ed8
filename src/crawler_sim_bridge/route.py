"""Where points lie in a pipe world (pure geometry on `PipeWorld`): displacement along the
route, the nearest pipe axis, and whether they are inside a pipe."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from crawler_model.pipes import PipeWorld


def axial_position_m(world: PipeWorld, start_s_m: float, position: Sequence[float]) -> float:
    """Displacement along the route of ``world`` from arc length ``start_s_m`` of its first path
    (m, + forward) of a world point."""
    path, s, _ = world.locate(position)
    offset = 0.0
    if path is not world.paths[0]:
        offset = world.paths[0].project(path.frame_at(0.0)[0])[0]
    return offset + s - start_s_m


def pipe_axis_at(
    world: PipeWorld, position: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, float]:
    """Nearest pipe-axis point (m), unit axis direction (forward) and pipe radius (m)."""
    path, s, _ = world.locate(position)
    centre, tangent, _, radius = path.frame_at(s)
    return centre, tangent, radius


def inside_pipe(world: PipeWorld, points: Iterable[Sequence[float]]) -> list[bool]:
    """Per point: it lies inside a pipe of ``world`` (within its radius)."""
    inside = []
    for point in points:
        path, s, dist = world.locate(point)
        inside.append(dist <= path.frame_at(s)[3])
    return inside
