"""Pure tests of the roll alignment (crawler_control.roll_alignment) on a lagging roll plant."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from crawler_control.roll_alignment import (
    Phase,
    RollAlignment,
    RollAlignmentConfig,
    wrap_angle,
)
from crawler_msgs_py.messages import ImuState

DT = 0.004
VERTICAL = (0.0, 0.0, 1.0)
HORIZONTAL = (1.0, 0.0, 0.0)
DEFAULT = RollAlignmentConfig.from_params()  # the node's defaults (roll_alignment.yaml)


def about(axis, **kw):
    return replace(DEFAULT, pipe_axis=axis, **kw)


def body_rotation(axis, roll_rad, backwards=False):
    """base_link with x along ±axis and roll ``roll_rad`` about ``axis``."""
    a = np.asarray(axis, dtype=float)
    up = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ref = up - a * (up @ a)
    ref /= np.linalg.norm(ref)
    x = -a if backwards else a
    body = np.column_stack([x, np.cross(ref, x), ref])
    return Rotation.from_rotvec(a * roll_rad) * Rotation.from_matrix(body)


class RollPlant:
    """Body roll about the pipe axis behind a first-order velocity loop (time constant tau_s),
    with an optional stiction band: commanded rates below ``stiction_radps`` do not move it."""

    def __init__(self, axis, roll_rad=0.0, tau_s=0.05, stiction_radps=0.0, backwards=False):
        self.axis, self.roll, self.tau, self.stiction = axis, roll_rad, tau_s, stiction_radps
        self.backwards = backwards
        self.rate = 0.0  # about the pipe axis
        self.t = 0.0

    def imu(self):
        rot = body_rotation(self.axis, self.roll, self.backwards)
        omega_body = rot.inv().apply(np.asarray(self.axis) * self.rate)
        return ImuState(self.t, rot.as_quat(), omega_body, np.zeros(3))

    def apply(self, body_rate):
        about_axis = -body_rate if self.backwards else body_rate
        target = 0.0 if abs(about_axis) < self.stiction else about_axis
        self.rate += (target - self.rate) * DT / self.tau
        self.roll += self.rate * DT
        self.t += DT


def align(plant, target_rad, seconds=20.0, config=None):
    core = RollAlignment(config or about(plant.axis))
    core.engage(target_rad)
    trace, published = [], []
    for _ in range(round(seconds / DT)):
        out = core.update(plant.imu(), plant.t)
        if out.rate_radps is not None:
            published.append(out.rate_radps)
        plant.apply(out.rate_radps or 0.0)
        trace.append(plant.roll)
        if core.phase is not Phase.ALIGNING and out.rate_radps is None:
            break
    return core, np.array(trace), published


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi / 2, -math.pi / 2)],
)
def test_wrap_angle(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped)


@pytest.mark.parametrize(
    ("axis", "start_deg", "target_deg", "tau_s", "stiction"),
    [
        (VERTICAL, 0.0, 90.0, 0.05, 0.0),
        (HORIZONTAL, 0.0, 90.0, 0.05, 0.0),
        (VERTICAL, 0.0, -90.0, 0.05, 0.0),
        (HORIZONTAL, 30.0, -45.0, 0.1, 0.0),  # slower roll motors
        (VERTICAL, 0.0, 90.0, 0.05, 0.03),  # stiction: the integral finishes the job
        (HORIZONTAL, 170.0, -170.0, 0.05, 0.0),  # across ±180°: the short way (+20°)
    ],
)
def test_alignment_within_spec(axis, start_deg, target_deg, tau_s, stiction):
    plant = RollPlant(axis, math.radians(start_deg), tau_s, stiction)
    core, trace, published = align(plant, math.radians(target_deg))
    assert core.phase is Phase.DONE
    travel = [wrap_angle(r - math.radians(start_deg)) for r in trace]
    goal = wrap_angle(math.radians(target_deg - start_deg))
    final_error = abs(wrap_angle(plant.roll - math.radians(target_deg)))
    overshoot = max(0.0, max(np.sign(goal) * (np.array(travel) - goal)))
    assert math.degrees(final_error) <= 2.0
    assert math.degrees(overshoot) <= 5.0
    assert abs(math.degrees(goal)) <= 180.0
    assert published[-1] == 0.0  # a final zero hands the roll channel back


@pytest.mark.parametrize("axis", [VERTICAL, HORIZONTAL, (0.7071, 0.0, 0.7071)])
def test_the_default_measures_the_axis_in_any_pipe(axis):
    """pipe_axis all zero (the YAML's): base_link's x at the start of the alignment is the axis,
    so a node started by hand aligns in a horizontal or inclined pipe as in a vertical one."""
    plant = RollPlant(axis, math.radians(10.0))
    core, _, _ = align(plant, math.radians(90.0), config=DEFAULT)
    assert core.phase is Phase.DONE, core.reason
    assert abs(math.degrees(wrap_angle(plant.roll - math.radians(90.0)))) <= 2.0


def test_robot_facing_down_the_axis_flips_output_sign():
    plant = RollPlant(HORIZONTAL, 0.0, backwards=True)
    core, _, published = align(plant, math.radians(60.0))
    assert core.phase is Phase.DONE
    assert max(published) <= 0.0 < -min(published)  # about body x, which points along -axis
    assert abs(math.degrees(wrap_angle(plant.roll - math.radians(60.0)))) <= 2.0


def test_rate_and_acceleration_limits():
    cfg = about(VERTICAL, max_rate_radps=0.3, max_accel_radps2=0.5)
    plant = RollPlant(VERTICAL)
    _, _, published = align(plant, math.radians(90.0), config=cfg)
    rates = np.array(published)
    assert np.abs(rates).max() <= 0.3 + 1e-12
    growth = np.diff(np.abs(rates))
    assert growth.max() <= 0.5 * DT + 1e-12


def test_done_needs_settling():
    plant = RollPlant(VERTICAL, math.radians(90.0))
    plant.rate = 0.5  # passing the target fast: not done
    core = RollAlignment(about(VERTICAL))
    core.engage(math.radians(90.0))
    core.update(plant.imu(), plant.t)
    assert core.phase is Phase.ALIGNING


def test_cancel_hands_back_once():
    plant = RollPlant(VERTICAL)
    core = RollAlignment(about(VERTICAL))
    core.engage(math.radians(90.0))
    for _ in range(50):
        out = core.update(plant.imu(), plant.t)
        plant.apply(out.rate_radps)
    assert out.rate_radps > 0.0
    assert core.cancel()
    assert core.tick(plant.t).rate_radps == 0.0
    plant.t += DT
    assert core.update(plant.imu(), plant.t).rate_radps is None
    assert core.tick(plant.t) is None
    assert core.phase is Phase.CANCELLED
    assert not core.cancel()


def test_idle_publishes_nothing():
    plant = RollPlant(VERTICAL)
    core = RollAlignment(about(VERTICAL))
    assert core.update(plant.imu(), 0.0).rate_radps is None
    assert core.tick(1.0) is None


@pytest.mark.parametrize(
    ("event", "reason"),
    [
        ("stale_sample", "imu stale"),
        ("silence", "imu silent"),
        ("timeout", "not aligned within timeout_s"),
        ("sideways", "off the axis"),
    ],
)
def test_abort_reasons(event, reason):
    cfg = about(VERTICAL, imu_timeout_s=0.1, timeout_s=1.0)
    core = RollAlignment(cfg)
    plant = RollPlant(VERTICAL)
    core.engage(math.radians(90.0))
    core.update(plant.imu(), 0.0)
    if event == "stale_sample":
        out = core.update(plant.imu(), 0.5)
    elif event == "silence":
        out = core.tick(0.2)
    elif event == "timeout":
        for _ in range(round(1.1 / DT)):
            plant.t += DT
            out = core.update(plant.imu(), plant.t)
            if core.phase is not Phase.ALIGNING:
                break
    else:
        plant.axis = HORIZONTAL  # the body's x axis now lies across the configured pipe axis
        plant.t += DT
        out = core.update(plant.imu(), plant.t)
    assert core.phase is Phase.ABORTED
    assert reason in core.reason
    assert out.rate_radps == 0.0  # one final zero


def test_repeated_imu_sample_does_not_integrate():
    plant = RollPlant(VERTICAL)
    core = RollAlignment(about(VERTICAL))
    core.engage(math.radians(90.0))
    core.update(plant.imu(), 0.0)
    plant.t += DT
    sample = plant.imu()
    first = core.update(sample, plant.t)
    assert core.update(sample, plant.t).rate_radps == first.rate_radps


def test_re_engage_restarts():
    plant = RollPlant(VERTICAL)
    core, _, _ = align(plant, math.radians(30.0))
    assert core.phase is Phase.DONE
    core, _, _ = align(plant, math.radians(-30.0))
    assert core.phase is Phase.DONE
    assert abs(math.degrees(wrap_angle(plant.roll + math.radians(30.0)))) <= 2.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pipe_axis": (1.0, 0.0)}, "3-vector"),
        ({"max_rate_radps": 0.0}, "max_rate_radps"),
        ({"timeout_s": -1.0}, "timeout_s"),
        ({"snap_step_rad": 0.0}, "snap_step_rad"),
    ],
)
def test_bad_config_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        replace(DEFAULT, **kwargs)


def test_engage_rejects_non_finite_target():
    with pytest.raises(ValueError, match="finite"):
        RollAlignment(DEFAULT).engage(math.nan)


def test_timeout_counts_from_first_imu_sample():
    """A target latched before the IMU (or the sim clock) is up waits without publishing."""
    core = RollAlignment(about(VERTICAL, timeout_s=30.0))
    core.engage(math.radians(90.0))
    assert core.tick(1000.0) is None
    assert core.phase is Phase.ALIGNING
    plant = RollPlant(VERTICAL)
    plant.t = 1000.0
    assert core.update(plant.imu(), plant.t).rate_radps == 0.0  # engaged: publishing, from rest
    while plant.t < 1029.9:  # the robot does not move (blocked): keeps trying for 30 s
        plant.t += 0.05
        out = core.update(plant.imu(), plant.t)
    assert out.rate_radps > 0.0
    assert core.phase is Phase.ALIGNING
    while core.phase is Phase.ALIGNING:
        plant.t += 0.05
        core.update(plant.imu(), plant.t)
    assert "timeout_s" in core.reason
    assert plant.t == pytest.approx(1030.0, abs=0.06)


def test_from_params_defaults_and_refusals():
    assert DEFAULT.pipe_axis == (0.0, 0.0, 0.0) and DEFAULT.axis is None  # measured
    assert DEFAULT.tolerance_rad == 0.01745
    assert RollAlignmentConfig.from_params({"pipe_axis": [1, 0, 0]}).pipe_axis == HORIZONTAL
    with pytest.raises(ValueError, match="3 values"):
        RollAlignmentConfig.from_params({"pipe_axis": [1.0, 0.0]})
    with pytest.raises(ValueError, match=r"k_p: 30\.0 is above the maximum"):
        RollAlignmentConfig.from_params({"k_p": 30.0})


@pytest.mark.parametrize(
    ("axis", "roll_deg", "step_deg", "target_deg"),
    [
        (HORIZONTAL, -88.4, 90.0, -90.0),
        (HORIZONTAL, -134.0, 90.0, -90.0),
        (HORIZONTAL, -136.0, 90.0, 180.0),
        (HORIZONTAL, 170.0, 90.0, 180.0),
        (HORIZONTAL, -170.0, 90.0, 180.0),  # ±180° is one angle
        (HORIZONTAL, 3.0, 90.0, 0.0),
        (VERTICAL, 50.0, 90.0, 90.0),
        (VERTICAL, 50.0, 30.0, 60.0),
        (HORIZONTAL, 100.0, 180.0, 180.0),
    ],
)
def test_snap_target_is_the_nearest_multiple_of_the_step(axis, roll_deg, step_deg, target_deg):
    core = RollAlignment(replace(DEFAULT, snap_step_rad=math.radians(step_deg)))
    plant = RollPlant(axis, math.radians(roll_deg))
    target, roll, measured = core.snap_target(plant.imu())
    assert math.degrees(roll) == pytest.approx(roll_deg)
    assert abs(wrap_angle(target - math.radians(target_deg))) < 1e-9
    assert measured == pytest.approx(axis)


@pytest.mark.parametrize("axis", [VERTICAL, HORIZONTAL, (0.6, 0.0, 0.8)])
def test_the_snap_aligns_about_the_pipe_the_robot_is_in(axis):
    """About base_link x, even when pipe_axis names another pipe (a run's start pipe)."""
    plant = RollPlant(axis, math.radians(-81.0), backwards=True)
    config = about((0.0, 1.0, 0.0) if axis != (0.0, 1.0, 0.0) else HORIZONTAL)
    core = RollAlignment(config)
    target, roll, measured = core.snap_target(plant.imu())
    assert target == pytest.approx(math.pi / 2)  # about -axis, -81° is +81°
    assert math.degrees(roll) == pytest.approx(81.0)
    core.engage(target, measured)
    for _ in range(round(20.0 / DT)):
        out = core.update(plant.imu(), plant.t)
        plant.apply(out.rate_radps or 0.0)
        if core.phase is not Phase.ALIGNING:
            break
    assert core.phase is Phase.DONE
    assert abs(math.degrees(plant.roll) + 90.0) < 1.0  # about ``axis``: -90°
