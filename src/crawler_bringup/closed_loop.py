"""The pure controllers stepped in lockstep with a backend, without ROS (tests and bench).

One :meth:`ClosedLoop.step` is what the bridge and the nodes do per joint-state sample:
``ModuleSync.update`` on the latest sample (``RollAlignment.update`` on its IMU first, the rate
handed to module_sync as the roll override), ``SeaTorqueController.update``, ``write``,
``advance`` by the control period, ``read``. It is deterministic and as fast as the backend.

The measurements of docs/control.md ("Measured in closed loop") are functions here, so the
acceptance tests (``test/test_closed_loop.py``) and ``bench/control_response.py`` run the same
experiments: :func:`step_response`, :func:`sine_gain`, :func:`bandwidth_hz`, :func:`align_roll`,
:func:`traction_loss`. :func:`build` puts a scenario, the controllers and their configurations
together (:func:`module_sync_config`, :func:`sea_config`: robot.yaml and the cores' defaults).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from crawler_control.module_sync import ModuleSync, ModuleSyncConfig
from crawler_control.roll_alignment import Phase, RollAlignment, RollAlignmentConfig
from crawler_control.sea_control import SeaConfig, SeaLimits, SeaTorqueController
from crawler_model import statics
from crawler_model.config import RobotParams, load_yaml
from crawler_msgs_py.messages import (
    BodyCommand,
    ModuleCommand,
    RobotCommand,
    SeaCommand,
    SeaSetpoint,
    roll_about_axis,
)
from crawler_msgs_py.names import PASSIVE_JOINTS, SEA_JOINTS
from crawler_sim_bridge.backend import SimBackend

_SEA = [PASSIVE_JOINTS.index(j) for j in SEA_JOINTS]

#: The paper's headline made physically consistent (docs/control.md, "The headline"), from the
#: same config/run.yaml as ``omnicrawler run`` and ``make demo``: the robot's four springs are
#: the ``springs`` statics optimum (SimBackend ``preload_from``); with J2/J3 as SEAs they keep
#: J1/J4 and the SEA torque controller is scheduled with ``sea_schedule`` for μ 0.55
#: (``scheduled_setpoints``); the drive feed-forward is shared by that case's statics normal
#: forces (`statics_load_share`).
_RUN = load_yaml("run.yaml")["run"]
HEADLINE_SPRINGS: tuple[str, float, float] = (
    _RUN["springs"]["model"],
    float(_RUN["springs"]["mu"]),
    float(_RUN["springs"]["margin"]),
)
HEADLINE_SEA_SCHEDULE: dict[str, Any] = {
    "mu": 0.55,
    "model": _RUN["sea_schedule"]["model"],
    "margin": float(_RUN["sea_schedule"]["margin"]),
}
#: Singular module at μ 0.7: SEAs scheduled for μ/2, so that modules 1 and 3 alone can carry
#: the weight (module 2 is pressed by both links, N2 ≈ N1 + N3).
SINGULAR_SEA_SCHEDULE: dict[str, Any] = {"mu": 0.35, "model": "paper", "margin": 1.0}


def module_sync_config(
    params: RobotParams | None = None, incline_deg: float = 90.0, **overrides: Any
) -> ModuleSyncConfig:
    """ModuleSyncConfig for this robot: geometry, speed limits (robot.yaml) and the whole weight
    component along a pipe of ``incline_deg`` as feed-forward, as the node builds it;
    ``overrides`` replace fields (e.g. ``load_share``)."""
    params = params or RobotParams.from_yaml()
    data = load_yaml("robot.yaml")["robot"]
    base = ModuleSyncConfig(
        sprocket_radius_m=params.sprocket_radius_m,
        module_diameter_m=params.module_diameter_m,
        motors_per_module=params.motors_per_module,
        max_drive_speed_radps=float(data["drive"]["no_load_speed_radps"]),
        max_roll_speed_radps=float(data["roll"]["no_load_speed_radps"]),
        load_n=params.total_weight_n * math.sin(math.radians(incline_deg)),
    )
    return replace(base, **overrides)


def sea_config(**limit_overrides: Any) -> SeaConfig:
    """SeaConfig with the default gains and the hardware limits from robot.yaml, as the node
    computes them; ``limit_overrides`` replace SeaLimits fields."""
    robot = load_yaml("robot.yaml")["robot"]
    sea = robot["sea"]
    k_s = float(sea["spring_stiffness_nm_per_rad"])
    limits = SeaLimits(
        max_motor_torque_nm=float(sea["saturation_torque_nm"]),
        setpoint_rate_nm_per_s=k_s * float(sea["no_load_speed_radps"]),
        torque_limit_nm=float(robot["springs"]["joint_torque_limit_nm"]),
        deflection_limit_rad=0.9 * float(sea["deflection_limit_rad"]),
    )
    return SeaConfig(k_s, limits=replace(limits, **limit_overrides))


def speed_bound_hz(amplitude_nm: float) -> float:
    """The motor-speed bound on the torque bandwidth for a sine of amplitude A (Nm):
    f ≤ ω_max k_s / (2π A), with the SEA motor's no-load speed and k_s from robot.yaml."""
    sea = load_yaml("robot.yaml")["robot"]["sea"]
    rate = float(sea["no_load_speed_radps"]) * float(sea["spring_stiffness_nm_per_rad"])
    return rate / (2.0 * math.pi * amplitude_nm)


def statics_load_share(
    params: RobotParams, diameter_m: float, mu: float, model: str, incline_deg: float = 90.0
) -> tuple[float, float, float]:
    """Per-module normal forces (N) of the statics optimum for the case: as ``load.share``
    each module then carries the same fraction of its grip μN. Raises ValueError if the
    case is infeasible."""
    result = statics.solve(params, statics.PipeCase(diameter_m, mu, incline_deg), model)
    if result.normal_n is None:
        raise ValueError(f"statics: {result.message}")
    n1, n2, n3 = result.normal_n
    return n1, n2, n3


@dataclass
class Trace:
    """Time series of a closed-loop run, one row per control step (SI units).

    Ground truth of the simulation: axial position, roll about the start axis (from the IMU
    orientation, unwrapped), normal forces, slip, the joint torques applied. What the
    controllers saw or decided: SEA torque estimates and references, joint angles j1..j4,
    traction flags.
    """

    t_s: list[float] = field(default_factory=list)
    axial_m: list[float] = field(default_factory=list)
    roll_rad: list[float] = field(default_factory=list)
    normal_n: list[np.ndarray] = field(default_factory=list)
    slip_mps: list[np.ndarray] = field(default_factory=list)
    joint_torque_nm: list[np.ndarray] = field(default_factory=list)
    joint_angle_rad: list[np.ndarray] = field(default_factory=list)
    sea_torque_nm: list[np.ndarray] = field(default_factory=list)
    sea_reference_nm: list[np.ndarray] = field(default_factory=list)
    traction: list[tuple[bool, ...]] = field(default_factory=list)
    in_pipe: list[bool] = field(default_factory=list)

    def array(self, name: str, rows: slice = slice(None)) -> np.ndarray:
        return np.array(getattr(self, name)[rows])

    def window(self, t0: float, t1: float = math.inf) -> slice:
        """Row slice of the samples with t0 ≤ t < t1."""
        t = self.array("t_s")
        return slice(int(np.searchsorted(t, t0 - 1e-9)), int(np.searchsorted(t, t1 - 1e-9)))

    def speed_mps(self, t0: float, t1: float = math.inf) -> float:
        """Mean axial speed between t0 and t1 (ground truth), m/s."""
        w = self.window(t0, t1)
        t, x = self.array("t_s", w), self.array("axial_m", w)
        return float((x[-1] - x[0]) / (t[-1] - t[0]))


class ClosedLoop:
    """A started backend (``SimBackend``) and the controllers, stepped in lockstep.

    Without ``module_sync`` the drives and roll actuators get zero velocity and effort; without
    ``sea`` the SEAs get ``backend.sea_hold_effort_nm`` (the backend's initial command).
    ``roll`` needs ``module_sync`` (it drives the roll channel through it). The trace's roll is
    measured about the pipe axis at the start. Raises ValueError for ``roll`` without
    ``module_sync``.
    """

    def __init__(
        self,
        backend: Any,
        *,
        module_sync: ModuleSync | None = None,
        sea: SeaTorqueController | None = None,
        roll: RollAlignment | None = None,
        control_dt_s: float = 0.002,
    ) -> None:
        if roll is not None and module_sync is None:
            raise ValueError("roll alignment needs module_sync to drive the roll actuators")
        self.backend = backend
        self.module_sync, self.sea, self.roll = module_sync, sea, roll
        self.dt = control_dt_s
        self.trace = Trace()
        self.sample = backend.read()
        self.axis = backend.pipe_axis_at(self.sample.pose.position)[1]
        self.crawl_mps = 0.0
        self._roll_last: float | None = None

    def step(self) -> None:
        """One control period: the body command (re-sent, as teleop does), the controllers on
        the latest sample, write, advance, read, record."""
        b, s = self.backend, self.sample
        now = b.now_s()
        module = ModuleCommand.zero()
        if self.module_sync is not None:
            self.module_sync.set_body_command(BodyCommand(self.crawl_mps, 0.0), now)
            if self.roll is not None:
                out = self.roll.update(s.imu, now)
                if out.rate_radps is not None:
                    self.module_sync.set_roll_override(out.rate_radps, now)
            module = self.module_sync.update(s.state, now)
        sea = (
            self.sea.update(s.state, now)
            if self.sea is not None
            else SeaCommand(effort=b.sea_hold_effort_nm)
        )
        b.write(RobotCommand(module, sea))
        b.advance(self.dt)
        self.sample = b.read()
        self._record()

    def run(self, duration_s: float, each: Callable[[ClosedLoop], None] | None = None) -> Trace:
        """Step for ``duration_s``; ``each(loop)`` is called before every step."""
        for _ in range(round(duration_s / self.dt)):
            if each is not None:
                each(self)
            self.step()
        return self.trace

    def _record(self) -> None:
        tr, b, s = self.trace, self.backend, self.sample
        roll = roll_about_axis(s.imu.orientation, self.axis)
        if self._roll_last is not None:  # unwrap
            roll = self._roll_last + math.remainder(roll - self._roll_last, 2 * math.pi)
        self._roll_last = roll
        c = s.contacts
        tr.t_s.append(b.now_s())
        tr.axial_m.append(c.axial_position_m)
        tr.roll_rad.append(roll)
        tr.normal_n.append(np.asarray(c.normal_force_n))
        tr.slip_mps.append(np.asarray(c.slip_velocity_mps))
        tr.joint_torque_nm.append(b.joint_torque_nm)
        tr.joint_angle_rad.append(s.state.select(PASSIVE_JOINTS))
        tr.sea_torque_nm.append(s.state.select(PASSIVE_JOINTS, "effort")[_SEA])
        if self.sea is not None:
            tr.sea_reference_nm.append(np.array(self.sea.status.reference_nm))
        if self.module_sync is not None:
            tr.traction.append(self.module_sync.status.traction)
        tr.in_pipe.append(b.robot_in_pipe())


def build(
    scenario: Any,
    *,
    physics_hz: float = 1000.0,
    control_hz: float | None = None,
    sea_setpoint_nm: Any = None,
    load_share: tuple[float, float, float] | None = None,
    roll_alignment: bool = False,
    backend_kwargs: Mapping[str, Any] | None = None,
) -> ClosedLoop:
    """A started SimBackend for ``scenario`` with module_sync (feed-forward for the incline at
    the start), the SEA torque controller (setpoints ``sea_setpoint_nm``, default the start
    preload) when J2/J3 are SEAs, and optionally roll alignment about the start axis.
    ``control_hz`` defaults to ``physics_hz``; ``backend_kwargs`` go to SimBackend (``mu``,
    ``preload_from``, ``joints``)."""
    backend = SimBackend(scenario, physics_hz=physics_hz, **dict(backend_kwargs or {}))
    backend.start()
    axis = backend.pipe_axis_at(backend.read().pose.position)[1]
    incline = math.degrees(math.asin(float(np.clip(axis[2], -1.0, 1.0))))
    extra = {} if load_share is None else {"load_share": tuple(load_share)}
    sync = ModuleSync(module_sync_config(backend.model.robot, incline, **extra))
    sea = None
    if any(s.mode == "sea" for s in backend.joint_setup):
        sea = SeaTorqueController(sea_config())
        setpoint = backend.sea_hold_effort_nm if sea_setpoint_nm is None else sea_setpoint_nm
        sea.set_setpoint(SeaSetpoint(effort=np.asarray(setpoint, dtype=float)))
    roll = RollAlignment(RollAlignmentConfig(pipe_axis=tuple(axis))) if roll_alignment else None
    return ClosedLoop(
        backend,
        module_sync=sync,
        sea=sea,
        roll=roll,
        control_dt_s=1.0 / (control_hz or physics_hz),
    )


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
    t, y = tr.array("t_s", w) - t0, tr.array("sea_torque_nm", w)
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
    t, y = tr.array("t_s", w) - t0, tr.array("sea_torque_nm", w)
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
    lost = [not f[module] for f in tr.traction[w]]
    others = [not all(f[:module] + f[module + 1 :]) for f in tr.traction[w]]
    first = next((i for i, x in enumerate(lost) if x), None)
    return TractionLossResult(
        speed_mps,
        tr.speed_mps(t1 - 1.0, t1),
        tr.speed_mps(t1, t2),
        tr.speed_mps(t2 + 0.3),
        None if first is None else tr.t_s[w][first] - t1,
        any(others),
        all(tr.in_pipe),
    )
