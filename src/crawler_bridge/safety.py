"""Pure safety rules of the bridge (no rclpy): the robot's one e-stop latch, and the command
limits every command is clamped to before it reaches a backend.

- :class:`EStopLatch`: anyone may latch it; only a *named* reset clears it (a ``false`` on the
  ``e_stop`` topic is no request at all). It records who latched and who cleared, and when.
- :class:`CommandLimits`: the actuators' limits from ``robot.yaml`` (drive and roll no-load
  speeds and saturation torques, the SEA motors' saturation torque); :meth:`CommandLimits.clamp`
  saturates a command to them and names what it clipped.
- :func:`measured_hold`: what "hold" means before any command when the backend has no idle
  command of its own: the robot as it is measured.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from crawler_model.config import RobotSpec
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, RobotState, SeaCommand
from crawler_msgs_py.names import DRIVE_JOINTS, ROLL_JOINTS, SEA_JOINTS, SEA_MOTORS

UNNAMED = "unnamed caller"


@dataclass
class EStopLatch:
    """The e-stop latch and its record (backend times in s, None = never)."""

    latched: bool = False
    latched_by: str = ""
    latched_at_s: float | None = None
    cleared_by: str = ""
    cleared_at_s: float | None = None
    latches: int = 0
    resets: int = 0
    refusals: int = 0  # clears refused: unnamed resets, false on the e_stop topic

    def latch(self, who: str, now_s: float) -> bool:
        """Latch at backend time ``now_s`` on behalf of ``who`` ("" = unnamed); True if it was
        not latched before (a repeat keeps the first latch's record)."""
        if self.latched:
            return False
        self.latched, self.latched_by, self.latched_at_s = True, who.strip() or UNNAMED, now_s
        self.latches += 1
        return True

    def reset(self, who: str, now_s: float) -> tuple[bool, str]:
        """Clear on behalf of ``who``, which must name the person or node that clears it.
        Returns (success, message); clearing a latch that is not set succeeds and changes
        nothing."""
        who = who.strip()
        if not who:
            self.refusals += 1
            return False, "refused: name who clears the e-stop"
        if not self.latched:
            return True, "e-stop was not latched"
        self.latched, self.cleared_by, self.cleared_at_s = False, who, now_s
        self.resets += 1
        return True, f"e-stop cleared by {who}"

    def ignore_clear(self) -> None:
        """A clear that is no reset (a false on the ``e_stop`` topic): counted, nothing else."""
        self.refusals += 1

    def values(self) -> dict[str, str]:
        """The record, for /diagnostics."""

        def when(t_s: float | None) -> str:
            return "never" if t_s is None else f"{t_s:.3f}"

        return {
            "e_stop": str(self.latched),
            "latched_by": self.latched_by,
            "latched_at_s": when(self.latched_at_s),
            "cleared_by": self.cleared_by,
            "cleared_at_s": when(self.cleared_at_s),
            "latches": str(self.latches),
            "resets": str(self.resets),
            "refused_clears": str(self.refusals),
        }


@dataclass(frozen=True)
class CommandLimits:
    """Largest magnitudes a backend may be commanded: rad/s for speeds, Nm for torques (drive
    torques at the sprocket, SEA torques at the gearbox output)."""

    drive_speed_radps: float
    drive_torque_nm: float
    roll_speed_radps: float
    roll_torque_nm: float
    sea_speed_radps: float
    sea_torque_nm: float

    @classmethod
    def from_robot(cls, robot: RobotSpec) -> CommandLimits:
        """The no-load speeds and saturation torques of ``robot.yaml``'s actuators."""
        return cls(
            drive_speed_radps=robot.drive.no_load_speed_radps,
            drive_torque_nm=robot.drive.saturation_torque_nm,
            roll_speed_radps=robot.roll.no_load_speed_radps,
            roll_torque_nm=robot.roll.saturation_torque_nm,
            sea_speed_radps=robot.sea.no_load_speed_radps,
            sea_torque_nm=robot.sea.saturation_torque_nm,
        )

    def clamp(
        self, command: ModuleCommand | SeaCommand
    ) -> tuple[ModuleCommand | SeaCommand, tuple[str, ...]]:
        """``command`` saturated to the limits, and what was clipped (e.g.
        ``"m1_drive_left.velocity 1e+06 -> 12"``; empty: ``command`` itself is returned)."""
        cls = type(command)
        clipped: list[str] = []
        fields = {}
        for attr, bound in zip(("velocity", "effort"), _bounds(self, cls), strict=True):
            value = getattr(command, attr)
            # the usual case, nothing beyond its bound, on floats (np.clip costs ~10× more)
            if all(-b <= v <= b for v, b in zip(value.tolist(), bound, strict=True)):
                fields[attr] = value
                continue
            fields[attr] = np.clip(value, -np.array(bound), bound)
            for i in np.flatnonzero(fields[attr] != value):
                clipped.append(f"{cls.NAMES[i]}.{attr} {value[i]:.3g} -> {fields[attr][i]:.3g}")
        if not clipped:
            return command, ()
        return cls(**fields), tuple(clipped)


@functools.lru_cache(maxsize=16)
def _bounds(limits: CommandLimits, cls: type) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(velocity, effort) bounds per actuator of a command class, in its NAMES order, built
    once per limits and class."""
    if cls is ModuleCommand:
        drives, rolls = len(DRIVE_JOINTS), len(ROLL_JOINTS)
        return (
            (limits.drive_speed_radps,) * drives + (limits.roll_speed_radps,) * rolls,
            (limits.drive_torque_nm,) * drives + (limits.roll_torque_nm,) * rolls,
        )
    if cls is SeaCommand:
        n = len(SEA_MOTORS)
        return (limits.sea_speed_radps,) * n, (limits.sea_torque_nm,) * n
    raise TypeError(f"no limits for {cls.__name__}")


def measured_hold(state: RobotState, limits: CommandLimits) -> RobotCommand:
    """The hold of a robot found as it is, for a backend without an idle command of its own:
    drives and roll at zero speed, the SEA motors holding the spring torque measured in
    ``state`` (j2/j3 effort, within the SEA torque limit), so the clamping stays as it is."""
    torque = np.clip(
        state.select(SEA_JOINTS, "effort"), -limits.sea_torque_nm, limits.sea_torque_nm
    )
    return RobotCommand(sea=SeaCommand(effort=torque))
