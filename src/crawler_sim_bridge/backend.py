"""`SimBackend`: the OmniCrawler in a pipe world in pybullet, behind the contract's Backend.

The robot moves only through forces, torques and contacts. Every physics step:

1. joint states, chassis velocities and wall contacts are read from pybullet;
2. each module's crawler (`actuators.CrawlerTrack`: two velocity-looped gearmotors on one chain)
   turns its sprocket commands into an axial track force, capped by μN of its wall contacts and
   by the motors' torque–speed line, applied at the normal-force-weighted centre of the
   contacts (the wall itself has no axial friction: the chassis have anisotropic friction
   [1, 1, 0] in their frame, z along the module axis, so the circumferential friction that rolls
   the modules remains);
3. the roll actuators (`VelocityServo`), the springs J1/J4 (`TorsionSpring`) and the SEAs J2/J3
   (`SeaActuator`: rotor ODE in series with k_s) give joint torques, sent with TORQUE_CONTROL;
4. pybullet steps.

Nothing sets the robot's pose after `start` places it in the pipe at the scenario's start.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from crawler_model import statics
from crawler_model.config import RobotParams, load_yaml
from crawler_model.pipes import (
    PipeWorld,
    add_pipe_visuals,
    build_pipe,
    perpendicular,
    plan_world,
)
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
from crawler_msgs_py.names import (
    DRIVE_JOINTS,
    MODULES,
    PASSIVE_JOINTS,
    ROLL_JOINTS,
    SEA_JOINTS,
    SEA_MOTORS,
)
from crawler_sim_bridge.actuators import (
    CrawlerTrack,
    EncoderBank,
    SeaActuator,
    TorsionSpring,
    VelocityServo,
    quantise,
)
from crawler_sim_bridge.model import SimModel
from crawler_sim_bridge.stdio import stdout_to_stderr
from crawler_sim_bridge.urdf import urdf_text

JOINT_MODES = ("spring", "sea")
DIAG_PREFIX = "omnicrawler/sim_backend"
_JOINT_IDX = {name: i for i, name in enumerate(PASSIVE_JOINTS)}


class SimError(RuntimeError):
    """The simulation cannot start or was used in the wrong state."""


@dataclass(frozen=True)
class JointSetup:
    """How one of J1..J4 is simulated.

    mode: "spring" (passive torsion spring) or "sea" (J2/J3 only: gearmotor + spring k_s);
    preload_nm: torque at the in-pipe start angle (the preload sense is positive);
    stiffness_nm_per_rad: spring rate (ignored for "sea", whose spring is ``sea.spring_...``).
    """

    mode: str
    preload_nm: float
    stiffness_nm_per_rad: float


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
            model = SimModel.from_dict(load_yaml("robot.yaml"))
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
        self.joint_setup = self._resolve_joints(joints or {}, preload_from)
        self._robot = -1
        self.world: PipeWorld | None = None
        self._started = False
        self._reset_counters()

    # ----------------------------------------------------------------- configuration
    def _incline_deg(self) -> float:
        tangent = self.scenario.main.frame_at(self.scenario.start_s_m)[1]
        return math.degrees(math.asin(float(np.clip(tangent[2], -1.0, 1.0))))

    def _resolve_joints(
        self, overrides: Mapping[str, Mapping[str, Any]], preload_from
    ) -> tuple[JointSetup, ...]:
        params = self.model.robot
        windup = np.array(statics.windup_deg(params, self.diameter_m))
        if preload_from is None:
            k_deg = np.array(self.model.springs.stiffness_nm_per_deg)
            torque = k_deg * windup
        else:
            kind, mu_star, margin = preload_from
            case = statics.PipeCase(
                self.diameter_m, float(mu_star), self._incline_deg(), self.scenario.roll_deg
            )
            result = statics.solve(params, case, model=kind, margin=float(margin))
            if not result.feasible or result.torque_nm is None:
                raise SimError(f"preload_from={preload_from}: {result.message}")
            torque = np.array(result.torque_nm)
            k_deg = np.abs(torque / windup)
        setups = []
        for name in PASSIVE_JOINTS:
            j = _JOINT_IDX[name]
            entry = dict(overrides.get(name, {}))
            unknown = set(entry) - {"mode", "preload_nm", "stiffness_nm_per_rad"}
            if unknown:
                raise ValueError(f"joints[{name!r}]: unknown keys {sorted(unknown)}")
            mode = entry.get("mode", "sea" if name in ("j2", "j3") else "spring")
            if mode not in JOINT_MODES or (mode == "sea" and name not in ("j2", "j3")):
                valid = JOINT_MODES if name in ("j2", "j3") else ("spring",)
                raise ValueError(f"joints[{name!r}].mode = {mode!r}: valid {list(valid)}")
            setup = JointSetup(
                mode,
                float(entry.get("preload_nm", torque[j])),
                float(entry.get("stiffness_nm_per_rad", math.degrees(1.0) * k_deg[j])),
            )
            if not (
                math.isfinite(setup.preload_nm)
                and math.isfinite(setup.stiffness_nm_per_rad)
                and setup.stiffness_nm_per_rad >= 0
            ):
                raise ValueError(f"joints[{name!r}]: preload must be finite, stiffness >= 0")
            setups.append(setup)
        unknown = set(overrides) - set(PASSIVE_JOINTS)
        if unknown:
            raise ValueError(f"joints: unknown joint(s) {sorted(unknown)}; valid {PASSIVE_JOINTS}")
        return tuple(setups)

    @property
    def preload_nm(self) -> np.ndarray:
        """Start torques of J1..J4 (Nm, preload sense positive)."""
        return np.array([s.preload_nm for s in self.joint_setup])

    @property
    def sea_hold_effort_nm(self) -> np.ndarray:
        """SEA motor efforts (j2_sea_motor, j3_sea_motor) that hold the start preload, Nm."""
        return np.array([s.preload_nm if s.mode == "sea" else 0.0 for s in self.joint_setup[1:3]])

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
        pb, cid, sim = pybullet, self._cid, self.model.sim
        pb.setGravity(0.0, 0.0, -self.model.robot.gravity_mps2, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.dt,
            numSolverIterations=sim.solver_iterations,
            contactERP=sim.contact_erp,
            contactBreakingThreshold=sim.contact_breaking_threshold_m,
            # Box friction: with pybullet's default cone friction the axial direction, zeroed by
            # the anisotropic friction, takes the whole μN and leaves no circumferential friction.
            enableConeFriction=0,
            numSubSteps=0,
            physicsClientId=cid,
        )
        self.world = plan_world(
            self.scenario.paths, sim.pipe_facets, sim.pipe_wall_thickness_m, sim.bend_segment_deg
        )
        self._place_frames()
        build_pipe(client, self.world, sim.pipe_friction)
        self._load_robot()
        self._make_actuators()
        self._reset_counters()
        self._started = True
        self.write(self.initial_command())

    def _place_frames(self) -> None:
        sc = self.scenario
        centre, tangent, _, _ = sc.main.frame_at(sc.start_s_m)
        ref = perpendicular(tangent)
        roll = math.radians(sc.roll_deg)
        wall_a = ref * math.cos(roll) + np.cross(tangent, ref) * math.sin(roll)
        # base_link: x along the pipe (forward), z toward wall A (modules 1 and 3), y = z × x.
        self._start_frame = np.column_stack([tangent, np.cross(wall_a, tangent), wall_a])
        offset = (self.diameter_m - self.model.robot.module_diameter_m) / 2.0
        self._start_position = centre - wall_a * offset

    def _load_robot(self) -> None:
        pb, cid = pybullet, self._cid
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "omnicrawler.urdf"
            path.write_text(self.robot_description(), encoding="utf-8")
            self._robot = pb.loadURDF(
                str(path),
                self._start_position.tolist(),
                Rotation.from_matrix(self._start_frame).as_quat().tolist(),
                flags=pb.URDF_USE_IMPLICIT_CYLINDER,
                physicsClientId=cid,
            )
        rid = self._robot
        index = {}
        for j in range(pb.getNumJoints(rid, physicsClientId=cid)):
            index[pb.getJointInfo(rid, j, physicsClientId=cid)[1].decode()] = j
        self._passive_ids = [index[n] for n in PASSIVE_JOINTS]
        self._roll_ids = [index[n] for n in ROLL_JOINTS]
        self._chassis_ids = list(self._roll_ids)  # a chassis is the child link of its roll joint
        self._joint_ids = self._passive_ids + self._roll_ids
        self._chassis_of = {link: i for i, link in enumerate(self._chassis_ids)}
        for j, q in zip(self._passive_ids, self.in_pipe_angles_rad(), strict=True):
            pb.resetJointState(rid, j, float(q), 0.0, physicsClientId=cid)
        # Default joint motors off, else they fight the TORQUE_CONTROL torques.
        pb.setJointMotorControlArray(
            rid,
            self._joint_ids,
            pb.VELOCITY_CONTROL,
            forces=[0.0] * len(self._joint_ids),
            physicsClientId=cid,
        )
        sim = self.model.sim
        for link in range(-1, pb.getNumJoints(rid, physicsClientId=cid)):
            pb.changeDynamics(rid, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        for link in self._chassis_ids:
            pb.changeDynamics(
                rid,
                link,
                lateralFriction=self.mu / sim.pipe_friction,
                anisotropicFriction=[1.0, 1.0, 0.0],  # no axial friction: the track gives it
                rollingFriction=0.0,
                spinningFriction=0.0,
                restitution=0.0,
                contactStiffness=sim.contact_stiffness_npm,
                contactDamping=sim.contact_damping_nspm,
                physicsClientId=cid,
            )

    def _make_actuators(self) -> None:
        m = self.model
        n_mod = len(MODULES)
        self.track = CrawlerTrack(
            m.drive,
            m.robot.sprocket_radius_m,
            n_mod,
            m.robot.motors_per_module,
            m.track_inertia_kgm2,
        )
        self._traction = [True] * n_mod
        self.roll_servo = VelocityServo(m.roll, n_mod)
        q0 = self.in_pipe_angles_rad().tolist()
        setup = self.joint_setup
        self._sea_mask = [s.mode == "sea" for s in setup[1:3]]
        self.springs = TorsionSpring(
            [s.stiffness_nm_per_rad for s in setup],
            [s.preload_nm for s in setup],
            q0,
            m.springs.damping_nms_per_rad,
        )
        self._free_rad = self.springs.free_angle_rad
        self.sea = SeaActuator(m.sea, 2)
        self.sea.wind(q0[1:3], self.sea_hold_effort_nm.tolist())
        window = max(1, round(m.sim.encoder_velocity_window_s * self.physics_hz))
        counts = np.concatenate(
            [
                np.full(len(DRIVE_JOINTS), m.drive.counts_per_rev),
                np.full(len(ROLL_JOINTS), m.roll.counts_per_rev),
                np.full(len(PASSIVE_JOINTS), float(m.springs.joint_encoder_counts_per_rev)),
                np.full(len(SEA_MOTORS), m.sea.motor.counts_per_rev),
            ]
        )
        self.encoders = EncoderBank(counts, window, self.dt)
        self.encoders.reset(self._true_positions([0.0] * n_mod, q0))
        self._normal = [0.0] * n_mod
        self._points = [(0.0, 0.0, 0.0)] * n_mod
        self._joint_tau = [0.0] * len(PASSIVE_JOINTS)
        self._roll_tau = [0.0] * n_mod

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
        n = len(DRIVE_JOINTS)
        velocity, effort = command.module.velocity.tolist(), command.module.effort.tolist()
        self._drive_cmd, self._drive_ff = velocity[:n], effort[:n]
        self._roll_cmd, self._roll_ff = velocity[n:], effort[n:]
        self._sea_cmd = [
            e if sea else 0.0
            for e, sea in zip(command.sea.effort.tolist(), self._sea_mask, strict=True)
        ]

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
        self._traction[module_index] = bool(enabled)

    # ----------------------------------------------------------------- physics step
    def _contacts(self) -> list[list[float]]:
        """Per module [ΣN, ΣN·x, ΣN·y, ΣN·z] over its wall contacts (N, N·m)."""
        acc = [[0.0, 0.0, 0.0, 0.0] for _ in MODULES]
        chassis_of = self._chassis_of
        for cp in pybullet.getContactPoints(bodyA=self._robot, physicsClientId=self._cid):
            i = chassis_of.get(cp[3])
            f = cp[9]
            if i is None or f <= 0.0:
                continue
            a, (x, y, z) = acc[i], cp[5]
            a[0] += f
            a[1] += f * x
            a[2] += f * y
            a[3] += f * z
        return acc

    def _step(self) -> None:
        pb, cid, rid, dt = pybullet, self._cid, self._robot, self.dt
        states = pb.getJointStates(rid, self._joint_ids, physicsClientId=cid)
        q = [s[0] for s in states]
        qd = [s[1] for s in states]
        links = pb.getLinkStates(rid, self._chassis_ids, computeLinkVelocity=1, physicsClientId=cid)
        acc = self._contacts()
        ground, axes, points = [], [], []
        for ls, (n, mx, my, mz) in zip(links, acc, strict=True):
            (cx, cy, cz), (x, y, z, w) = ls[0], ls[1]
            axis = (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))
            px, py, pz = (mx / n, my / n, mz / n) if n > 0 else (cx, cy, cz)
            (vx, vy, vz), (wx, wy, wz) = ls[6], ls[7]
            rx, ry, rz = px - cx, py - cy, pz - cz
            # Speed of the chassis surface at the contact centre along the module axis.
            ground.append(
                (vx + wy * rz - wz * ry) * axis[0]
                + (vy + wz * rx - wx * rz) * axis[1]
                + (vz + wx * ry - wy * rx) * axis[2]
            )
            axes.append(axis)
            points.append((px, py, pz))
        normal = [a[0] for a in acc]
        self._normal = normal
        self._points = points
        self.encoders.push(self._true_positions(q[4:7], q[0:4]))
        caps = [self.mu * n if on else 0.0 for n, on in zip(normal, self._traction, strict=True)]
        force = self.track.update(self._drive_cmd, self._drive_ff, ground, caps, dt)
        for i, f in enumerate(force):
            if f != 0.0 and normal[i] > 0.0:
                ax = axes[i]
                pb.applyExternalForce(
                    rid,
                    self._chassis_ids[i],
                    (f * ax[0], f * ax[1], f * ax[2]),
                    points[i],
                    pb.WORLD_FRAME,
                    physicsClientId=cid,
                )
        self._roll_tau = self.roll_servo.update(self._roll_cmd, qd[4:7], self._roll_ff, dt)
        joint_tau = self.springs.update(q[0:4], qd[0:4])
        sea_tau = self.sea.update(self._sea_cmd, q[1:3], qd[1:3], dt)
        for k, sea in enumerate(self._sea_mask):
            if sea:
                joint_tau[1 + k] = sea_tau[k]
        self._joint_tau = joint_tau
        pb.setJointMotorControlArray(
            rid,
            self._joint_ids,
            pb.TORQUE_CONTROL,
            forces=joint_tau + self._roll_tau,
            physicsClientId=cid,
        )
        pb.stepSimulation(physicsClientId=cid)
        self._steps += 1

    def _true_positions(self, roll_q: Sequence[float], passive_q: Sequence[float]) -> list[float]:
        """Angles of every ALL_JOINTS entry (rad) before quantisation; a SEA simulated as a plain
        spring reports its spring's free angle as motor angle."""
        m = self.model.robot.motors_per_module
        sprocket = [a for a in self.track.angle_rad for _ in range(m)]
        sea = [
            a if on else free
            for a, on, free in zip(
                self.sea.angle_rad, self._sea_mask, self._free_rad[1:3], strict=True
            )
        ]
        return sprocket + list(roll_q) + list(passive_q) + sea

    # ----------------------------------------------------------------- measurements
    def read(self) -> BackendSample:
        """Encoders (quantised; velocities over the encoder window), IMU of base_link and the
        ground truth, at `now_s`. Raises SimError if not started."""
        self._require_started()
        pb, cid, rid, t = pybullet, self._cid, self._robot, self.now_s()
        states = pb.getJointStates(rid, self._joint_ids, physicsClientId=cid)
        q = [s[0] for s in states]
        position = quantise(
            np.array(self._true_positions(q[4:7], q[0:4])), self.encoders.counts_per_rev
        )
        velocity = self.encoders.velocity_to(position)
        first = len(DRIVE_JOINTS) + len(ROLL_JOINTS)
        qj = position[first : first + len(PASSIVE_JOINTS)]
        estimate = self.springs.torque(qj.tolist())
        k_s = self.model.sea.spring_stiffness_nm_per_rad
        for k, sea in enumerate(self._sea_mask):
            if sea:
                estimate[1 + k] = k_s * (position[first + 4 + k] - qj[1 + k])
        sea_effort = [
            e if on else 0.0 for e, on in zip(self.sea.motor_torque_nm, self._sea_mask, strict=True)
        ]
        effort = np.array(self.track.motor_torque_nm + self._roll_tau + estimate + sea_effort)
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
        contacts = ContactTruth(
            self.axial_position_m(pos),
            np.array(self._normal),
            np.array(self.track.force_n),
            np.array(self.track.slip_mps),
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
        slipping = [MODULES[i] for i, s in enumerate(self.track.slipping) if s]
        out.append(
            Diagnostic(
                f"{DIAG_PREFIX}: traction",
                Level.WARN if slipping else Level.OK,
                f"slipping: {', '.join(slipping)}" if slipping else "gripping",
                {
                    f"{m}_slip_mps": f"{v:.4f}"
                    for m, v in zip(MODULES, self.track.slip_mps, strict=True)
                },
            )
        )
        states = pybullet.getJointStates(
            self._robot, self._passive_ids[1:3], physicsClientId=self._cid
        )
        deflection = [a - s[0] for a, s in zip(self.sea.angle_rad, states, strict=True)]
        limit = self.model.sea.deflection_limit_rad
        over = [
            name
            for name, d, on in zip(SEA_JOINTS, deflection, self._sea_mask, strict=True)
            if on and abs(d) > limit
        ]
        out.append(
            Diagnostic(
                f"{DIAG_PREFIX}: sea",
                Level.ERROR if over else Level.OK,
                f"spring deflection beyond {limit:g} rad: {', '.join(over)}" if over else "ok",
                {
                    f"{n}_deflection_rad": f"{d:.4f}"
                    for n, d in zip(SEA_JOINTS, deflection, strict=True)
                },
            )
        )
        inside = self.robot_in_pipe()
        out.append(
            Diagnostic(
                f"{DIAG_PREFIX}: pipe",
                Level.OK if inside else Level.ERROR,
                "inside the pipe" if inside else "robot left the pipe",
            )
        )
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
        return np.array(self._joint_tau)

    @property
    def contact_points_m(self) -> np.ndarray:
        """Normal-force-weighted wall contact point of each module in the last step (world, m;
        the chassis centre when a module has no contact), rows m1..m3."""
        return np.array(self._points)

    def module_axes(self) -> np.ndarray:
        """Unit axis (forward) of each chassis in world, rows m1..m3."""
        self._require_started()
        links = pybullet.getLinkStates(self._robot, self._chassis_ids, physicsClientId=self._cid)
        return np.array([Rotation.from_quat(ls[1]).as_matrix()[:, 2] for ls in links])

    def module_positions(self) -> np.ndarray:
        """World positions of the three chassis centres (m), rows m1..m3."""
        self._require_started()
        links = pybullet.getLinkStates(self._robot, self._chassis_ids, physicsClientId=self._cid)
        return np.array([ls[0] for ls in links])

    def robot_in_pipe(self) -> bool:
        """True while every module centre lies inside a pipe of the world (within its radius)."""
        assert self.world is not None
        for point in self.module_positions():
            path, s, dist = self.world.locate(point)
            if dist > path.frame_at(s)[3]:
                return False
        return True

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
        import matplotlib.image

        pb, cid = pybullet, self._cid
        pos, orn = pb.getBasePositionAndOrientation(self._robot, physicsClientId=cid)
        rot = Rotation.from_quat(orn).as_matrix()
        target = (
            np.asarray(pos) + rot[:, 2] * (self.diameter_m - self.model.robot.module_diameter_m) / 2
        )
        side = rot[:, 1]
        # Slightly from the modules-1/3 side and from above, to show the pipe's curvature.
        eye = target + (side + 0.25 * rot[:, 2] + 0.15 * rot[:, 0]) * distance_m
        assert self.world is not None
        visuals = add_pipe_visuals(self._client, self.world, cutaway=side)
        try:
            view = pb.computeViewMatrix(eye.tolist(), target.tolist(), rot[:, 0].tolist())
            proj = pb.computeProjectionMatrixFOV(40.0, width / height, 0.05, 5.0)
            _, _, rgba, _, _ = pb.getCameraImage(
                width,
                height,
                view,
                proj,
                renderer=pb.ER_TINY_RENDERER,
                lightDirection=(eye + rot[:, 0] * distance_m).tolist(),
                physicsClientId=cid,
            )
        finally:
            for body in visuals:
                pb.removeBody(body, physicsClientId=cid)
        image = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3]
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        matplotlib.image.imsave(out, image)
        return out
