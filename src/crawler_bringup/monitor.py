"""What a run did, from the contract topics (pure): the climb from ground truth
(:class:`ClimbMonitor`, its samples kept in a :class:`crawler_bringup.recorder.Recorder`), the SEA
torque tracking (:class:`TorqueTracking`) and a one-line :func:`verdict`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crawler_bringup.recorder import Recorder
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import RobotState
from crawler_msgs_py.names import MODULES, SEA_JOINTS

FALL_THRESHOLD_M = 0.05
CONTACT_LOST_N = 0.05  # total wall normal force below this = no contact, N
CONTACT_LOST_S = 0.1  # ... for this long (after contact was made) = lost the wall, s


@dataclass
class ClimbMonitor:
    """Climb figures from ground truth, fed sample by sample (pure); the samples go to
    ``recorder`` (:class:`crawler_bringup.recorder.Recorder`).

    ``climbed_m`` is the newest axial displacement of ``base_link`` (+ = toward module 1, up in
    a vertical pipe). Slip per module is the time integral of its slip velocity, except while
    the robot, having touched the wall, has no contact (total normal force < ``contact_lost_n``)
    and from the loss of the wall contact on (a track spinning outside the pipe does not slip on
    it); ``max_slip_m`` the largest magnitude any module reached. The robot *fell* when it ended
    up more than ``fall_threshold_m`` behind its best position in the commanded direction — for
    a climb, it slid back that far from its highest point; for a descent, it went that much
    further down than commanded. The commanded speed is ``speed_mps`` from ``speed_from_s`` on,
    replaced from then on by each `command` (the operator's ``cmd_body``, e.g. a joy script that
    climbs and comes back down). The wall contact is lost when the total normal force stays
    below ``contact_lost_n`` for ``contact_lost_s`` after contact was made. Diagnostics at WARN
    or above are kept (first message per status name).
    """

    speed_mps: float
    speed_from_s: float = 0.0
    fall_threshold_m: float = FALL_THRESHOLD_M
    contact_lost_n: float = CONTACT_LOST_N
    contact_lost_s: float = CONTACT_LOST_S
    recorder: Recorder = field(default_factory=Recorder)
    _state_stamp_s: float | None = None
    _pending: ContactTruth | None = None
    _first_t_s: float | None = None
    _last_t_s: float | None = None
    _slip_m: np.ndarray = field(default_factory=lambda: np.zeros(len(MODULES)))
    _max_slip_m: float = 0.0
    _command_mps: float | None = None
    _descent_m: float = 0.0
    _best_m: float = -math.inf
    _drawdown_m: float = 0.0
    _fell_at_s: float | None = None
    _had_contact: bool = False
    _no_contact_since_s: float | None = None
    _contact_lost_at_s: float | None = None
    _diagnostics: dict[str, Diagnostic] = field(default_factory=dict)
    _route_m: list[tuple[float, float, float]] = field(default_factory=list)
    _route_t_s: float = -math.inf

    @property
    def route_m(self) -> np.ndarray:
        """The true positions of base_link (world, m), N×3 in time order: the route it took."""
        return np.array(self._route_m).reshape(-1, 3)

    def add_pose(self, t_s: float, position_m: tuple[float, float, float]) -> None:
        """A ground-truth position of base_link at ``t_s`` (s; older or repeated stamps are
        ignored)."""
        if t_s > self._route_t_s:
            self._route_t_s = t_s
            self._route_m.append(position_m)

    @property
    def t_s(self) -> list[float]:
        """Times of the ground-truth samples, s."""
        rec = self.recorder
        return rec.array("t_s", rec.has("axial_m")).tolist()

    @property
    def axial_m(self) -> list[float]:
        """Axial displacement of the ground-truth samples, m."""
        rec = self.recorder
        return rec.array("axial_m", rec.has("axial_m")).tolist()

    def set_time(self, t_s: float) -> None:
        """The stamp of the newest state. It dates the ground-truth sample of the same cycle,
        which carries no stamp and may arrive before or after its state."""
        self._state_stamp_s = t_s
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self.add_contacts(pending)

    def command(self, speed_mps: float) -> None:
        """The operator's newest crawl speed (m/s, + = toward module 1), valid from the newest
        sample on."""
        self._command_mps = speed_mps

    def _commanded_mps(self, t_s: float) -> float:
        if self._command_mps is not None:
            return self._command_mps
        return self.speed_mps if t_s >= self.speed_from_s else 0.0

    def add_state(self, state: RobotState) -> None:
        """A state for the joint record (also dates ground truth, see `set_time`)."""
        self.recorder.add_state(state.stamp_s, state)
        self.set_time(state.stamp_s)

    def add_contacts(self, contacts: ContactTruth, t_s: float | None = None) -> None:
        """One ground-truth sample at ``t_s`` (default: the newest state stamp not used yet;
        without one the sample waits for the next state)."""
        t = self._state_stamp_s if t_s is None else t_s
        last = self._last_t_s
        if t is None or (last is not None and t <= last):
            self._pending = contacts
            return
        in_contact = contacts.normal_force_n.sum() >= self.contact_lost_n
        on_wall = self._contact_lost_at_s is None and (in_contact or not self._had_contact)
        if last is None:
            self._first_t_s = t
        elif on_wall:
            self._slip_m += contacts.slip_velocity_mps * (t - last)
            self._max_slip_m = max(self._max_slip_m, float(np.max(np.abs(self._slip_m))))
        if last is not None:
            self._descent_m += min(self._commanded_mps(last), 0.0) * (t - last)
        x = contacts.axial_position_m
        progress = x - self._descent_m
        self._best_m = max(self._best_m, progress)
        self._drawdown_m = max(self._drawdown_m, self._best_m - progress)
        if self._fell_at_s is None and self._drawdown_m > self.fall_threshold_m:
            self._fell_at_s = t
        if in_contact:
            self._had_contact, self._no_contact_since_s = True, None
        elif self._had_contact and self._no_contact_since_s is None:
            self._no_contact_since_s = t
        if (
            self._contact_lost_at_s is None
            and self._no_contact_since_s is not None
            and t - self._no_contact_since_s >= self.contact_lost_s
        ):
            self._contact_lost_at_s = self._no_contact_since_s
        self._last_t_s = t
        self.recorder.add_contacts(t, contacts)

    def add_diagnostic(self, entry: Diagnostic, t_s: float) -> None:
        if entry.level >= Level.WARN and entry.level != Level.STALE:
            self._diagnostics.setdefault(entry.name, entry)

    @property
    def fell(self) -> bool:
        return self._fell_at_s is not None

    def faults(self) -> list[str]:
        out = [f"{d.level.name}: {d.name}: {d.message}" for d in self._diagnostics.values()]
        if self._fell_at_s is not None:
            out.append(
                f"fell: {self._drawdown_m:.3f} m behind its best position "
                f"(first > {self.fall_threshold_m} m at t = {self._fell_at_s:.3f} s)"
            )
        if self._contact_lost_at_s is not None:
            out.append(f"lost wall contact at t = {self._contact_lost_at_s:.3f} s")
        if self._last_t_s is None:
            out.append("no ground truth received (backend without ground truth?)")
        return out

    def report(self) -> dict[str, Any]:
        """climbed_m, peak_m (the largest displacement toward module 1), mean_speed_mps (over
        the observed window from ``speed_from_s``), max_slip_m, fell, faults."""
        t, x = self.t_s, self.axial_m
        climbed = x[-1] if x else 0.0
        first = int(np.searchsorted(t, self.speed_from_s - 1e-9))
        first = min(first, max(len(t) - 1, 0))
        span = t[-1] - t[first] if len(t) > 1 else 0.0
        moved = climbed - x[first] if x else 0.0
        return {
            "climbed_m": round(climbed, 6),
            "peak_m": round(max(x), 6) if x else 0.0,
            "mean_speed_mps": round(moved / span, 6) if span > 0 else 0.0,
            "max_slip_m": round(self._max_slip_m, 6),
            "fell": self.fell,
            "faults": self.faults(),
        }


@dataclass
class TorqueTracking:
    """SEA torque tracking (pure): the spring torque estimates of J2/J3 (``joint_states``
    effort) against the newest setpoint on ``sea_setpoints``, over the samples from ``from_s``
    (backend time) on that have a setpoint."""

    from_s: float = 0.0
    setpoint_nm: np.ndarray | None = None
    setpoints: list[tuple[float, np.ndarray]] = field(default_factory=list)
    _sum_sq: np.ndarray = field(default_factory=lambda: np.zeros(len(SEA_JOINTS)))
    _count: int = 0
    _last_t_s: float = 0.0

    def set_setpoint(self, effort_nm: Any) -> None:
        """A new setpoint (Nm, J2, J3), valid from the newest sample's time on."""
        self.setpoint_nm = np.asarray(effort_nm, dtype=float).copy()
        self.setpoints.append((self._last_t_s, self.setpoint_nm))

    def add(self, t_s: float, torque_nm: Any) -> None:
        """One sample of the measured torques (Nm, J2, J3) at ``t_s``."""
        self._last_t_s = t_s
        if self.setpoint_nm is not None and t_s >= self.from_s - 1e-9:
            self._sum_sq += (np.asarray(torque_nm, dtype=float) - self.setpoint_nm) ** 2
            self._count += 1

    def rms_error_nm(self) -> list[float] | None:
        """RMS of measured − setpoint per SEA (Nm), None before any setpoint sample."""
        if self._count == 0:
            return None
        return [round(float(v), 6) for v in np.sqrt(self._sum_sq / self._count)]


def verdict(report: dict[str, Any]) -> str:
    """One line on what the robot physically did (from the report's fields)."""
    if report["fell"]:
        return f"SLIPS: lost its grip (net {report['climbed_m']:+.3f} m, see faults)"
    if any(f.startswith("lost wall contact") for f in report["faults"]):
        return "LOST THE WALL: no wall contact (see faults)"
    if abs(report["climbed_m"]) < 0.005:
        return f"HOLDS: net {1000 * report['climbed_m']:+.1f} mm"
    way = "climbs" if report["climbed_m"] > 0 else "descends"
    peak = report.get("peak_m", report["climbed_m"])
    there = (
        f" (up to {peak:+.3f} m and back)" if peak - report["climbed_m"] > FALL_THRESHOLD_M else ""
    )
    return (
        f"HOLDS and {way} {report['climbed_m']:+.3f} m{there} at "
        f"{report['mean_speed_mps']:+.4f} m/s mean, max slip {report['max_slip_m']:.4f} m"
    )
