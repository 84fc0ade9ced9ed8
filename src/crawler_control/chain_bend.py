"""Is the chain bent? (pure, no rclpy): the angle between modules 1 and 3 from the J1..J4
encoders, and a detector with a hold time.

In a straight pipe the braced chain keeps modules 1 and 3 parallel, whatever the pipe's
diameter or module 2's tilt: module 1 sits at j1 + j2 to module 2, module 3 at −(j3 + j4)
(J3, link 2 and module 3 are mirrored), so (j1 + j2) + (j3 + j4) = 0. In a bend or a branch
entry the modules follow the curve and that sum is the angle between them (it does not cancel
in a curve: both terms have the curve's sign). While the chain is bent the straight-pipe models
do not hold: module_sync stops holding the modules' track progress equal (the walls of a bend
differ in length) and the online clamping does not lower the SEA setpoints
(docs/control.md "Through a bend").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from crawler_model.params import ParamSpec, from_fields, resolve_own
from crawler_msgs_py.messages import RobotState
from crawler_msgs_py.names import ALL_JOINTS, PASSIVE_JOINTS

_JOINTS = [ALL_JOINTS.index(j) for j in PASSIVE_JOINTS]  # J1..J4

#: The detector's parameters (module_sync and sea_torque_controller declare them).
BEND_SPECS = (
    ParamSpec(
        "bend.threshold_deg",
        15.0,
        "the chain is bent while modules 1 and 3 are more than this off parallel, deg",
        0.5,
        45.0,
    ),
    ParamSpec(
        "bend.straight_s",
        0.5,
        "... and straight again after this long within it, s",
        0.0,
        10.0,
    ),
)


def chain_bend_rad(state: RobotState) -> float:
    """The angle between modules 1 and 3, (j1 + j2) + (j3 + j4), rad (0 in a straight pipe)."""
    j1, j2, j3, j4 = (float(state.position[i]) for i in _JOINTS)
    return (j1 + j2) + (j3 + j4)


@dataclass(frozen=True)
class BendConfig:
    """``threshold_deg``: bent beyond this angle between modules 1 and 3 (deg);
    ``straight_s``: straight again after this long within it (s)."""

    threshold_deg: float = 15.0
    straight_s: float = 0.5

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> BendConfig:
        """From node parameter values (`BEND_SPECS` names; others are ignored). Raises
        ValueError for a bad value."""
        return from_fields(cls, resolve_own(BEND_SPECS, values), "bend.")


class BendDetector:
    """``update(state) -> bent`` per joint-state sample (the state's stamp is the clock)."""

    def __init__(self, config: BendConfig) -> None:
        self.config = config
        self.bent = False
        self.bend_rad = 0.0
        self._straight_since: float | None = None

    def update(self, state: RobotState) -> bool:
        """Bent from the first sample beyond ``threshold_deg``, until ``straight_s`` of samples
        within it."""
        c = self.config
        self.bend_rad = chain_bend_rad(state)
        if abs(self.bend_rad) > math.radians(c.threshold_deg):
            self.bent, self._straight_since = True, None
        elif self.bent:
            if self._straight_since is None or state.stamp_s < self._straight_since:
                self._straight_since = state.stamp_s
            if state.stamp_s - self._straight_since >= c.straight_s:
                self.bent, self._straight_since = False, None
        return self.bent
