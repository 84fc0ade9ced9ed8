"""roll_alignment's ``roll_alignment/snap`` service in process: it aligns to the nearest
multiple of ``snap_step_rad`` from the newest IMU sample, about the pipe the robot is in, and is
refused while e-stopped or without a fresh sample (teleop's side: test_teleop_release_node.py)."""

import math

import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Bool

from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_msgs_py.names import Services, Topics
from test_control_nodes import imu, make  # noqa: F401 (fixture)

pytestmark = pytest.mark.ros


def test_the_snap_aligns_to_the_nearest_quarter_turn(make):  # noqa: F811 (the fixture)
    # pipe_axis the start pipe's (a run's vertical rise); the robot is in a horizontal pipe now
    h = make(RollAlignmentNode, [Parameter("pipe_axis", value=[0.0, 0.0, 1.0])])
    h.listen(Topics.ROLL_STATE, Topics.ROLL_COMMAND)
    h.connect(Topics.IMU, Topics.E_STOP_STATE)
    refused = h.call(Services.ROLL_SNAP)  # no IMU sample yet
    assert not refused.success and "no fresh imu" in refused.message
    h.publish(Topics.IMU, imu(h.t, math.radians(-81.5)))
    assert h.spin_until(lambda: h.node._imu is not None)
    response = h.call(Services.ROLL_SNAP)
    assert response.success and "-90.0°" in response.message and "-81.5°" in response.message
    assert h.node.core.target_rad == pytest.approx(-math.pi / 2)
    assert h.spin_until(
        lambda: [m.data for m in h.received[Topics.ROLL_STATE]][-1:] == ["aligning"]
    )
    rates = h.received[Topics.ROLL_COMMAND]
    for i in (1, 2):  # the first sample starts the alignment at rest, the second moves it
        h.set_time(1.0 + 0.01 * i)
        h.publish(Topics.IMU, imu(h.t, math.radians(-81.5)))
        assert h.spin_until(lambda n=i: len(rates) == n)
    assert rates[-1].data < 0.0  # toward -90° about the pipe it is in, not aborted
    assert h.node.core.phase.value == "aligning"
    h.set_time(1.5)  # the sample is 0.5 s old: stale
    stale = h.call(Services.ROLL_SNAP)
    assert not stale.success and "no fresh imu" in stale.message
    h.publish(Topics.IMU, imu(h.t, 0.2))
    assert h.spin_until(lambda: h.node._imu.stamp_s == pytest.approx(1.5))
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    assert h.spin_until(lambda: h.node.e_stop)
    latched = h.call(Services.ROLL_SNAP)
    assert not latched.success and "e-stop" in latched.message
    assert h.node.core.phase.value == "aborted"  # the e-stop ended the alignment; nothing new
