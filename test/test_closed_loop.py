"""Control acceptance in closed loop: the pure controllers against the pybullet SimBackend.

No ROS: `crawler_bringup.closed_loop` steps module_sync, roll_alignment and the SEA torque
controller in lockstep with the backend (read → update → write → advance), deterministic; the
experiments are `crawler_bringup.control_experiments`.
Physics (= control) rates: SEA step and bandwidth 1 kHz (the torque loop's own rate); traction
loss 500 Hz; roll alignment, the headline, bend and T-junction 240 Hz (measured: the same
results within 0.3° / 0.5 mm / 0.001 m/s as at 1 kHz). The numbers behind every assertion are
in docs/control.md ("Measured in closed loop"); ``bench/control_response.py`` prints them all.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from crawler_bringup.climb_plot import plot_climb
from crawler_bringup.closed_loop import (
    HEADLINE_SEA_SCHEDULE,
    HEADLINE_SPRINGS,
    SINGULAR_SEA_SCHEDULE,
    build,
    statics_load_share,
)
from crawler_bringup.control_experiments import (
    align_roll,
    sine_gain,
    speed_bound_hz,
    step_response,
    traction_loss,
)
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_model.config import RobotParams
from crawler_model.scenario import load_scenario

PARAMS = RobotParams.from_yaml()
D = 0.075
SPRINGS = {"j2": {"mode": "spring"}, "j3": {"mode": "spring"}}


# -- SEA torque loop in the vertical pipe ------------------------------------------------------


@pytest.fixture(scope="module")
def sea_loop():
    """The default robot braced in vertical_acrylic, SEAs holding their start preload."""
    loop = build("vertical_acrylic", physics_hz=1000.0)
    loop.run(0.3)
    yield loop
    loop.backend.stop()


def test_sea_steps_within_targets(sea_loop):
    """±0.05 Nm steps and the 0.1 Nm step down meet rise < 50 ms, overshoot < 10 %, error < 2 %;
    the 0.1 Nm step up meets overshoot and error but is slower: the motor, holding ~0.4 Nm,
    has only ~1.5 rad/s left on its torque–speed line (docs/control.md)."""
    base = sea_loop.backend.sea_hold_effort_nm.copy()
    within = []
    for before, after in ((base, base + 0.05), (base + 0.05, base), (base + 0.1, base)):
        if not np.allclose(sea_loop.sea.setpoint_nm, before):
            step_response(sea_loop, sea_loop.sea.setpoint_nm, before)
        within += step_response(sea_loop, before, after)
    up = step_response(sea_loop, base, base + 0.1)
    for r in within:
        assert r.rise_s < 0.050, r
        assert r.overshoot < 0.10, r
        assert r.steady_state_error < 0.02, r
    for r in up:
        assert 0.050 <= r.rise_s < 0.080, r  # speed-limited, not a loop problem
        assert r.overshoot < 0.10 and r.steady_state_error < 0.02, r
    x = sea_loop.trace.array("axial_m")
    assert abs(x[-1] - x[0]) < 1e-3  # the robot stayed clamped


def test_sea_bandwidth_reaches_speed_bound(sea_loop):
    """A = 0.1 Nm: the gain at 0.8 × ω_max k_s / (2π A) is still above −3 dB."""
    amplitude = 0.1
    base = sea_loop.backend.sea_hold_effort_nm + amplitude + 0.01
    gain = sine_gain(sea_loop, base, amplitude, 0.8 * speed_bound_hz(amplitude))
    assert gain.min() >= 1.0 / math.sqrt(2.0), gain


# -- roll alignment --------------------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["horizontal", "vertical_acrylic"])
def test_roll_alignment_to_90_deg(scenario):
    loop = build(scenario, physics_hz=240.0, roll_alignment=True)
    try:
        loop.run(0.3)
        r = align_roll(loop, loop.trace.roll_rad[-1] + math.pi / 2)
    finally:
        loop.backend.stop()
    assert r.phase == "done" and r.done_s < 10.0, r
    assert abs(r.error_deg) <= 2.0, r
    assert r.overshoot_deg <= 5.0, r
    assert min(r.min_normal_n) > 0.5, r  # clamped throughout
    assert abs(r.axial_drift_mm) < 1.0, r


# -- singular module -------------------------------------------------------------------------


def test_singular_module_others_carry_the_load():
    """Module 2 without traction for 2 s while climbing at 0.1 m/s. The SEAs clamp for μ/2,
    so modules 1 and 3 alone can carry the weight."""
    loop = build(
        "vertical_acrylic",
        physics_hz=500.0,
        sea_setpoint_nm=scheduled_setpoints(PARAMS, D, **SINGULAR_SEA_SCHEDULE).effort,
        load_share=statics_load_share(PARAMS, D, SINGULAR_SEA_SCHEDULE["mu"], "paper"),
        backend_kwargs={"preload_from": HEADLINE_SPRINGS},
    )
    try:
        loop.run(0.5)
        r = traction_loss(loop, 1, 0.1)
    finally:
        loop.backend.stop()
    assert r.in_pipe, r
    assert r.speed_window_mps >= 0.7 * 0.1, r
    assert r.detect_s is not None and r.detect_s < 0.2, r
    assert not r.others_flagged, r
    assert r.speed_after_mps >= 0.7 * 0.1, r
    assert all(loop.trace.traction[-1]), "module 2 gripping again after the window"


def test_singular_module_falls_with_the_paper_clamping():
    """The physics behind the previous test: with the paper's preloads (N1 + N3 ≈ 5 N, grip
    3.5 N < weight 4.8 N at μ 0.7) modules 1 and 3 cannot carry the robot alone."""
    loop = build("vertical_acrylic", physics_hz=500.0, load_share=(1.0, 2.0, 1.0))
    try:
        loop.run(0.5)
        r = traction_loss(loop, 1, 0.1)
    finally:
        loop.backend.stop()
    assert r.speed_before_mps == pytest.approx(0.1, abs=0.005)
    assert r.detect_s is not None and r.detect_s < 0.2
    assert not r.in_pipe


# -- the headline ------------------------------------------------------------------------------


@pytest.mark.parametrize(("mu", "holds"), [(0.7, True), (0.55, False)])
def test_springs_for_mu_07_hold_at_07_and_slip_at_055(mu, holds):
    loop = build(
        "vertical_glossy",
        physics_hz=240.0,
        load_share=statics_load_share(PARAMS, D, HEADLINE_SPRINGS[1], "paper"),
        backend_kwargs={"preload_from": HEADLINE_SPRINGS, "joints": SPRINGS, "mu": mu},
    )
    try:
        tr = loop.run(2.0)
    finally:
        loop.backend.stop()
    x = tr.array("axial_m")
    drift = x[-1] - x[tr.window(1.0).start]
    if holds:
        assert all(tr.in_pipe) and abs(drift) < 1e-3
    else:
        assert drift < -0.1  # slides down and out
        assert not tr.in_pipe[-1]


def test_seas_scheduled_for_055_hold_and_climb_half_a_metre(tmp_path):
    sched = scheduled_setpoints(PARAMS, D, **HEADLINE_SEA_SCHEDULE).effort
    loop = build(
        "vertical_glossy",
        physics_hz=240.0,
        sea_setpoint_nm=sched,
        load_share=statics_load_share(PARAMS, D, HEADLINE_SEA_SCHEDULE["mu"], "paper"),
        backend_kwargs={"preload_from": HEADLINE_SPRINGS},
    )
    try:
        tr = loop.run(1.0)
        x_hold = tr.axial_m[-1]
        loop.crawl_mps = 0.1
        loop.run(5.2)
        torque = tr.sea_torque_nm(tr.window(1.0))
    finally:
        loop.backend.stop()
    assert abs(x_hold) < 5e-3  # holds at μ 0.55
    assert tr.axial_m[-1] - x_hold >= 0.5
    assert tr.speed_mps(2.0) == pytest.approx(0.1, abs=0.005)
    assert all(tr.in_pipe)
    assert np.abs(torque - sched).max() < 0.01  # the SEAs track the schedule while climbing
    png = plot_climb(tr, tmp_path / "climb.png", commanded=(0.1, 1.0), setpoints=[(0.0, sched)])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the closed-loop trace plots as a run


# -- bend and T-junction ----------------------------------------------------------------------


@pytest.mark.slow
def test_bend_90_after_aligning_roll_to_the_bend_plane():
    """Start across the bend (roll 90°, the paper's maximum-energy posture), align the zig-zag
    plane to the bend plane (roll 0), crawl through vertical → horizontal."""
    scenario = replace(load_scenario("bend_90"), roll_deg=90.0)
    loop = build(scenario, physics_hz=240.0, roll_alignment=True)
    try:
        loop.run(0.3)
        r = align_roll(loop, 0.0)
        k = len(loop.trace.t_s)
        loop.crawl_mps = 0.1
        tr = loop.run(10.0)
        end = loop.sample.pose.position
        sea_fault = loop.sea.fault
    finally:
        loop.backend.stop()
    assert r.phase == "done" and abs(r.error_deg) <= 2.0, r
    assert all(tr.in_pipe)
    assert end[2] > 1.05 and end[0] > 0.3  # base_link in the horizontal run
    rows = slice(k, None)
    assert np.abs(tr.array("joint_torque_nm", rows)).max() < PARAMS.joint_torque_limit_nm
    assert sea_fault is None
    angle = tr.array("joint_angle_rad", rows)
    assert np.degrees(angle.max(0) - angle.min(0))[1:3].min() > 5.0  # J2/J3 complied


@pytest.mark.slow
def test_t_junction_passed_in_the_horizontal_pipe():
    loop = build("t_junction", physics_hz=240.0)
    try:
        loop.run(0.5)
        loop.crawl_mps = 0.1
        tr = loop.run(9.0)
        modules_x = loop.backend.module_positions()[:, 0]
    finally:
        loop.backend.stop()
    assert all(tr.in_pipe)
    assert modules_x.min() > 0.95 + 0.075  # all three modules past the branch opening
    assert tr.speed_mps(1.0) == pytest.approx(0.1, abs=0.01)
