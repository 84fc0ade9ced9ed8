"""module_sync's parameters and configuration (pure, no rclpy): :data:`MODULE_SYNC_SPECS` is the
node's parameter table (its defaults are those of ``config/module_sync.yaml``);
:meth:`ModuleSyncConfig.from_params` builds the configuration of
`crawler_control.module_sync.ModuleSync` from it and the robot.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from crawler_control.chain_bend import BEND_SPECS, BendConfig
from crawler_control.drive_sync import SlipConfig, SyncGains
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec, from_fields, resolve
from crawler_msgs_py.names import MODULES

_N = len(MODULES)


def roll_joint_per_body_rate(pipe_diameter_m: float, module_diameter_m: float) -> float:
    """Roll joint rate per body roll rate about the pipe axis, −D/d (dimensionless).

    The module shell (diameter d) rolls without slip on the wall (diameter D) while its axis,
    (D − d)/2 from the pipe axis, is carried round by the links at the body rate Ω. No slip at
    the contact gives the shell's absolute spin ω_abs = −Ω (D − d)/d; the roll joint measures the
    shell relative to its link, ω_joint = ω_abs − Ω = −Ω D/d. Raises ValueError unless D > d > 0.
    """
    if not (pipe_diameter_m > module_diameter_m > 0.0):
        raise ValueError(
            f"need pipe diameter > module diameter > 0, got D={pipe_diameter_m} m, "
            f"d={module_diameter_m} m"
        )
    return -pipe_diameter_m / module_diameter_m


def _gain_specs(prefix: str, what: str) -> tuple[ParamSpec, ...]:
    return (
        ParamSpec(
            f"{prefix}.k_track", 4.0, f"{what}: gain on the common-reference error, 1/s", 0.0, 100.0
        ),
        ParamSpec(
            f"{prefix}.k_couple",
            8.0,
            f"{what}: gain on the lead over the other modules' mean progress, 1/s",
            0.0,
            100.0,
        ),
        ParamSpec(
            f"{prefix}.max_correction_radps",
            4.0,
            f"{what}: cap on the feedback correction, rad/s",
            0.0,
            50.0,
        ),
        ParamSpec(
            f"{prefix}.max_lag_rad",
            0.5,
            f"{what}: the reference stays within this of the mean progress (no wind-up), rad",
            0.01,
            20.0,
        ),
    )


MODULE_SYNC_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "pipe_diameter_m", 0.075, "pipe inner diameter D (sets the roll ratio −D/d), m", 0.06, 0.2
    ),
    *_gain_specs("drive", "drive sync"),
    ParamSpec(
        "drive.k_side", 8.0, "gain holding a module's left/right chains together, 1/s", 0.0, 100.0
    ),
    ParamSpec(
        "drive.bend_min_sea_nm",
        0.05,
        "in a bent chain the drives' progress is left free while J2 and J3 both clamp with at "
        "least this (the branch release's 0 Nm: held together), Nm",
        0.0,
        1.0,
    ),
    ParamSpec(
        "drive.k_load",
        50.0,
        "gain steering the measured drive efforts toward the load shares, rad/s per Nm",
        0.0,
        500.0,
    ),
    *_gain_specs("roll", "roll sync"),
    ParamSpec(
        "slip.effort_ratio",
        0.25,
        "a module whose |effort| is below this × the others' mean has lost traction",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.recover_ratio",
        0.5,
        "a flagged module grips again above this × the others' mean (≥ effort_ratio)",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.min_total_effort_nm",
        0.02,
        "effort verdicts only while the modules together carry at least this, Nm",
        0.0,
        6.0,
    ),
    ParamSpec(
        "slip.min_share",
        0.2,
        "effort verdicts only for modules with at least this × the largest load.share",
        0.0,
        1.0,
    ),
    ParamSpec(
        "slip.overspeed_radps",
        2.0,
        "a module whose sprockets turn this much faster than the others' mean is slipping, rad/s",
        0.01,
        100.0,
    ),
    ParamSpec(
        "slip.detect_time_s", 0.1, "how long the signature must last to flag a module, s", 0.0, 5.0
    ),
    ParamSpec(
        "slip.recover_time_s",
        0.3,
        "how long a flagged module must look normal to grip again, s",
        0.0,
        5.0,
    ),
    ParamSpec(
        "load.incline_deg",
        90.0,
        "pipe incline for the weight feed-forward (90 = vertical, module 1 up), deg",
        -90.0,
        90.0,
    ),
    ParamSpec(
        "load.feedforward_fraction",
        1.0,
        "fraction of the weight component along the pipe sent as drive effort feed-forward",
        0.0,
        1.5,
    ),
    ParamSpec(
        "load.share",
        [1.0, 2.0, 1.0],
        "relative load share of modules m1..m3 (renormalised over the gripping ones)",
        0.0,
        10.0,
    ),
    ParamSpec("cmd_timeout_s", 0.25, "cmd_body older than this counts as zero, s", 0.01, 10.0),
    ParamSpec(
        "state_timeout_s",
        0.1,
        "joint_states older than this (or silent this long) → hold (zero speed), s",
        0.001,
        5.0,
        read_only=True,
    ),
    ParamSpec(
        "roll_override_timeout_s",
        0.2,
        "roll_alignment/cmd_roll owns the roll channel while younger than this, s",
        0.01,
        5.0,
    ),
)


def weight_feedforward_n(robot: RobotParams, fraction: float, incline_deg: float) -> float:
    """The drives' weight feed-forward ``load_n`` (N): ``fraction`` × the robot's weight along a
    pipe at ``incline_deg`` (90 = vertical, module 1 up)."""
    return fraction * robot.total_weight_n * math.sin(math.radians(incline_deg))


@dataclass(frozen=True)
class ModuleSyncConfig:
    """Everything :class:`ModuleSync` needs (SI units). Build it with :meth:`from_params`.

    ``load_n`` is the axial load the drives carry (weight component along the pipe toward
    module 3, N), split over the gripping modules by ``load_share`` and sent as effort
    feed-forward per motor. ``k_load`` (rad/s per Nm) steers the measured drive efforts of the
    gripping modules to the same split (load balancing, see :class:`ModuleSync`). ``bend``:
    when the chain counts as bent: the drives' progress is not held equal then while both SEA
    efforts are at least ``bend_min_sea_nm`` (Nm).
    """

    sprocket_radius_m: float
    module_diameter_m: float
    module_length_m: float
    link_length_m: float
    motors_per_module: int
    pipe_diameter_m: float
    drive: SyncGains
    k_side: float
    k_load: float
    bend_min_sea_nm: float
    roll: SyncGains
    slip: SlipConfig
    max_drive_speed_radps: float
    max_roll_speed_radps: float
    load_n: float
    load_share: tuple[float, float, float]
    cmd_timeout_s: float
    state_timeout_s: float
    roll_override_timeout_s: float
    bend: BendConfig = field(default_factory=BendConfig)

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None, robot: RobotParams) -> ModuleSyncConfig:
        """From module_sync parameter values (:data:`MODULE_SYNC_SPECS` and
        `crawler_control.chain_bend.BEND_SPECS` names; the others take their defaults) and the
        robot: its geometry, the speed limits (the drive and roll motors' no-load speeds) and
        the weight for the feed-forward ``load_n`` (N). Raises ValueError for an unknown, bad or
        inconsistent value."""
        v = resolve((*MODULE_SYNC_SPECS, *BEND_SPECS), values)
        return cls(
            sprocket_radius_m=robot.sprocket_radius_m,
            module_diameter_m=robot.module_diameter_m,
            module_length_m=robot.module_length_m,
            link_length_m=robot.link_length_m,
            motors_per_module=robot.motors_per_module,
            pipe_diameter_m=v["pipe_diameter_m"],
            drive=from_fields(SyncGains, v, "drive."),
            k_side=v["drive.k_side"],
            k_load=v["drive.k_load"],
            bend_min_sea_nm=v["drive.bend_min_sea_nm"],
            roll=from_fields(SyncGains, v, "roll."),
            slip=from_fields(SlipConfig, v, "slip."),
            max_drive_speed_radps=robot.drive_no_load_speed_radps,
            max_roll_speed_radps=robot.roll_no_load_speed_radps,
            load_n=weight_feedforward_n(
                robot, v["load.feedforward_fraction"], v["load.incline_deg"]
            ),
            load_share=tuple(v["load.share"]),  # type: ignore[arg-type]  (length checked by __post_init__)
            cmd_timeout_s=v["cmd_timeout_s"],
            state_timeout_s=v["state_timeout_s"],
            roll_override_timeout_s=v["roll_override_timeout_s"],
            bend=BendConfig.from_params(v),
        )

    def __post_init__(self) -> None:
        roll_joint_per_body_rate(self.pipe_diameter_m, self.module_diameter_m)
        if self.sprocket_radius_m <= 0.0:
            raise ValueError("sprocket_radius_m must be > 0")
        if len(self.load_share) != _N or min(self.load_share) < 0 or sum(self.load_share) <= 0:
            raise ValueError(f"load_share: {_N} values >= 0 with a positive sum")
