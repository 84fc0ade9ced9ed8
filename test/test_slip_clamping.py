"""Slip-adaptive clamping (`crawler_control.slip_clamping`): the pure core on synthetic joint
states and IMU samples, and the full stack at 240 Hz (robot of config/run.yaml, SEAs on,
``setpoint_source: online``) in a pipe with less friction than the clamping is sized for."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import crawler_bringup.run as run_module
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_control.slip_clamping import SLIP_SPECS, SlipBoostConfig, SlipClamping
from crawler_model.config import RobotParams
from crawler_model.params import defaults
from crawler_msgs_py.messages import ImuState, RobotState, SeaSetpoint
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS

DEFAULT = SlipBoostConfig.from_params({})  # the schema defaults

PARAMS = RobotParams.from_yaml()
G = PARAMS.gravity_mps2
R_SPROCKET = PARAMS.sprocket_radius_m
DT = 1.0 / 240.0
SCHEDULE = SeaSetpoint(effort=np.array([0.17, 0.28]))
BOUND = 0.9
VERTICAL = Rotation.from_matrix(  # base_link x straight up (module 1 on top), z along world x
    np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
).as_quat()


def _state(track_mps, t):
    state = RobotState.zeros(t)
    for name in DRIVE_JOINTS:
        state.velocity[ALL_JOINTS.index(name)] = track_mps / R_SPROCKET
    return state


def _imu(body_accel_mps2, t):
    """The specific force of a body accelerating along the vertical pipe axis."""
    return ImuState(t, VERTICAL, np.zeros(3), np.array([body_accel_mps2 + G, 0.0, 0.0]))


def _run(core, seconds, t0, track_mps, accel=lambda _t: 0.0):
    """Step the core at 240 Hz; the boost and residual per sample."""
    out = []
    for k in range(round(seconds / DT)):
        t = t0 + k * DT
        core.imu(_imu(accel(t), t))
        sp = core.update(
            _state(track_mps(t) if callable(track_mps) else track_mps, t), SCHEDULE, BOUND
        )
        out.append((t, core.boost, core.residual_mps, sp.effort.copy()))
    return out


def test_config_defaults_and_checks():
    schema = defaults(SLIP_SPECS)
    assert {f"slip.{k}": v for k, v in vars(DEFAULT).items()} == schema
    for bad in ({"max_boost": 0.9}, {"leak_time_s": 0.0}, {"hold_s": -1.0}):
        with pytest.raises(ValueError, match="must be"):
            replace(DEFAULT, **bad)


def test_no_boost_while_the_body_moves_with_its_tracks():
    core = SlipClamping(PARAMS, DEFAULT)

    # hold, then start climbing at 0.5 m/s² to 0.1 m/s; the IMU agrees with the encoders
    def speed(t):
        return float(np.clip((t - 1.0) * 0.5, 0.0, 0.1))

    def accel(t):
        return 0.5 if 1.0 <= t < 1.2 else 0.0

    out = _run(core, 4.0, 0.0, speed, accel)
    assert max(abs(r) for _, _, r, _ in out) < 0.005
    assert core.boost == 1.0 and not core.boosting
    assert out[-1][3] == pytest.approx(SCHEDULE.effort)


def test_a_slide_with_standing_tracks_boosts_holds_and_relaxes():
    cfg = DEFAULT
    core = SlipClamping(PARAMS, cfg)
    _run(core, 0.5, 0.0, 0.0)  # holding
    # the robot slides down at 1 m/s² for 0.2 s while its tracks stand, then grips again
    slide = _run(core, 0.2, 0.5, 0.0, lambda _t: -1.0)
    assert core.slipping and core.boosting
    first = next(t for t, b, _, _ in slide if b > 1.0)
    assert first - 0.5 <= 0.12  # 3 mm downhill after ~77 ms, then detect_time_s
    peak = core.boost
    assert peak == pytest.approx(1.0 + cfg.boost_rate_per_s * (0.7 - first), abs=0.03)
    stopped = _run(core, 1.5, 0.7, 0.0, lambda t: 0.2 / 0.05 if t < 0.75 else 0.0)  # brakes
    assert not core.slipping
    rising = [k for k in range(1, len(stopped)) if stopped[k][1] > stopped[k - 1][1]]
    last = stopped[rising[-1]][0] if rising else 0.7  # the last sample detected as slip
    peak = core.boost
    held = [b for t, b, _, _ in stopped if t > last]
    assert held and min(held) == pytest.approx(peak)  # held after the slip (hold_s > the rest)
    assert last + cfg.hold_s < 3.0
    _run(core, 3.0 - 2.2, 2.2, 0.0)
    after = _run(core, 2.0, 3.0, 0.0)
    assert after[-1][1] < peak  # relaxing at relax_rate_per_s
    relax = (after[0][1] - after[-1][1]) / 2.0
    assert relax == pytest.approx(cfg.relax_rate_per_s, rel=0.02)
    _run(core, 20.0, 5.0, 0.0)
    assert core.boost == 1.0 and not core.boosting
    assert core.peak_boost == pytest.approx(peak)


def test_a_long_slide_against_climbing_tracks_boosts_to_the_bound():
    core = SlipClamping(PARAMS, replace(DEFAULT, max_boost=10.0))
    _run(core, 0.2, 0.0, 0.1)
    # the tracks keep turning upward at 0.1 m/s while the body accelerates down the pipe
    out = _run(core, 2.0, 0.2, 0.1, lambda _t: -0.5)
    assert max(b for _, b, _, _ in out) > 2.0
    assert all(np.all(sp <= BOUND + 1e-12) for *_, sp in out)
    assert all(np.all(sp >= SCHEDULE.effort - 1e-12) for *_, sp in out)
    assert max(sp[1] for *_, sp in out) == pytest.approx(BOUND)


def test_tracks_spinning_under_a_standing_body_are_left_to_module_sync():
    # no downhill motion of the body: no clamping boost (the traction monitor flags a spinner)
    core = SlipClamping(PARAMS, DEFAULT)
    _run(core, 0.2, 0.0, 0.0)
    _run(core, 3.0, 0.2, 0.1)
    assert core.peak_boost == 1.0


def test_no_detection_in_the_start_up_transient():
    cfg = DEFAULT
    core = SlipClamping(PARAMS, cfg)
    _run(core, cfg.start_delay_s - 0.01, 0.0, 0.0, lambda _t: -2.0)  # a sag at the start
    assert core.peak_boost == 1.0
    _run(core, 0.1, cfg.start_delay_s - 0.01, 0.0, lambda _t: -2.0)  # ...that goes on: slip
    assert core.boosting


def test_disabled_passes_the_schedule():
    core = SlipClamping(PARAMS, replace(DEFAULT, enabled=False))
    out = _run(core, 1.0, 0.0, 0.0, lambda _t: -1.0)
    assert all(b == 1.0 for _, b, _, _ in out)
    assert out[-1][3] == pytest.approx(SCHEDULE.effort)


def test_an_accelerometer_bias_below_threshold_over_leak_time_is_no_slip():
    core = SlipClamping(PARAMS, DEFAULT)
    bias = -0.5 * DEFAULT.speed_threshold_mps / DEFAULT.leak_time_s  # downhill
    out = _run(core, 10.0, 0.0, 0.0, lambda _t: bias)
    assert max(abs(r) for _, _, r, _ in out) < DEFAULT.speed_threshold_mps
    assert not core.boosting
    assert math.isclose(out[-1][2], bias * DEFAULT.leak_time_s, rel_tol=0.05)


# ------------------------------------------------------------------- full stack, 240 Hz


def _climb(monkeypatch, scenario, slip=True, **kw):
    plan_run = run_module.plan_run

    def planned(opts):
        plan = plan_run(opts)
        plan.params["sea_torque_controller"]["slip.enabled"] = slip
        return plan

    monkeypatch.setattr(run_module, "plan_run", planned)
    opts = RunOptions(scenario, duration_s=3.0, settle_s=0.5, physics_hz=240.0, rate_hz=240.0, **kw)
    r = execute(opts).report
    assert r["lockstep_stalls"] == 0
    return r


@pytest.mark.ros
def test_without_adaptation_the_overestimated_friction_slips(monkeypatch):
    r = _climb(monkeypatch, "vertical_acrylic", slip=False, mu=0.5, design_mu=0.7)
    assert r["fell"], r


@pytest.mark.ros
def test_slip_adaptation_holds_and_climbs_on_less_friction_than_assumed(monkeypatch):
    r = _climb(monkeypatch, "vertical_acrylic", mu=0.5, design_mu=0.7)
    assert not r["fell"], r
    assert not [f for f in r["faults"] if f.startswith("ERROR")], r
    assert r["climbed_m"] > 0.22 and r["mean_speed_mps"] == pytest.approx(0.1, abs=0.01), r
    assert r["max_slip_m"] < 0.05, r
    assert any("clamping boosted" in f for f in r["faults"]), r  # and it says so


@pytest.mark.ros
@pytest.mark.parametrize(
    ("scenario", "kw"),
    [("vertical_acrylic", {"mu": 0.9, "design_mu": 0.55}), ("vertical_glossy", {})],
)
def test_with_enough_friction_no_boost(monkeypatch, scenario, kw):
    r = _climb(monkeypatch, scenario, **kw)
    assert not r["fell"] and r["faults"] == [], r
    assert r["climbed_m"] > 0.22 and r["mean_speed_mps"] == pytest.approx(0.1, abs=0.01), r
