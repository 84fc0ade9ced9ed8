"""The robot's actuators wired to its joints: crawler tracks, roll servos, the J1..J4 springs,
the J2/J3 SEAs and the encoders. Fed the joint states and wall contacts of a physics step, they
give the track forces and joint torques to apply, and the encoder readings and efforts of
``joint_states`` (plain Python/numpy, no pybullet)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import RobotCommand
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
from crawler_sim_bridge.contacts import WallContacts
from crawler_sim_bridge.joints import JointSetup, sea_hold_effort_nm
from crawler_sim_bridge.model import SimModel

#: The traction status warns when a module's track slid more than SLIP_WARN_M along the wall
#: within the last SLIP_WINDOW_S. 15 mm is 1.7x the worst settling transient of a nominal run
#: (<= 9 mm at start and when a climb starts, docs/bringup.md) and under a third of the 50 mm
#: after which a run counts as fallen; the 1 s window holds such a transient (<= 0.1 s) whole
#: and flags a creep of 15 mm/s or more.
SLIP_WARN_M = 0.015
SLIP_WINDOW_S = 1.0


class SlipWindow:
    """Slip distance ∫|slip velocity| dt of each module over the last ``window_s`` (m), from
    one slip velocity sample per physics step of ``dt_s``."""

    def __init__(self, modules: int, window_s: float, dt_s: float) -> None:
        self._dt_s = dt_s
        self._steps = np.zeros((max(1, round(window_s / dt_s)), modules))
        self._next = 0

    def push(self, slip_mps: Sequence[float]) -> None:
        """One step's slip velocities (m/s), module order."""
        self._steps[self._next] = np.abs(slip_mps) * self._dt_s
        self._next = (self._next + 1) % len(self._steps)

    @property
    def slip_m(self) -> list[float]:
        """Slip distance of each module over the window (m)."""
        return self._steps.sum(axis=0).tolist()


class Actuation:
    """Every actuator of the robot, stepped at ``physics_hz``.

    Joint vectors ``q``/``qd`` are J1..J4 then the roll joints m1..m3 (rad, rad/s), the order
    of `crawler_sim_bridge.world.RobotBody.joint_ids`. ``joint_angles_rad``: J1..J4 at the
    start (the springs' preload angles; the SEAs are wound to hold their preload there).
    """

    def __init__(
        self,
        model: SimModel,
        setup: Sequence[JointSetup],
        joint_angles_rad: Sequence[float],
        physics_hz: float,
    ) -> None:
        m = model
        n_mod = len(MODULES)
        self.dt = 1.0 / physics_hz
        self.track = CrawlerTrack(
            m.drive,
            m.robot.sprocket_radius_m,
            n_mod,
            m.robot.motors_per_module,
            m.track_inertia_kgm2,
        )
        self.slip_window = SlipWindow(n_mod, SLIP_WINDOW_S, self.dt)
        #: per module: False = no axial track force (fault injection)
        self.traction = [True] * n_mod
        self.roll_servo = VelocityServo(m.roll, n_mod)
        q0 = list(joint_angles_rad)
        self.sea_mask = [s.mode == "sea" for s in setup[1:3]]
        self.springs = TorsionSpring(
            [s.stiffness_nm_per_rad for s in setup],
            [s.preload_nm for s in setup],
            q0,
            m.springs.damping_nms_per_rad,
        )
        self._free_rad = self.springs.free_angle_rad
        self._motors_per_module = m.robot.motors_per_module
        self._k_s = m.sea.spring_stiffness_nm_per_rad
        self._deflection_limit_rad = m.sea.deflection_limit_rad
        self.sea = SeaActuator(m.sea, 2)
        self.sea.wind(q0[1:3], sea_hold_effort_nm(setup).tolist())
        window = max(1, round(m.sim.encoder_velocity_window_s * physics_hz))
        counts = np.concatenate(
            [
                np.full(len(DRIVE_JOINTS), m.drive.counts_per_rev),
                np.full(len(ROLL_JOINTS), m.roll.counts_per_rev),
                np.full(len(PASSIVE_JOINTS), float(m.springs.joint_encoder_counts_per_rev)),
                np.full(len(SEA_MOTORS), m.sea.motor.counts_per_rev),
            ]
        )
        self.encoders = EncoderBank(counts, window, self.dt)
        self.encoders.reset(self.true_positions([0.0] * n_mod, q0))
        #: torques of the last step on J1..J4 (Nm) and on the roll joints (Nm)
        self.joint_tau = [0.0] * len(PASSIVE_JOINTS)
        self.roll_tau = [0.0] * n_mod
        self.command(RobotCommand.zero())

    def command(self, command: RobotCommand) -> None:
        """Hold ``command`` until the next one (SEA efforts of joints simulated as springs are
        dropped)."""
        n = len(DRIVE_JOINTS)
        velocity, effort = command.module.velocity.tolist(), command.module.effort.tolist()
        self._drive_cmd, self._drive_ff = velocity[:n], effort[:n]
        self._roll_cmd, self._roll_ff = velocity[n:], effort[n:]
        self._sea_cmd = [
            e if sea else 0.0
            for e, sea in zip(command.sea.effort.tolist(), self.sea_mask, strict=True)
        ]

    def update(
        self, q: Sequence[float], qd: Sequence[float], contacts: WallContacts, mu: float
    ) -> tuple[list[float], list[float]]:
        """Advance every actuator by one step from the joint states and wall contacts (traction
        capped at ``mu`` × normal force).

        Returns the axial track force of each module (N, along its axis, applied at its contact
        centre) and the torques of J1..J4 and the roll joints (Nm), in ``q`` order.
        """
        dt = self.dt
        self.encoders.push(self.true_positions(q[4:7], q[0:4]))
        caps = [
            mu * n if on else 0.0 for n, on in zip(contacts.normal_n, self.traction, strict=True)
        ]
        force = self.track.update(
            self._drive_cmd, self._drive_ff, contacts.ground_speed_mps, caps, dt
        )
        self.slip_window.push(self.track.slip_mps)
        self.roll_tau = self.roll_servo.update(self._roll_cmd, qd[4:7], self._roll_ff, dt)
        joint_tau = self.springs.update(q[0:4], qd[0:4])
        sea_tau = self.sea.update(self._sea_cmd, q[1:3], qd[1:3], dt)
        for k, sea in enumerate(self.sea_mask):
            if sea:
                joint_tau[1 + k] = sea_tau[k]
        self.joint_tau = joint_tau
        return force, joint_tau + self.roll_tau

    def true_positions(self, roll_q: Sequence[float], passive_q: Sequence[float]) -> list[float]:
        """Angles of every ALL_JOINTS entry (rad) before quantisation; a SEA simulated as a plain
        spring reports its spring's free angle as motor angle."""
        m = self._motors_per_module
        sprocket = [a for a in self.track.angle_rad for _ in range(m)]
        sea = [
            a if on else free
            for a, on, free in zip(
                self.sea.angle_rad, self.sea_mask, self._free_rad[1:3], strict=True
            )
        ]
        return sprocket + list(roll_q) + list(passive_q) + sea

    def measure(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Encoder positions (quantised, rad), velocities (over the encoder window, rad/s) and
        efforts (Nm) in ALL_JOINTS order. A joint's effort is its spring torque estimated from
        the encoders (k_s (θm − θj) for a SEA joint)."""
        position = quantise(
            np.array(self.true_positions(q[4:7], q[0:4])), self.encoders.counts_per_rev
        )
        velocity = self.encoders.velocity_to(position)
        first = len(DRIVE_JOINTS) + len(ROLL_JOINTS)
        qj = position[first : first + len(PASSIVE_JOINTS)]
        estimate = self.springs.torque(qj.tolist())
        for k, sea in enumerate(self.sea_mask):
            if sea:
                estimate[1 + k] = self._k_s * (position[first + 4 + k] - qj[1 + k])
        sea_effort = [
            e if on else 0.0 for e, on in zip(self.sea.motor_torque_nm, self.sea_mask, strict=True)
        ]
        effort = np.array(self.track.motor_torque_nm + self.roll_tau + estimate + sea_effort)
        return position, velocity, effort

    def diagnostics(self, prefix: str, sea_joint_rad: Sequence[float]) -> list[Diagnostic]:
        """``<prefix>: traction`` (WARN: modules whose track slid more than `SLIP_WARN_M` within
        the last `SLIP_WINDOW_S`) and ``<prefix>: sea`` (SEA spring deflection beyond its
        travel), given the J2, J3 angles ``sea_joint_rad`` (rad)."""
        window_m = self.slip_window.slip_m
        slipping = [m for m, d in zip(MODULES, window_m, strict=True) if d > SLIP_WARN_M]
        traction = Diagnostic(
            f"{prefix}: traction",
            Level.WARN if slipping else Level.OK,
            f"slipping: {', '.join(slipping)} (> {1000 * SLIP_WARN_M:g} mm within "
            f"{SLIP_WINDOW_S:g} s)"
            if slipping
            else "gripping",
            {f"{m}_slip_mps": f"{v:.4f}" for m, v in zip(MODULES, self.track.slip_mps, strict=True)}
            | {f"{m}_slip_window_m": f"{d:.4f}" for m, d in zip(MODULES, window_m, strict=True)},
        )
        deflection = [a - q for a, q in zip(self.sea.angle_rad, sea_joint_rad, strict=True)]
        limit = self._deflection_limit_rad
        over = [
            name
            for name, d, on in zip(SEA_JOINTS, deflection, self.sea_mask, strict=True)
            if on and abs(d) > limit
        ]
        sea = Diagnostic(
            f"{prefix}: sea",
            Level.ERROR if over else Level.OK,
            f"spring deflection beyond {limit:g} rad: {', '.join(over)}" if over else "ok",
            {
                f"{n}_deflection_rad": f"{d:.4f}"
                for n, d in zip(SEA_JOINTS, deflection, strict=True)
            },
        )
        return [traction, sea]
