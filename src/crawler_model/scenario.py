"""Scenario files: a pipe world, its friction, the robot's start and what it should achieve.

``load_scenario("vertical_acrylic")`` reads ``config/scenarios/vertical_acrylic.yaml`` (found with
`crawler_model.config.config_dir`); any existing path to a YAML file works as well, so users
can write their own pipes. The format is described in docs/simulation.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from crawler_model.config import config_dir
from crawler_model.pipes import PipePath

SCENARIO_DIR = "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot be found or read; the message lists the valid names."""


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


def _number(data: dict, key: str, what: str, default: float | None = None) -> float:
    if key not in data:
        if default is None:
            raise ScenarioError(f"{what}.{key}: missing")
        return default
    try:
        value = float(data[key])
    except (TypeError, ValueError):
        raise ScenarioError(f"{what}.{key}: expected a number, got {data[key]!r}") from None
    if not math.isfinite(value):
        raise ScenarioError(f"{what}.{key}: must be finite")
    return value


def _mapping(data: Any, what: str) -> dict:
    if not isinstance(data, dict):
        raise ScenarioError(f"{what}: expected a mapping, got {type(data).__name__}")
    return data


def parse_scenario(data: dict[str, Any], name: str, source: Path | None = None) -> Scenario:
    """Build a `Scenario` from the parsed YAML (top key ``scenario``).

    Raises:
        ScenarioError: a missing or bad field (the message names it).
    """
    top = _mapping(_mapping(data, name).get("scenario"), f"{name}: scenario")
    what = f"{name}: scenario"
    mu = _number(top, "friction_mu", what)
    if mu <= 0:
        raise ScenarioError(f"{what}.friction_mu: must be > 0")
    pipe = _mapping(top.get("pipe"), f"{what}.pipe")
    try:
        main = PipePath.build(
            pipe.get("start_m", [0.0, 0.0, 0.0]),
            pipe.get("direction", [0.0, 0.0, 1.0]),
            _number(pipe, "diameter_m", f"{what}.pipe"),
            pipe.get("segments", []),
            name="pipe",
        )
        paths = [main]
        for i, branch in enumerate(top.get("branches", []) or []):
            branch = _mapping(branch, f"{what}.branches[{i}]")
            at = _number(branch, "at_m", f"{what}.branches[{i}]")
            origin = main.frame_at(at)[0]
            paths.append(
                PipePath.build(
                    origin,
                    branch.get("direction", [0.0, 0.0, 1.0]),
                    _number(branch, "diameter_m", f"{what}.branches[{i}]"),
                    [
                        {
                            "straight": {
                                "length_m": _number(branch, "length_m", f"{what}.branches[{i}]")
                            }
                        }
                    ],
                    name=f"branches[{i}]",
                )
            )
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{what}: {exc}") from None
    robot = _mapping(top.get("robot", {}), f"{what}.robot")
    start = _number(robot, "axial_position_m", f"{what}.robot")
    if not 0.0 <= start <= main.length_m:
        raise ScenarioError(
            f"{what}.robot.axial_position_m = {start:g}: "
            f"must lie on the pipe (0..{main.length_m:g} m)"
        )
    preload = robot.get("preload_from")
    preload_from = None
    if preload is not None:
        preload = _mapping(preload, f"{what}.robot.preload_from")
        preload_from = (
            str(preload.get("model", "freebody")),
            _number(preload, "mu", f"{what}.robot.preload_from"),
            _number(preload, "margin", f"{what}.robot.preload_from", 1.0),
        )
    return Scenario(
        name=name,
        description=str(top.get("description", "")).strip(),
        mu=mu,
        paths=tuple(paths),
        start_s_m=start,
        roll_deg=_number(robot, "roll_deg", f"{what}.robot", 0.0),
        expect=dict(_mapping(top.get("expect", {}) or {}, f"{what}.expect")),
        source=source,
        preload_from=preload_from,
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
        with path.open(encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario: {exc}") from None
    return parse_scenario(data, path.stem, path)
