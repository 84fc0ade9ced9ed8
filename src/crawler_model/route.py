"""Route files (pure): the plan the route follower (`crawler_control.route_follower`) sequences —
the pipe ahead of the robot as a list of segments, measured along the pipe's centre line from
where ``base_link`` stands when the route starts.

```yaml
route:
  description: up the vertical run, through the 90° bend, 0.25 m into the horizontal run
  segments:
    - straight: {length_m: 0.45}
    - bend: {angle_deg: 90.0, radius_m: 0.2, roll_deg: 0.0}
    - straight: {length_m: 0.25}
    - junction: {branch: straight, length_m: 0.1}
```

* ``straight``: ``length_m`` of straight pipe.
* ``bend``: turns by ``angle_deg`` on a centre-line radius ``radius_m`` (its length along the
  route is radius × angle); ``roll_deg`` is the roll_alignment target about the pipe axis
  before the bend (`crawler_msgs_py.messages.roll_about_axis` about the axis the robot measures
  there) that puts the zig-zag plane in the bend plane.
* ``junction``: crosses a junction, ``length_m`` along the route. ``branch``: ``straight`` (no
  turn expected; the roll is kept unless ``roll_deg`` is given), ``left`` / ``right`` (a turn
  of ``angle_deg``, default 90°, after rolling to ``roll_deg``, or by default to the measured
  roll + 90° / − 90°), or a number: the roll target in degrees, straight on.

:func:`load_route` reads one with the project's safe YAML reader; a bad file is a
:class:`RouteError` with one line naming the file and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, model_validator

from crawler_model.config import config_dir, read_yaml
from crawler_model.schemas import Positive, Section, Text, parse

ROUTE_DIR = "routes"
Roll = Annotated[float, Field(ge=-180.0, le=180.0, allow_inf_nan=False)]
Angle = Annotated[float, Field(gt=0.0, le=180.0, allow_inf_nan=False)]


class RouteError(ValueError):
    """A route file that cannot be found or read: one line naming the file and the field."""


class StraightSpec(Section):
    length_m: Positive


class BendSpec(Section):
    angle_deg: Angle
    radius_m: Positive
    roll_deg: Roll


class JunctionSpec(Section):
    branch: Literal["straight", "left", "right"] | Roll
    length_m: Positive
    roll_deg: Roll | None = None
    angle_deg: Angle | None = None

    @model_validator(mode="after")
    def _consistent(self) -> JunctionSpec:
        turns = self.branch in ("left", "right")
        if not turns and self.angle_deg is not None:
            raise ValueError("angle_deg: only a left or right branch turns")
        if not isinstance(self.branch, str) and self.roll_deg is not None:
            raise ValueError("roll_deg: the branch is already a roll target")
        return self


class SegmentSpec(Section):
    straight: StraightSpec | None = None
    bend: BendSpec | None = None
    junction: JunctionSpec | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> SegmentSpec:
        if len(self.model_fields_set) != 1:
            raise ValueError("expected exactly one of straight / bend / junction")
        return self


class RouteSpec(Section):
    description: Text = ""
    segments: Annotated[list[SegmentSpec], Field(min_length=1, max_length=1000)]


class RouteFile(Section):
    route: RouteSpec


@dataclass(frozen=True)
class Segment:
    """One segment of a route: ``kind`` straight / bend / junction, ``length_m`` along the
    route, ``turn_rad`` the turn expected over it (0 on a straight or straight-on junction),
    ``roll_rad`` the absolute roll target before it (None: keep the roll), ``roll_offset_rad``
    a roll relative to the measured one (a left / right branch without ``roll_deg``; 0 else)."""

    kind: str
    length_m: float
    turn_rad: float = 0.0
    roll_rad: float | None = None
    roll_offset_rad: float = 0.0
    label: str = ""

    @property
    def aligns(self) -> bool:
        """The robot stops and rolls before this segment."""
        return self.roll_rad is not None or self.roll_offset_rad != 0.0


@dataclass(frozen=True)
class Route:
    """A parsed route; ``source`` is its file (None when built from data)."""

    segments: tuple[Segment, ...]
    description: str = ""
    source: Path | None = None

    @property
    def length_m(self) -> float:
        """Total length along the route, m."""
        return sum(s.length_m for s in self.segments)


def _segment(spec: SegmentSpec, index: int) -> Segment:
    if spec.straight is not None:
        return Segment("straight", spec.straight.length_m, label=f"straight {index}")
    if spec.bend is not None:
        b = spec.bend
        turn = math.radians(b.angle_deg)
        return Segment(
            "bend", b.radius_m * turn, turn, math.radians(b.roll_deg), label=f"bend {index}"
        )
    j = spec.junction
    assert j is not None
    label = f"junction {index} ({j.branch})"
    if not isinstance(j.branch, str):
        return Segment("junction", j.length_m, 0.0, math.radians(j.branch), label=label)
    roll = None if j.roll_deg is None else math.radians(j.roll_deg)
    if j.branch == "straight":
        return Segment("junction", j.length_m, 0.0, roll, label=label)
    offset = 0.0 if roll is not None else (math.pi / 2 if j.branch == "left" else -math.pi / 2)
    turn = math.radians(90.0 if j.angle_deg is None else j.angle_deg)
    return Segment("junction", j.length_m, turn, roll, offset, label=label)


def parse_route(data: Any, source: Path | None = None) -> Route:
    """A `Route` from parsed YAML (top key ``route``). Raises RouteError naming the field."""
    where = str(source) if source is not None else "route"
    spec = parse(RouteFile, data, where, RouteError).route
    segments = tuple(_segment(s, i) for i, s in enumerate(spec.segments))
    return Route(segments, spec.description.strip(), source)


def route_dir() -> Path:
    """Directory of the shipped routes."""
    return config_dir() / ROUTE_DIR


def load_route(name: str | Path) -> Route:
    """A route by path, or by name from ``config/routes/``.

    Raises:
        RouteError: no such file (listing the shipped names), unreadable YAML or a bad field.
    """
    path = Path(name)
    if not path.is_file():
        path = route_dir() / f"{name}.yaml"
        if not path.is_file():
            shipped = sorted(p.stem for p in route_dir().glob("*.yaml"))
            raise RouteError(
                f"unknown route {str(name)!r}; shipped: {', '.join(shipped) or 'none'} "
                "(or a path to a route .yaml)"
            )
    try:
        data = read_yaml(path)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise RouteError(f"{path}: cannot read route: {' '.join(str(exc).split())}") from None
    return parse_route(data, path)
