"""Closed-loop torque control of the two series elastic actuators J2/J3 (pure, no rclpy).

Measured torque from the spring deflection (the contract's SEA motor angle is already at the
gearbox output, i.e. θ_motor/N):

    τ = k_s (θ_m − θ_j − offset),   τ̇ = k_s (θ̇_m − θ̇_j)

Per joint (:class:`SeaAxis`), with r the setpoint after a rate limit (ṙ then bounded):

    u = k_ff r + k_p (r − τ) + k_i ∫(r − τ) + k_d (ṙ − τ̇)

The feed-forward carries the static torque (in steady state the motor holds the spring with
u = τ), P and D place the motor-inertia/spring resonance (with the joint held, J s² + (b + k_s
k_d) s + k_s (k_ff + k_p) is the closed-loop characteristic polynomial), I removes the friction
error. The D term acts on the torque-rate error, so it damps without braking a ramp of the
reference and without a derivative kick (ṙ ≤ setpoint_rate_nm_per_s). The integral is clamped
to ±i_limit_nm and frozen while the output saturates in the error's direction (anti-windup);
the output is limited to ±max_motor_torque_nm and its slew to max_output_rate_nm_per_s.

Safety (:class:`SeaTorqueController`): |τ| > torque_limit_nm or |θ_m − θ_j − offset| >
deflection_limit_rad trips a latched fault until :meth:`reset_fault` with the joint back inside
the limits; the fault, a latched e-stop, a joint-state sample older than state_timeout_s, or
none for that long, give the hold: the last torque command, within ±torque_limit_nm — the
SEAs keep clamping, since zero torque would unwind the springs and drop a climbing robot (the
e-stop and stale states are not latched: control resumes bumplessly, the reference and the
output restarting from the measured torque). Until a setpoint is given the controller holds the
torque it measures when control starts (it never tracks a setpoint nobody asked for), and a hold
before any control holds the torque measured at the first sample.

The configuration and its parameter table are in :mod:`crawler_control.sea_config`, the
scheduled setpoints in :mod:`crawler_control.sea_schedule`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crawler_control.sea_config import SeaConfig, SeaGains, SeaLimits, check_setpoint
from crawler_msgs_py.messages import RobotState, SeaCommand, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS, SEA_JOINTS, SEA_MOTORS

_MOTOR = [ALL_JOINTS.index(m) for m in SEA_MOTORS]  # RobotState indices, J2 then J3
_JOINT = [ALL_JOINTS.index(j) for j in SEA_JOINTS]


class SeaAxis:
    """One SEA's torque loop (no safety logic; see :class:`SeaTorqueController`)."""

    def __init__(self, gains: SeaGains, limits: SeaLimits) -> None:
        self.gains, self.limits = gains, limits
        self.reference_nm = 0.0
        self.output_nm = 0.0
        self._integral = 0.0

    @property
    def integral_nm(self) -> float:
        """The integral term k_i ∫e, Nm."""
        return self.gains.k_i * self._integral

    def reset(self, torque_nm: float) -> None:
        """Bumpless restart: the reference and the output start at the measured torque (what
        the motor must give to hold the spring where it is, within ±max_motor_torque_nm)."""
        bound = self.limits.max_motor_torque_nm
        self.reference_nm = torque_nm
        self.output_nm = min(max(torque_nm, -bound), bound)
        self._integral = 0.0

    def update(self, setpoint_nm: float, torque_nm: float, torque_rate: float, dt: float) -> float:
        """Motor torque at the gearbox output (Nm) for one step of ``dt`` s."""
        g, lim = self.gains, self.limits
        step = lim.setpoint_rate_nm_per_s * dt
        change = min(max(setpoint_nm - self.reference_nm, -step), step)
        self.reference_nm += change
        r = self.reference_nm
        r_rate = change / dt if dt > 0.0 else 0.0
        error = r - torque_nm
        base = g.k_ff * r + g.k_p * error + g.k_d * (r_rate - torque_rate)
        u = base + g.k_i * self._integral
        saturated = abs(u) >= lim.max_motor_torque_nm and error * u > 0.0
        if not saturated and g.k_i > 0.0:
            bound = g.i_limit_nm / g.k_i
            self._integral = min(max(self._integral + error * dt, -bound), bound)
        u = base + g.k_i * self._integral
        u = min(max(u, -lim.max_motor_torque_nm), lim.max_motor_torque_nm)
        slew = lim.max_output_rate_nm_per_s * dt
        self.output_nm += min(max(u - self.output_nm, -slew), slew)
        return self.output_nm


@dataclass(frozen=True)
class SeaStatus:
    """For diagnostics: fault (latched, None = none), safe (why the output is 0 now, None =
    controlling), measured torque, reference and deflection per SEA (Nm, Nm, rad)."""

    fault: str | None
    safe: str | None
    torque_nm: tuple[float, float]
    reference_nm: tuple[float, float]
    deflection_rad: tuple[float, float]


class SeaTorqueController:
    """Both SEAs: ``set_setpoint`` then ``update(state, now_s) -> SeaCommand`` per sample."""

    def __init__(self, config: SeaConfig) -> None:
        self.config = config
        self._axes = [SeaAxis(config.gains, config.limits) for _ in SEA_JOINTS]
        self._setpoint = np.zeros(len(SEA_JOINTS))
        self._setpoint_given = False
        self._found_nm: list[float] | None = None  # the torque measured at the first sample
        self._fault: str | None = None
        self._safe: str | None = "no joint_states yet"
        self._last_stamp: float | None = None
        self._torque = [0.0] * len(SEA_JOINTS)
        self._deflection = [0.0] * len(SEA_JOINTS)
        self._last_out = SeaCommand.zero()
        self._e_stop = False

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): forget the old clock's last stamp, so
        the new clock's joint states are taken (as after a gap: no derivative across it); the
        setpoint, the torque and the e-stop stay."""
        self._last_stamp = None
        self._safe = "clock went back"  # the next sample resumes bumplessly, as after a gap

    def reconfigure(self, config: SeaConfig) -> None:
        """New stiffness/offsets/gains/limits; the loops keep their state."""
        self.config = config
        for axis in self._axes:
            axis.gains, axis.limits = config.gains, config.limits

    def set_setpoint(self, setpoint: SeaSetpoint) -> None:
        """Desired joint torques (Nm, + opens the zig-zag). Raises ValueError (see
        :func:`check_setpoint`); the previous setpoint then stays."""
        check_setpoint(setpoint, self.config.limits)
        self._setpoint = setpoint.effort.copy()
        self._setpoint_given = True

    @property
    def setpoint_nm(self) -> np.ndarray:
        return self._setpoint.copy()

    def set_e_stop(self, latched: bool) -> None:
        """While latched the output holds the last torque command; afterwards control resumes
        bumplessly."""
        self._e_stop = latched

    @property
    def status(self) -> SeaStatus:
        def pair(values: Sequence[float]) -> tuple[float, float]:
            return float(values[0]), float(values[1])

        return SeaStatus(
            self._fault,
            self._safe,
            pair(self._torque),
            pair(np.array([a.reference_nm for a in self._axes])),
            pair(self._deflection),
        )

    def measure(self, state: RobotState) -> tuple[list[float], list[float], list[float]]:
        """(torque Nm, torque rate Nm/s, deflection rad) of J2, J3 from the encoders."""
        k = self.config.stiffness_nm_per_rad
        pos, vel = state.position.tolist(), state.velocity.tolist()
        deflection = [
            pos[m] - pos[j] - offset
            for m, j, offset in zip(_MOTOR, _JOINT, self.config.deflection_offset_rad, strict=True)
        ]
        rate = [k * (vel[m] - vel[j]) for m, j in zip(_MOTOR, _JOINT, strict=True)]
        return [k * d for d in deflection], rate, deflection

    def update(self, state: RobotState, now_s: float) -> SeaCommand:
        """One control step on a joint-state sample; ``now_s`` is the node clock (s)."""
        lim = self.config.limits
        torque, rate, deflection = self.measure(state)
        self._torque, self._deflection = torque, deflection
        if self._found_nm is None:
            self._found_nm = list(torque)
        if self._fault is None:
            over = [
                f"{j}: |τ| = {abs(t):.3f} Nm > torque_limit_nm {lim.torque_limit_nm}"
                for j, t in zip(SEA_JOINTS, torque, strict=True)
                if abs(t) > lim.torque_limit_nm
            ] + [
                f"{j}: |deflection| = {abs(d):.3f} rad > deflection_limit_rad "
                f"{lim.deflection_limit_rad}"
                for j, d in zip(SEA_JOINTS, deflection, strict=True)
                if abs(d) > lim.deflection_limit_rad
            ]
            if over:
                self._fault = "; ".join(over)
        if self._fault is not None:
            return self.hold("fault latched")
        if self._e_stop:
            return self.hold("e-stop latched")
        age = now_s - state.stamp_s
        if age > lim.state_timeout_s:
            return self.hold(f"joint_states stale ({age:.3f} s old)")
        if self._last_stamp is not None and state.stamp_s <= self._last_stamp:
            return self._last_out  # repeated sample
        resume = self._safe is not None or (
            self._last_stamp is not None and state.stamp_s - self._last_stamp > lim.state_timeout_s
        )
        dt = 0.0 if resume else state.stamp_s - self._last_stamp
        self._last_stamp = state.stamp_s
        if resume:
            for axis, t in zip(self._axes, torque, strict=True):
                axis.reset(float(t))
            self._safe = None
            if not self._setpoint_given:  # hold what is there until someone asks for a torque
                self._setpoint = np.array(torque)
        setpoint = self._setpoint.tolist()
        out = [
            axis.update(sp, t, r, dt)
            for axis, sp, t, r in zip(self._axes, setpoint, torque, rate, strict=True)
        ]
        self._last_out = SeaCommand(effort=out)
        return self._last_out

    def tick(self, now_s: float) -> SeaCommand | None:
        """Watchdog: the hold once when joint_states went silent, else None."""
        last = self._last_stamp
        if (
            self._safe is None
            and last is not None
            and now_s - last > self.config.limits.state_timeout_s
        ):
            return self.hold("joint_states silent")
        return None

    def reset_fault(self) -> tuple[bool, str]:
        """Clear a latched fault if the last measurement is within the limits."""
        if self._fault is None:
            return True, "no fault latched"
        lim = self.config.limits
        if np.any(np.abs(self._torque) > lim.torque_limit_nm) or np.any(
            np.abs(self._deflection) > lim.deflection_limit_rad
        ):
            return False, f"still outside the limits: {self._fault}"
        self._fault = None
        return True, "fault cleared"

    @property
    def fault(self) -> str | None:
        """The latched fault, or None."""
        return self._fault

    def hold(self, reason: str) -> SeaCommand:
        """The safe state: keep clamping with the last torque command (before any: the torque
        measured at the first sample), within the torque limit (zero SEA torque would unwind the
        springs and drop a climbing robot)."""
        self._safe = reason
        lim = self.config.limits.torque_limit_nm
        held = self._last_out.effort
        if self._last_stamp is None and self._found_nm is not None:
            held = self._found_nm  # never controlled: keep the torque found at the start
        self._last_out = SeaCommand(effort=np.clip(held, -lim, lim))
        return self._last_out
