"""The one time-series recorder of runs (pure: no ROS, no physics, no plotting).

:class:`Recorder` keeps one row per distinct time with the union of what a run can tell: ground
truth (axial position, roll, per-module wall forces and slip, applied joint torques, in-pipe),
joint states (angles, efforts = the SEA spring torque estimates for J2/J3) and controller
status (SEA references, traction flags). A source fills what it knows; the rest of a row is
NaN. ``omnicrawler run`` fills it from the contract topics
(:class:`crawler_bringup.monitor.ClimbMonitor`), the closed-loop harness and the sim report from
a backend sample per control step (:meth:`Recorder.add_sample`);
:func:`crawler_bringup.climb_plot.plot_climb` draws it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import RobotState, roll_about_axis
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, SEA_JOINTS

_SEA = [PASSIVE_JOINTS.index(j) for j in SEA_JOINTS]


def _nan(width: int) -> np.ndarray:
    fill = np.full(width, math.nan)
    fill.setflags(write=False)  # one shared fill per column
    return fill


#: The value of a column in a row its source did not fill (NaN of the column's width).
_FILL: dict[str, Any] = {
    "axial_m": math.nan,
    "roll_rad": math.nan,
    "normal_n": _nan(len(MODULES)),
    "traction_n": _nan(len(MODULES)),
    "slip_mps": _nan(len(MODULES)),
    "joint_torque_nm": _nan(len(PASSIVE_JOINTS)),
    "joint_angle_rad": _nan(len(PASSIVE_JOINTS)),
    "joint_effort_nm": _nan(len(PASSIVE_JOINTS)),
    "sea_reference_nm": _nan(len(SEA_JOINTS)),
    "traction": _nan(len(MODULES)),
    "in_pipe": math.nan,
}


@dataclass
class Recorder:
    """Time series of a run, one row per distinct time (SI units; rows in time order).

    Ground truth: ``axial_m`` (displacement of base_link along the pipe axis, m), ``roll_rad``
    (IMU roll about the source's pipe axis, unwrapped), per module ``normal_n``, ``traction_n``
    (N) and ``slip_mps``, ``joint_torque_nm`` (the torques applied at J1..J4), ``in_pipe``. Joint
    states: ``joint_angle_rad``, ``joint_effort_nm`` (J1..J4). Controllers: ``sea_reference_nm``
    (J2, J3), ``traction`` (per-module flags of module_sync). Columns a source cannot fill are
    NaN.
    """

    t_s: list[float] = field(default_factory=list)
    axial_m: list[float] = field(default_factory=list)
    roll_rad: list[float] = field(default_factory=list)
    normal_n: list[np.ndarray] = field(default_factory=list)
    traction_n: list[np.ndarray] = field(default_factory=list)
    slip_mps: list[np.ndarray] = field(default_factory=list)
    joint_torque_nm: list[np.ndarray] = field(default_factory=list)
    joint_angle_rad: list[np.ndarray] = field(default_factory=list)
    joint_effort_nm: list[np.ndarray] = field(default_factory=list)
    sea_reference_nm: list[np.ndarray] = field(default_factory=list)
    traction: list[Any] = field(default_factory=list)
    in_pipe: list[Any] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t_s)

    def add(self, t_s: float, **values: Any) -> None:
        """Values of some columns at ``t_s`` (s): a new row, or, at the newest row's time, the
        rest of that row. Raises ValueError for an unknown column."""
        unknown = values.keys() - _FILL.keys()
        if unknown:
            raise ValueError(f"no such column: {', '.join(sorted(unknown))}")
        if self.t_s and t_s == self.t_s[-1]:
            for name, value in values.items():
                getattr(self, name)[-1] = value
            return
        self.t_s.append(t_s)
        for name, fill in _FILL.items():
            getattr(self, name).append(values.get(name, fill))

    def add_contacts(self, t_s: float, contacts: ContactTruth) -> None:
        """The ground-truth wall contact at ``t_s``."""
        self.add(
            t_s,
            axial_m=contacts.axial_position_m,
            normal_n=np.asarray(contacts.normal_force_n),
            traction_n=np.asarray(contacts.traction_force_n),
            slip_mps=np.asarray(contacts.slip_velocity_mps),
        )

    def add_state(self, t_s: float, state: RobotState) -> None:
        """The passive joints' angles and efforts of a joint state at ``t_s``."""
        self.add(
            t_s,
            joint_angle_rad=state.select(PASSIVE_JOINTS),
            joint_effort_nm=state.select(PASSIVE_JOINTS, "effort"),
        )

    def add_sample(
        self, t_s: float, sample: BackendSample, axis: Sequence[float], **values: Any
    ) -> None:
        """A backend sample at ``t_s``: its joint state, ground-truth contacts (if any) and the
        IMU roll about ``axis`` (unwrapped against the previous row), plus ``values``."""
        if sample.imu is not None:
            roll = roll_about_axis(sample.imu.orientation, axis)
            last = self.roll_rad[-1] if self.roll_rad else math.nan
            if not math.isnan(last):  # unwrap
                roll = last + math.remainder(roll - last, 2 * math.pi)
            values["roll_rad"] = roll
        self.add_state(t_s, sample.state)
        if sample.contacts is not None:
            self.add_contacts(t_s, sample.contacts)
        self.add(t_s, **values)

    def array(self, name: str, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        """Column ``name`` as an array (rows × width), optionally only ``rows`` (a slice or a
        mask)."""
        return np.array(getattr(self, name))[rows]

    def has(self, name: str) -> np.ndarray:
        """Mask of the rows in which column ``name`` was filled."""
        filled = ~np.isnan(np.array(getattr(self, name), dtype=float))
        return filled if filled.ndim == 1 else filled.any(axis=1)

    def sea_torque_nm(self, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        """The SEA spring torque estimates J2, J3 (joint-state efforts), Nm."""
        return self.array("joint_effort_nm", rows)[:, _SEA]

    def window(self, t0: float, t1: float = math.inf) -> slice:
        """Row slice of the samples with t0 ≤ t < t1 (s)."""
        t = self.array("t_s")
        return slice(int(np.searchsorted(t, t0 - 1e-9)), int(np.searchsorted(t, t1 - 1e-9)))

    def speed_mps(self, t0: float, t1: float = math.inf) -> float:
        """Mean axial speed between t0 and t1 (ground truth), m/s."""
        w = self.window(t0, t1)
        t, x = self.array("t_s", w), self.array("axial_m", w)
        return float((x[-1] - x[0]) / (t[-1] - t[0]))
