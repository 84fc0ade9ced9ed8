"""The SEAs' branch release (pure core): hold, release on module 1's turn-in, never in a
climbing pipe."""

import math

import numpy as np
import pytest

from crawler_control.sea_release import RELEASE_SPECS, BranchRelease, ReleaseConfig
from crawler_model.params import defaults
from crawler_msgs_py.messages import RobotState
from crawler_msgs_py.names import ALL_JOINTS

C = ReleaseConfig.from_params({})


def state(j1_deg, j2_deg):
    position = np.zeros(len(ALL_JOINTS))
    position[ALL_JOINTS.index("j1")] = math.radians(j1_deg)
    position[ALL_JOINTS.index("j2")] = math.radians(j2_deg)
    n = len(ALL_JOINTS)
    return RobotState(0.0, position, np.zeros(n), np.zeros(n))


def test_off_until_armed_then_holds_then_releases_when_module_1_turns_in():
    r = BranchRelease(C)
    assert r.update(state(-25.0, 25.0), 0.0) is None
    assert r.arm(1.0)[0] and r.phase == "holding"
    held = r.update(state(-25.0, 25.0), 1.0)
    assert held.effort.tolist() == pytest.approx(list(C.hold_nm))
    assert r.update(state(-20.0, 25.0), 1.0).effort.tolist() == pytest.approx(list(C.hold_nm))
    assert r.update(state(-15.0 + 0.1, 25.0), 1.0).effort.tolist() == [0.0, 0.0]
    assert r.phase == "released"
    # stays released while module 1 turns on and back, short of release.end_after_deg
    assert r.update(state(0.0, 29.0), 1.0).effort.tolist() == [0.0, 0.0]
    assert r.update(state(0.0, 0.0), 1.0).effort.tolist() == [0.0, 0.0]
    assert r.disarm("junction passed")[0] and r.update(state(0.0, 0.0), 1.0) is None


@pytest.mark.parametrize(
    ("end_deg", "yaws", "ended_at"),
    [
        # pipe_network_left: released at 10°, module 1 in at 49°, modules 1 and 2 aligned
        (10.0, [10.1, 19.5, 48.7, 24.4, 16.9, 10.0, 9.9, 5.0], 6),
        (10.0, [10.1, 19.5, 29.9, 5.0, 2.0], None),  # never reached end_after_deg
        (10.0, [10.1, 8.0, 5.0, 35.0, 12.0], None),  # dips early: not yet past end_after_deg
        (0.0, [10.1, 48.7, 5.0, 0.0], None),  # 0: only a disarm ends it
    ],
)
def test_the_release_ends_once_modules_1_and_2_are_in_the_branch(end_deg, yaws, ended_at):
    """Module 1's yaw rises past release.end_after_deg as it turns in and falls back below
    release.end_deg once module 2 has followed it: the SEAs clamp again (the online clamping),
    module 3 turns in clamped."""
    r = BranchRelease(ReleaseConfig.from_params({"release.end_deg": end_deg}))
    r.arm(0.0)
    r.update(state(-25.0, 25.0), 0.0)
    for k, yaw in enumerate(yaws):
        out = r.update(state(0.0, yaw), 0.0)
        if k == ended_at:
            assert out is None and r.phase == "off" and r.ended == "modules 1 and 2 in the branch"
            return
        assert out.effort.tolist() == [0.0, 0.0] and r.phase == "released"
    assert ended_at is None


def test_the_trigger_is_a_rising_crossing_not_a_yaw_left_from_the_bend():
    """After the bend the chain sits at j1 + j2 ≈ 10° before the roll: no release until the yaw
    has been below the trigger and rises to it again."""
    r = BranchRelease(C)
    r.arm(0.0)
    assert r.update(state(-24.8, 35.2), 0.0).effort.tolist() == pytest.approx(list(C.hold_nm))
    assert r.phase == "holding"
    r.update(state(-25.0, 25.0), 0.0)
    r.update(state(-14.0, 25.0), 0.0)
    assert r.phase == "released"


@pytest.mark.parametrize("incline", [25.0, -25.0, 90.0, None])
def test_refused_in_a_climbing_pipe_or_without_an_imu(incline):
    r = BranchRelease(C)
    ok, message = r.arm(incline)
    assert not ok and "refused" in message and r.phase == "off"


def test_an_armed_release_ends_when_the_pipe_climbs():
    r = BranchRelease(C)
    r.arm(0.0)
    r.update(state(-25.0, 25.0), 0.0)
    r.update(state(-10.0, 25.0), 0.0)
    assert r.phase == "released"
    assert r.update(state(-10.0, 25.0), C.max_incline_deg + 1.0) is None
    assert r.phase == "off" and "incline" in r.ended


def test_disarm_when_off_and_arm_twice():
    r = BranchRelease(C)
    assert r.disarm("x") == (False, "not armed")
    assert r.arm(0.0)[0] and r.arm(0.0) == (True, "already armed (holding)")


def test_config():
    assert C.hold_nm == tuple(defaults(RELEASE_SPECS)["release.hold_nm"])
    with pytest.raises(ValueError, match="pair"):
        ReleaseConfig.from_params({"release.hold_nm": [0.3]})
    with pytest.raises(ValueError):
        ReleaseConfig.from_params({"release.max_incline_deg": 60.0})
    with pytest.raises(ValueError, match="end_after_deg"):
        ReleaseConfig.from_params({"release.end_deg": 30.0})
