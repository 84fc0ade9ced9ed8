"""The online SEA clamping (`crawler_control.clamping`): the pure core on synthetic joint states
and IMU samples, and the acceptance runs of the whole stack (240 Hz lockstep,
robot of config/run.yaml, SEAs on, ``setpoint_source: online``)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from crawler_bringup.plan import InfeasibleError, RunOptions, plan_run
from crawler_bringup.run import execute
from crawler_control.clamping import (
    ClampingConfig,
    ClampingScheduler,
    pipe_attitude_deg,
    pipe_diameter_m,
)
from crawler_control.module_sync import ModuleSync
from crawler_control.module_sync_config import ModuleSyncConfig, weight_feedforward_n
from crawler_model.config import RobotParams
from crawler_model.statics import PipeCase, solve_sea
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS

PARAMS = RobotParams.from_yaml()
SPRINGS = (0.1245, 0.1236)  # J1/J4 of the run.yaml springs in Ø75 mm, Nm
CONFIG = ClampingConfig(
    design_mu=0.55, margin=1.2, torque_bound_nm=0.9, rate_nm_per_s=0.5, period_s=0.04
)
RATE = {"physics_hz": 240.0, "rate_hz": 240.0}


def _state(diameter_m=0.075, springs=SPRINGS, seas=(0.2, 0.25), stamp_s=0.0):
    beta = math.asin((diameter_m - PARAMS.module_diameter_m) / PARAMS.link_length_m)
    state = RobotState.zeros(stamp_s)
    for name, q in zip(("j1", "j2", "j3", "j4"), (-beta, beta, beta, -beta), strict=True):
        state.position[ALL_JOINTS.index(name)] = q
    for name, tau in zip(("j1", "j4", "j2", "j3"), (*springs, *seas), strict=True):
        state.effort[ALL_JOINTS.index(name)] = tau
    return state


def _imu(incline_deg=90.0, roll_deg=0.0):
    """base_link in a pipe rising at ``incline_deg`` along world x, rolled about its axis."""
    a = math.radians(incline_deg)
    axis = np.array([math.cos(a), 0.0, math.sin(a)])  # body x
    up = np.array([-math.sin(a), 0.0, math.cos(a)])  # wall A up at roll 0 (body z)
    if incline_deg == 90.0:
        up = np.array([1.0, 0.0, 0.0])
    r = math.radians(roll_deg)
    z = up * math.cos(r) + np.cross(axis, up) * math.sin(r)
    frame = np.column_stack([axis, np.cross(z, axis), z])
    return ImuState(0.0, Rotation.from_matrix(frame).as_quat(), np.zeros(3), np.zeros(3))


@pytest.mark.parametrize(
    ("incline", "roll"), [(90.0, 0.0), (45.0, 0.0), (45.0, 30.0), (0.0, -60.0)]
)
def test_attitude_from_the_imu(incline, roll):
    got = pipe_attitude_deg(_imu(incline, roll))
    assert got[0] == pytest.approx(incline, abs=1e-9)
    if incline < 90.0:
        assert got[1] == pytest.approx(roll, abs=1e-9)


@pytest.mark.parametrize("diameter", [0.065, 0.075, 0.1])
def test_diameter_from_the_joint_angles(diameter):
    assert pipe_diameter_m(PARAMS, _state(diameter)) == pytest.approx(diameter, abs=1e-9)
    assert pipe_diameter_m(PARAMS, RobotState.zeros()) == PARAMS.pipe_diameter_range_m[0]


def test_setpoints_are_the_statics_with_the_measured_springs_and_move_at_the_rate():
    sched = ClampingScheduler(PARAMS, CONFIG)
    first = sched.update(_state(), _imu(), 0.0).effort
    expected = solve_sea(PARAMS, PipeCase(0.075, 0.55 / 1.2), SPRINGS, 0.9).torque_nm
    assert first == pytest.approx(expected[1:3], abs=1e-9)  # the first solution at once
    assert sched.status.result.torque_nm[0::3] == pytest.approx(SPRINGS)
    # the springs relax (J1/J4 effort down): a new solution, approached at rate_nm_per_s
    relaxed = _state(springs=(0.05, 0.05))
    target = solve_sea(PARAMS, PipeCase(0.075, 0.55 / 1.2), (0.05, 0.05), 0.9).torque_nm[1:3]
    assert not np.allclose(target, first, atol=1e-3)
    now, prev = 0.0, first
    for _ in range(10):
        now += 0.01
        sp = sched.update(relaxed, _imu(), now).effort
        assert np.max(np.abs(sp - prev)) <= 0.5 * 0.01 + 1e-12
        prev = sp
    for _ in range(200):
        now += 0.01
        sp = sched.update(relaxed, _imu(), now).effort
    assert sp == pytest.approx(target, abs=1e-9)


def test_resolves_at_the_period_only():
    sched = ClampingScheduler(PARAMS, CONFIG)
    times = np.arange(0.0, 1.0, 1.0 / 240.0)
    solves = set()
    for t in times:
        sched.update(_state(stamp_s=t), _imu(), float(t))
        solves.add(sched.solved_s)
    assert len(solves) >= 20 and len(solves) == pytest.approx(1.0 / CONFIG.period_s, abs=1)


def test_infeasible_holds_the_last_feasible_setpoints_and_says_why():
    sched = ClampingScheduler(PARAMS, CONFIG)
    good = sched.update(_state(), _imu(), 0.0).effort
    # a pipe at whose estimated case no SEA torque ≤ 0.9 Nm holds: springs pulling the wrong way
    bad = _state(springs=(-0.9, -0.9))
    held = sched.update(bad, _imu(), 1.0).effort
    assert not sched.status.feasible and "infeasible" in sched.status.message
    assert held == pytest.approx(good)


def test_before_a_feasible_solve_the_measured_clamping_is_held():
    sched = ClampingScheduler(PARAMS, CONFIG)
    out = sched.update(_state(springs=(-0.9, -0.9), seas=(0.2, 0.25)), _imu(), 0.0).effort
    assert out == pytest.approx([0.2, 0.25]) and sched.status.result is None


def test_load_for_module_sync_is_the_same_solution():
    sched = ClampingScheduler(PARAMS, CONFIG)
    assert sched.load() is None
    sched.update(_state(), _imu(45.0), 0.0)
    incline, share = sched.load()
    normal = np.array(sched.status.result.normal_n)
    assert incline == pytest.approx(45.0) and share == pytest.approx(normal / normal.max())
    sync = ModuleSync(ModuleSyncConfig.from_params({}, PARAMS))
    sync.set_load(weight_feedforward_n(PARAMS, 1.0, incline), share)
    assert sync.config.load_share == share
    assert sync.config.load_n == pytest.approx(PARAMS.total_weight_n * math.sqrt(0.5))


@pytest.mark.parametrize("bad", [{"design_mu": 0.0}, {"margin": 0.9}, {"min_normal_n": -1.0}])
def test_config_checks(bad):
    values = {
        "design_mu": 0.55,
        "margin": 1.2,
        "torque_bound_nm": 0.9,
        "rate_nm_per_s": 0.5,
        "period_s": 0.04,
    }
    with pytest.raises(ValueError):
        ClampingConfig(**{**values, **bad})


# ------------------------------------------------------------------- full stack, 240 Hz


def _climb(scenario, **kw):
    r = execute(RunOptions(scenario, duration_s=3.0, settle_s=0.5, sea="on", **RATE, **kw)).report
    assert r["lockstep_stalls"] == 0 and not [f for f in r["faults"] if f.startswith("ERROR")]
    return r


@pytest.mark.ros
@pytest.mark.parametrize(
    ("scenario", "kw"),
    [
        ("vertical_acrylic", {"mu": 0.9}),  # fell with the per-run schedule
        ("incline_45", {}),  # μ 0.7; fell with the per-run schedule
        ("vertical_glossy", {"design_mu": 0.55}),  # μ 0.55 = design_mu
        ("vertical_100", {}),  # Ø100 mm, μ 0.7; fell with the per-run schedule
    ],
)
def test_online_clamping_holds_and_climbs(scenario, kw):
    r = _climb(scenario, **kw)
    assert not r["fell"], r
    assert r["climbed_m"] > 0.22 and r["mean_speed_mps"] == pytest.approx(0.1, abs=0.01), r
    assert r["max_slip_m"] < 0.03, r


def test_a_design_case_no_sea_torque_holds_is_refused_before_starting():
    with pytest.raises(InfeasibleError, match=r"^infeasible: needs μ ≥"):
        plan_run(RunOptions("vertical_glossy", design_mu=0.1))


def test_while_the_chain_is_bent_the_setpoints_only_rise():
    """In a bend the straight-pipe statics do not hold (through bend_90 they fell to 0.06 Nm at
    J3 while module 3 still carried the robot): the setpoints are not lowered until the chain
    has been straight for bend.straight_s."""
    sched = ClampingScheduler(PARAMS, CONFIG)
    first = sched.update(_state(), _imu(), 0.0).effort
    target = solve_sea(PARAMS, PipeCase(0.075, 0.55 / 1.2), (0.05, 0.05), 0.9).torque_nm[1:3]
    assert np.all(target < first - 0.05)  # the relaxed springs need less

    def relaxed(now, bend_deg):
        state = _state(springs=(0.05, 0.05), stamp_s=now)
        state.position[ALL_JOINTS.index("j2")] += math.radians(bend_deg)  # module 1 turned
        return state

    now = 0.0
    for _ in range(100):
        now += 0.01
        sp = sched.update(relaxed(now, 20.0), _imu(), now).effort
        assert sp == pytest.approx(first, abs=1e-12)
    assert sched.bent
    for _ in range(300):  # straight: down to the solution at the rate
        now += 0.01
        sp = sched.update(relaxed(now, 0.0), _imu(), now).effort
    assert not sched.bent and sp == pytest.approx(target, abs=1e-9)
