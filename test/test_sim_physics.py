"""Acceptance tests of the physics (issue 3): every assertion is a physical outcome.

Drives are commanded through `crawler_bringup.sim_report.crawl_command` (sprocket v/r, the
weight feed-forward shared by normal force, SEAs holding). Rates: 1 kHz for hold, slip, climb
and roll; 240 Hz for the second climb rate and the scenario runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from crawler_bringup.sim_report import record, statics_check
from crawler_model import statics
from crawler_model.config import RobotParams
from crawler_model.scenario import load_scenario
from crawler_sim_bridge.backend import SimBackend

SPRING_J2_J3 = {"j2": {"mode": "spring"}, "j3": {"mode": "spring"}}


def _started(scenario: str = "vertical_acrylic", **kwargs) -> SimBackend:
    backend = SimBackend(scenario, **kwargs)
    backend.start()
    return backend


def _drift_mm(rec, after_s: float) -> float:
    x = rec.array("axial_m")
    k = int(np.searchsorted(rec.array("t_s"), after_s))
    return 1000.0 * float(x[-1] - x[k])


@pytest.mark.slow
@pytest.mark.parametrize("joints", [SPRING_J2_J3, {}], ids=["springs", "seas"])
def test_passive_hold_from_the_optimiser(joints: dict) -> None:
    """Ø75 mm, μ 0.7, preload = free-body LP torques × 1.2, drives at zero speed."""
    backend = _started(physics_hz=1000.0, preload_from=("freebody", 0.7, 1.2), joints=joints)
    try:
        rec = record(backend, 6.0)
        assert abs(_drift_mm(rec, 1.0)) < 1.0
        assert all(rec.in_pipe)
        assert np.all(rec.array("normal_n")[-1] > 0.5)
    finally:
        backend.stop()


@pytest.mark.parametrize(
    ("model", "mu", "holds"),
    [
        ("freebody", 0.75, True),  # μ* + 0.05
        ("freebody", 0.65, False),  # μ* − 0.05
        ("paper", 0.65, True),  # the paper model's torques hold where it says they slide
    ],
)
def test_slip_threshold_agrees_with_the_free_body_model(model: str, mu: float, holds: bool) -> None:
    """Springs at the LP-minimal torques for μ* = 0.7 (margin 1)."""
    params = RobotParams.from_yaml()
    torques = statics.solve(params, statics.PipeCase(0.075, 0.7), model=model).torque_nm
    predicted = statics.holding_mu(params, 0.075, torques, "freebody")
    assert predicted is not None and (predicted < mu) == holds  # the model the physics follows
    backend = _started(
        physics_hz=1000.0, mu=mu, preload_from=(model, 0.7, 1.0), joints=SPRING_J2_J3
    )
    try:
        rec = record(backend, 2.5)
        drift = _drift_mm(rec, 0.5)
        if holds:
            assert abs(drift) < 1.0 and all(rec.in_pipe)
        else:
            assert drift < -50.0  # slides down (or out of the pipe)
    finally:
        backend.stop()


@pytest.mark.parametrize("hz", [1000.0, 240.0])
def test_climb_at_the_commanded_speed(hz: float) -> None:
    backend = _started(physics_hz=hz)
    try:
        rec = record(backend, 0.5)
        record(backend, 3.0, speed_mps=0.1, out=rec)
        assert rec.speed_mps(1.5) == pytest.approx(0.1, abs=0.01)
        assert all(rec.in_pipe)
        assert np.all(rec.array("slip_mps")[-100:] == 0.0)
    finally:
        backend.stop()


def test_descend() -> None:
    backend = _started(physics_hz=240.0)
    try:
        rec = record(backend, 0.5)
        record(backend, 3.0, speed_mps=-0.1, out=rec)
        assert rec.speed_mps(1.5) == pytest.approx(-0.1, abs=0.01)
        assert all(rec.in_pipe)
    finally:
        backend.stop()


def test_too_little_friction_slips_without_crashing() -> None:
    """μ 0.35 is below what the paper's springs need (free-body holding μ 0.48): commanded up
    at 0.1 m/s, the tracks run while the robot slides down, and the slip is reported."""
    backend = _started(physics_hz=1000.0, mu=0.35)
    try:
        rec = record(backend, 1.0, speed_mps=0.1)
        slip = rec.array("slip_mps")
        inside = np.array(rec.in_pipe)
        assert rec.axial_m[-1] < -0.05
        assert np.all(slip[inside].max(axis=0) > 0.1)  # track minus ground speed, every module
        assert np.all(np.isfinite(slip)) and np.all(np.isfinite(backend.read().state.position))
    finally:
        backend.stop()


def test_a_robot_that_left_the_pipe_is_frozen_where_it_left_with_an_error() -> None:
    """μ 0.2, drives at rest: it slides out of the bottom of the pipe; once no module is inside,
    the physics stops (no free fall to -2 km), the clock runs on and the pipe status says so."""
    backend = _started(physics_hz=240.0, mu=0.2)
    try:
        while backend.left_pipe_s is None and backend.now_s() < 5.0:
            backend.advance(0.1)
        assert backend.left_pipe_s is not None, "never left the pipe"
        z = backend.read().pose.position[2]
        assert z < 0.0  # below the pipe's open end (z = 0)
        backend.advance(1.0)
        assert backend.read().pose.position[2] == z
        assert backend.now_s() == pytest.approx(backend.left_pipe_s + 1.0, abs=0.11)
        (pipe,) = [d for d in backend.diagnostics() if d.name.endswith(": pipe")]
        assert pipe.level.name == "ERROR" and "physics stopped" in pipe.message, pipe
    finally:
        backend.stop()


def test_roll_by_the_commanded_angle_while_clamped() -> None:
    """Rolling the modules in sync turns the robot about the pipe axis by −(d/D)·(roll joint
    angle) (each module rolls on the wall); command +30°."""
    backend = _started(physics_hz=1000.0)
    target_deg = 30.0
    ratio = backend.diameter_m / backend.model.robot.module_diameter_m
    rate = -1.0  # roll joint rad/s
    try:
        rec = record(backend, 0.3)
        record(backend, math.radians(target_deg) * ratio / abs(rate), roll_radps=rate, out=rec)
        record(backend, 0.5, out=rec)
        roll = np.degrees(rec.array("roll_rad"))
        assert roll[-1] - roll[0] == pytest.approx(target_deg, abs=3.0)
        assert np.min(rec.array("normal_n")) > 1.0  # clamped all the way
        assert abs(rec.axial_m[-1] - rec.axial_m[0]) < 0.005
    finally:
        backend.stop()


def test_static_contact_forces_match_the_free_body_model() -> None:
    """The paper's springs in Ø75 mm, μ 0.7: N from the model with the simulated track forces and
    joint torques, and τ from the model with the simulated forces, both within 3 %."""
    backend = _started(physics_hz=1000.0, joints=SPRING_J2_J3)
    try:
        record(backend, 1.5)
        check = statics_check(backend)
        assert check["normal_model_n"] == pytest.approx(check["normal_sim_n"], rel=0.03)
        assert check["torque_model_nm"] == pytest.approx(check["torque_sim_nm"], rel=0.03)
    finally:
        backend.stop()


@pytest.mark.parametrize(
    "name",
    ["vertical_acrylic", "vertical_glossy", "horizontal", "bend_90", "t_junction"],
)
def test_scenario_runs_inside_the_pipe(name: str) -> None:
    """Each world at 240 Hz: 1 s holding, then 4 s crawling forward; the scenario's expect block
    says what must come out."""
    expect = load_scenario(name).expect
    backend = _started(name, physics_hz=240.0)
    try:
        rec = record(backend, 1.0)
        if expect.get("holds"):
            assert abs(_drift_mm(rec, 0.5)) < 1.0
        start = rec.axial_m[-1]
        speed = float(expect.get("crawl_speed_mps", 0.1))
        record(backend, expect["stays_in_pipe_s"] - 1.0, speed_mps=speed, out=rec)
        assert all(rec.in_pipe)
        assert np.all(np.isfinite(rec.array("normal_n")))
        if "crawl_speed_mps" in expect:
            assert rec.speed_mps(2.0) == pytest.approx(speed, rel=0.1)
        if "min_advance_m" in expect:
            assert rec.axial_m[-1] - start >= expect["min_advance_m"]
        if "front_tilt_deg" in expect:
            axes = backend.module_axes()
            assert math.degrees(math.acos(float(axes[0] @ axes[2]))) >= expect["front_tilt_deg"]
        if "front_contact_dip" in expect:
            front = rec.array("normal_n")[round(1.5 / 0.01) :, 0]
            assert front.min() < expect["front_contact_dip"] * front.max()
    finally:
        backend.stop()


@pytest.mark.slow
def test_bend_passed_open_loop_with_the_zigzag_in_the_bend_plane() -> None:
    """bend_90 at roll 0: crawling at 0.1 m/s with the SEAs at constant torque, the robot gets
    through the 90° bend into the horizontal run (no bend controller involved)."""
    expect = load_scenario("bend_90").expect
    backend = _started("bend_90", physics_hz=240.0)
    try:
        rec = record(backend, expect["passes_bend_s"], speed_mps=0.1)
        tangent = backend.pipe_axis_at(backend.read().pose.position)[1]
        assert abs(tangent[2]) < 0.1  # base_link is in the horizontal run
        assert all(rec.in_pipe)
    finally:
        backend.stop()
