"""Robot parameters from ``config/robot.yaml`` (Table I of the design paper, SI units).

`config_dir()` finds the configuration directory of an installed package (ament index, then
``<prefix>/share/omnicrawler/config``) or of the source tree; `load_yaml()` reads any file there
and `RobotParams.from_yaml()` turns ``robot.yaml`` into a frozen dataclass.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

PACKAGE = "omnicrawler"
ROBOT_YAML = "robot.yaml"


def _ament_config_dir() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE)) / "config"
    except (LookupError, OSError, ValueError):  # not found / AMENT_PREFIX_PATH unset
        return None


def config_dir() -> Path:
    """The directory holding ``robot.yaml``.

    Order: the ament index share directory (a colcon/ROS install), the repository's ``config/``
    next to this source tree, then ``<sys.prefix>/share/omnicrawler/config`` (a pip install).

    Raises:
        FileNotFoundError: none of the candidates holds ``robot.yaml``.
    """
    candidates = [
        _ament_config_dir(),
        Path(__file__).resolve().parents[2] / "config",
        Path(sys.prefix) / "share" / PACKAGE / "config",
    ]
    for candidate in candidates:
        if candidate is not None and (candidate / ROBOT_YAML).is_file():
            return candidate
    searched = ", ".join(str(c) for c in candidates if c is not None)
    raise FileNotFoundError(f"no {ROBOT_YAML} found in: {searched}")


def resolve_config(name: str | Path) -> Path:
    """An existing file path as given, else ``name`` relative to `config_dir()`.

    Raises:
        FileNotFoundError: the file exists in neither place.
    """
    path = Path(name)
    if path.is_file():
        return path
    if not path.is_absolute():
        candidate = config_dir() / path
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"configuration file not found: {name}")


def load_yaml(name: str | Path) -> dict[str, Any]:
    """Parse a YAML mapping, e.g. ``load_yaml("robot.yaml")`` or ``load_yaml("scenarios/x.yaml")``.

    Raises:
        FileNotFoundError: see `resolve_config`.
        ValueError: the file does not hold a YAML mapping.
    """
    path = resolve_config(name)
    with path.open(encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a YAML mapping at the top level")
    return data


def lookup(data: dict[str, Any], dotted: str) -> Any:
    """``data["a"]["b"]`` for ``dotted`` "a.b". Raises ValueError "missing key a.b"."""
    node: Any = data
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            raise ValueError(f"missing key {dotted}")
        node = node[key]
    return node


@dataclass(frozen=True)
class RobotParams:
    """The robot description of ``robot.yaml`` (SI units; angles in degrees where named _deg).

    The statics optimiser validates the physical ranges (see `crawler_model.statics`).
    """

    gravity_mps2: float
    module_count: int
    module_mass_kg: float
    module_length_m: float
    module_diameter_m: float
    link_count: int
    link_mass_kg: float
    link_length_m: float
    pipe_diameter_range_m: tuple[float, float]
    design_pipe_diameter_m: float
    motors_per_module: int
    saturation_torque_nm: float
    sprocket_radius_m: float
    free_angle_deg: tuple[float, float, float, float]
    joint_torque_limit_nm: float

    @property
    def module_weight_n(self) -> float:
        """Weight of one module, N."""
        return self.module_mass_kg * self.gravity_mps2

    @property
    def link_weight_n(self) -> float:
        """Weight of one link, N."""
        return self.link_mass_kg * self.gravity_mps2

    @property
    def total_weight_n(self) -> float:
        """Weight of the whole chain, N."""
        return self.module_count * self.module_weight_n + self.link_count * self.link_weight_n

    @property
    def traction_limit_n(self) -> float:
        """Largest axial crawler force of one module, N: the paper's 2·τmax/(d/2)."""
        return self.motors_per_module * self.saturation_torque_nm / self.sprocket_radius_m

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobotParams:
        """Build from the parsed ``robot.yaml`` mapping.

        Raises:
            ValueError: a key is missing or a list has the wrong length.
        """

        def get(key: str) -> Any:
            return lookup(data, "robot." + key)

        range_m = tuple(float(v) for v in get("pipe_diameter_range_m"))
        free = tuple(float(v) for v in get("springs.free_angle_deg"))
        if len(range_m) != 2 or len(free) != 4:
            raise ValueError(
                "robot.pipe_diameter_range_m needs 2 values and robot.springs.free_angle_deg 4 "
                f"(got {len(range_m)} and {len(free)})"
            )
        return cls(
            gravity_mps2=float(get("gravity_mps2")),
            module_count=int(get("module.count")),
            module_mass_kg=float(get("module.mass_kg")),
            module_length_m=float(get("module.length_m")),
            module_diameter_m=float(get("module.diameter_m")),
            link_count=int(get("link.count")),
            link_mass_kg=float(get("link.mass_kg")),
            link_length_m=float(get("link.length_m")),
            pipe_diameter_range_m=(range_m[0], range_m[1]),
            design_pipe_diameter_m=float(get("design_pipe_diameter_m")),
            motors_per_module=int(get("drive.motors_per_module")),
            saturation_torque_nm=float(get("drive.saturation_torque_nm")),
            sprocket_radius_m=float(get("drive.sprocket_radius_m")),
            free_angle_deg=(free[0], free[1], free[2], free[3]),
            joint_torque_limit_nm=float(get("springs.joint_torque_limit_nm")),
        )

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> RobotParams:
        """Load ``robot.yaml`` from `config_dir()` or from an explicit ``path``.

        Raises:
            FileNotFoundError: the file is missing.
            ValueError: see `from_dict`.
        """
        name = ROBOT_YAML if path is None else path
        try:
            return cls.from_dict(load_yaml(name))
        except ValueError as exc:
            raise ValueError(f"{resolve_config(name)}: {exc}") from exc
