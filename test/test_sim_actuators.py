"""Pure tests of the actuator models (no pybullet)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crawler_sim_bridge.actuators import (
    CrawlerTrack,
    EncoderBank,
    GearmotorSpec,
    SeaActuator,
    SeaSpec,
    TorsionSpring,
    VelocityServo,
    quantise,
)

MOTOR = GearmotorSpec(
    gear_ratio=100.0, no_load_speed_radps=10.0, saturation_torque_nm=1.0, kp=0.01, ki=0.1
)


@pytest.mark.parametrize(
    ("torque", "speed", "expected"),
    [
        (2.0, 0.0, 1.0),  # stall: saturation torque
        (2.0, 5.0, 0.5),  # half speed: half the torque in the driving sense
        (2.0, 10.0, 0.0),  # no-load speed: nothing left
        (2.0, -5.0, 1.0),  # braking a backward motion: up to saturation
        (-2.0, 5.0, -1.0),  # braking a forward motion
        (-2.0, -5.0, -0.5),  # driving backward at half speed
        (0.3, 5.0, 0.3),  # inside the envelope: unchanged
        (2.0, 20.0, 0.0),  # beyond no-load speed the motor cannot push forward
    ],
)
def test_gearmotor_envelope(torque: float, speed: float, expected: float) -> None:
    assert MOTOR.saturate(torque, speed) == pytest.approx(expected)


def test_gearmotor_rejects_bad_numbers() -> None:
    with pytest.raises(ValueError, match="no_load_speed_radps"):
        GearmotorSpec(gear_ratio=10.0, no_load_speed_radps=0.0, saturation_torque_nm=1.0)
    with pytest.raises(ValueError, match="kp"):
        GearmotorSpec(gear_ratio=10.0, no_load_speed_radps=1.0, saturation_torque_nm=1.0, kp=-1)


def test_servo_integrates_and_holds_integrator_when_saturated() -> None:
    servo = VelocityServo(MOTOR, 1)
    out = servo.update([1.0], [0.0], [0.0], 0.1)
    assert out[0] == pytest.approx(0.01 + 0.01)
    for _ in range(10_000):
        out = servo.update([100.0], [0.0], [0.0], 0.1)
    assert out[0] == pytest.approx(1.0)  # saturated at stall
    assert servo.integral_nm[0] < 1.0  # anti-windup: held, not grown without bound
    back = servo.update([0.0], [0.0], [0.0], 0.1)
    assert back[0] < 1.0


def test_servo_linear_predicts_the_next_output() -> None:
    servo = VelocityServo(MOTOR, 2)
    servo.update([1.0, 2.0], [0.0, 0.0], [0.1, 0.0], 0.01)
    a, b = servo.linear([1.0, 2.0], [0.1, 0.0], 0.01)
    predicted = a - b * 0.5
    actual = sum(servo.update([1.0, 2.0], [0.5, 0.5], [0.1, 0.0], 0.01))
    assert actual == pytest.approx(predicted)


def _track() -> CrawlerTrack:
    return CrawlerTrack(MOTOR, 0.025, modules=1, motors=2, track_inertia_kgm2=1e-5)


def test_track_sticks_within_cap_and_follows_ground() -> None:
    track = _track()
    force = track.update([0.0, 0.0], [0.01, 0.01], [0.05], [10.0], 0.001)
    assert not track.slipping[0]
    assert track.speed_radps[0] == pytest.approx(0.05 / 0.025)
    assert force[0] == pytest.approx(sum(track.motor_torque_nm) / 0.025)


def test_track_slips_at_the_cap_and_regrips() -> None:
    track = _track()
    # Feed-forward far beyond the cap: slips, the force is exactly the cap.
    for _ in range(50):
        force = track.update([0.0, 0.0], [0.5, 0.5], [0.0], [2.0], 0.001)
    assert track.slipping[0]
    assert force[0] == pytest.approx(2.0)
    assert track.slip_mps[0] > 0.0  # the chain runs forward over the wall
    # Drop the push: the chain decelerates, grips again, force back inside the cap.
    for _ in range(2000):
        force = track.update([0.0, 0.0], [0.0, 0.0], [0.0], [2.0], 0.001)
    assert not track.slipping[0]
    assert abs(force[0]) <= 2.0
    assert track.slip_mps[0] == 0.0


def test_track_without_contact_gives_no_force_and_spins() -> None:
    track = _track()
    for _ in range(3000):
        force = track.update([4.0, 4.0], [0.0, 0.0], [0.0], [0.0], 0.001)
    assert force[0] == 0.0
    assert track.speed_radps[0] == pytest.approx(4.0, rel=0.05)  # free sprocket tracks the command


SEA = SeaSpec(
    motor=GearmotorSpec(
        gear_ratio=1000.0,
        no_load_speed_radps=3.0,
        saturation_torque_nm=1.0,
        rotor_inertia_kgm2=1e-8,
    ),
    spring_stiffness_nm_per_rad=1.0,
    spring_damping_nms_per_rad=0.002,
    viscous_friction_nms_per_rad=0.05,
    coulomb_friction_nm=0.05,
    deflection_limit_rad=1.0,
)


@pytest.mark.parametrize("command", [0.3, -0.2, 0.8])
def test_sea_settles_at_the_commanded_torque_against_a_fixed_joint(command: float) -> None:
    sea = SeaActuator(SEA, 1)
    for _ in range(20_000):
        spring = sea.update([command], [0.0], [0.0], 0.001)
    # Static: the spring carries the command to within the gearbox's Coulomb friction.
    assert abs(spring[0] - command) <= SEA.coulomb_friction_nm + 1e-6
    assert sea.angle_rad[0] == pytest.approx(spring[0] / SEA.spring_stiffness_nm_per_rad, abs=1e-3)


def test_sea_saturates_and_holds_its_wind_with_zero_command() -> None:
    sea = SeaActuator(SEA, 1)
    sea.update([5.0], [0.0], [0.0], 0.001)
    assert sea.motor_torque_nm[0] == pytest.approx(1.0)  # clipped at saturation
    sea = SeaActuator(SEA, 1)
    sea.wind([0.1], [0.04])  # below the gearbox friction: stays wound
    for _ in range(2000):
        spring = sea.update([0.0], [0.1], [0.0], 0.001)
    assert spring[0] == pytest.approx(0.04, abs=1e-6)


def test_torsion_spring_preload_and_rate() -> None:
    spring = TorsionSpring([0.5, 0.0], [0.2, -0.1], [0.3, 0.0], damping_nms_per_rad=0.01)
    assert spring.torque([0.3, 1.0]) == pytest.approx([0.2, -0.1])
    assert spring.torque([0.4, 0.0]) == pytest.approx([0.15, -0.1])
    assert spring.update([0.3, 0.0], [1.0, 0.0]) == pytest.approx([0.19, -0.1])
    assert spring.free_angle_rad == pytest.approx([0.7, 0.0])
    with pytest.raises(ValueError, match="stiffness"):
        TorsionSpring([-1.0], [0.0], [0.0], 0.0)


def test_quantise_rounds_to_counts() -> None:
    step = 2 * math.pi / 4096
    assert quantise(np.array([0.4 * step, 0.6 * step, -1.6 * step]), np.full(3, 4096.0)) == (
        pytest.approx([0.0, step, -2 * step])
    )


def test_encoder_velocity_over_the_window() -> None:
    bank = EncoderBank(np.array([1e6]), window_steps=10, dt=0.001)
    bank.reset(np.array([0.0]))
    speed = 2.0
    for k in range(50):
        bank.push(np.array([speed * k * 0.001]))
    now = quantise(np.array([speed * 50 * 0.001]), bank.counts_per_rev)
    assert bank.velocity_to(now)[0] == pytest.approx(speed, rel=1e-3)
