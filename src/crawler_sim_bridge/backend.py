"""`SimBackend`: the OmniCrawler in a pipe world in pybullet, behind the contract's Backend.

It owns the simulation's lifecycle, clock, commands, measurements and diagnostics. The robot
moves only through forces, torques and contacts, one `physics.step_physics` per physics step;
the client comes from `client`, the world is built by `world`, the joints' set-up resolved by
`joints`, the body read by `sensors`, points located in the pipes by `route`, pictures rendered
by `snapshot`. Nothing sets the robot's pose after `start` places it in the pipe at the
scenario's start.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pybullet

from crawler_model.config import RobotParams
from crawler_model.pipes import PipeWorld
from crawler_model.scenario import Scenario, load_scenario
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import RobotCommand, RobotState, SeaCommand
from crawler_msgs_py.names import MODULES
from crawler_sim_bridge.actuation import Actuation
from crawler_sim_bridge.client import connect
from crawler_sim_bridge.contacts import wall_contacts
from crawler_sim_bridge.errors import SimError
from crawler_sim_bridge.joints import JointSetup, resolve_joints, sea_hold_effort_nm
from crawler_sim_bridge.model import SimModel
from crawler_sim_bridge.physics import step_physics
from crawler_sim_bridge.route import axial_position_m, inside_pipe, pipe_axis_at
from crawler_sim_bridge.sensors import BaseImu, chassis_axes, chassis_positions
from crawler_sim_bridge.snapshot import render_snapshot
from crawler_sim_bridge.status import DIAG_PREFIX, physics_status, pipe_status
from crawler_sim_bridge.urdf import urdf_text
from crawler_sim_bridge.world import RobotBody, build_world

#: How often the physics checks that the robot is still inside the pipe, s of sim time.
PIPE_CHECK_S = 0.05


class SimBackend(Backend):
    """The robot in a scenario's pipe world (pybullet, DIRECT unless ``gui``).

    Args:
        scenario: a scenario name (``config/scenarios/<name>.yaml``), a path, or a `Scenario`.
        params: robot geometry/masses (default: ``robot.yaml``); actuator data always come from
            ``robot.yaml`` (``model`` replaces both).
        physics_hz: physics rate (240–1000 Hz are tested); actuator models run every step.
        client: an injected pybullet client (e.g. ``pybullet_utils.bullet_client.BulletClient``)
            — it is reset but not disconnected by `stop`; default: a new DIRECT (or GUI) client.
        mu: friction coefficient, overrides the scenario's.
        joints: per-joint overrides, e.g. ``{"j2": {"mode": "spring"}, "j1": {"preload_nm":
            0.2, "stiffness_nm_per_rad": 0.5}}``; keys mode / preload_nm / stiffness_nm_per_rad.
        preload_from: ``(statics_model, mu, margin)``: preload all four joints with the
            torques of `crawler_model.statics.solve` for the start pipe (stiffness τ/Δθ as the
            paper); default: the scenario's ``robot.preload_from``, else the paper's stiffness
            (``springs.stiffness_nm_per_deg``) wound by the geometric wind-up.

    Raises:
        ValueError: a bad rate, μ or joint override (the message names it).
        crawler_model.scenario.ScenarioError: unknown or malformed scenario.
        SimError: ``preload_from`` has no feasible statics solution.
    """

    simulated = True

    def __init__(
        self,
        scenario: str | Path | Scenario = "vertical_acrylic",
        *,
        params: RobotParams | None = None,
        model: SimModel | None = None,
        physics_hz: float = 1000.0,
        client: Any = None,
        gui: bool = False,
        mu: float | None = None,
        joints: Mapping[str, Mapping[str, Any]] | None = None,
        preload_from: tuple[str, float, float] | None = None,
    ) -> None:
        if not (math.isfinite(physics_hz) and 50.0 <= physics_hz <= 10000.0):
            raise ValueError(f"physics_hz = {physics_hz!r}: must be in [50, 10000] Hz")
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if model is None:
            model = SimModel.from_yaml()
        if params is not None:
            model = replace(model, robot=params)
        self.model = model
        self.mu = float(self.scenario.mu if mu is None else mu)
        if not (math.isfinite(self.mu) and self.mu > 0):
            raise ValueError(f"mu = {mu!r}: must be finite and > 0")
        self.physics_hz = float(physics_hz)
        self.dt = 1.0 / self.physics_hz
        self._client_given = client
        self._client: Any = None
        self._gui = gui
        self.diameter_m = self.scenario.start_diameter_m
        if preload_from is None:
            preload_from = self.scenario.preload_from
        self.joint_setup: tuple[JointSetup, ...] = resolve_joints(
            self.model, self.scenario, joints or {}, preload_from
        )
        self._body: RobotBody | None = None
        self.world: PipeWorld | None = None
        self._started = False
        self._reset_counters()

    # ----------------------------------------------------------------- configuration
    @property
    def preload_nm(self) -> np.ndarray:
        """Start torques of J1..J4 (Nm, preload sense positive)."""
        return np.array([s.preload_nm for s in self.joint_setup])

    @property
    def sea_hold_effort_nm(self) -> np.ndarray:
        """SEA motor efforts (j2_sea_motor, j3_sea_motor) that hold the start preload, Nm."""
        return sea_hold_effort_nm(self.joint_setup)

    def in_pipe_angles_rad(self) -> np.ndarray:
        """j1..j4 of the chain braced straight in the start pipe: (−β, β, β, −β), rad."""
        r = self.model.robot
        beta = math.asin((self.diameter_m - r.module_diameter_m) / r.link_length_m)
        return np.array([-beta, beta, beta, -beta])

    def initial_command(self) -> RobotCommand:
        """What the actuators do before the first `write`: drives at zero speed, SEAs holding
        their start preload (as if their torque loop had been running)."""
        return RobotCommand(sea=SeaCommand(effort=self.sea_hold_effort_nm))

    def robot_description(self) -> str:
        """The URDF of the simulated robot (the text the bridge publishes)."""
        return urdf_text(self.model)

    # ----------------------------------------------------------------- lifecycle
    def _reset_counters(self) -> None:
        self._steps = 0
        self._t_target = 0.0
        self._imu = BaseImu(self.model.robot.gravity_mps2)
        self.left_pipe_s: float | None = None  # sim time the physics stopped at (robot left)
        self._inside_at_check: list[bool] | None = None  # `_inside` at the last pipe check

    @property
    def client(self) -> Any:
        """The pybullet client (a ``pybullet_utils.bullet_client.BulletClient``) once started."""
        self._require_started()
        return self._client

    def start(self) -> None:
        """Build the world and place the robot.

        Raises:
            SimError: already started, the injected client is not a BulletClient, or
                ``gui=True`` without a display.
        """
        if self._started:
            raise SimError("SimBackend.start: already started")
        client = connect(self._client_given, self._gui)
        self._client = client
        self._cid = client._client
        q0 = self.in_pipe_angles_rad()
        self.world, self._body = build_world(
            client,
            self.model,
            self.scenario,
            self.diameter_m,
            self.dt,
            self.robot_description(),
            q0,
            self.mu,
        )
        self.actuation = Actuation(self.model, self.joint_setup, q0.tolist(), self.physics_hz)
        self._pipe_check_steps = max(1, round(PIPE_CHECK_S * self.physics_hz))
        self._normal = [0.0] * len(MODULES)
        self._points = [(0.0, 0.0, 0.0)] * len(MODULES)
        self._reset_counters()
        self._started = True
        self.write(self.initial_command())

    def stop(self) -> None:
        """Zero the actuators and release the pybullet client (idempotent)."""
        if not self._started:
            return
        self.write(RobotCommand.zero())
        if self._client_given is None:
            with contextlib.suppress(pybullet.error):  # a GUI window may already be closed
                self._client.disconnect()
        self._client = None
        self._started = False

    def _require_started(self) -> None:
        if not self._started:
            raise SimError("SimBackend: call start() first")

    # ----------------------------------------------------------------- time and commands
    def now_s(self) -> float:
        return self._steps * self.dt

    def advance(self, dt_s: float) -> None:
        """Step the physics by ``dt_s`` s (rounded to whole steps, without drifting over calls).

        Raises:
            ValueError: dt_s negative or not finite. SimError: not started.
        """
        self._require_started()
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"advance: dt_s = {dt_s!r} must be finite and >= 0")
        self._t_target += dt_s
        target = round(self._t_target * self.physics_hz)
        while self._steps < target:
            self._step()

    def write(self, command: RobotCommand) -> None:
        """Hold ``command`` until the next write (every actuator is saturated at its limits)."""
        self._require_started()
        self.actuation.command(command)

    def set_traction(self, module_index: int, enabled: bool) -> None:
        """Fault injection: ``enabled=False`` makes module ``module_index`` (0 = m1) produce no
        axial track force, like a module rolled onto its singular line; its wall contact and
        circumferential friction remain.

        Raises:
            ValueError: a bad index. SimError: not started.
        """
        if not (isinstance(module_index, int) and 0 <= module_index < len(MODULES)):
            raise ValueError(f"module_index = {module_index!r}: valid 0..{len(MODULES) - 1}")
        self._require_started()
        self.actuation.traction[module_index] = bool(enabled)

    # ----------------------------------------------------------------- physics step
    def _step(self) -> None:
        """One physics step; once the whole robot has left the pipe, only the clock runs (the
        world that was simulated no longer holds it: no free fall to -2 km, the telemetry shows
        where it left)."""
        if self.left_pipe_s is not None:
            self._steps += 1
            return
        body = self._body
        assert body is not None
        contacts = wall_contacts(self._cid, body)
        self._normal = contacts.normal_n
        self._points = contacts.points_m
        step_physics(self._cid, body, self.actuation, contacts, self.mu)
        self._steps += 1
        if self._steps % self._pipe_check_steps == 0:
            self._inside_at_check = self._inside()
            if self._inside_at_check.count(True) == 0:
                self.left_pipe_s = self.now_s()

    # ----------------------------------------------------------------- measurements
    def read(self) -> BackendSample:
        """Encoders (quantised; velocities over the encoder window), IMU of base_link and the
        ground truth, at `now_s`. Raises SimError if not started."""
        self._require_started()
        assert self._body is not None
        cid, rid, t = self._cid, self._body.body_id, self.now_s()
        states = pybullet.getJointStates(rid, self._body.joint_ids, physicsClientId=cid)
        position, velocity, effort = self.actuation.measure([s[0] for s in states])
        state = RobotState(t, position, velocity, effort)
        imu, pose = self._imu.read(cid, rid, t)
        track = self.actuation.track
        contacts = ContactTruth(
            self.axial_position_m(pose.position),
            np.array(self._normal),
            np.array(track.force_n),
            np.array(track.slip_mps),
        )
        return BackendSample(state, imu, pose, contacts)

    def diagnostics(self) -> list[Diagnostic]:
        """physics (time, steps, scenario), traction (slipping modules), sea (deflection beyond
        the spring travel), pipe (robot outside the pipe)."""
        if not self._started:
            return [Diagnostic(f"{DIAG_PREFIX}: physics", Level.STALE, "not started")]
        out = [
            physics_status(self.scenario.name, self.now_s(), self._steps, self.physics_hz, self.mu)
        ]
        assert self._body is not None
        states = pybullet.getJointStates(
            self._body.body_id, self._body.passive_ids[1:3], physicsClientId=self._cid
        )
        out += self.actuation.diagnostics(DIAG_PREFIX, [st[0] for st in states])
        inside = self._inside_at_check  # every PIPE_CHECK_S of sim time
        if self.left_pipe_s is None and inside is None:
            inside = self._inside()
        out.append(pipe_status(self.left_pipe_s, inside))
        return out

    # ----------------------------------------------------------------- geometry and truth
    def axial_position_m(self, position: Sequence[float]) -> float:
        """Displacement along the pipe route from the start (m, + forward) of a world point."""
        assert self.world is not None
        return axial_position_m(self.world, self.scenario.start_s_m, position)

    def pipe_axis_at(self, position: Sequence[float]) -> tuple[np.ndarray, np.ndarray, float]:
        """Nearest pipe-axis point (m), unit axis direction (forward) and pipe radius (m)."""
        self._require_started()
        assert self.world is not None
        return pipe_axis_at(self.world, position)

    @property
    def joint_torque_nm(self) -> np.ndarray:
        """Torques of the last step on J1..J4 (springs / SEA springs, Nm, preload sense +)."""
        return np.array(self.actuation.joint_tau)

    @property
    def contact_points_m(self) -> np.ndarray:
        """Normal-force-weighted wall contact point of each module in the last step (world, m;
        the chassis centre when a module has no contact), rows m1..m3."""
        return np.array(self._points)

    def module_axes(self) -> np.ndarray:
        """Unit axis (forward) of each chassis in world, rows m1..m3."""
        self._require_started()
        assert self._body is not None
        return chassis_axes(self._cid, self._body)

    def module_positions(self) -> np.ndarray:
        """World positions of the three chassis centres (m), rows m1..m3."""
        self._require_started()
        assert self._body is not None
        return chassis_positions(self._cid, self._body)

    def robot_in_pipe(self) -> bool:
        """True while every module centre lies inside a pipe of the world (within its radius)."""
        return all(self._inside())

    def _inside(self) -> list[bool]:
        """Per module: its centre lies inside a pipe of the world (within its radius)."""
        assert self.world is not None
        return inside_pipe(self.world, self.module_positions())

    # ----------------------------------------------------------------- pictures
    def snapshot(
        self, path: str | Path, width: int = 480, height: int = 800, distance_m: float = 0.85
    ) -> Path:
        """Render the robot in its pipe to a PNG with pybullet's TinyRenderer (works headless).

        The camera looks at the pipe axis across the zig-zag plane (slightly from above), the
        pipe axis up in the image; the wall on the camera side is cut away. Returns the path.

        Raises:
            SimError: not started. ValueError: a non-positive size or distance.
        """
        self._require_started()
        if width <= 0 or height <= 0 or not distance_m > 0:
            raise ValueError("snapshot: width, height and distance_m must be > 0")
        assert self.world is not None and self._body is not None
        offset = (self.diameter_m - self.model.robot.module_diameter_m) / 2
        return render_snapshot(
            self._client,
            self._cid,
            self._body.body_id,
            self.world,
            offset,
            path,
            width,
            height,
            distance_m,
        )
