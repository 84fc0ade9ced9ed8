"""Actuator models of the OmniCrawler, pure Python/numpy (no pybullet, no rclpy).

Every class handles a small set of identical actuators (plain float lists: numpy is slower than
scalar code on 2–6 elements, and these run every physics step) and is advanced with
``update(..., dt)`` once per physics step. Units: rad, rad/s, Nm, N, m, s; torques and speeds of a
gearmotor are at its gearbox output (the sprocket for the drives).

* `GearmotorSpec`: torque–speed line of a DC gearmotor, reflected rotor inertia, encoder.
* `VelocityServo`: the motor board's PI velocity loop with anti-windup, saturated on the line.
* `CrawlerTrack`: the crawler chain of each module — two drive motors on one track whose lugs
  either stick to the wall (the sprocket then turns with the module's ground speed) or slip with
  Coulomb friction μN (the sprocket then spins up on the rotor inertia).
* `SeaActuator`: SEA rotor ODE (reflected inertia, viscous + Coulomb friction, torque–speed
  limit) in series with the spring k_s; returns the spring torque to apply to the joint.
* `TorsionSpring`: passive preloaded torsion springs (J1/J4, or J2/J3 without their SEA motors).
* `EncoderBank`: quantises angles to counts and differentiates counts over a window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class GearmotorSpec:
    """A DC gearmotor seen at its gearbox output.

    The drive envelope is the line from ``saturation_torque_nm`` at stall to zero torque at
    ``no_load_speed_radps``; braking (torque against the motion) is allowed up to the
    saturation torque. ``kp``/``ki`` are the board's velocity-loop gains (Nm per rad/s, Nm per
    rad), unused for torque-commanded motors.
    """

    gear_ratio: float
    no_load_speed_radps: float
    saturation_torque_nm: float
    rotor_inertia_kgm2: float = 0.0
    encoder_counts_per_motor_rev: int = 12
    kp: float = 0.0
    ki: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gear_ratio", "no_load_speed_radps", "saturation_torque_nm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be finite and > 0")
        for name in ("rotor_inertia_kgm2", "kp", "ki"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: must be finite and >= 0")

    @property
    def reflected_inertia_kgm2(self) -> float:
        """Rotor inertia seen at the output, J·N² (kg m²)."""
        return self.rotor_inertia_kgm2 * self.gear_ratio**2

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per output revolution."""
        return self.encoder_counts_per_motor_rev * self.gear_ratio

    def saturate(self, torque_nm: float, speed_radps: float) -> float:
        """Clip an output torque (Nm) to the envelope at the output speed (rad/s)."""
        tau_s, ratio = self.saturation_torque_nm, speed_radps / self.no_load_speed_radps
        hi = tau_s * min(max(1.0 - ratio, 0.0), 1.0)
        lo = -tau_s * min(max(1.0 + ratio, 0.0), 1.0)
        return min(max(torque_nm, lo), hi)


class VelocityServo:
    """PI velocity loop of a motor board, one per motor: τ = kp·e + ki·∫e + τ_ff, saturated on
    the torque–speed line; the integrator is held where the output saturates (anti-windup)."""

    def __init__(self, spec: GearmotorSpec, count: int) -> None:
        self.spec = spec
        self.integral_nm = [0.0] * count
        self.torque_nm = [0.0] * count

    def update(
        self,
        speed_cmd: Sequence[float],
        speed: Sequence[float],
        torque_ff: Sequence[float],
        dt: float,
    ) -> list[float]:
        """Output torques (Nm) for commanded and measured speeds (rad/s) and feed-forwards (Nm)."""
        kp, ki, sat = self.spec.kp, self.spec.ki, self.spec.saturate
        out = self.torque_nm
        for i, (w_cmd, w, ff) in enumerate(zip(speed_cmd, speed, torque_ff, strict=True)):
            err = w_cmd - w
            trial = self.integral_nm[i] + ki * err * dt
            raw = kp * err + trial + ff
            out[i] = sat(raw, w)
            if out[i] == raw:
                self.integral_nm[i] = trial
        return list(out)

    def linear(
        self, speed_cmd: Sequence[float], torque_ff: Sequence[float], dt: float
    ) -> tuple[float, float]:
        """(a, b) of the summed unsaturated output after one more step, Στ(ω) = a − b·ω, if all
        motors see the speed ω: used to integrate a rotor implicitly."""
        kp, ki = self.spec.kp, self.spec.ki
        a = sum(
            (kp + ki * dt) * w + i + ff
            for w, i, ff in zip(speed_cmd, self.integral_nm, torque_ff, strict=True)
        )
        return a, len(self.integral_nm) * (kp + ki * dt)


class CrawlerTrack:
    """The crawler chain of ``modules`` modules, each driven by ``motors`` velocity-looped motors.

    Stick: the lugs rest on the wall, the sprocket turns at ground speed / r and the track pushes
    the module with Σ motor torque / r, as long as that is within the traction cap μN.
    Slip: Coulomb friction at velocity level, as a constraint solver does it: the track force is
    the one that would end the slip within the step, clipped to ±μN; while it is clipped, the
    chain (inertia ``track_inertia_kgm2`` at the sprocket) runs under the motor torque less the
    friction, integrated implicitly together with the velocity loops.

    Not modelled: the motors' reflected rotor inertia (it would add several kg of equivalent mass
    to each module's axial motion and needs an implicit coupling with the chassis that an
    external-force interface cannot give).
    """

    def __init__(
        self,
        spec: GearmotorSpec,
        sprocket_radius_m: float,
        modules: int,
        motors: int,
        track_inertia_kgm2: float,
    ) -> None:
        if not (math.isfinite(sprocket_radius_m) and sprocket_radius_m > 0):
            raise ValueError(f"sprocket_radius_m = {sprocket_radius_m!r}: must be > 0")
        if not (math.isfinite(track_inertia_kgm2) and track_inertia_kgm2 > 0):
            raise ValueError(f"track_inertia_kgm2 = {track_inertia_kgm2!r}: must be > 0")
        self.spec = spec
        self.radius_m = sprocket_radius_m
        self.modules = modules
        self.motors = motors
        self.inertia_kgm2 = track_inertia_kgm2
        self.servos = [VelocityServo(spec, motors) for _ in range(modules)]
        self.angle_rad = [0.0] * modules
        self.speed_radps = [0.0] * modules
        self.slipping = [False] * modules
        self.force_n = [0.0] * modules
        self.slip_mps = [0.0] * modules

    @property
    def motor_torque_nm(self) -> list[float]:
        """Last torque of each motor at the sprocket (Nm), module-major."""
        return [tau for servo in self.servos for tau in servo.torque_nm]

    def update(
        self,
        speed_cmd: Sequence[float],
        torque_ff: Sequence[float],
        ground_mps: Sequence[float],
        cap_n: Sequence[float],
        dt: float,
    ) -> list[float]:
        """Advance one step; returns the axial track force on each module (N, + = forward).

        speed_cmd, torque_ff: per motor (modules × motors, module-major), rad/s and Nm;
        ground_mps: each module's axial speed over the wall at its contacts (m/s);
        cap_n: traction cap μN per module (N, 0 when the module has no wall contact).
        """
        r, m, j = self.radius_m, self.motors, self.inertia_kgm2
        for i, servo in enumerate(self.servos):
            cmd, ff = speed_cmd[i * m : (i + 1) * m], torque_ff[i * m : (i + 1) * m]
            v, cap, w = ground_mps[i], cap_n[i], self.speed_radps[i]
            grip = v / r
            if self.slipping[i]:
                # Force that ends the slip within this step (chain decelerated to ground speed).
                a, b = servo.linear(cmd, ff, dt)
                needed = (a - b * grip - j * (grip - w) / dt) / r
            else:
                needed = sum(servo.update(cmd, [grip] * m, ff, dt)) / r
            if abs(needed) <= cap:
                if self.slipping[i]:
                    servo.update(cmd, [grip] * m, ff, dt)
                force, w, slipping = needed, grip, False
            else:
                force = math.copysign(cap, needed)
                if not self.slipping[i]:
                    w = grip
                a, b = servo.linear(cmd, ff, dt)
                w = (j * w + dt * (a - force * r)) / (j + dt * b)
                servo.update(cmd, [w] * m, ff, dt)
                slipping = True
            self.slipping[i] = slipping
            self.speed_radps[i] = w
            self.angle_rad[i] += w * dt
            self.slip_mps[i] = w * r - v if slipping else 0.0
            self.force_n[i] = force
        return list(self.force_n)


@dataclass(frozen=True)
class SeaSpec:
    """Series elastic actuator: gearmotor (torques/speeds at the output) + spring + gearbox loss."""

    motor: GearmotorSpec
    spring_stiffness_nm_per_rad: float
    spring_damping_nms_per_rad: float
    viscous_friction_nms_per_rad: float
    coulomb_friction_nm: float
    deflection_limit_rad: float

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.spring_stiffness_nm_per_rad) and self.spring_stiffness_nm_per_rad > 0
        ):
            raise ValueError("spring_stiffness_nm_per_rad: must be finite and > 0")
        for name in (
            "spring_damping_nms_per_rad",
            "viscous_friction_nms_per_rad",
            "coulomb_friction_nm",
            "deflection_limit_rad",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: must be finite and >= 0")


class SeaActuator:
    """Rotor ODE of ``count`` SEAs, integrated implicitly in the spring and the viscous terms.

    J φ̈ = τm − k(φ − q) − c(φ̇ − q̇) − b φ̇ − τc sgn(φ̇), with φ the gearbox-output angle, q the
    joint angle, J the reflected rotor inertia and τm the commanded torque clipped to the motor's
    torque–speed line. The joint receives the spring torque k(φ − q) + c(φ̇ − q̇).
    """

    def __init__(self, spec: SeaSpec, count: int) -> None:
        self.spec = spec
        self.inertia_kgm2 = max(spec.motor.reflected_inertia_kgm2, 1e-9)
        self.angle_rad = [0.0] * count
        self.speed_radps = [0.0] * count
        self.motor_torque_nm = [0.0] * count
        self.spring_torque_nm = [0.0] * count

    def wind(self, joint_rad: Sequence[float], torque_nm: Sequence[float]) -> None:
        """Place the rotors so that the springs carry ``torque_nm`` at ``joint_rad`` (at rest)."""
        k = self.spec.spring_stiffness_nm_per_rad
        self.angle_rad = [q + tau / k for q, tau in zip(joint_rad, torque_nm, strict=True)]
        self.speed_radps = [0.0] * len(self.angle_rad)

    def update(
        self,
        torque_cmd: Sequence[float],
        joint_rad: Sequence[float],
        joint_radps: Sequence[float],
        dt: float,
    ) -> list[float]:
        """Advance one step; returns the spring torque on each joint (Nm, + opens the zig-zag)."""
        s = self.spec
        k, c, b, j = (
            s.spring_stiffness_nm_per_rad,
            s.spring_damping_nms_per_rad,
            s.viscous_friction_nms_per_rad,
            self.inertia_kgm2,
        )
        mass = j + dt * (b + c) + dt * dt * k
        friction = dt * s.coulomb_friction_nm
        for i, (cmd, q, qd) in enumerate(zip(torque_cmd, joint_rad, joint_radps, strict=True)):
            tau_m = s.motor.saturate(cmd, self.speed_radps[i])
            momentum = j * self.speed_radps[i] + dt * (tau_m - k * (self.angle_rad[i] - q) + c * qd)
            momentum = math.copysign(max(abs(momentum) - friction, 0.0), momentum)
            speed = momentum / mass
            self.angle_rad[i] += dt * speed
            self.speed_radps[i] = speed
            self.motor_torque_nm[i] = tau_m
            self.spring_torque_nm[i] = k * (self.angle_rad[i] - q) + c * (speed - qd)
        return list(self.spring_torque_nm)


class TorsionSpring:
    """Preloaded linear torsion springs: τ = τ0 − k (q − q0) − c q̇ (Nm).

    ``preload_nm`` τ0 is the torque at the reference angle ``reference_rad`` q0 (the in-pipe
    angle); k ≥ 0 keeps the spring passive whatever the sign of τ0.
    """

    def __init__(
        self,
        stiffness_nm_per_rad: Sequence[float],
        preload_nm: Sequence[float],
        reference_rad: Sequence[float],
        damping_nms_per_rad: float,
    ) -> None:
        self.stiffness = [float(k) for k in stiffness_nm_per_rad]
        if any(not (math.isfinite(k) and k >= 0) for k in self.stiffness):
            raise ValueError(f"spring stiffness must be finite and >= 0, got {self.stiffness}")
        self.preload = [float(v) for v in preload_nm]
        self.reference = [float(v) for v in reference_rad]
        self.damping = float(damping_nms_per_rad)

    @property
    def free_angle_rad(self) -> list[float]:
        """Angle of zero spring torque (rad); the reference angle for a zero-rate spring."""
        return [
            q0 + (tau / k if k > 0 else 0.0)
            for q0, tau, k in zip(self.reference, self.preload, self.stiffness, strict=True)
        ]

    def torque(self, joint_rad: Sequence[float]) -> list[float]:
        """Static spring torques at ``joint_rad`` (Nm), without damping."""
        return [
            tau - k * (q - q0)
            for tau, k, q, q0 in zip(
                self.preload, self.stiffness, joint_rad, self.reference, strict=True
            )
        ]

    def update(self, joint_rad: Sequence[float], joint_radps: Sequence[float]) -> list[float]:
        c = self.damping
        return [t - c * w for t, w in zip(self.torque(joint_rad), joint_radps, strict=True)]


def quantise(angle_rad: np.ndarray, counts_per_rev: np.ndarray) -> np.ndarray:
    """Angles rounded to whole encoder counts (rad)."""
    step = TWO_PI / counts_per_rev
    return np.round(angle_rad / step) * step


class EncoderBank:
    """Incremental encoders: positions in whole counts, velocity = count difference over a window.

    `push` the true angles once per physics step (before it); `velocity_to` the newest quantised
    reading gives (reading − reading one window ago) / window (rad/s). The window keeps the true
    angles and quantises the one it reads: the same counts as quantising every step, at one
    quantisation per read instead of per physics step.
    """

    def __init__(self, counts_per_rev: np.ndarray, window_steps: int, dt: float) -> None:
        self.counts_per_rev = np.asarray(counts_per_rev, dtype=float)
        self.window = max(int(window_steps), 1)
        self.dt = dt
        self._ring = np.zeros((self.window, self.counts_per_rev.size))
        self._head = 0  # the oldest sample, overwritten by the next push

    def reset(self, angle_rad: np.ndarray) -> None:
        """Fill the window with ``angle_rad`` (at rest)."""
        self._ring[:] = np.asarray(angle_rad, dtype=float)

    def push(self, angle_rad: Sequence[float]) -> None:
        self._ring[self._head] = angle_rad
        self._head = (self._head + 1) % self.window

    def velocity_to(self, position_rad: np.ndarray) -> np.ndarray:
        """Windowed velocity ending at the quantised ``position_rad`` (rad/s)."""
        oldest = quantise(self._ring[self._head], self.counts_per_rev)
        return (position_rad - oldest) / (self.window * self.dt)
