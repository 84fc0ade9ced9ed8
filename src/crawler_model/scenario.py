"""Scenario files: a pipe world, its friction, the robot's start and what it should achieve.

``load_scenario("vertical_acrylic")`` reads ``config/scenarios/vertical_acrylic.yaml`` (found with
`crawler_model.config.config_dir`); any existing path to a YAML file works as well, so users
can write their own pipes. The format is described in docs/simulation.md; :class:`ScenarioFile`
is its typed model (every key, its type and range).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, model_validator

from crawler_model import statics
from crawler_model.config import config_dir, read_yaml
from crawler_model.pipes import PipePath
from crawler_model.schemas import (
    Finite,
    Flag,
    NonNegative,
    Positive,
    Section,
    Text,
    Vector3,
    parse,
)

SCENARIO_DIR = "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot be found or read: the message lists the valid names, or names
    the file and the bad field."""


def scenario_dir() -> Path:
    """Directory of the shipped scenarios."""
    return config_dir() / SCENARIO_DIR


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (file stems), sorted."""
    directory = scenario_dir()
    return sorted(p.stem for p in directory.glob("*.yaml")) if directory.is_dir() else []


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario. ``paths[0]`` is the main pipe, the rest are branches.

    ``start_s_m``: base_link (module 2's centre) along the main pipe from its start, m;
    ``roll_deg``: the robot's roll about the pipe axis (0 = modules 1/3 toward the roll-zero
    reference, see `crawler_msgs_py.messages.roll_about_axis`);
    ``preload_from``: optional (statics model, μ, margin) for the joint preloads (see
    `crawler_sim_bridge.backend.SimBackend`).
    """

    name: str
    description: str
    mu: float
    paths: tuple[PipePath, ...]
    start_s_m: float
    roll_deg: float
    expect: dict[str, Any] = field(default_factory=dict)
    preload_from: tuple[str, float, float] | None = None
    source: Path | None = None

    @property
    def main(self) -> PipePath:
        return self.paths[0]

    @property
    def start_diameter_m(self) -> float:
        """Pipe diameter at the robot's start, m."""
        return 2.0 * self.main.frame_at(self.start_s_m)[3]


class StraightSpec(Section):
    """A straight piece of pipe, m."""

    length_m: Positive


class TaperSpec(Section):
    """A cone over ``length_m`` to ``to_diameter_m``, m."""

    length_m: Positive
    to_diameter_m: Positive


class BendSpec(Section):
    """A bend by ``angle_deg`` (deg) of centre-line radius ``radius_m`` (m) turning
    ``toward`` (a direction, world)."""

    angle_deg: Positive
    radius_m: Positive
    toward: Vector3


class SegmentSpec(Section):
    """One of ``straight``, ``taper`` or ``bend``."""

    straight: StraightSpec | None = None
    taper: TaperSpec | None = None
    bend: BendSpec | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> SegmentSpec:
        if len(self.model_fields_set) != 1:
            raise ValueError("expected exactly one of straight / taper / bend")
        return self

    def piece(self) -> dict[str, dict[str, Any]]:
        """The `PipePath.build` form, e.g. ``{"straight": {"length_m": 0.9}}``."""
        return self.model_dump(exclude_unset=True)


class PipeSpec(Section):
    """``scenario.pipe``: the main pipe from ``start_m`` (m, world) along ``direction``."""

    diameter_m: Positive
    start_m: Vector3 = (0.0, 0.0, 0.0)
    direction: Vector3 = (0.0, 0.0, 1.0)
    segments: Annotated[list[SegmentSpec], Field(min_length=1)]


class BranchSpec(Section):
    """``scenario.branches[i]``: a branch whose axis starts on the main axis at ``at_m`` (m
    along the main pipe) along ``direction``: a straight of ``length_m`` (a T), or
    ``segments`` like the main pipe's (e.g. a bend leaving the main pipe, then a straight: a
    swept branch)."""

    at_m: NonNegative
    direction: Vector3 = (0.0, 0.0, 1.0)
    diameter_m: Positive
    length_m: Positive | None = None
    segments: Annotated[list[SegmentSpec], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> BranchSpec:
        if (self.length_m is None) == (self.segments is None):
            raise ValueError("expected exactly one of length_m / segments")
        return self

    def pieces(self) -> list[dict[str, dict[str, Any]]]:
        """The branch's `PipePath.build` segments."""
        if self.segments is None:
            return [{"straight": {"length_m": self.length_m}}]
        return [s.piece() for s in self.segments]


class PreloadSpec(Section):
    """``scenario.robot.preload_from``: the statics case whose torques preload the joints."""

    model: Literal[statics.MODELS] = "freebody"  # type: ignore[valid-type]
    mu: Positive
    margin: Annotated[Finite, Field(ge=1.0)] = 1.0


class RobotStartSpec(Section):
    """``scenario.robot``: where the robot starts (m along the main pipe, roll deg)."""

    axial_position_m: NonNegative
    roll_deg: Finite = 0.0
    preload_from: PreloadSpec | None = None


class ExpectSpec(Section):
    """``scenario.expect``: what the simulation tests check (see test/test_sim_physics.py)."""

    holds: Flag | None = None
    crawl_speed_mps: Finite | None = None
    min_advance_m: Finite | None = None
    front_tilt_deg: Finite | None = None
    passes_bend_s: Positive | None = None
    front_contact_dip: Positive | None = None
    stays_in_pipe_s: Positive | None = None


class ScenarioSpec(Section):
    """``scenario``: the world, its friction, the robot's start and the expectations."""

    description: Text = ""
    friction_mu: Positive
    pipe: PipeSpec
    branches: tuple[BranchSpec, ...] = ()
    robot: RobotStartSpec
    expect: ExpectSpec = ExpectSpec()


class ScenarioFile(Section):
    """The typed model of a scenario file."""

    scenario: ScenarioSpec


def parse_scenario(data: Any, name: str, source: Path | None = None) -> Scenario:
    """Build a `Scenario` from the parsed YAML (top key ``scenario``); errors name ``source``
    (else ``name``) and the field.

    Raises:
        ScenarioError: a missing, unknown or bad field, or a pipe that cannot be built.
    """
    where = str(source) if source is not None else name
    spec = parse(ScenarioFile, data, where, ScenarioError).scenario
    pipe = spec.pipe
    try:
        main = PipePath.build(
            pipe.start_m,
            pipe.direction,
            pipe.diameter_m,
            [s.piece() for s in pipe.segments],
            name="pipe",
        )
        paths = [main]
        for i, branch in enumerate(spec.branches):
            paths.append(
                PipePath.build(
                    main.frame_at(branch.at_m)[0],
                    branch.direction,
                    branch.diameter_m,
                    branch.pieces(),
                    name=f"branches[{i}]",
                )
            )
    except ValueError as exc:  # the geometry: PipePath names the field
        raise ScenarioError(f"{where}: scenario.{exc}") from None
    robot = spec.robot
    if robot.axial_position_m > main.length_m:
        raise ScenarioError(
            f"{where}: scenario.robot.axial_position_m = {robot.axial_position_m:g}: "
            f"must lie on the pipe (0..{main.length_m:g} m)"
        )
    preload = robot.preload_from
    return Scenario(
        name=name,
        description=spec.description.strip(),
        mu=spec.friction_mu,
        paths=tuple(paths),
        start_s_m=robot.axial_position_m,
        roll_deg=robot.roll_deg,
        expect=spec.expect.model_dump(exclude_none=True),
        source=source,
        preload_from=None if preload is None else (preload.model, preload.mu, preload.margin),
    )


def load_scenario(name: str | Path) -> Scenario:
    """A shipped scenario by name, or a scenario YAML by path.

    Raises:
        ScenarioError: unknown name / missing file (listing the valid names), unreadable YAML or
        a bad field.
    """
    path = Path(name)
    if not (path.suffix in (".yaml", ".yml") and path.is_file()):
        path = scenario_dir() / f"{name}.yaml"
        if not path.is_file():
            raise ScenarioError(
                f"unknown scenario {str(name)!r}; valid: {', '.join(scenario_names())} "
                "(or a path to a scenario .yaml)"
            )
    try:
        data = read_yaml(path)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario: {exc}") from None
    return parse_scenario(data, path.stem, path)
