"""The route_follower node in process (sim time driven by the test): fake odometry, IMU and joint
states in, cmd_body / roll_target / progress out; the pipe axis set on a stand-in roll_alignment
node through its parameter service; the start / pause / cancel services; the mismatch on
/diagnostics; the node's YAML and its documentation."""

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Float64, String

from crawler_control.route_config import ROUTE_FOLLOWER_SPECS
from crawler_control.route_follower_node import RouteFollowerNode
from crawler_control.route_io import State
from crawler_model.config import config_dir
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import BodyCommand, ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS, Services, Topics
from crawler_msgs_py.odometry import OdometryState
from test_control_nodes import SIM_TIME, Harness, undocumented_parameters
from test_route_follower import orientation

pytestmark = pytest.mark.ros


class Robot:
    """Publishes one measurement cycle (joint_states, imu, odom, odom/distance) per call."""

    def __init__(self, h):
        self.h, self.d = h, 0.0
        h.connect(Topics.JOINT_STATES, Topics.IMU, Topics.ODOM, Topics.ODOM_DISTANCE)

    def cycle(self, t, v, turn_deg=0.0):
        h = self.h
        self.d += v * 0.05
        q = np.array(orientation(turn_deg))
        n = len(ALL_JOINTS)
        h.publish(
            Topics.JOINT_STATES, RobotState(t, np.zeros(n), np.zeros(n), np.zeros(n)).to_msg()
        )
        h.publish(Topics.IMU, ImuState(t, q, np.zeros(3), np.array([0, 0, 9.81])).to_msg())
        odom = OdometryState(
            t, np.zeros(3), q, np.array([v, 0.0, 0.0]), np.zeros(3), np.eye(6), np.eye(6)
        )
        h.publish(Topics.ODOM, odom.to_msg())
        h.publish(Topics.ODOM_DISTANCE, Float64(data=self.d))
        h.set_time(t)


@pytest.fixture
def rig(ros_context):
    node = RouteFollowerNode(
        context=ros_context,
        parameter_overrides=[*SIM_TIME, Parameter("route_file", value="bend_90")],
    )
    h = Harness(ros_context, node)
    roll = rclpy.create_node("roll_alignment", context=ros_context)
    roll.declare_parameter("pipe_axis", [0.0, 0.0, 1.0])
    h.executor.add_node(roll)
    h.set_time(1.0)
    h.listen(Topics.BODY_COMMAND, Topics.ROLL_TARGET, Topics.ROUTE_PROGRESS, Topics.DIAGNOSTICS)
    try:
        yield h, node, roll
    finally:
        roll.destroy_node()
        h.close()


def _speeds(h):
    return [BodyCommand.from_msg(m).crawl_speed_mps for m in h.received[Topics.BODY_COMMAND]]


def _progress(h):
    return Diagnostic.from_msg(h.received[Topics.ROUTE_PROGRESS][-1]).values


def test_start_crawls_stops_before_the_bend_sets_the_axis_and_rolls(rig):
    h, node, roll = rig
    robot = Robot(h)
    robot.cycle(1.05, 0.0)
    assert _speeds(h) == []  # idle: nothing on cmd_body (teleop may drive)
    response = h.call(Services.ROUTE_START)
    assert response.success and response.message.startswith("started: 3 segments")
    t = 1.05
    while node.core.state is State.CRAWLING and t < 30:
        t += 0.05
        robot.cycle(t, _speeds(h)[-1] if _speeds(h) else 0.0)
    assert 0.1 in _speeds(h) and 0.03 in _speeds(h)
    assert node.core.state is State.STOPPING
    assert robot.d == pytest.approx(0.45 - 0.35, abs=0.01)
    for _ in range(10):  # stopped for stop_settle_s
        t += 0.05
        robot.cycle(t, 0.0)
    assert h.spin_until(lambda: node.core.state is State.ALIGNING)
    assert h.spin_until(lambda: h.received[Topics.ROLL_TARGET])
    assert h.received[Topics.ROLL_TARGET][-1].data == pytest.approx(0.0)
    assert roll.get_parameter("pipe_axis").value == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)
    h.connect(Topics.ROLL_STATE)
    h.publish(Topics.ROLL_STATE, String(data="aligning"))
    assert h.spin_until(lambda: node.core._roll_seen_aligning)
    h.publish(Topics.ROLL_STATE, String(data="done"))
    assert h.spin_until(lambda: node.core.state is State.TRAVERSING)
    t += 0.05
    robot.cycle(t, 0.0)
    assert h.spin_until(lambda: _speeds(h)[-1] == 0.05)
    assert h.spin_until(lambda: _progress(h)["state"] == "traversing")
    values = _progress(h)
    assert values["segment_label"] == "bend 1" and values["segments_done"] == "1"
    # pause holds (one zero), start resumes, cancel holds
    assert h.call(Services.ROUTE_PAUSE).success
    assert h.spin_until(lambda: _speeds(h)[-1] == 0.0)
    assert h.call(Services.ROUTE_START).message == "resumed (traversing, bend 1)"
    assert h.call(Services.ROUTE_CANCEL).success
    assert h.spin_until(lambda: node.core.state is State.CANCELLED)
    assert not h.call(Services.ROUTE_PAUSE).success


def test_a_bend_where_none_was_expected_is_an_error_on_diagnostics_and_holds(rig):
    h, node, _ = rig
    robot = Robot(h)
    robot.cycle(1.05, 0.0)
    assert h.call(Services.ROUTE_START).success
    robot.cycle(1.1, 0.1)
    robot.cycle(1.15, 0.1, turn_deg=40.0)
    robot.cycle(1.2, 0.1, turn_deg=40.0)
    assert h.spin_until(lambda: node.core.state is State.FAILED)
    assert h.spin_until(lambda: _speeds(h) and _speeds(h)[-1] == 0.0)

    def error():
        return [d for d in h.diagnostics() if d.level == Level.ERROR]

    assert h.spin_until(error)
    assert error()[0].name == "omnicrawler/route_follower: route"
    assert error()[0].message.startswith("failed: a bend where none was expected")
    assert h.spin_until(lambda: _progress(h)["state"] == "failed")


def test_the_clock_going_back_fails_a_running_route(rig):
    h, node, _ = rig
    robot = Robot(h)
    robot.cycle(1.05, 0.0)
    assert h.call(Services.ROUTE_START).success
    robot.cycle(1.1, 0.1)
    h.set_time(0.5)  # a restarted simulation
    assert h.spin_until(lambda: node.core.state is State.FAILED)
    assert "the clock went back" in node.core.error and node.clock_resets == 1


def test_e_stop_pauses_and_start_refuses_while_latched(rig):
    h, node, _ = rig
    robot = Robot(h)
    robot.cycle(1.05, 0.0)
    assert h.call(Services.ROUTE_START).success
    h.connect(Topics.E_STOP_STATE)
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    assert h.spin_until(lambda: node.core.state is State.PAUSED)
    assert h.call(Services.ROUTE_START).message == "e-stop latched"


def test_a_bad_route_file_is_refused_at_start_up_and_at_run_time(ros_context, tmp_path):
    with pytest.raises(ValueError, match="unknown route 'nowhere'"):
        RouteFollowerNode(
            context=ros_context, parameter_overrides=[Parameter("route_file", value="nowhere")]
        )
    node = RouteFollowerNode(context=ros_context)
    try:
        bad = tmp_path / "bad.yaml"
        bad.write_text("route: {segments: []}")
        result = node.set_parameters([Parameter("route_file", value=str(bad))])[0]
        assert not result.successful and "at least 1 item" in result.reason
        assert node.set_parameters([Parameter("route_file", value="t_junction")])[0].successful
        assert node.route.length_m == pytest.approx(0.75)
    finally:
        node.destroy_node()


def test_yaml_starts_the_node_and_the_doc_lists_its_parameters(ros_context):
    args = ["--ros-args", "--params-file", str(config_dir() / "route_follower.yaml")]
    node = RouteFollowerNode(context=ros_context, cli_args=args)
    try:
        assert node.get_parameter("cruise_speed_mps").value == 0.1
    finally:
        node.destroy_node()
    assert undocumented_parameters("route_follower", ROUTE_FOLLOWER_SPECS) == []
