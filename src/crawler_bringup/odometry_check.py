"""The odometry of a run against the simulation's ground truth (pure): what ``omnicrawler run``
reports as ``odom_*`` (docs/control.md "Odometry")."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class OdometryCheck:
    """Fed from ``odom`` (:meth:`add_odom`, stamped), ``odom/distance`` (:meth:`add_distance`,
    the distance of the newest ``odom``: the node publishes the two together) and
    ``ground_truth/pose`` (:meth:`add_pose`); :meth:`report` compares the newest odometry with
    the ground truth at its stamp."""

    _first_t_s: float | None = None
    _last_t_s: float = 0.0
    _position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    _distance_m: float | None = None
    _pose_t_s: list[float] = field(default_factory=list)
    _pose_position: list[np.ndarray] = field(default_factory=list)

    def add_odom(self, t_s: float, position_m: Sequence[float]) -> None:
        """An odometry pose at ``t_s`` (position of base_link in odom, m)."""
        self._first_t_s = t_s if self._first_t_s is None else self._first_t_s
        self._last_t_s, self._position_m = t_s, np.asarray(position_m, dtype=float)

    def add_distance(self, distance_m: float) -> None:
        """The odometry's distance along the pipe (m) of the newest pose."""
        self._distance_m = distance_m

    def add_pose(self, t_s: float, position_m: Sequence[float]) -> None:
        """The true position of base_link in world at ``t_s`` (m)."""
        if not self._pose_t_s or t_s > self._pose_t_s[-1]:
            self._pose_t_s.append(t_s)
            self._pose_position.append(np.asarray(position_m, dtype=float))

    def _true_position(self, t_s: float) -> np.ndarray:
        t, p = np.asarray(self._pose_t_s), np.asarray(self._pose_position)
        return np.array([np.interp(t_s, t, p[:, i]) for i in range(3)])

    def report(self, truth_t_s: Sequence[float], truth_axial_m: Sequence[float]) -> dict[str, Any]:
        """``odom_distance_m`` (the odometry's last distance), ``odom_error_m`` (it minus the
        true axial displacement since the odometry's first pose, from the ground-truth series
        ``truth_t_s`` / ``truth_axial_m``), ``odom_travelled_m`` (the true path length over
        that span), ``odom_error_pct`` (|error| / path length × 100) and
        ``odom_position_error_m`` (|odometry position − true displacement of base_link|); the
        errors are None without ground truth, everything None without odometry."""
        out: dict[str, Any] = dict.fromkeys(
            (
                "odom_distance_m",
                "odom_error_m",
                "odom_travelled_m",
                "odom_error_pct",
                "odom_position_error_m",
            )
        )
        if self._distance_m is None or self._first_t_s is None:
            return out
        out["odom_distance_m"] = round(self._distance_m, 6)
        t0, t1 = self._first_t_s, self._last_t_s
        t, x = np.asarray(truth_t_s, dtype=float), np.asarray(truth_axial_m, dtype=float)
        if t.size >= 2:
            inside = (t > t0) & (t < t1)
            span = np.concatenate([[np.interp(t0, t, x)], x[inside], [np.interp(t1, t, x)]])
            error = self._distance_m - (span[-1] - span[0])
            travelled = float(np.abs(np.diff(span)).sum())
            out["odom_error_m"] = round(error, 6)
            out["odom_travelled_m"] = round(travelled, 6)
            out["odom_error_pct"] = round(100 * abs(error) / travelled, 3) if travelled else None
        if self._pose_t_s:
            moved = self._true_position(t1) - self._true_position(t0)
            error_m = float(np.linalg.norm(self._position_m - moved))
            out["odom_position_error_m"] = round(error_m, 6)
        return out
