"""The telemetry bag is a real rosbag2/MCAP bag: rosbags reads back every message, typed."""

import time

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from crawler_bringup.telemetry import TelemetryLog, record_topics, ros_type_name
from crawler_msgs_py import ALL_JOINTS, Topics
from crawler_msgs_py.messages import RobotState, SeaSetpoint

pytestmark = pytest.mark.ros


def test_type_names():
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    assert ros_type_name(JointState) == "sensor_msgs/msg/JointState"
    assert ros_type_name(Float64MultiArray) == "std_msgs/msg/Float64MultiArray"


def test_refuses_to_overwrite(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(FileExistsError):
        TelemetryLog(tmp_path / "bag", {})


def test_recorded_bag_reads_back_with_counts(ros_context, tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from crawler_msgs_py.topics import TOPICS

    node = rclpy.create_node("telemetry_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    topics = [Topics.JOINT_STATES, Topics.SEA_SETPOINTS]
    log = record_topics(node, tmp_path / "bag", topics)
    pubs = {t: node.create_publisher(TOPICS[t].msg_type, t, TOPICS[t].qos) for t in topics}
    n = len(ALL_JOINTS)
    deadline = time.monotonic() + 10.0
    sent = 0
    while log.counts[Topics.JOINT_STATES] < 20 and time.monotonic() < deadline:
        pubs[Topics.JOINT_STATES].publish(
            RobotState(sent * 0.01, np.full(n, sent), np.zeros(n), np.zeros(n)).to_msg()
        )
        if sent == 0:
            pubs[Topics.SEA_SETPOINTS].publish(SeaSetpoint(effort=[0.3, 0.2]).to_msg())
        sent += 1
        executor.spin_once(timeout_sec=0.01)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.01)
    counts = dict(log.counts)
    log.close()
    log.close()  # idempotent
    executor.shutdown()
    node.destroy_node()

    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    assert list((tmp_path / "bag").glob("*.mcap"))
    typestore = get_typestore(Stores.ROS2_JAZZY)
    read = {t: 0 for t in topics}
    with Reader(tmp_path / "bag") as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            Topics.JOINT_STATES: "sensor_msgs/msg/JointState",
            Topics.SEA_SETPOINTS: "sensor_msgs/msg/JointState",
        }
        for conn, _, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            read[conn.topic] += 1
            if conn.topic == Topics.SEA_SETPOINTS:
                assert list(msg.effort) == [0.3, 0.2]
                assert list(msg.name) == ["j2", "j3"]
    assert read == counts
    assert read[Topics.JOINT_STATES] >= 20 and read[Topics.SEA_SETPOINTS] == 1
