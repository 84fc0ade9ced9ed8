"""Pure tests of the SEA torque controller (crawler_control.sea_control) on a plant model.

The plant is a gearmotor seen at its gearbox output (reflected inertia, viscous and Coulomb
friction, linear torque–speed limit) in series with the spring k_s, joint side held by the
clamped robot (optionally moved). Encoders are quantised and their velocities taken as count
differences over a window, like the bridge reports them. Numbers come from config/robot.yaml.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from crawler_control.sea_config import SeaConfig, sea_specs
from crawler_control.sea_control import SeaAxis, SeaTorqueController
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_model.config import RobotParams, load_robot_file
from crawler_model.statics import PipeCase, solve
from crawler_msgs_py.messages import RobotState, SeaCommand, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS

ROBOT = load_robot_file().robot
SEA = ROBOT.sea
K_S = SEA.spring_stiffness_nm_per_rad
OMEGA_MAX = SEA.no_load_speed_radps
DT = 0.001
M2, M3 = ALL_JOINTS.index("j2_sea_motor"), ALL_JOINTS.index("j3_sea_motor")
J2, J3 = ALL_JOINTS.index("j2"), ALL_JOINTS.index("j3")


class SeaPlant:
    """Both SEAs (identical), integrated at 10 kHz, sampled at 1 kHz."""

    def __init__(self, joint_rad=0.3, friction=1.0, coulomb=None):
        self.inertia = SEA.rotor_inertia_kgm2 * SEA.gear_ratio**2
        self.viscous = SEA.viscous_friction_nms_per_rad * friction
        self.coulomb = SEA.coulomb_friction_nm * friction if coulomb is None else coulomb
        self.stall = SEA.saturation_torque_nm
        self.q_motor = 2 * math.pi / (SEA.encoder_counts_per_motor_rev * SEA.gear_ratio)
        self.q_joint = 2 * math.pi / ROBOT.springs.joint_encoder_counts_per_rev
        self.window = round(0.01 / DT)
        self.joint = np.array([joint_rad, joint_rad])
        self.motor = self.joint.copy()
        self.speed = np.zeros(2)
        self.t = 0.0
        self._history = []

    def torque(self):
        """True spring torque, Nm."""
        return K_S * (self.motor - self.joint) + SEA.spring_damping_nms_per_rad * self.speed

    def _available(self, u):
        w = self.speed
        hi = self.stall * np.clip(1 - np.maximum(w, 0) / OMEGA_MAX, 0, 1)
        lo = -self.stall * np.clip(1 + np.minimum(w, 0) / OMEGA_MAX, 0, 1)
        return np.clip(u, lo, hi)

    def step(self, cmd: SeaCommand, joint_rate=(0.0, 0.0)):
        h = DT / 10
        for _ in range(10):
            net = self._available(cmd.effort) - self.torque() - self.viscous * self.speed
            moving = np.abs(self.speed) > 1e-6
            stuck = ~moving & (np.abs(net) <= self.coulomb)
            sign = np.where(moving, np.sign(self.speed), np.sign(net))
            new = self.speed + (net - self.coulomb * sign) / self.inertia * h
            new = np.where(moving & (new * self.speed < 0), 0.0, new)
            self.speed = np.where(stuck, 0.0, new)
            self.motor = self.motor + self.speed * h
            self.joint = self.joint + np.asarray(joint_rate) * h
        self.t += DT

    def state(self):
        motor = np.round(self.motor / self.q_motor) * self.q_motor
        joint = np.round(self.joint / self.q_joint) * self.q_joint
        self._history = [*self._history[-self.window :], (motor, joint)]
        n = len(self._history) - 1
        old = self._history[0]
        pos, vel = np.zeros(len(ALL_JOINTS)), np.zeros(len(ALL_JOINTS))
        pos[[M2, M3]], pos[[J2, J3]] = motor, joint
        if n:
            vel[[M2, M3]] = (motor - old[0]) / (n * DT)
            vel[[J2, J3]] = (joint - old[1]) / (n * DT)
        effort = np.zeros(len(ALL_JOINTS))
        effort[[J2, J3]] = K_S * (motor - joint)
        return RobotState(self.t, pos, vel, effort)


#: The node's defaults for the robot of robot.yaml (k_s, setpoint slew k_s x no-load speed, ...).
DEFAULT = SeaConfig.from_params({}, RobotParams.from_yaml())


def config(**limits):
    return replace(DEFAULT, limits=replace(DEFAULT.limits, **limits))


def test_defaults_come_from_robot_yaml():
    assert DEFAULT.stiffness_nm_per_rad == K_S
    assert DEFAULT.limits.setpoint_rate_nm_per_s == pytest.approx(K_S * OMEGA_MAX)
    assert DEFAULT.limits.max_motor_torque_nm == SEA.saturation_torque_nm
    assert DEFAULT.limits.torque_limit_nm == ROBOT.springs.joint_torque_limit_nm
    assert DEFAULT.limits.deflection_limit_rad == pytest.approx(0.9 * SEA.deflection_limit_rad)
    assert {s.name for s in sea_specs(RobotParams.from_yaml())} >= {"k_p", "schedule.model"}
    with pytest.raises(ValueError, match="expected 2 values"):
        SeaConfig.from_params({"deflection_offset_rad": [0.0]}, RobotParams.from_yaml())


def settle(ctrl, plant, setpoint, seconds):
    ctrl.set_setpoint(SeaSetpoint(effort=np.array(setpoint)))
    measured, outputs = [], []
    for _ in range(round(seconds / DT)):
        state = plant.state()
        out = ctrl.update(state, plant.t)
        plant.step(out)
        measured.append(ctrl.status.torque_nm)
        outputs.append(out.effort.copy())
    return np.array(measured), np.array(outputs)


def step_metrics(before, after, trace):
    y = (trace - before) / (after - before)
    t = np.arange(len(y)) * DT
    rise = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)] if (y >= 0.9).any() else math.inf
    return rise, max(0.0, y.max() - 1.0), abs(y[-100:].mean() - 1.0)


@pytest.mark.parametrize(
    ("before", "after"),
    [(0.05, 0.15), (0.15, 0.05), (0.15, 0.2), (0.2, 0.1), (-0.1, 0.0)],
)
def test_step_response_targets(before, after):
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    settle(ctrl, plant, [before, before], 1.0)
    trace, _ = settle(ctrl, plant, [after, before], 0.5)
    rise, overshoot, error = step_metrics(before, after, trace[:, 0])
    assert rise < 0.050
    assert overshoot < 0.10
    assert error < 0.02
    assert np.abs(trace[:, 1] - before).max() < 0.005  # the other SEA holds its torque


@pytest.mark.parametrize("amplitude_nm", [0.1, 0.15])
def test_bandwidth_reaches_motor_speed_bound(amplitude_nm):
    """At 80% of f = ω_max k_s / (2π A) the loop still passes ≥ 1/√2 of the amplitude."""
    f = 0.8 * OMEGA_MAX * K_S / (2 * math.pi * amplitude_nm)
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    settle(ctrl, plant, [0.15, 0.15], 0.5)
    trace = []
    for i in range(round(1.5 / DT)):
        ctrl.set_setpoint(
            SeaSetpoint(effort=np.full(2, 0.15 + amplitude_nm * math.sin(2 * math.pi * f * i * DT)))
        )
        out = ctrl.update(plant.state(), plant.t)
        plant.step(out)
        trace.append(ctrl.status.torque_nm[0])
    t = np.arange(len(trace)) * DT
    keep = t > 0.5
    basis = np.column_stack(
        [np.sin(2 * math.pi * f * t), np.cos(2 * math.pi * f * t), np.ones_like(t)]
    )
    coef = np.linalg.lstsq(basis[keep], np.array(trace)[keep], rcond=None)[0]
    assert math.hypot(coef[0], coef[1]) / amplitude_nm >= 1 / math.sqrt(2)


def test_feedforward_removes_proportional_droop():
    """Frictionless plant, no integral: with k_ff = 1 the torque settles on the setpoint; without
    feed-forward the P loop droops by 1/(1 + k_p)."""

    def final(k_ff):
        gains = replace(DEFAULT.gains, k_p=5.0, k_i=0.0, k_d=0.5, k_ff=k_ff)
        ctrl = SeaTorqueController(replace(DEFAULT, gains=gains))
        plant = SeaPlant(friction=0.0)
        trace, _ = settle(ctrl, plant, [0.2, 0.2], 1.0)
        return trace[-200:, 0].mean()

    assert final(1.0) == pytest.approx(0.2, abs=0.002)
    assert final(0.0) == pytest.approx(0.2 * 5.0 / 6.0, abs=0.003)


def test_tracks_while_joint_moves():
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    settle(ctrl, plant, [0.15, 0.15], 0.5)
    errors = []
    for i in range(1000):
        rate = 0.1 * math.cos(2 * math.pi * i * DT)  # joint swings ±16 mrad at 1 Hz
        out = ctrl.update(plant.state(), plant.t)
        plant.step(out, joint_rate=(rate, -rate))
        errors.append(plant.torque() - 0.15)
    assert np.sqrt(np.mean(np.square(errors))) < 0.003


def test_output_saturation_and_slew():
    limits = {"max_motor_torque_nm": 0.4, "max_output_rate_nm_per_s": 50.0}
    ctrl, plant = SeaTorqueController(config(**limits)), SeaPlant()
    _, outputs = settle(ctrl, plant, [0.6, -0.6], 1.0)
    assert np.abs(outputs).max() <= 0.4 + 1e-12
    assert np.abs(np.diff(outputs, axis=0)).max() <= 50.0 * DT + 1e-12
    assert np.abs(outputs).max() == pytest.approx(0.4)


def test_setpoint_rate_limit():
    ctrl, plant = SeaTorqueController(config(setpoint_rate_nm_per_s=1.0)), SeaPlant()
    settle(ctrl, plant, [0.0, 0.0], 0.1)
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.5, 0.0])))
    refs = []
    for _ in range(200):
        plant.step(ctrl.update(plant.state(), plant.t))
        refs.append(ctrl.status.reference_nm[0])
    assert np.diff(refs).max() <= 1.0 * DT + 1e-12
    assert refs[-1] == pytest.approx(0.2, abs=0.002)


def test_anti_windup_limits_overshoot_after_saturation():
    """Setpoint the motor cannot reach (stiction far above the stall torque) for 1 s, then a
    reachable one once the motor frees: the integral must not have wound up."""
    axis = SeaAxis(DEFAULT.gains, replace(DEFAULT.limits, max_motor_torque_nm=1.0))
    axis.reset(0.0)
    for _ in range(1000):  # stuck at 0 Nm with the setpoint 2 Nm away
        u = axis.update(2.0, 0.0, 0.0, DT)
    assert u == pytest.approx(1.0)
    assert axis.integral_nm == pytest.approx(0.0)  # frozen while saturated toward the error
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    settle(ctrl, plant, [0.0, 0.0], 0.2)
    plant.coulomb = 5.0  # jammed gearbox
    settle(ctrl, plant, [0.3, 0.3], 1.0)
    plant.coulomb = SEA.coulomb_friction_nm  # freed
    trace, _ = settle(ctrl, plant, [0.3, 0.3], 0.5)
    assert trace[:, 0].max() < 0.3 * 1.10


def trip_state(torque_nm=0.0, deflection=None, stamp=1.0):
    pos = np.zeros(len(ALL_JOINTS))
    pos[M2] = deflection if deflection is not None else torque_nm / K_S
    return RobotState(stamp, pos, np.zeros(len(ALL_JOINTS)), np.zeros(len(ALL_JOINTS)))


@pytest.mark.parametrize(
    ("limits", "torque", "message"),
    [
        ({"torque_limit_nm": 0.5, "deflection_limit_rad": 0.9}, 0.51, "j2: |τ| = 0.510 Nm"),
        ({"torque_limit_nm": 1.0, "deflection_limit_rad": 0.3}, 0.31, "j2: |deflection| = 0.310"),
        ({"torque_limit_nm": 0.5, "deflection_limit_rad": 0.9}, -0.6, "j2: |τ| = 0.600 Nm"),
    ],
)
def test_limits_trip_latched_fault_that_holds_the_last_torque(limits, torque, message):
    ctrl = SeaTorqueController(config(**limits))
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.2, 0.2])))
    for i in range(10):
        before = ctrl.update(trip_state(0.0, stamp=1.0 + i * DT), 1.0 + i * DT)
    assert np.all(before.effort > 0.0)
    held = np.minimum(before.effort, limits["torque_limit_nm"])  # within the limit
    out = ctrl.update(trip_state(torque, stamp=1.1), 1.1)
    assert np.array_equal(out.effort, held)  # holding: the SEAs keep clamping
    assert message in ctrl.fault
    out = ctrl.update(trip_state(0.0, stamp=1.2), 1.2)  # back inside: still latched
    assert np.array_equal(out.effort, held) and ctrl.status.safe == "fault latched"


def test_the_hold_stays_within_the_torque_limit():
    ctrl = SeaTorqueController(config(torque_limit_nm=0.5, max_motor_torque_nm=0.9))
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.45, 0.45])))
    out = None
    for i in range(1000):  # the joint never follows: the output winds up past the limit
        out = ctrl.update(trip_state(0.0, stamp=1.0 + i * DT), 1.0 + i * DT)
    assert out.effort[0] > 0.5
    held = ctrl.update(trip_state(0.6, stamp=2.0), 2.0)  # trips the torque limit
    assert ctrl.fault is not None and held.effort[0] == 0.5


def test_reset_fault_refused_outside_limits_then_resumes():
    ctrl = SeaTorqueController(config(torque_limit_nm=0.5))
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.2, 0.2])))
    ctrl.update(trip_state(0.6, stamp=1.0), 1.0)
    ok, message = ctrl.reset_fault()
    assert not ok and "still outside" in message
    ctrl.update(trip_state(0.1, stamp=1.001), 1.001)
    assert ctrl.reset_fault() == (True, "fault cleared")
    out = ctrl.update(trip_state(0.1, stamp=1.002), 1.002)
    # bumpless: the reference and the output restart at the measured 0.1 Nm (the motor keeps
    # holding the spring where it is, no drop to zero)
    assert ctrl.status.reference_nm[0] == pytest.approx(0.1)
    assert out.effort[0] == pytest.approx(0.1)
    assert ctrl.fault is None


def test_without_a_setpoint_the_controller_holds_the_measured_torque():
    """Started on a clamped robot before anyone sent a setpoint (a bridge started first, or the
    online clamping before its first solve): it keeps the torque it finds, never unclamps by
    tracking a zero nobody asked for; a setpoint given later is tracked from there."""
    ctrl, plant = SeaTorqueController(DEFAULT), SeaPlant()
    plant.motor = plant.joint + 0.3 / K_S  # the springs hold 0.3 Nm (the start preload)
    outputs = []
    for _ in range(500):
        out = ctrl.update(plant.state(), plant.t)
        outputs.append(out.effort.copy())
        plant.step(out)
    assert np.array(outputs).min() == pytest.approx(0.3, abs=0.01)  # from the first sample on
    assert plant.torque() == pytest.approx([0.3, 0.3], abs=0.01)
    assert ctrl.setpoint_nm == pytest.approx([0.3, 0.3], abs=1e-3)
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.2, 0.2])))
    for _ in range(1000):
        plant.step(ctrl.update(plant.state(), plant.t))
    assert plant.torque() == pytest.approx([0.2, 0.2], abs=0.01)


def test_a_hold_before_any_output_holds_the_measured_torque():
    ctrl = SeaTorqueController(config(state_timeout_s=0.05))
    out = ctrl.update(trip_state(0.3, stamp=1.0), 1.2)  # the first sample is already stale
    assert out.effort == pytest.approx([0.3, 0.0]) and "stale" in ctrl.status.safe


@pytest.mark.parametrize("age", [0.051, 0.5])
def test_stale_sample_holds_the_last_torque(age):
    ctrl, plant = SeaTorqueController(config(state_timeout_s=0.05)), SeaPlant()
    _, outputs = settle(ctrl, plant, [0.2, 0.2], 0.2)
    out = ctrl.update(plant.state(), plant.t + age)
    assert np.array_equal(out.effort, outputs[-1]) and np.all(out.effort > 0.1)
    assert "stale" in ctrl.status.safe


def test_silence_holds_once_then_bumpless_resume():
    ctrl, plant = SeaTorqueController(config(state_timeout_s=0.05)), SeaPlant()
    _, held = settle(ctrl, plant, [0.2, 0.2], 0.5)
    assert ctrl.tick(plant.t + 0.02) is None
    out = ctrl.tick(plant.t + 0.06)
    assert np.array_equal(out.effort, held[-1]) and ctrl.status.safe == "joint_states silent"
    assert ctrl.tick(plant.t + 0.1) is None
    plant.t += 0.2
    trace, outputs = settle(ctrl, plant, [0.2, 0.2], 0.5)
    assert ctrl.status.safe is None
    assert trace[-1, 0] == pytest.approx(0.2, abs=0.004)
    assert (
        np.abs(np.diff(outputs[:, 0])).max() <= DEFAULT.limits.max_output_rate_nm_per_s * DT + 1e-9
    )


def test_e_stop_holds_then_resumes():
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    _, before = settle(ctrl, plant, [0.2, 0.2], 0.3)
    ctrl.set_e_stop(True)
    trace, outputs = settle(ctrl, plant, [0.2, 0.2], 0.1)
    assert np.all(outputs == before[-1]) and ctrl.status.safe == "e-stop latched"
    assert trace[-1, 0] == pytest.approx(0.2, abs=0.01)  # the spring stays wound: clamping
    ctrl.set_e_stop(False)
    trace, _ = settle(ctrl, plant, [0.2, 0.2], 0.5)
    assert trace[-1, 0] == pytest.approx(0.2, abs=0.004)


def test_repeated_sample_repeats_output():
    ctrl, plant = SeaTorqueController(config()), SeaPlant()
    settle(ctrl, plant, [0.2, 0.2], 0.05)
    state = plant.state()
    first = ctrl.update(state, plant.t)
    assert ctrl.update(state, plant.t) is first


def test_deflection_offset_calibration():
    ctrl = SeaTorqueController(replace(DEFAULT, deflection_offset_rad=(0.1, -0.1)))
    torque, _, deflection = ctrl.measure(trip_state(deflection=0.3))
    assert deflection == pytest.approx([0.2, 0.1])
    assert torque == pytest.approx([0.2 * K_S, 0.1 * K_S])


@pytest.mark.parametrize(
    ("diameter", "mu", "incline", "margin"),
    [(0.075, 0.55, 90.0, 1.0), (0.075, 0.7, 90.0, 1.1), (0.09, 0.6, 45.0, 1.2)],
)
def test_scheduler_uses_statics_optimum(diameter, mu, incline, margin):
    params = RobotParams.from_yaml()
    sp = scheduled_setpoints(params, diameter, mu, incline, margin=margin)
    expected = solve(params, PipeCase(diameter, mu, incline), margin=margin).torque_nm
    assert sp.effort == pytest.approx([expected[1], expected[2]])
    assert np.all(sp.effort > 0.0)  # + opens the zig-zag


def test_scheduler_lower_mu_needs_more_torque():
    params = RobotParams.from_yaml()
    high = scheduled_setpoints(params, 0.075, 0.7).effort
    low = scheduled_setpoints(params, 0.075, 0.55).effort
    assert np.all(low > high)


@pytest.mark.parametrize("torque", [1.0, -1.0, 1.5])
def test_setpoint_at_or_over_trip_limit_refused(torque):
    ctrl = SeaTorqueController(config(torque_limit_nm=1.0))
    ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.2, 0.3])))
    with pytest.raises(ValueError, match="not below torque_limit_nm"):
        ctrl.set_setpoint(SeaSetpoint(effort=np.array([0.2, torque])))
    assert ctrl.setpoint_nm == pytest.approx([0.2, 0.3])


def test_scheduler_infeasible_raises():
    with pytest.raises(ValueError, match="needs"):
        scheduled_setpoints(RobotParams.from_yaml(), 0.075, 0.05)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: replace(DEFAULT, stiffness_nm_per_rad=0.0), "stiffness_nm_per_rad"),
        (lambda: replace(DEFAULT.limits, torque_limit_nm=0.0), "torque_limit_nm"),
        (lambda: replace(DEFAULT.limits, state_timeout_s=-1.0), "state_timeout_s"),
    ],
)
def test_bad_config_rejected(build, match):
    with pytest.raises(ValueError, match=match):
        build()
