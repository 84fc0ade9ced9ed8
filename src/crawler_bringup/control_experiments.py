"""The measurements of docs/control.md ("Measured in closed loop") on a
:class:`crawler_bringup.closed_loop.ClosedLoop`, so that the acceptance tests
(``test/test_closed_loop.py``) and ``bench/control_response.py`` run the same experiments:
:func:`step_response`, :func:`sine_gain`, :func:`bandwidth_hz` (with :func:`speed_bound_hz`),
:func:`align_roll`, :func:`traction_loss`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crawler_bringup.closed_loop import ClosedLoop
from crawler_control.roll_alignment import Phase
from crawler_model.config import RobotParams
from crawler_msgs_py.messages import SeaSetpoint
from crawler_msgs_py.names import SEA_JOINTS


def speed_bound_hz(amplitude_nm: float) -> float:
    """The motor-speed bound on the torque bandwidth for a sine of amplitude A (Nm):
    f ≤ ω_max k_s / (2π A), with the SEA motor's no-load speed and k_s from robot.yaml."""
    robot = RobotParams.from_yaml()
    rate = robot.sea_no_load_speed_radps * robot.sea_stiffness_nm_per_rad
    return rate / (2.0 * math.pi * amplitude_nm)


@dataclass(frozen=True)
class StepResult:
    """One SEA's response to a setpoint step: 10–90 % rise time (s), overshoot and
    steady-state error (fractions of the step; the error is the mean over the last 0.1 s)."""

    before_nm: float
    after_nm: float
    rise_s: float
    overshoot: float
    steady_state_error: float


def step_response(
    loop: ClosedLoop, before_nm: np.ndarray, after_nm: np.ndarray, duration_s: float = 0.4
) -> list[StepResult]:
    """Step both SEA setpoints from ``before_nm`` (where they are) to ``after_nm`` and measure
    the estimated spring torques over ``duration_s``. Returns J2, J3."""
    assert loop.sea is not None
    t0 = loop.backend.now_s()
    loop.sea.set_setpoint(SeaSetpoint(effort=np.asarray(after_nm, dtype=float)))
    tr = loop.run(duration_s)
    w = tr.window(t0)
    t, y = tr.array("t_s", w) - t0, tr.sea_torque_nm(w)
    out = []
    for k in range(len(SEA_JOINTS)):
        a, b = float(before_nm[k]), float(after_nm[k])
        n = (y[:, k] - a) / (b - a)
        rise = (
            float(t[np.argmax(n >= 0.9)] - t[np.argmax(n >= 0.1)]) if n.max() >= 0.9 else math.inf
        )
        final = float(np.mean(y[t > duration_s - 0.1, k]))
        out.append(
            StepResult(a, b, rise, max(0.0, float(n.max()) - 1.0), abs(final - b) / abs(b - a))
        )
    return out


def sine_gain(
    loop: ClosedLoop, base_nm: np.ndarray, amplitude_nm: float, freq_hz: float, cycles: int = 4
) -> np.ndarray:
    """Gain |τ| / A of both SEAs for the setpoint base + A sin(2π f t): the fundamental of the
    estimated torque over the last ``cycles`` periods (after ≥ 0.3 s of settling), then the
    setpoint back to base for 0.15 s. Returns J2, J3."""
    assert loop.sea is not None
    sea, base = loop.sea, np.asarray(base_nm, dtype=float)
    t0 = loop.backend.now_s()
    periods = math.ceil(0.3 * freq_hz) + cycles
    omega = 2.0 * math.pi * freq_hz

    def drive(lp: ClosedLoop) -> None:
        t = lp.backend.now_s() - t0
        sea.set_setpoint(SeaSetpoint(effort=base + amplitude_nm * math.sin(omega * t)))

    tr = loop.run(periods / freq_hz, drive)
    w = tr.window(t0 + (periods - cycles) / freq_hz)
    t, y = tr.array("t_s", w) - t0, tr.sea_torque_nm(w)
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    sea.set_setpoint(SeaSetpoint(effort=base))
    loop.run(0.15)
    return np.hypot(coef[0], coef[1]) / amplitude_nm


def bandwidth_hz(
    loop: ClosedLoop,
    base_nm: np.ndarray,
    amplitude_nm: float,
    lo_hz: float,
    hi_hz: float,
    rel_tol: float = 0.05,
) -> float:
    """−3 dB frequency (gain 1/√2, the lower of J2/J3) between ``lo_hz`` (gain above) and
    ``hi_hz`` (below), by bisection on a log scale to ``rel_tol``. Raises ValueError if the
    bracket does not hold."""

    def gain(f: float) -> float:
        return float(sine_gain(loop, base_nm, amplitude_nm, f).min())

    half = 1.0 / math.sqrt(2.0)
    if gain(lo_hz) < half or gain(hi_hz) >= half:
        raise ValueError(f"−3 dB point not within [{lo_hz}, {hi_hz}] Hz at A = {amplitude_nm} Nm")
    while hi_hz / lo_hz > 1.0 + rel_tol:
        mid = math.sqrt(lo_hz * hi_hz)
        if gain(mid) >= half:
            lo_hz = mid
        else:
            hi_hz = mid
    return math.sqrt(lo_hz * hi_hz)


@dataclass(frozen=True)
class RollResult:
    """Roll alignment: final phase, time to done (s, None if not done), final error and
    overshoot past the target (deg, from the trace's IMU roll), the smallest normal force of
    each module and the axial drift (mm) while it ran."""

    phase: str
    done_s: float | None
    error_deg: float
    overshoot_deg: float
    min_normal_n: tuple[float, ...]
    axial_drift_mm: float


def align_roll(loop: ClosedLoop, target_rad: float, timeout_s: float = 15.0) -> RollResult:
    """Engage roll alignment to the absolute roll ``target_rad`` and run until it finishes
    (plus 0.5 s to see the robot come to rest) or ``timeout_s``; the crawl command stays 0."""
    assert loop.roll is not None
    loop.crawl_mps = 0.0
    tr = loop.trace
    start_roll, start_x, t0 = tr.roll_rad[-1], tr.axial_m[-1], loop.backend.now_s()
    loop.roll.engage(target_rad)
    done = None
    while loop.backend.now_s() - t0 < timeout_s and loop.roll.phase is Phase.ALIGNING:
        loop.step()
    if loop.roll.phase is Phase.DONE:
        done = loop.backend.now_s() - t0
    loop.run(0.5)
    w = tr.window(t0)
    roll = tr.array("roll_rad", w)
    target = start_roll + math.remainder(target_rad - start_roll, 2 * math.pi)
    sense = 1.0 if target >= start_roll else -1.0
    return RollResult(
        loop.roll.phase.value,
        done,
        math.degrees(target - roll[-1]),
        max(0.0, math.degrees(float((sense * (roll - target)).max()))),
        tuple(float(v) for v in tr.array("normal_n", w).min(axis=0)),
        1000.0 * (tr.axial_m[-1] - start_x),
    )


@dataclass(frozen=True)
class TractionLossResult:
    """Module ``module`` without traction from ``t0_s`` for ``duration_s`` while crawling at
    ``command_mps``: mean speed before (1 s), in and after (from 0.3 s after) the window, the
    time until module_sync flagged it (s, None if never), whether another module was flagged
    in the window, and whether the robot stayed in the pipe."""

    command_mps: float
    speed_before_mps: float
    speed_window_mps: float
    speed_after_mps: float
    detect_s: float | None
    others_flagged: bool
    in_pipe: bool


def traction_loss(
    loop: ClosedLoop, module: int, speed_mps: float, duration_s: float = 2.0, after_s: float = 1.0
) -> TractionLossResult:
    """Crawl at ``speed_mps`` (1 s to get going, 1 s measured), take module ``module``'s
    traction away for ``duration_s`` (``SimBackend.set_traction``), give it back, crawl on for
    ``after_s``."""
    b, tr = loop.backend, loop.trace
    loop.crawl_mps = speed_mps
    loop.run(2.0)
    t1 = b.now_s()
    b.set_traction(module, False)
    loop.run(duration_s)
    b.set_traction(module, True)
    t2 = b.now_s()
    loop.run(after_s)
    w = tr.window(t1, t2)
    flags = tr.array("traction", w).astype(bool)
    lost = np.flatnonzero(~flags[:, module])
    return TractionLossResult(
        speed_mps,
        tr.speed_mps(t1 - 1.0, t1),
        tr.speed_mps(t1, t2),
        tr.speed_mps(t2 + 0.3),
        tr.t_s[w][lost[0]] - t1 if lost.size else None,
        not np.delete(flags, module, axis=1).all(),
        all(tr.in_pipe),
    )
