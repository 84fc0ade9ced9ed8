"""The pure controllers stepped in lockstep with a backend, without ROS (tests and bench).

One :meth:`ClosedLoop.step` is what the bridge and the nodes do per joint-state sample:
``ModuleSync.update`` on the latest sample (``RollAlignment.update`` on its IMU first, the rate
handed to module_sync as the roll override), ``SeaTorqueController.update``, ``write``,
``advance`` by the control period, ``read``. It is deterministic and as fast as the backend.

Every step is recorded (:func:`record_sample`) in the loop's ``trace``, a
:class:`crawler_bringup.recorder.Recorder`. :func:`build` puts a scenario, the controllers and
their configurations together (:func:`module_sync_config`, :func:`sea_config`: robot.yaml and the
nodes' parameter defaults); the experiments on it are in :mod:`crawler_bringup.control_experiments`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from crawler_bringup.recorder import Recorder
from crawler_control.module_sync import ModuleSync
from crawler_control.module_sync_config import ModuleSyncConfig
from crawler_control.roll_alignment import RollAlignment, RollAlignmentConfig
from crawler_control.sea_config import SeaConfig
from crawler_control.sea_control import SeaTorqueController
from crawler_model import statics
from crawler_model.config import RobotParams
from crawler_model.design import load_run
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.messages import (
    BodyCommand,
    ModuleCommand,
    RobotCommand,
    SeaCommand,
    SeaSetpoint,
)
from crawler_sim_bridge.backend import SimBackend

#: The paper's headline made physically consistent (docs/control.md, "The headline"), from the
#: same config/run.yaml as ``omnicrawler run`` and ``make demo``: the robot's four springs are
#: the ``springs`` statics optimum (SimBackend ``preload_from``); with J2/J3 as SEAs they keep
#: J1/J4 and the SEA torque controller is scheduled with ``sea_schedule`` for μ 0.55
#: (``scheduled_setpoints``); the drive feed-forward is shared by that case's statics normal
#: forces (`statics_load_share`).
_RUN = load_run()
HEADLINE_SPRINGS: tuple[str, float, float] = (
    _RUN.springs.model,
    _RUN.springs.mu,
    _RUN.springs.margin,
)
HEADLINE_SEA_SCHEDULE: dict[str, Any] = {
    "mu": 0.55,
    "model": _RUN.sea_schedule.model,
    "margin": _RUN.sea_schedule.margin,
}
#: Singular module at μ 0.7: SEAs scheduled for μ/2, so that modules 1 and 3 alone can carry
#: the weight (module 2 is pressed by both links, N2 ≈ N1 + N3).
SINGULAR_SEA_SCHEDULE: dict[str, Any] = {"mu": 0.35, "model": "paper", "margin": 1.0}


def module_sync_config(
    params: RobotParams | None = None, incline_deg: float = 90.0, **overrides: Any
) -> ModuleSyncConfig:
    """ModuleSyncConfig as the node builds it from its parameter defaults for this robot
    (geometry, speed limits), with the whole weight component along a pipe of ``incline_deg``
    as feed-forward; ``overrides`` replace fields (e.g. ``load_share``)."""
    base = ModuleSyncConfig.from_params(
        {"load.incline_deg": incline_deg}, params or RobotParams.from_yaml()
    )
    return replace(base, **overrides)


def sea_config(**limit_overrides: Any) -> SeaConfig:
    """SeaConfig as the node builds it from its parameter defaults (the gains, and the hardware
    limits from robot.yaml); ``limit_overrides`` replace SeaLimits fields."""
    base = SeaConfig.from_params({}, RobotParams.from_yaml())
    return replace(base, limits=replace(base.limits, **limit_overrides))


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


def record_sample(
    rec: Recorder, backend: SimBackend, sample: BackendSample, axis: np.ndarray, **values: Any
) -> None:
    """Append ``sample`` (just read from the started SimBackend ``backend``) to ``rec`` at the
    backend's time, with the applied joint torques, whether the robot is in the pipe and
    ``values``; the roll is measured about ``axis``."""
    rec.add_sample(
        backend.now_s(),
        sample,
        axis,
        joint_torque_nm=backend.joint_torque_nm,
        in_pipe=backend.robot_in_pipe(),
        **values,
    )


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
        self.trace = Recorder()
        self.sample = backend.read()
        self.axis = backend.pipe_axis_at(self.sample.pose.position)[1]
        self.crawl_mps = 0.0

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
        status: dict[str, Any] = {}
        if self.sea is not None:
            status["sea_reference_nm"] = np.array(self.sea.status.reference_nm)
        if self.module_sync is not None:
            status["traction"] = self.module_sync.status.traction
        record_sample(self.trace, b, self.sample, self.axis, **status)

    def run(self, duration_s: float, each: Callable[[ClosedLoop], None] | None = None) -> Recorder:
        """Step for ``duration_s``; ``each(loop)`` is called before every step."""
        for _ in range(round(duration_s / self.dt)):
            if each is not None:
                each(self)
            self.step()
        return self.trace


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
    roll = (
        RollAlignment(RollAlignmentConfig.from_params({"pipe_axis": [float(v) for v in axis]}))
        if roll_alignment
        else None
    )
    return ClosedLoop(
        backend,
        module_sync=sync,
        sea=sea,
        roll=roll,
        control_dt_s=1.0 / (control_hz or physics_hz),
    )
