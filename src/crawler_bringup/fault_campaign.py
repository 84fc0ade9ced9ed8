"""The fault campaign's rows (pure: no ROS): what ``bench/faults.py`` measures for each injected
fault — detected (and how long after the injection), the safe state, the robot's drift, recovered
— from the time series it recorded, and the table it prints (docs/safety.md, "Fault campaign").

Times are backend seconds, positions the ground-truth axial displacement in metres; drifts are
reported in millimetres.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from crawler_msgs_py.diagnostics import Diagnostic, Level

SCENARIO = "vertical_glossy"
SPEED_MPS = 0.1  # the climb
FAULT_AT_S = 2.0  # backend time of the injection
HOLD_S = 1.5  # observed after the injection, before the fault ends
RECOVER_S = 1.5  # observed after the fault ended (or the re-enable / restart)
#: A row holds when its drift stays below this, mm (the campaign's pass line).
MAX_DRIFT_MM = 5.0
#: "Climbs again": the mean speed over the recovery window reaches this share of the command.
CLIMB_SHARE = 0.5


@dataclass(frozen=True)
class FaultRow:
    """One row of the campaign.

    ``drift_mm``: for a fault the design holds the robot through, the largest distance from
    where it was when the fault was detected, until the fault ended (the hold); for one it
    rides through (``holds`` False: the robot climbs on by design), the largest deviation from
    the commanded climb. ``run_on_mm``: how far it moved between the injection and the
    detection. ``recovered``: "yes", "no", "after re-enable" or "after reset".
    """

    fault: str
    backend: str
    detected: bool
    detect_after_s: float | None
    safe_state: str
    drift_mm: float | None
    recovered: str
    note: str = ""
    run_on_mm: float | None = None
    holds: bool = True

    @property
    def ok(self) -> bool:
        """Detected, and within `MAX_DRIFT_MM` (a row without a drift needs only detection)."""
        return self.detected and (self.drift_mm is None or self.drift_mm < MAX_DRIFT_MM)

    def to_dict(self) -> dict[str, object]:
        return asdict(self) | {"ok": self.ok}


def _window(t: np.ndarray, x: np.ndarray, start_s: float, end_s: float) -> tuple[np.ndarray, ...]:
    keep = (t >= start_s - 1e-9) & (t <= end_s + 1e-9)
    return t[keep], x[keep]


def position_at(t: Sequence[float], x: Sequence[float], t_s: float) -> float:
    """The last position sampled at or before ``t_s`` (the first sample if none is). Raises
    ValueError for an empty series."""
    ta, xa = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    if ta.size == 0:
        raise ValueError("no samples")
    before = np.flatnonzero(ta <= t_s + 1e-9)
    return float(xa[before[-1]] if before.size else xa[0])


def hold_drift_mm(t: Sequence[float], x: Sequence[float], start_s: float, end_s: float) -> float:
    """The largest distance from the position at ``start_s`` over [start_s, end_s], mm."""
    x0 = position_at(t, x, start_s)
    _, xw = _window(np.asarray(t, dtype=float), np.asarray(x, dtype=float), start_s, end_s)
    return round(1000.0 * float(np.max(np.abs(xw - x0), initial=0.0)), 2)


def path_deviation_mm(
    t: Sequence[float], x: Sequence[float], start_s: float, end_s: float, speed_mps: float
) -> float:
    """The largest deviation from the climb at ``speed_mps`` from the position at ``start_s``
    over [start_s, end_s], mm."""
    x0 = position_at(t, x, start_s)
    tw, xw = _window(np.asarray(t, dtype=float), np.asarray(x, dtype=float), start_s, end_s)
    path = x0 + speed_mps * (tw - start_s)
    return round(1000.0 * float(np.max(np.abs(xw - path), initial=0.0)), 2)


def moved_mm(t: Sequence[float], x: Sequence[float], start_s: float, end_s: float) -> float:
    """Displacement between ``start_s`` and ``end_s``, mm."""
    return round(1000.0 * (position_at(t, x, end_s) - position_at(t, x, start_s)), 2)


def climbs(
    t: Sequence[float], x: Sequence[float], start_s: float, end_s: float, speed_mps: float
) -> bool:
    """Whether the mean speed over [start_s, end_s] reaches `CLIMB_SHARE` of ``speed_mps``."""
    if end_s <= start_s:
        return False
    speed = (position_at(t, x, end_s) - position_at(t, x, start_s)) / (end_s - start_s)
    return speed >= CLIMB_SHARE * speed_mps


#: A test on one status.
Predicate = Callable[[Diagnostic], bool]
#: ``/diagnostics`` as recorded: (backend time of the array, its statuses).
DiagnosticLog = Sequence[tuple[float, Sequence[Diagnostic]]]


def status(suffix: str, level: Level = Level.WARN) -> Predicate:
    """A status whose name ends with ``suffix`` at ``level`` or worse."""
    return lambda d: d.name.endswith(suffix) and d.level >= level


def detection(log: DiagnosticLog, pred: Predicate, t0_s: float) -> tuple[float | None, str]:
    """(backend time of the first status matching ``pred`` at or after ``t0_s``, its message);
    (None, "") if none does."""
    for stamp, entries in log:
        if stamp >= t0_s - 1e-9:
            hit = next((d for d in entries if pred(d)), None)
            if hit is not None:
                return stamp, hit.message
    return None, ""


def last_status(log: DiagnosticLog, suffix: str) -> Diagnostic | None:
    """The newest status whose name ends with ``suffix``."""
    for _, entries in reversed(log):
        for d in entries:
            if d.name.endswith(suffix):
                return d
    return None


@dataclass(frozen=True)
class Outcome:
    """What a row observed, in backend time: the injection ``t0``, the detection (None: not
    detected) and its status message, the end of the fault, and the window in which the robot
    should climb again (None: no recovery tried)."""

    t0: float
    detect: float | None
    message: str
    fault_end: float
    recover: tuple[float, float] | None = None


def make_row(
    fault: str,
    backend: str,
    t: Sequence[float],
    x: Sequence[float],
    o: Outcome,
    *,
    safe_state: str = "",
    recovered_as: str = "yes",
    note: str = "",
    holds: bool = True,
) -> FaultRow:
    """The row of one fault from the axial series (t, x) and what was observed; ``safe_state``
    defaults to the detecting status's message, ``recovered_as`` is what "climbs again" is
    reported as (e.g. "after re-enable")."""
    start = o.t0 if o.detect is None else o.detect
    if holds:
        drift = hold_drift_mm(t, x, start, o.fault_end)
    else:
        drift = path_deviation_mm(t, x, o.t0, o.fault_end, SPEED_MPS)
    recovered = "no"
    if o.recover is not None and climbs(t, x, *o.recover, SPEED_MPS):
        recovered = recovered_as
    return FaultRow(
        fault,
        backend,
        o.detect is not None,
        None if o.detect is None else round(o.detect - o.t0, 3),
        safe_state or o.message,
        drift,
        recovered,
        note,
        run_on_mm=None if o.detect is None or not holds else moved_mm(t, x, o.t0, o.detect),
        holds=holds,
    )


def _cell(value: object) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def markdown(rows: Iterable[FaultRow]) -> str:
    """The campaign as a markdown table (a failing row's drift in bold)."""
    head = (
        "| fault | backend | detected | after, s | safe state | run-on, mm | drift, mm | "
        "recovered | note |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        drift = _cell(r.drift_mm)
        if r.drift_mm is not None and r.drift_mm >= MAX_DRIFT_MM:
            drift = f"**{drift}**"
        after = None if r.detect_after_s is None else round(r.detect_after_s, 3)
        cells = [r.fault, r.backend, _cell(r.detected), _cell(after), r.safe_state]
        cells += [_cell(r.run_on_mm), drift, r.recovered, r.note]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines)
