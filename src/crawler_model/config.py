"""Robot parameters from ``config/robot.yaml`` (Table I of the design paper, SI units).

`config_dir()` finds the configuration directory of an installed package (ament index, then
``<prefix>/share/omnicrawler/config``) or of the source tree; `load_yaml()` reads any file there.
:class:`RobotFile` is the typed model of ``robot.yaml`` (every key, its type and range) and the
one way in to the file: `load_robot_file()` reads and validates it, and every reader (the
statics model, the controllers, the simulator, the CAN bridge) takes its values from there.
`RobotParams.from_yaml()` keeps what the statics model and the controllers use as a frozen
dataclass.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import Field, model_validator

from crawler_model.schemas import Count, Finite, NonNegative, Positive, Section, parse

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


#: Limits of every configuration file read (scenarios and joy scripts may come from users):
#: bigger files and more aliases (a "billion laughs" bomb expands exponentially when validated)
#: are refused before anything is built from them.
MAX_YAML_BYTES = 1 << 20
MAX_YAML_ALIASES = 16


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses more than MAX_YAML_ALIASES aliases."""

    _aliases = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_YAML_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_YAML_ALIASES} aliases: refused")
        return super().compose_node(parent, index)


def read_yaml(path: str | Path) -> Any:
    """The parsed content of a YAML (or JSON) file, read with the safe loader within the limits
    above.

    Raises:
        OSError: the file cannot be read.
        yaml.YAMLError: not YAML, or too many aliases.
        ValueError: the file is larger than MAX_YAML_BYTES.
    """
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_YAML_BYTES:
        raise ValueError(f"{path}: {size} bytes, more than the {MAX_YAML_BYTES} a file may have")
    return yaml.load(path.read_text(encoding="utf-8"), Loader=_BoundedLoader)


def load_yaml(name: str | Path) -> dict[str, Any]:
    """Parse a YAML mapping, e.g. ``load_yaml("robot.yaml")`` or ``load_yaml("scenarios/x.yaml")``.

    Raises:
        FileNotFoundError: see `resolve_config`.
        ValueError: the file does not hold a YAML mapping, or is over the limits of `read_yaml`.
    """
    path = resolve_config(name)
    try:
        data = read_yaml(path)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a YAML mapping at the top level")
    return data


def node_parameters(name: str | Path, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in a node YAML, keyed ``/**/<node>:`` so that it
    applies under any namespace (as ``--params-file`` reads it).

    Raises:
        FileNotFoundError: see `resolve_config`.
        ValueError: the file has no such section.
    """
    data = load_yaml(name)
    try:
        return data[f"/**/{node}"]["ros__parameters"]
    except (KeyError, TypeError):
        raise ValueError(f"{name}: no '/**/{node}: ros__parameters' section") from None


class ModuleSpec(Section):
    """``robot.module``: the three crawler modules (Table I)."""

    count: Count
    mass_kg: Positive
    length_m: Positive
    diameter_m: Positive


class LinkSpec(Section):
    """``robot.link``: the links between the modules (Table I)."""

    count: Count
    mass_kg: Positive
    length_m: Positive


class GearmotorSpec(Section):
    """A gearmotor at its gearbox output: ratio, no-load speed (rad/s), saturation torque (Nm),
    motor encoder (counts per motor revolution), torque constant (Nm/A)."""

    gear_ratio: Positive
    no_load_speed_radps: Positive
    saturation_torque_nm: Positive
    encoder_counts_per_motor_rev: Count
    torque_constant_nm_per_a: Positive


class VelocityLoopSpec(GearmotorSpec):
    """A gearmotor with the board's PI velocity loop (Nm per rad/s, Nm per rad)."""

    velocity_kp_nm_per_radps: NonNegative
    velocity_ki_nm_per_rad: NonNegative


class DriveSpec(VelocityLoopSpec):
    """``robot.drive``: the crawler chain motors (per motor, torques at the sprocket)."""

    motors_per_module: Count
    sprocket_radius_m: Positive
    track_mass_kg: Positive


class SpringsSpec(Section):
    """``robot.springs``: the torsion springs J1..J4 and their joint encoders."""

    free_angle_deg: tuple[Finite, Finite, Finite, Finite]
    joint_torque_limit_nm: Positive
    stiffness_nm_per_deg: tuple[NonNegative, NonNegative, NonNegative, NonNegative]
    damping_nms_per_rad: NonNegative
    joint_encoder_counts_per_rev: Count


class SeaSpec(GearmotorSpec):
    """``robot.sea``: the series elastic actuators at J2/J3 (at the gearbox output)."""

    rotor_inertia_kgm2: Positive
    viscous_friction_nms_per_rad: NonNegative
    coulomb_friction_nm: NonNegative
    spring_stiffness_nm_per_rad: Positive
    spring_damping_nms_per_rad: NonNegative
    deflection_limit_rad: Positive


class ControlRatesSpec(Section):
    """``robot.control_rates``: the control schedule of the boards and the host, Hz."""

    sea_hz: Positive
    drive_hz: Positive
    heartbeat_hz: Positive


class RobotSpec(Section):
    """``robot``: the robot description."""

    gravity_mps2: Positive
    module: ModuleSpec
    link: LinkSpec
    pipe_diameter_range_m: tuple[Positive, Positive]
    design_pipe_diameter_m: Positive
    drive: DriveSpec
    springs: SpringsSpec
    roll: VelocityLoopSpec
    sea: SeaSpec
    control_rates: ControlRatesSpec

    @model_validator(mode="after")
    def _range_increases(self) -> RobotSpec:
        low, high = self.pipe_diameter_range_m
        if not low < high:
            raise ValueError(f"pipe_diameter_range_m: {low} is not below {high}")
        return self


class SimPipeSpec(Section):
    """``simulation.pipe``: how the pipe walls are built."""

    facets: Annotated[Count, Field(ge=8)]
    wall_thickness_m: Positive
    bend_segment_deg: Positive


class SimulationSpec(Section):
    """``simulation``: the physics settings of the pybullet backend."""

    yoke_mass_kg: Positive
    link_radius_m: Positive
    joint_limit_deg: Positive
    collision_margin_m: NonNegative
    collision_spheres: Annotated[Count, Field(ge=2)]
    contact_stiffness_npm: Positive
    contact_damping_nspm: NonNegative
    pipe_friction: Positive
    solver_iterations: Count
    contact_erp: Annotated[NonNegative, Field(le=1.0)]
    contact_breaking_threshold_m: Positive
    encoder_velocity_window_s: Positive
    pipe: SimPipeSpec


class RobotFile(Section):
    """The typed model of ``robot.yaml``."""

    robot: RobotSpec
    simulation: SimulationSpec

    @model_validator(mode="after")
    def _yoke_lighter_than_module(self) -> RobotFile:
        yoke, module = self.simulation.yoke_mass_kg, self.robot.module.mass_kg
        if not yoke < module:
            raise ValueError(
                f"simulation.yoke_mass_kg: {yoke} is not below robot.module.mass_kg {module}"
            )
        return self


def load_robot_file(path: str | Path | None = None) -> RobotFile:
    """``robot.yaml`` from `config_dir()` (or an explicit ``path``) validated as
    :class:`RobotFile`.

    Raises:
        FileNotFoundError: the file is missing (see `resolve_config`).
        ValueError: the file is not a mapping, or a key is missing, unknown or out of range
            (the message names the file's path and the key).
    """
    resolved = resolve_config(ROBOT_YAML if path is None else path)
    stat = resolved.stat()
    return _robot_file(str(resolved.resolve()), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=8)
def _robot_file(path: str, _mtime_ns: int, _size: int) -> RobotFile:
    """The parsed file (immutable), once per version of it: a process builds many nodes and
    models from the same robot.yaml, and parsing it takes ~18 ms."""
    return parse(RobotFile, load_yaml(path), path)


@dataclass(frozen=True)
class RobotParams:
    """What the statics model and the controllers use of ``robot.yaml`` (SI units; angles in
    degrees where named _deg): Table I, the drive/roll no-load speeds (rad/s) and the SEA data
    (spring k_s Nm/rad, saturation torque Nm, no-load speed rad/s, spring travel rad).

    :class:`RobotFile` checks types and signs; the statics optimiser validates the physical
    ranges (see `crawler_model.statics`).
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
    drive_no_load_speed_radps: float
    roll_no_load_speed_radps: float
    sea_stiffness_nm_per_rad: float
    sea_saturation_torque_nm: float
    sea_no_load_speed_radps: float
    sea_deflection_limit_rad: float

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
    def from_dict(cls, data: Any, source: str = ROBOT_YAML) -> RobotParams:
        """Build from the parsed ``robot.yaml`` mapping (validated as :class:`RobotFile`; a
        :class:`RobotFile` is taken as it is).

        Raises:
            ValueError: a key is missing, unknown or out of range (the message names
                ``source`` and the key).
        """
        return cls.from_spec(parse(RobotFile, data, source).robot)

    @classmethod
    def from_spec(cls, robot: RobotSpec) -> RobotParams:
        """Build from the validated ``robot`` section."""
        return cls(
            gravity_mps2=robot.gravity_mps2,
            module_count=robot.module.count,
            module_mass_kg=robot.module.mass_kg,
            module_length_m=robot.module.length_m,
            module_diameter_m=robot.module.diameter_m,
            link_count=robot.link.count,
            link_mass_kg=robot.link.mass_kg,
            link_length_m=robot.link.length_m,
            pipe_diameter_range_m=robot.pipe_diameter_range_m,
            design_pipe_diameter_m=robot.design_pipe_diameter_m,
            motors_per_module=robot.drive.motors_per_module,
            saturation_torque_nm=robot.drive.saturation_torque_nm,
            sprocket_radius_m=robot.drive.sprocket_radius_m,
            free_angle_deg=robot.springs.free_angle_deg,
            joint_torque_limit_nm=robot.springs.joint_torque_limit_nm,
            drive_no_load_speed_radps=robot.drive.no_load_speed_radps,
            roll_no_load_speed_radps=robot.roll.no_load_speed_radps,
            sea_stiffness_nm_per_rad=robot.sea.spring_stiffness_nm_per_rad,
            sea_saturation_torque_nm=robot.sea.saturation_torque_nm,
            sea_no_load_speed_radps=robot.sea.no_load_speed_radps,
            sea_deflection_limit_rad=robot.sea.deflection_limit_rad,
        )

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> RobotParams:
        """Load ``robot.yaml`` from `config_dir()` or from an explicit ``path``.

        Raises:
            FileNotFoundError: the file is missing.
            ValueError: see `from_dict`.
        """
        return cls.from_spec(load_robot_file(path).robot)
