"""SEA release for a swept side branch (pure, no rclpy; docs/control.md "Taking the swept
branch").

The chain turns into a swept side branch only if the SEAs clamp firmly while module 1 dives
into the entry (it is pressed in by J1 and J2) and then both let go while module 1 turns in,
before its front reaches the crotch: with the SEAs slack, module 2 is no longer pressed onto the
main pipe's straight far wall and follows module 1. :class:`BranchRelease` is that sequence,
armed (:meth:`BranchRelease.arm`, by the route follower for a chosen branch) and ended
(:meth:`BranchRelease.disarm`: the junction passed, any hold, e-stop or fault):

* ``holding``: J2/J3 setpoints ``release.hold_nm`` (the online clamping is lower and falls as
  module 1 swings into the opening, and module 1 then does not turn in far enough);
* ``released``: 0 Nm from the first sample with module 1's yaw relative to module 2, j1 + j2
  from the joint encoders, ≥ ``release.trigger_deg`` after one below it (a rising crossing:
  after a bend the chain may sit at that yaw before the roll into the branch's plane), until
  that yaw, having reached ``release.end_after_deg``, falls back below ``release.end_deg``:
  modules 1 and 2 are both in the branch, and the SEAs clamp again (the online clamping) while
  module 3 turns in. Slack there, module 3 pushed against the chain held by the drives and
  slipped 40 mm (docs/control.md "Through a bend").

Never in a climbing pipe: arming is refused, and an armed release ends, when the IMU incline
exceeds ``release.max_incline_deg`` (with the clamping gone a robot in a vertical pipe falls).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_model.params import ParamSpec, from_fields, resolve_own
from crawler_msgs_py.messages import RobotState, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS

_J1, _J2 = ALL_JOINTS.index("j1"), ALL_JOINTS.index("j2")

#: The branch release's parameters (sea_torque_controller declares them).
RELEASE_SPECS = (
    ParamSpec(
        "release.hold_nm",
        [0.366, 0.275],
        "branch release: J2, J3 setpoints while armed, before the release, Nm (the start preload "
        "of the swept-branch bench)",
        -1.0,
        1.0,
    ),
    ParamSpec(
        "release.trigger_deg",
        10.0,
        "branch release: 0 Nm from j1 + j2 (module 1 turning into the entry) at or above this, deg",
        0.5,
        60.0,
    ),
    ParamSpec(
        "release.end_deg",
        10.0,
        "branch release: ended (the online clamping again) when j1 + j2 falls back below this "
        "after reaching release.end_after_deg (modules 1 and 2 in the branch); 0 = only a "
        "disarm ends it, deg",
        0.0,
        60.0,
    ),
    ParamSpec(
        "release.end_after_deg",
        30.0,
        "branch release: release.end_deg ends it only once j1 + j2 has reached this since the "
        "release, deg",
        0.0,
        90.0,
    ),
    ParamSpec(
        "release.max_incline_deg",
        20.0,
        "branch release: refused, and ended, with the IMU incline beyond ± this, deg",
        0.0,
        45.0,
    ),
)


#: The parameter of a node that asks for the release (route_follower, teleop): which node.
SEA_CONTROLLER_NODE = ParamSpec(
    "sea_controller_node",
    "sea_torque_controller",
    "the sea_torque_controller node whose branch_release service is called (relative name)",
    read_only=True,
)


@dataclass(frozen=True)
class ReleaseConfig:
    """The `RELEASE_SPECS` values, named without their ``release.`` prefix. Raises ValueError
    for a hold that is not a J2, J3 pair."""

    hold_nm: tuple[float, float]
    trigger_deg: float
    end_deg: float
    end_after_deg: float
    max_incline_deg: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> ReleaseConfig:
        """From node parameter values (`RELEASE_SPECS` names, defaults for the missing ones;
        others are ignored)."""
        v = resolve_own(RELEASE_SPECS, values)
        v["release.hold_nm"] = tuple(float(x) for x in v["release.hold_nm"])
        return from_fields(cls, v, "release.")

    def __post_init__(self) -> None:
        if len(self.hold_nm) != 2:
            raise ValueError(f"hold_nm must be a J2, J3 pair, got {list(self.hold_nm)}")
        if self.end_deg > 0.0 and self.end_after_deg <= self.end_deg:
            raise ValueError(
                f"end_after_deg ({self.end_after_deg}) must exceed end_deg ({self.end_deg})"
            )


class BranchRelease:
    """``phase`` off / holding / released; :meth:`update` gives the setpoint that replaces the
    online one (None while off)."""

    def __init__(self, config: ReleaseConfig) -> None:
        self.config = config
        self.phase = "off"
        self._below = False  # j1 + j2 was below the trigger since arming
        self._peak_deg = 0.0  # the largest j1 + j2 since the release
        #: why the last release ended ("" while armed or never armed)
        self.ended = ""

    @property
    def armed(self) -> bool:
        return self.phase != "off"

    def arm(self, incline_deg: float | None) -> tuple[bool, str]:
        """Hold ``hold_nm`` now, release at the trigger. Refused without an IMU incline or
        beyond ``max_incline_deg``. Returns (accepted, message)."""
        limit = self.config.max_incline_deg
        if incline_deg is None:
            return False, "refused: no IMU incline yet"
        if abs(incline_deg) > limit:
            return False, f"refused: incline {incline_deg:.1f}° beyond ±{limit:.1f}°"
        if self.armed:
            return True, f"already armed ({self.phase})"
        self.phase, self.ended, self._below = "holding", "", False
        hold = ", ".join(f"{x:.3f}" for x in self.config.hold_nm)
        return True, f"armed: holding [{hold}] Nm, 0 Nm from j1 + j2 ≥ {self.config.trigger_deg}°"

    def disarm(self, reason: str) -> tuple[bool, str]:
        """Back to the online clamping. Returns (was armed, message)."""
        if not self.armed:
            return False, "not armed"
        self.phase, self.ended = "off", reason
        return True, f"disarmed ({reason}): back to the online clamping"

    def update(self, state: RobotState, incline_deg: float | None) -> SeaSetpoint | None:
        """The setpoint for this joint-state sample, or None (off; also when the incline leaves
        the limit or modules 1 and 2 are in the branch, which disarms)."""
        if not self.armed:
            return None
        c = self.config
        if incline_deg is None or abs(incline_deg) > c.max_incline_deg:
            self.disarm(f"incline {incline_deg}° beyond ±{c.max_incline_deg}°")
            return None
        yaw = math.degrees(float(state.position[_J1]) + float(state.position[_J2]))
        if self.phase == "holding":
            if yaw < c.trigger_deg:
                self._below = True
            elif self._below:
                self.phase, self._peak_deg = "released", yaw
        else:
            self._peak_deg = max(self._peak_deg, yaw)
            if c.end_deg > 0.0 and self._peak_deg >= c.end_after_deg and yaw < c.end_deg:
                self.disarm("modules 1 and 2 in the branch")
                return None
        effort = (0.0, 0.0) if self.phase == "released" else c.hold_nm
        return SeaSetpoint(effort=effort)
