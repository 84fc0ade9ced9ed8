"""The chain-bend detector (`crawler_control.chain_bend`), and what bends change in module_sync
and the online clamping: pure tables on synthetic joint states."""

import math

import numpy as np
import pytest

from crawler_control.chain_bend import BendConfig, BendDetector, chain_bend_rad
from crawler_msgs_py.messages import RobotState
from crawler_msgs_py.names import ALL_JOINTS

JOINTS = [ALL_JOINTS.index(j) for j in ("j1", "j2", "j3", "j4")]


def bent_state(angles_deg, stamp_s=0.0):
    """A joint state with J1..J4 at ``angles_deg``."""
    state = RobotState.zeros(stamp_s)
    state.position[JOINTS] = np.radians(angles_deg)
    return state


@pytest.mark.parametrize(
    ("angles_deg", "bend_deg"),
    [
        ((-24.6, 24.6, 24.6, -24.6), 0.0),  # straight, Ø75 mm
        ((-10.0, 10.0, 10.0, -10.0), 0.0),  # straight, a narrower pipe
        ((-14.0, 35.0, -10.3, -10.7), 0.0),  # straight, module 2 tilted (after bend_90)
        ((15.9, 20.0, 62.3, -13.1), 85.1),  # in bend_90 (from its bag)
        ((-24.6, 54.6, 24.6, -24.6), 30.0),  # module 1 turned into a curve
        ((-24.6, 24.6, 54.6, -24.6), 30.0),  # module 3 still in it: the same sign
    ],
)
def test_chain_bend_is_the_angle_between_modules_1_and_3(angles_deg, bend_deg):
    assert math.degrees(chain_bend_rad(bent_state(angles_deg))) == pytest.approx(bend_deg)


def test_bent_at_once_straight_after_the_hold_time():
    det = BendDetector(BendConfig(threshold_deg=5.0, straight_s=0.5))
    straight, bent = (-24.6, 24.6, 24.6, -24.6), (-24.6, 30.6, 24.6, -24.6)  # 6° off
    assert not det.update(bent_state(straight, 0.0))
    assert det.update(bent_state(bent, 0.1))
    assert det.bend_rad == pytest.approx(math.radians(6.0))
    assert det.update(bent_state(straight, 0.2))  # straight for 0.0 s
    assert det.update(bent_state(straight, 0.6))  # 0.4 s
    assert det.update(bent_state(bent, 0.65))  # bent again: the hold restarts
    assert det.update(bent_state(straight, 0.7))
    assert det.update(bent_state(straight, 1.1))
    assert not det.update(bent_state(straight, 1.2))  # 0.5 s straight


def test_a_clock_going_back_restarts_the_hold():
    det = BendDetector(BendConfig(threshold_deg=5.0, straight_s=0.5))
    det.update(bent_state((0.0, 10.0, 0.0, 0.0), 10.0))
    det.update(bent_state((0.0, 0.0, 0.0, 0.0), 10.4))
    assert det.update(bent_state((0.0, 0.0, 0.0, 0.0), 0.0))  # a restarted simulation
    assert det.update(bent_state((0.0, 0.0, 0.0, 0.0), 0.4))
    assert not det.update(bent_state((0.0, 0.0, 0.0, 0.0), 0.5))


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"bend.threshold_deg": 0.0}, "bend.threshold_deg"),
        ({"bend.straight_s": -1.0}, "bend.straight_s"),
    ],
)
def test_config_refuses_bad_values(values, match):
    with pytest.raises(ValueError, match=match):
        BendConfig.from_params(values)
