"""Pipe worlds for pybullet: centre lines (straight, taper, arc) and walls of convex pieces.

A pipe is a `PipePath`: segments joined end to end, each with its own diameter. The wall is
built from rings of thin convex hulls (``facets`` around, one ring per straight/taper segment,
one per ``bend_segment_deg`` of a bend), each hull its own static body: a concave triangle mesh
pipe is noisy in Bullet, and compound shapes keep only 16 children. The facets' inner faces lie
at the nominal radius (the polygon's inradius), so a module touching a facet centre sees the true
diameter. Branches (T-junctions) are separate paths; wall pieces of one pipe whose inner face lies
inside the other pipe are left out, which opens the junction.

Pure numpy: `crawler_sim_bridge.world` turns the pieces into pybullet bodies.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


def unit(v: Sequence[float], what: str) -> np.ndarray:
    """``v`` scaled to length 1.

    Raises:
        ValueError: ``v`` is not a non-zero finite 3-vector (the message starts with ``what``).
    """
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    if a.shape != (3,) or not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"{what}: expected a non-zero 3-vector, got {list(v)}")
    return a / n


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation of ``v`` about the unit ``axis`` by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)


def perpendicular(axis: np.ndarray) -> np.ndarray:
    """The roll-zero reference of a pipe axis: world z (world x for a near-vertical axis)
    projected normal to the axis — the convention of `crawler_msgs_py.messages.roll_about_axis`."""
    up = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ref = up - axis * (up @ axis)
    return ref / np.linalg.norm(ref)


@dataclass(frozen=True)
class Station:
    """A cross-section of the pipe: arc length s (m), centre, unit tangent and radius (m)."""

    s_m: float
    center: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray  # angular reference of the ring (parallel-transported)
    radius_m: float


@dataclass(frozen=True)
class Segment:
    """One piece of centre line starting at ``start`` with tangent ``tangent``.

    kind "straight" (``length_m``, ``diameter_m`` → ``end_diameter_m`` for a taper) or "bend"
    (``angle_deg`` about a centre of curvature at ``radius_m`` toward ``toward``).
    """

    kind: str
    s0_m: float
    start: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    length_m: float
    diameter_m: float
    end_diameter_m: float
    toward: np.ndarray | None = None
    bend_radius_m: float = 0.0

    def at(self, u_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Point, tangent, ring normal and radius at distance ``u_m`` into the segment."""
        frac = 0.0 if self.length_m <= 0 else u_m / self.length_m
        radius = 0.5 * (self.diameter_m + frac * (self.end_diameter_m - self.diameter_m))
        if self.kind == "straight":
            return self.start + self.tangent * u_m, self.tangent, self.normal, radius
        assert self.toward is not None
        theta = u_m / self.bend_radius_m
        rb, t, w = self.bend_radius_m, self.tangent, self.toward
        point = self.start + rb * (w * (1.0 - math.cos(theta)) + t * math.sin(theta))
        tangent = t * math.cos(theta) + w * math.sin(theta)
        normal = _rotate(self.normal, np.cross(t, w), theta)
        return point, tangent, normal, radius

    def closest(self, x: np.ndarray) -> tuple[float, float]:
        """(u, distance) of the centre-line point nearest to ``x`` within this segment."""
        if self.kind == "straight":
            u = float(np.clip((x - self.start) @ self.tangent, 0.0, self.length_m))
        else:
            assert self.toward is not None
            centre = self.start + self.bend_radius_m * self.toward
            rel = x - centre
            theta = math.atan2(float(rel @ self.tangent), float(-(rel @ self.toward)))
            u = float(np.clip(theta, 0.0, self.length_m / self.bend_radius_m)) * self.bend_radius_m
        point = self.at(u)[0]
        return u, float(np.linalg.norm(x - point))


@dataclass(frozen=True)
class PipePath:
    """A centre line of segments joined end to end (tangent-continuous)."""

    segments: tuple[Segment, ...]
    name: str = "main"

    @classmethod
    def build(
        cls,
        start: Sequence[float],
        direction: Sequence[float],
        diameter_m: float,
        pieces: Sequence[dict],
        name: str = "main",
    ) -> PipePath:
        """From a start point (m), a unit direction and segment dicts (see docs/simulation.md):
        ``{"straight": {"length_m": L}}``, ``{"taper": {"length_m": L, "to_diameter_m": D}}``,
        ``{"bend": {"angle_deg": a, "radius_m": R, "toward": [x, y, z]}}``.

        Raises:
            ValueError: an unknown segment, a non-positive length/diameter, or a bend whose
            ``toward`` is parallel to the pipe.
        """
        point = np.asarray(start, dtype=float)
        tangent = unit(direction, f"{name}.direction")
        normal = perpendicular(tangent)
        diameter = _positive(diameter_m, f"{name}.diameter_m")
        s = 0.0
        out = []
        if not pieces:
            raise ValueError(f"{name}.segments: at least one segment is needed")
        for i, piece in enumerate(pieces):
            what = f"{name}.segments[{i}]"
            if not isinstance(piece, dict) or len(piece) != 1:
                raise ValueError(f"{what}: expected one of straight / taper / bend, got {piece!r}")
            ((kind, spec),) = piece.items()
            if not isinstance(spec, dict):
                raise ValueError(f"{what}.{kind}: expected a mapping, got {spec!r}")
            if kind in ("straight", "taper"):
                length = _positive(spec.get("length_m"), f"{what}.{kind}.length_m")
                end_d = (
                    _positive(spec.get("to_diameter_m"), f"{what}.taper.to_diameter_m")
                    if kind == "taper"
                    else diameter
                )
                seg = Segment("straight", s, point, tangent, normal, length, diameter, end_d)
            elif kind == "bend":
                angle = math.radians(_positive(spec.get("angle_deg"), f"{what}.bend.angle_deg"))
                radius = _positive(spec.get("radius_m"), f"{what}.bend.radius_m")
                toward = unit(spec.get("toward", [0, 0, 0]), f"{what}.bend.toward")
                toward = toward - tangent * (toward @ tangent)
                if np.linalg.norm(toward) < 1e-6:
                    raise ValueError(f"{what}.bend.toward: must not be parallel to the pipe")
                toward /= np.linalg.norm(toward)
                if radius <= diameter / 2:
                    raise ValueError(f"{what}.bend.radius_m: must exceed the pipe radius")
                seg = Segment(
                    "bend",
                    s,
                    point,
                    tangent,
                    normal,
                    radius * angle,
                    diameter,
                    diameter,
                    toward,
                    radius,
                )
            else:
                raise ValueError(f"{what}: unknown segment {kind!r}; valid: straight, taper, bend")
            out.append(seg)
            point, tangent, normal, _ = seg.at(seg.length_m)
            diameter = seg.end_diameter_m
            s += seg.length_m
        return cls(tuple(out), name)

    @property
    def length_m(self) -> float:
        return sum(seg.length_m for seg in self.segments)

    def _segment(self, s_m: float) -> Segment:
        for seg in self.segments:
            if s_m <= seg.s0_m + seg.length_m:
                return seg
        return self.segments[-1]

    def frame_at(self, s_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Centre point, unit tangent, ring normal and radius (m) at arc length ``s_m``
        (clamped to the path)."""
        s = float(np.clip(s_m, 0.0, self.length_m))
        seg = self._segment(s)
        return seg.at(s - seg.s0_m)

    def project(self, x: Sequence[float]) -> tuple[float, float]:
        """(arc length s, distance from the centre line) of the centre-line point nearest ``x``."""
        p = np.asarray(x, dtype=float)
        best = (0.0, math.inf)
        for seg in self.segments:
            u, dist = seg.closest(p)
            if dist < best[1]:
                best = (seg.s0_m + u, dist)
        return best

    def stations(self, bend_segment_deg: float, refine: Sequence[tuple[float, float, float]] = ()):
        """Ring boundaries: segment ends, every ``bend_segment_deg`` in bends, and every ``step``
        m inside each ``(s_from, s_to, step)`` of ``refine`` (around junctions)."""
        marks = {0.0}
        for seg in self.segments:
            marks.add(seg.s0_m + seg.length_m)
            if seg.kind == "bend":
                n = max(
                    1, math.ceil(math.degrees(seg.length_m / seg.bend_radius_m) / bend_segment_deg)
                )
                marks.update(seg.s0_m + seg.length_m * k / n for k in range(1, n))
        for lo, hi, step in refine:
            lo, hi = max(lo, 0.0), min(hi, self.length_m)
            n = max(1, math.ceil((hi - lo) / step))
            marks.update(lo + (hi - lo) * k / n for k in range(n + 1))
        out = []
        for s in sorted(marks):
            c, t, n, r = self.frame_at(s)
            out.append(Station(s, c, t, n, r))
        return out


def _positive(value, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a number > 0, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{what}: expected a number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Piece:
    """One convex wall piece: 8 hull vertices (world, m) and the centre of its inner face."""

    vertices: np.ndarray  # (8, 3): [station a/b][angle 0/1][inner/outer]
    inner_center: np.ndarray
    outward: np.ndarray  # unit, from the axis through the piece


@dataclass
class PipeWorld:
    """The pipes of a scenario and, once built, their pybullet body ids."""

    paths: tuple[PipePath, ...]
    pieces: list[Piece] = field(default_factory=list)
    body_ids: list[int] = field(default_factory=list)

    def locate(self, x: Sequence[float]) -> tuple[PipePath, float, float]:
        """(path, s, distance from its axis) of the pipe whose centre line is nearest to ``x``."""
        best = None
        for path in self.paths:
            s, dist = path.project(x)
            if best is None or dist < best[2]:
                best = (path, s, dist)
        assert best is not None
        return best

    def inside(self, x: Sequence[float], slack_m: float = 0.0) -> bool:
        """True if ``x`` lies within some pipe's radius (+ slack)."""
        for path in self.paths:
            s, dist = path.project(x)
            if dist <= path.frame_at(s)[3] + slack_m:
                return True
        return False


def _inside_other(point: np.ndarray, others: Sequence[PipePath]) -> bool:
    for path in others:
        s, dist = path.project(point)
        r = path.frame_at(s)[3]
        # Strictly inside and not beyond the path's ends.
        if dist < r - 1e-6 and 1e-6 < s < path.length_m - 1e-6:
            return True
    return False


def ring_pieces(
    stations: Sequence[Station], facets: int, thickness_m: float, others: Sequence[PipePath] = ()
) -> list[Piece]:
    """Convex wall pieces between consecutive stations, leaving out those opening onto ``others``.

    The vertices sit at radius r / cos(π/facets) so that each flat inner face is at r.
    """
    out = []
    half = math.pi / facets
    for a, b in itertools.pairwise(stations):
        if b.s_m - a.s_m < 1e-9:
            continue
        rings = []
        for st in (a, b):
            binormal = np.cross(st.tangent, st.normal)
            rho = st.radius_m / math.cos(half)
            rings.append((st, binormal, rho))
        for j in range(facets):
            phis = (2 * half * j - half, 2 * half * j + half)
            verts = []
            for st, binormal, rho in rings:
                for phi in phis:
                    e = st.normal * math.cos(phi) + binormal * math.sin(phi)
                    verts.append(st.center + e * rho)
                    verts.append(st.center + e * (rho + thickness_m))
            v = np.array(verts)
            inner = v[[0, 2, 4, 6]].mean(axis=0)
            mid = 0.5 * (a.center + b.center)
            out_dir = inner - mid
            out_dir -= a.tangent * (out_dir @ a.tangent)
            if others and _inside_other(inner, others):
                continue
            out.append(Piece(v, inner, out_dir / np.linalg.norm(out_dir)))
    return out


def plan_world(
    paths: Sequence[PipePath],
    facets: int,
    thickness_m: float,
    bend_segment_deg: float,
    junction_step_m: float = 0.005,
) -> PipeWorld:
    """All wall pieces of ``paths`` (the first is the main pipe); pure geometry, no pybullet."""
    world = PipeWorld(tuple(paths))
    for i, path in enumerate(paths):
        others = [p for k, p in enumerate(paths) if k != i]
        refine = []
        for other in others:
            # Refine where an end of either pipe lies within two radii of the other's axis.
            for a, b in ((other, path), (path, other)):
                for s_end in (0.0, a.length_m):
                    end = a.frame_at(s_end)[0]
                    s, dist = b.project(end)
                    span = 2.0 * max(b.frame_at(s)[3], a.frame_at(s_end)[3])
                    if dist < span:
                        s_here = s if b is path else s_end
                        refine.append((s_here - span, s_here + span, junction_step_m))
            refine.extend(_close_run(path, other, junction_step_m))
        stations = path.stations(bend_segment_deg, refine)
        world.pieces.extend(ring_pieces(stations, facets, thickness_m, others))
    return world


def _close_run(path: PipePath, other: PipePath, step_m: float) -> list[tuple[float, float, float]]:
    """The refinement of ``path`` along which ``other``'s centre line runs within two radii of
    its axis (a swept branch leaving the main pipe gradually; a T's crossing is covered by
    its ends): one ``(s_from, s_to, step_m)`` spanning the projections of those points, widened
    by two radii, or nothing when ``other`` meets ``path`` in a point only."""
    near = []
    for u in np.arange(0.0, other.length_m + step_m / 2, step_m):
        point = other.frame_at(float(u))[0]
        s, dist = path.project(point)
        if dist < 2.0 * path.frame_at(s)[3]:
            near.append(s)
    if not near or max(near) - min(near) < step_m:
        return []
    span = 2.0 * max(path.frame_at(min(near))[3], path.frame_at(max(near))[3])
    return [(min(near) - span, max(near) + span, step_m)]
