"""The odometry node in process: fake joint_states and imu in, odom and odom/distance out; its
YAML and its documentation."""

import numpy as np
import pytest
from rclpy.parameter import Parameter

from crawler_control.odometry import ODOMETRY_SPECS
from crawler_control.odometry_node import OdometryNode
from crawler_model.config import config_dir
from crawler_model.params import defaults
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.names import Topics
from crawler_msgs_py.odometry import OdometryState
from test_control_nodes import Harness, undocumented_parameters, yaml_parameters
from test_odometry import UP, imu, sample

pytestmark = pytest.mark.ros


def test_joint_states_and_imu_in_odom_out_whichever_arrives_first(ros_context):
    node = OdometryNode(
        context=ros_context, parameter_overrides=[Parameter("publish_rate_hz", value=50.0)]
    )
    h = Harness(ros_context, node)
    try:
        h.listen(Topics.ODOM, Topics.ODOM_DISTANCE)
        h.connect(Topics.JOINT_STATES, Topics.IMU)
        assert h.spin_until(lambda: node.count_subscribers(Topics.ODOM) >= 1)
        odom, distance = h.received[Topics.ODOM], h.received[Topics.ODOM_DISTANCE]
        for k in range(41):  # 0.4 s at 100 Hz, climbing at 0.1 m/s
            t = 1.0 + k / 100
            msgs = [
                (Topics.IMU, imu(t, UP).to_msg()),
                (Topics.JOINT_STATES, sample(t, (0.1 * k / 100,) * 3, (0.1,) * 3).to_msg()),
            ]
            for topic, msg in msgs if k % 2 else msgs[::-1]:
                h.publish(topic, msg)
            h.spin_until(lambda t=t: node.core.last is not None and node.core.last.stamp_s >= t)
        # published on the first sample, then every 20 ms of sample time
        assert h.spin_until(lambda: len(odom) >= 21 and len(distance) >= 21)
        assert len(odom) == 21
        last = OdometryState.from_msg(odom[-1])
        assert last.stamp_s == pytest.approx(1.4)
        assert last.position == pytest.approx([0.0, 0.0, 0.04], abs=1e-6)
        assert last.orientation == pytest.approx(UP.as_quat())
        assert last.linear_velocity[0] == pytest.approx(0.1)
        assert distance[-1].data == pytest.approx(0.04)
        assert last.pose_covariance[2, 2] > 0.0
        # a malformed sample is counted and changes nothing
        bad = sample(1.5, (0.2,) * 3, (0.1,) * 3).to_msg()
        bad.position[0] = float("nan")
        h.publish(Topics.JOINT_STATES, bad)
        assert h.spin_until(lambda: node.malformed_count == 1)
        assert node.core.last.distance_m == pytest.approx(0.04)
        (status,) = node.diagnostics()
        assert status.name == "omnicrawler/odometry: odometry"
        assert (status.level, status.message) == (Level.OK, "tracking")
        assert status.values["distance_m"] == "0.0400"
        assert status.values["trusted"] == "grip,grip,grip"
        assert status.values["tf"] == ("off (no tf2_msgs)" if node._tf_pub is None else "on")
    finally:
        h.close()


def test_without_imu_the_distance_still_integrates_and_diagnostics_warn(ros_context):
    node = OdometryNode(context=ros_context)
    h = Harness(ros_context, node)
    try:
        assert node.diagnostics()[0].level == Level.WARN  # waiting for joint_states
        h.connect(Topics.JOINT_STATES)
        for k in range(3):
            h.publish(Topics.JOINT_STATES, sample(k * 0.1, (0.01 * k,) * 3, (0.1,) * 3).to_msg())
        # each sample waits for its IMU sample until the next one comes: the last still waits
        assert h.spin_until(lambda: node.core.last is not None and node.core.last.stamp_s > 0.05)
        assert node.core.last.stamp_s == pytest.approx(0.1)
        assert node.core.last.distance_m == pytest.approx(0.01)
        assert np.all(node.core.last.position_m == 0.0)
        (status,) = node.diagnostics()
        assert status.level == Level.WARN and "IMU" in status.message
    finally:
        h.close()


def test_yaml_holds_every_parameter_at_its_default_and_the_node_starts_from_it(ros_context):
    assert yaml_parameters("odometry.yaml") == defaults(ODOMETRY_SPECS)
    args = ["--ros-args", "--params-file", str(config_dir() / "odometry.yaml")]
    node = OdometryNode(context=ros_context, cli_args=args)
    try:
        assert node.get_parameter("slip.speed_tolerance_mps").value == 0.02
    finally:
        node.destroy_node()


def test_interfaces_doc_lists_the_node_parameters():
    assert undocumented_parameters("odometry", ODOMETRY_SPECS) == []
