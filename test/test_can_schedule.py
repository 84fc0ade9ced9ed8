"""The DBC's cycle times are robot.yaml's control schedule; a CAN backend refuses a mismatch."""

from __future__ import annotations

import pytest

from crawler_hw_bridge.backend import CanBackend
from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.errors import CanInitError
from crawler_hw_bridge.schedule import check_schedule, scheduled_rate_hz
from crawler_model.config import load_robot_file

ROBOT = load_robot_file().robot


@pytest.mark.parametrize(
    ("board", "kind", "rate_hz"),
    [
        ("SEA_J2", "SeaCmd", 200.0),
        ("SEA_J3", "SeaMotorFeedback", 200.0),
        ("SEA_J2", "JointEncoder", 200.0),
        ("M1", "JointEncoder", 100.0),
        ("M2", "ImuQuat", 100.0),
        ("M3", "DriveCmd", 100.0),
        ("M1", "RollFeedback", 100.0),
        ("SEA_J2", "Heartbeat", 10.0),
        (HOST, "Heartbeat", 10.0),
    ],
)
def test_the_shipped_dbc_runs_each_frame_at_its_robot_yaml_rate(board, kind, rate_hz):
    codec = Codec.from_file()
    assert scheduled_rate_hz(board, kind, ROBOT.control_rates) == rate_hz
    assert codec.cycle_time_s(board, kind) == pytest.approx(1.0 / rate_hz)


def test_the_shipped_dbc_matches_robot_yaml():
    check_schedule(Codec.from_file(), ROBOT.control_rates)  # raises on any mismatch


def test_a_can_backend_refuses_a_dbc_off_the_robots_schedule():
    rates = ROBOT.control_rates.model_copy(update={"sea_hz": 500.0})
    with pytest.raises(CanInitError, match=r"SEA_J2 SeaCmd every 5 ms, not 500 Hz"):
        CanBackend(robot=ROBOT.model_copy(update={"control_rates": rates}))
