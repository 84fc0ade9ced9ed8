"""The simulation model read from ``config/robot.yaml``: Table I, actuator data, physics settings.

Nothing of the robot model is a constant in code: `SimModel.from_yaml` reads the ``robot``
section (via `crawler_model.config.RobotParams` and the actuator keys) and the ``simulation``
section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crawler_model.config import ROBOT_YAML, RobotParams, load_yaml, lookup
from crawler_sim_bridge.actuators import GearmotorSpec, SeaSpec


def _get(data: dict[str, Any], dotted: str) -> Any:
    try:
        return lookup(data, dotted)
    except ValueError as exc:
        raise ValueError(f"{ROBOT_YAML}: {exc}") from None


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
    def from_dict(cls, data: dict[str, Any]) -> SimModel:
        """Build from the parsed robot.yaml. Raises ValueError for a missing or bad key."""
        robot = RobotParams.from_dict(data)

        def motor(section: str, saturation: float, inertia: float = 0.0) -> GearmotorSpec:
            s = f"robot.{section}."
            return GearmotorSpec(
                gear_ratio=float(_get(data, s + "gear_ratio")),
                no_load_speed_radps=float(_get(data, s + "no_load_speed_radps")),
                saturation_torque_nm=saturation,
                rotor_inertia_kgm2=inertia,
                encoder_counts_per_motor_rev=int(_get(data, s + "encoder_counts_per_motor_rev")),
                kp=float(_get(data, s + "velocity_kp_nm_per_radps")) if section != "sea" else 0.0,
                ki=float(_get(data, s + "velocity_ki_nm_per_rad")) if section != "sea" else 0.0,
            )

        drive = motor("drive", robot.saturation_torque_nm)
        track_mass = float(_get(data, "robot.drive.track_mass_kg"))
        if not (math.isfinite(track_mass) and track_mass > 0):
            raise ValueError(f"{ROBOT_YAML}: robot.drive.track_mass_kg must be > 0")
        roll = motor("roll", float(_get(data, "robot.roll.saturation_torque_nm")))
        sea_motor = motor(
            "sea",
            float(_get(data, "robot.sea.saturation_torque_nm")),
            float(_get(data, "robot.sea.rotor_inertia_kgm2")),
        )
        sea = SeaSpec(
            motor=sea_motor,
            spring_stiffness_nm_per_rad=float(_get(data, "robot.sea.spring_stiffness_nm_per_rad")),
            spring_damping_nms_per_rad=float(_get(data, "robot.sea.spring_damping_nms_per_rad")),
            viscous_friction_nms_per_rad=float(
                _get(data, "robot.sea.viscous_friction_nms_per_rad")
            ),
            coulomb_friction_nm=float(_get(data, "robot.sea.coulomb_friction_nm")),
            deflection_limit_rad=float(_get(data, "robot.sea.deflection_limit_rad")),
        )
        stiffness = tuple(float(v) for v in _get(data, "robot.springs.stiffness_nm_per_deg"))
        if len(stiffness) != 4:
            raise ValueError(f"{ROBOT_YAML}: robot.springs.stiffness_nm_per_deg needs 4 values")
        springs = SpringSpec(
            stiffness_nm_per_deg=(stiffness[0], stiffness[1], stiffness[2], stiffness[3]),
            damping_nms_per_rad=float(_get(data, "robot.springs.damping_nms_per_rad")),
            joint_encoder_counts_per_rev=int(
                _get(data, "robot.springs.joint_encoder_counts_per_rev")
            ),
        )
        sim = SimSettings(
            yoke_mass_kg=float(_get(data, "simulation.yoke_mass_kg")),
            link_radius_m=float(_get(data, "simulation.link_radius_m")),
            joint_limit_deg=float(_get(data, "simulation.joint_limit_deg")),
            collision_margin_m=float(_get(data, "simulation.collision_margin_m")),
            collision_spheres=int(_get(data, "simulation.collision_spheres")),
            contact_stiffness_npm=float(_get(data, "simulation.contact_stiffness_npm")),
            contact_damping_nspm=float(_get(data, "simulation.contact_damping_nspm")),
            pipe_friction=float(_get(data, "simulation.pipe_friction")),
            solver_iterations=int(_get(data, "simulation.solver_iterations")),
            contact_erp=float(_get(data, "simulation.contact_erp")),
            contact_breaking_threshold_m=float(
                _get(data, "simulation.contact_breaking_threshold_m")
            ),
            encoder_velocity_window_s=float(_get(data, "simulation.encoder_velocity_window_s")),
            pipe_facets=int(_get(data, "simulation.pipe.facets")),
            pipe_wall_thickness_m=float(_get(data, "simulation.pipe.wall_thickness_m")),
            bend_segment_deg=float(_get(data, "simulation.pipe.bend_segment_deg")),
        )
        if not 0.0 < sim.yoke_mass_kg < robot.module_mass_kg:
            raise ValueError(f"{ROBOT_YAML}: simulation.yoke_mass_kg must be in (0, module mass)")
        if not (math.isfinite(sim.pipe_friction) and sim.pipe_friction > 0):
            raise ValueError(f"{ROBOT_YAML}: simulation.pipe_friction must be > 0")
        if sim.collision_spheres < 2:
            raise ValueError(f"{ROBOT_YAML}: simulation.collision_spheres must be >= 2")
        if sim.pipe_facets < 8:
            raise ValueError(f"{ROBOT_YAML}: simulation.pipe.facets must be >= 8")
        return cls(robot, drive, track_mass, roll, sea, springs, sim)

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> SimModel:
        """Load robot.yaml from `crawler_model.config.config_dir()` or ``path``."""
        return cls.from_dict(load_yaml(ROBOT_YAML if path is None else path))
