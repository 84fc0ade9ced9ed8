"""The simulation model read from ``config/robot.yaml``: Table I, actuator data, physics settings.

Nothing of the robot model is a constant in code: `SimModel.from_file` takes the ``robot`` and
``simulation`` sections of the typed :class:`crawler_model.config.RobotFile` (which checks every
key, its type and range) and `SimModel.from_yaml` loads it with
`crawler_model.config.load_robot_file`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crawler_model.config import (
    ROBOT_YAML,
    RobotFile,
    RobotParams,
    VelocityLoopSpec,
    load_robot_file,
)
from crawler_model.config import GearmotorSpec as GearmotorSection
from crawler_model.schemas import parse
from crawler_sim_bridge.actuators import GearmotorSpec, SeaSpec


def _motor(
    spec: GearmotorSection, inertia_kgm2: float = 0.0, kp: float = 0.0, ki: float = 0.0
) -> GearmotorSpec:
    return GearmotorSpec(
        gear_ratio=spec.gear_ratio,
        no_load_speed_radps=spec.no_load_speed_radps,
        saturation_torque_nm=spec.saturation_torque_nm,
        rotor_inertia_kgm2=inertia_kgm2,
        encoder_counts_per_motor_rev=spec.encoder_counts_per_motor_rev,
        kp=kp,
        ki=ki,
    )


def _servo(spec: VelocityLoopSpec) -> GearmotorSpec:
    return _motor(spec, kp=spec.velocity_kp_nm_per_radps, ki=spec.velocity_ki_nm_per_rad)


@dataclass(frozen=True)
class SpringSpec:
    """Torsion springs J1..J4 (paper stiffness, Nm/deg), their damping and joint encoders."""

    stiffness_nm_per_deg: tuple[float, float, float, float]
    damping_nms_per_rad: float
    joint_encoder_counts_per_rev: int


@dataclass(frozen=True)
class SimSettings:
    """pybullet settings (``simulation`` section of robot.yaml)."""

    yoke_mass_kg: float
    link_radius_m: float
    joint_limit_deg: float
    collision_margin_m: float
    collision_spheres: int
    contact_stiffness_npm: float
    contact_damping_nspm: float
    pipe_friction: float
    solver_iterations: int
    contact_erp: float
    contact_breaking_threshold_m: float
    encoder_velocity_window_s: float
    pipe_facets: int
    pipe_wall_thickness_m: float
    bend_segment_deg: float


@dataclass(frozen=True)
class SimModel:
    """Everything the simulator needs to know about the robot."""

    robot: RobotParams
    drive: GearmotorSpec
    track_mass_kg: float
    roll: GearmotorSpec
    sea: SeaSpec
    springs: SpringSpec
    sim: SimSettings

    @property
    def chassis_mass_kg(self) -> float:
        """Mass of the rolling part of a module (module mass minus its yoke), kg."""
        return self.robot.module_mass_kg - self.sim.yoke_mass_kg

    @property
    def track_inertia_kgm2(self) -> float:
        """Inertia of one module's chain and lugs at the sprocket, m·r² (kg m²)."""
        return self.track_mass_kg * self.robot.sprocket_radius_m**2

    @property
    def collision_radius_m(self) -> float:
        """Module collision radius: d/2 less Bullet's collision margin, m."""
        return self.robot.module_diameter_m / 2.0 - self.sim.collision_margin_m

    @classmethod
    def from_file(cls, file: RobotFile) -> SimModel:
        """Build from the validated ``robot.yaml``."""
        robot, sim = file.robot, file.simulation
        sea = robot.sea
        return cls(
            robot=RobotParams.from_spec(robot),
            drive=_servo(robot.drive),
            track_mass_kg=robot.drive.track_mass_kg,
            roll=_servo(robot.roll),
            sea=SeaSpec(
                motor=_motor(sea, inertia_kgm2=sea.rotor_inertia_kgm2),
                spring_stiffness_nm_per_rad=sea.spring_stiffness_nm_per_rad,
                spring_damping_nms_per_rad=sea.spring_damping_nms_per_rad,
                viscous_friction_nms_per_rad=sea.viscous_friction_nms_per_rad,
                coulomb_friction_nm=sea.coulomb_friction_nm,
                deflection_limit_rad=sea.deflection_limit_rad,
            ),
            springs=SpringSpec(
                stiffness_nm_per_deg=robot.springs.stiffness_nm_per_deg,
                damping_nms_per_rad=robot.springs.damping_nms_per_rad,
                joint_encoder_counts_per_rev=robot.springs.joint_encoder_counts_per_rev,
            ),
            sim=SimSettings(
                yoke_mass_kg=sim.yoke_mass_kg,
                link_radius_m=sim.link_radius_m,
                joint_limit_deg=sim.joint_limit_deg,
                collision_margin_m=sim.collision_margin_m,
                collision_spheres=sim.collision_spheres,
                contact_stiffness_npm=sim.contact_stiffness_npm,
                contact_damping_nspm=sim.contact_damping_nspm,
                pipe_friction=sim.pipe_friction,
                solver_iterations=sim.solver_iterations,
                contact_erp=sim.contact_erp,
                contact_breaking_threshold_m=sim.contact_breaking_threshold_m,
                encoder_velocity_window_s=sim.encoder_velocity_window_s,
                pipe_facets=sim.pipe.facets,
                pipe_wall_thickness_m=sim.pipe.wall_thickness_m,
                bend_segment_deg=sim.pipe.bend_segment_deg,
            ),
        )

    @classmethod
    def from_dict(cls, data: Any, source: str = ROBOT_YAML) -> SimModel:
        """Build from the parsed ``robot.yaml`` mapping, validated as
        :class:`crawler_model.config.RobotFile` first.

        Raises:
            ValueError: a key is missing, unknown or out of range (the message names
                ``source`` and the key).
        """
        return cls.from_file(parse(RobotFile, data, source))

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> SimModel:
        """Load robot.yaml from `crawler_model.config.config_dir()` or ``path``.

        Raises:
            FileNotFoundError: the file is missing.
            ValueError: see `crawler_model.config.load_robot_file` (the message names the path).
        """
        return cls.from_file(load_robot_file(path))
