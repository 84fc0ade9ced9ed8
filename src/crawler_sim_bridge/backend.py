"""`SimBackend`: the OmniCrawler in a pipe world in pybullet, behind the contract's Backend.

The robot moves only through forces, torques and contacts. Every physics step:

1. joint states, chassis velocities and wall contacts (`contacts.wall_contacts`) are read from
   pybullet;
2. each module's crawler (`actuators.CrawlerTrack`: two velocity-looped gearmotors on one chain)
   turns its sprocket commands into an axial track force, capped by μN of its wall contacts and
   by the motors' torque–speed line, applied at the normal-force-weighted centre of the
   contacts (the wall itself has no axial friction: the chassis have anisotropic friction
   [1, 1, 0] in their frame, z along the module axis, so the circumferential friction that rolls
   the modules remains);
3. the roll actuators (`VelocityServo`), the springs J1/J4 (`TorsionSpring`) and the SEAs J2/J3
   (`SeaActuator`: rotor ODE in series with k_s) give joint torques, sent with TORQUE_CONTROL;
4. pybullet steps.

Steps 2–3 are `actuation.Actuation`; the world is built by `world`, the joints' set-up resolved
by `joints`, pictures rendered by `snapshot`. Nothing sets the robot's pose after `start` places
it in the pipe at the scenario's start.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from crawler_model.config import RobotParams
from crawler_model.pipes import PipeWorld, plan_world
from crawler_model.scenario import Scenario, load_scenario
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.messages import (
    ContactTruth,
    Diagnostic,
    GroundTruthPose,
    ImuState,
    Level,
    RobotCommand,
    RobotState,
    SeaCommand,
)
from crawler_msgs_py.names import MODULES
from crawler_sim_bridge.actuation import Actuation
from crawler_sim_bridge.contacts import wall_contacts
from crawler_sim_bridge.errors import SimError
from crawler_sim_bridge.joints import JointSetup, resolve_joints, sea_hold_effort_nm
from crawler_sim_bridge.model import SimModel
from crawler_sim_bridge.snapshot import render_snapshot
from crawler_sim_bridge.stdio import stdout_to_stderr
from crawler_sim_bridge.urdf import urdf_text
from crawler_sim_bridge.world import (
    RobotBody,
    build_pipe,
    configure_physics,
    load_robot,
    start_pose,
)

DIAG_PREFIX = "omnicrawler/sim_backend"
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
        self._last_read_t = 0.0
        self._last_read_v = np.zeros(3)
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
        if self._client_given is not None:
            client = self._client_given
            if not hasattr(client, "_client"):
                raise SimError("client: expected a pybullet_utils.bullet_client.BulletClient")
            client.resetSimulation()
        else:
            from pybullet_utils import bullet_client

            if self._gui and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
                # pybullet would print "cannot connect to X server" and exit the process.
                raise SimError("gui=True needs a display, and DISPLAY is not set")
            mode = pybullet.GUI if self._gui else pybullet.DIRECT
            with stdout_to_stderr():  # pybullet prints "argv[0]=" on stdout when connecting
                client = bullet_client.BulletClient(connection_mode=mode)
        self._client = client
        self._cid = client._client
        sim = self.model.sim
        configure_physics(self._cid, self.model, self.dt)
        self.world = plan_world(
            self.scenario.paths, sim.pipe_facets, sim.pipe_wall_thickness_m, sim.bend_segment_deg
        )
        frame, position = start_pose(
            self.scenario, self.diameter_m, self.model.robot.module_diameter_m
        )
        build_pipe(client, self.world, sim.pipe_friction)
        q0 = self.in_pipe_angles_rad()
        self._body = load_robot(
            self._cid, self.robot_description(), position, frame, q0, self.mu, sim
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
        pb, cid, body = pybullet, self._cid, self._body
        assert body is not None
        rid = body.body_id
        states = pb.getJointStates(rid, body.joint_ids, physicsClientId=cid)
        q = [s[0] for s in states]
        qd = [s[1] for s in states]
        contacts = wall_contacts(cid, body)
        normal, points, axes = contacts.normal_n, contacts.points_m, contacts.axes
        self._normal = normal
        self._points = points
        force, torques = self.actuation.update(q, qd, contacts, self.mu)
        for i, f in enumerate(force):
            if f != 0.0 and normal[i] > 0.0:
                ax = axes[i]
                pb.applyExternalForce(
                    rid,
                    body.chassis_ids[i],
                    (f * ax[0], f * ax[1], f * ax[2]),
                    points[i],
                    pb.WORLD_FRAME,
                    physicsClientId=cid,
                )
        pb.setJointMotorControlArray(
            rid,
            body.joint_ids,
            pb.TORQUE_CONTROL,
            forces=torques,
            physicsClientId=cid,
        )
        pb.stepSimulation(physicsClientId=cid)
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
        pb, cid, rid, t = pybullet, self._cid, self._body.body_id, self.now_s()
        states = pb.getJointStates(rid, self._body.joint_ids, physicsClientId=cid)
        position, velocity, effort = self.actuation.measure([s[0] for s in states])
        state = RobotState(t, position, velocity, effort)
        pos, orn = pb.getBasePositionAndOrientation(rid, physicsClientId=cid)
        lin, ang = pb.getBaseVelocity(rid, physicsClientId=cid)
        rot = Rotation.from_quat(orn).as_matrix()
        lin = np.asarray(lin)
        span = t - self._last_read_t
        accel = (lin - self._last_read_v) / span if span > 0 else np.zeros(3)
        self._last_read_t, self._last_read_v = t, lin
        specific = accel + np.array([0.0, 0.0, self.model.robot.gravity_mps2])
        imu = ImuState(t, np.asarray(orn), rot.T @ np.asarray(ang), rot.T @ specific)
        pose = GroundTruthPose(t, np.asarray(pos), np.asarray(orn))
        track = self.actuation.track
        contacts = ContactTruth(
            self.axial_position_m(pos),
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
        values = {
            "scenario": self.scenario.name,
            "sim_time_s": f"{self.now_s():.3f}",
            "steps": str(self._steps),
            "physics_hz": f"{self.physics_hz:g}",
            "mu": f"{self.mu:g}",
        }
        out = [Diagnostic(f"{DIAG_PREFIX}: physics", Level.OK, "running", values)]
        assert self._body is not None
        states = pybullet.getJointStates(
            self._body.body_id, self._body.passive_ids[1:3], physicsClientId=self._cid
        )
        out += self.actuation.diagnostics(DIAG_PREFIX, [st[0] for st in states])
        left = self.left_pipe_s
        if left is not None:
            message = f"robot left the pipe (all out at {left:.2f} s: physics stopped, frozen)"
        else:
            inside = self._inside_at_check  # every PIPE_CHECK_S of sim time
            if inside is None:
                inside = self._inside()
            message = "inside the pipe" if all(inside) else "robot left the pipe"
        values = {} if left is None else {"left_at_s": f"{left:.3f}"}
        level = Level.OK if message == "inside the pipe" else Level.ERROR
        out.append(Diagnostic(f"{DIAG_PREFIX}: pipe", level, message, values))
        return out

    # ----------------------------------------------------------------- geometry and truth
    def axial_position_m(self, position: Sequence[float]) -> float:
        """Displacement along the pipe route from the start (m, + forward) of a world point."""
        assert self.world is not None
        path, s, _ = self.world.locate(position)
        offset = 0.0
        if path is not self.world.paths[0]:
            offset = self.world.paths[0].project(path.frame_at(0.0)[0])[0]
        return offset + s - self.scenario.start_s_m

    def pipe_axis_at(self, position: Sequence[float]) -> tuple[np.ndarray, np.ndarray, float]:
        """Nearest pipe-axis point (m), unit axis direction (forward) and pipe radius (m)."""
        self._require_started()
        assert self.world is not None
        path, s, _ = self.world.locate(position)
        centre, tangent, _, radius = path.frame_at(s)
        return centre, tangent, radius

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
        links = pybullet.getLinkStates(
            self._body.body_id, self._body.chassis_ids, physicsClientId=self._cid
        )
        return np.array([Rotation.from_quat(ls[1]).as_matrix()[:, 2] for ls in links])

    def module_positions(self) -> np.ndarray:
        """World positions of the three chassis centres (m), rows m1..m3."""
        self._require_started()
        assert self._body is not None
        links = pybullet.getLinkStates(
            self._body.body_id, self._body.chassis_ids, physicsClientId=self._cid
        )
        return np.array([ls[0] for ls in links])

    def robot_in_pipe(self) -> bool:
        """True while every module centre lies inside a pipe of the world (within its radius)."""
        return all(self._inside())

    def _inside(self) -> list[bool]:
        """Per module: its centre lies inside a pipe of the world (within its radius)."""
        assert self.world is not None
        inside = []
        for point in self.module_positions():
            path, s, dist = self.world.locate(point)
            inside.append(dist <= path.frame_at(s)[3])
        return inside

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
