"""The sea_torque_controller's configuration (pure, no rclpy).

:func:`sea_specs` is the node's parameter table (the hardware defaults from the robot, the
others those of ``config/sea_torque_controller.yaml``); :meth:`SeaConfig.from_params` builds
the configuration (stiffness, offsets, :class:`SeaGains`, :class:`SeaLimits`) from it, and
:func:`check_setpoint` refuses a setpoint the limits would trip on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_control.clamping import CLAMPING_SPECS
from crawler_control.sea_release import RELEASE_SPECS
from crawler_control.slip_clamping import SLIP_SPECS
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec, from_fields, resolve
from crawler_model.statics import MODELS
from crawler_msgs_py.messages import SeaSetpoint
from crawler_msgs_py.names import SEA_JOINTS

SOURCES = ("topic", "schedule", "online")
#: The controller trips on spring travel a little before the mechanical end stop.
DEFLECTION_TRIP_FRACTION = 0.9


def sea_specs(robot: RobotParams) -> tuple[ParamSpec, ...]:
    """The parameter table; the hardware defaults (k_s, motor saturation, setpoint slew = k_s ×
    motor no-load speed, joint torque limit, 0.9 × spring travel, scheduled diameter range)
    from ``robot``."""
    k_s = robot.sea_stiffness_nm_per_rad
    d_min, d_max = robot.pipe_diameter_range_m
    return (
        ParamSpec("stiffness_nm_per_rad", k_s, "SEA spring stiffness k_s, Nm/rad", 0.01, 100.0),
        ParamSpec(
            "deflection_offset_rad",
            [0.0, 0.0],
            "calibrated zero of θ_motor − θ_joint for J2, J3, rad",
            -0.5,
            0.5,
        ),
        ParamSpec("k_p", 60.0, "proportional gain on the torque error, Nm/Nm", 0.0, 500.0),
        ParamSpec("k_i", 50.0, "integral gain on the torque error, 1/s", 0.0, 5000.0),
        ParamSpec("k_d", 1.1, "gain on the torque-rate error, s", 0.0, 10.0),
        ParamSpec("k_ff", 1.0, "setpoint feed-forward, Nm/Nm", 0.0, 2.0),
        ParamSpec("i_limit_nm", 0.3, "authority of the integral term, Nm", 0.0, 5.0),
        ParamSpec(
            "max_motor_torque_nm",
            robot.sea_saturation_torque_nm,
            "output saturation: motor torque at the gearbox output, Nm",
            0.001,
            5.0,
        ),
        ParamSpec("max_output_rate_nm_per_s", 200.0, "output slew limit, Nm/s", 0.1, 1e5),
        ParamSpec(
            "setpoint_rate_nm_per_s",
            k_s * robot.sea_no_load_speed_radps,
            "setpoint slew limit, Nm/s (default k_s × motor no-load speed: the fastest torque "
            "change the motor can make)",
            0.01,
            1e4,
        ),
        ParamSpec(
            "torque_limit_nm",
            robot.joint_torque_limit_nm,
            "|spring torque| above this trips the latched fault, Nm",
            0.001,
            5.0,
        ),
        ParamSpec(
            "deflection_limit_rad",
            DEFLECTION_TRIP_FRACTION * robot.sea_deflection_limit_rad,
            "|spring deflection| above this trips the latched fault, rad",
            0.001,
            3.0,
        ),
        ParamSpec(
            "state_timeout_s",
            0.05,
            "joint_states older than this (or silent this long) → hold the last torque, s",
            0.001,
            5.0,
            read_only=True,
        ),
        ParamSpec(
            "setpoint_source",
            "online",
            "topic: setpoints from sea_setpoints; schedule: from the statics optimiser for the "
            "schedule.* pipe; online: from the robot's joint states and IMU (clamping.py)",
            choices=SOURCES,
        ),
        *CLAMPING_SPECS,
        *SLIP_SPECS,
        *RELEASE_SPECS,
        ParamSpec("schedule.diameter_m", 0.075, "scheduled pipe diameter D, m", d_min, d_max),
        ParamSpec("schedule.mu", 0.7, "scheduled friction coefficient μ", 0.05, 2.0),
        ParamSpec(
            "schedule.incline_deg", 90.0, "scheduled incline (90 = vertical), deg", -90.0, 90.0
        ),
        ParamSpec(
            "schedule.roll_deg", 0.0, "scheduled robot roll about the pipe axis, deg", -180.0, 180.0
        ),
        ParamSpec("schedule.margin", 1.0, "factor on the optimal torques (≥ 1)", 1.0, 3.0),
        ParamSpec("schedule.model", "freebody", "statics model", choices=MODELS),
    )


@dataclass(frozen=True)
class SeaGains:
    """k_p (Nm/Nm), k_i (1/s), k_d (s: Nm per Nm/s of torque rate), k_ff (Nm/Nm) and the
    integral authority i_limit_nm (Nm)."""

    k_p: float
    k_i: float
    k_d: float
    k_ff: float
    i_limit_nm: float


@dataclass(frozen=True)
class SeaLimits:
    """Output saturation (Nm) and slew (Nm/s), setpoint slew (Nm/s), the fault trips (Nm, rad)
    and the encoder staleness limit (s)."""

    max_motor_torque_nm: float
    max_output_rate_nm_per_s: float
    setpoint_rate_nm_per_s: float
    torque_limit_nm: float
    deflection_limit_rad: float
    state_timeout_s: float

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value > 0.0:
                raise ValueError(f"{name} must be > 0, got {value}")


@dataclass(frozen=True)
class SeaConfig:
    """Spring stiffness k_s (Nm/rad), calibrated deflection offsets (rad, J2, J3), gains, limits.
    Build it with :meth:`from_params`. Raises ValueError for a non-positive stiffness."""

    stiffness_nm_per_rad: float
    deflection_offset_rad: tuple[float, float]
    gains: SeaGains
    limits: SeaLimits

    def __post_init__(self) -> None:
        if not self.stiffness_nm_per_rad > 0.0:
            raise ValueError(f"stiffness_nm_per_rad must be > 0, got {self.stiffness_nm_per_rad}")

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None, robot: RobotParams) -> SeaConfig:
        """From sea_torque_controller parameter values (:func:`sea_specs` names; the others
        take their defaults for ``robot``). Raises ValueError for an unknown or bad value, e.g.
        ``deflection_offset_rad`` not 2 values."""
        v = resolve(sea_specs(robot), values)
        offsets = v["deflection_offset_rad"]
        if len(offsets) != 2:
            raise ValueError(f"deflection_offset_rad: expected 2 values, got {len(offsets)}")
        return cls(
            v["stiffness_nm_per_rad"],
            (float(offsets[0]), float(offsets[1])),
            from_fields(SeaGains, v),
            from_fields(SeaLimits, v),
        )


def check_setpoint(setpoint: SeaSetpoint, limits: SeaLimits) -> None:
    """Raises ValueError unless every |setpoint| is below the torque trip limit (a setpoint
    on or above it could only end in a fault)."""
    over = [
        f"{j}: {t:.4f} Nm"
        for j, t in zip(SEA_JOINTS, setpoint.effort, strict=True)
        if abs(t) >= limits.torque_limit_nm
    ]
    if over:
        raise ValueError(
            f"SEA setpoint(s) {', '.join(over)} not below torque_limit_nm {limits.torque_limit_nm}"
        )
