"""sea_torque_controller's branch release in process: armed over ~/branch_release, refused in
a climbing pipe, the hold then 0 Nm once module 1 turns in, ended by an e-stop."""

import math

import numpy as np
import pytest
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_msgs_py.messages import ImuState
from crawler_msgs_py.names import Topics
from test_control_nodes import SIM_TIME, Harness, joint_state

pytestmark = pytest.mark.ros

SERVICE = "sea_torque_controller/branch_release"
LEVEL = np.array([0.0, 0.0, 0.0, 1.0])  # base_link x along world x: a horizontal pipe
UP = np.array([0.0, -math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)])  # x up: vertical


def chain(t, yaw_deg):
    """The chain braced at 25° with module 1 turned by ``yaw_deg`` (j1 + j2)."""
    beta = math.radians(25.0)
    return joint_state(t, j1=-beta + math.radians(yaw_deg), j2=beta, j3=beta, j4=-beta)


def step(h, t, yaw_deg, q=LEVEL):
    h.set_time(t)
    h.publish(Topics.IMU, ImuState(t, q, np.zeros(3), np.zeros(3)).to_msg())
    assert h.spin_until(lambda: h.node._imu is not None and h.node._imu.stamp_s >= t)
    n = len(h.received[Topics.SEA_COMMANDS])
    h.publish(Topics.JOINT_STATES, chain(t, yaw_deg))
    assert h.spin_until(lambda: len(h.received[Topics.SEA_COMMANDS]) > n)


def arm(h, data=True):
    return h.call(SERVICE, SetBool, SetBool.Request(data=data))


@pytest.fixture
def harness(ros_context):
    node = SeaTorqueControllerNode(context=ros_context, parameter_overrides=list(SIM_TIME))
    h = Harness(ros_context, node)
    h.set_time(1.0)
    h.listen(Topics.SEA_COMMANDS)
    h.connect(Topics.IMU, Topics.JOINT_STATES, Topics.E_STOP_STATE)
    yield h
    h.close()


def test_armed_it_holds_then_lets_go_as_module_1_turns_in_and_an_e_stop_ends_it(harness):
    h = harness
    hold = list(h.node.release.config.hold_nm)
    step(h, 1.01, 0.0)
    assert arm(h).success and h.node.release.phase == "holding"
    step(h, 1.02, 0.0)
    assert h.node.core.setpoint_nm == pytest.approx(hold)
    step(h, 1.03, 12.0)
    assert h.node.release.phase == "released"
    assert h.node.core.setpoint_nm == pytest.approx([0.0, 0.0])
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    assert h.spin_until(lambda: h.node.release.phase == "off")
    assert h.node.release.ended == "e-stop"


def test_refused_in_a_vertical_pipe_and_ended_when_the_pipe_climbs(harness):
    h = harness
    step(h, 1.01, 0.0, UP)
    response = arm(h)
    assert not response.success and "incline" in response.message
    assert h.node.release.phase == "off"
    step(h, 1.02, 0.0)
    assert arm(h).success
    step(h, 1.03, 0.0, UP)
    assert h.node.release.phase == "off" and "incline" in h.node.release.ended
    assert h.node.core.setpoint_nm != pytest.approx([0.0, 0.0])
    assert arm(h).success is False  # still vertical
    step(h, 1.04, 0.0)
    assert arm(h).success and arm(h, False).success and h.node.release.phase == "off"
