"""Two processes exchange every contract message type over DDS (wheels + rmw + contract)."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool, Float64, String

from commands import interrupt
from crawler_msgs_py import ALL_JOINTS, Topics, qos
from crawler_msgs_py.diagnostics import Diagnostic, Level, diagnostic_array
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import (
    BodyCommand,
    ImuState,
    ModuleCommand,
    RobotState,
    SeaCommand,
    SeaSetpoint,
    s_to_stamp,
)
from crawler_msgs_py.odometry import OdometryState
from crawler_msgs_py.topics import TOPICS

pytestmark = [pytest.mark.ros, pytest.mark.multiprocess]

N = len(ALL_JOINTS)
SAMPLES = {
    Topics.CLOCK: Clock(clock=s_to_stamp(1.5)),
    Topics.DIAGNOSTICS: diagnostic_array(
        2.0, [Diagnostic("omnicrawler/test", Level.WARN, "hi", {"k": "v"})]
    ),
    Topics.JOINT_STATES: RobotState(2.0, np.arange(N) * 0.5, np.ones(N), -np.ones(N)).to_msg(),
    Topics.IMU: ImuState(
        2.0, np.array([0, 0, 0, 1.0]), np.zeros(3), np.array([0, 0, 9.81])
    ).to_msg(),
    Topics.BODY_COMMAND: BodyCommand(0.1, 0.2).to_msg(),
    Topics.MODULE_COMMANDS: ModuleCommand(velocity=np.linspace(0, 4, 9)).to_msg(2.0),
    Topics.SEA_COMMANDS: SeaCommand(effort=[0.3, 0.25]).to_msg(2.0),
    Topics.SEA_SETPOINTS: SeaSetpoint(effort=[0.37, 0.28]).to_msg(2.0),
    Topics.ROLL_TARGET: Float64(data=1.5708),
    Topics.ROLL_COMMAND: Float64(data=-0.2),
    Topics.ROLL_STATE: String(data="aborted: imu stale"),
    Topics.ROUTE_PROGRESS: Diagnostic("route_follower", Level.OK, "crawling", {"k": "v"}).to_msg(),
    Topics.E_STOP: Bool(data=True),
    Topics.E_STOP_STATE: Bool(data=True),
    Topics.JOY: Joy(axes=[0.0, 0.5], buttons=[1, 0, 0]),
    Topics.ROBOT_DESCRIPTION: String(data="<robot name='omnicrawler'/>"),
    Topics.GROUND_TRUTH_POSE: GroundTruthPose(
        2.0, np.array([0, 0, 0.2]), np.array([0, 0, 0, 1.0])
    ).to_msg(),
    Topics.GROUND_TRUTH_CONTACTS: ContactTruth(0.2, np.ones(3), np.zeros(3), np.zeros(3)).to_msg(),
    Topics.ODOM: OdometryState(
        2.0,
        np.array([0.01, 0.0, 0.3]),
        np.array([0.0, -0.7071, 0.0, 0.7071]),
        np.array([0.1, 0.0, 0.0]),
        np.zeros(3),
        np.eye(6) * 1e-4,
        np.eye(6) * 2.5e-5,
    ).to_msg(),
    Topics.ODOM_DISTANCE: Float64(data=0.3),
}


def test_samples_cover_every_topic():
    assert set(SAMPLES) == set(TOPICS)


def test_every_contract_message_crosses_processes(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(__file__).parents[1] / "src"), env.get("PYTHONPATH", "")]
    )
    child = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name("contract_echo.py"))],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    node = rclpy.create_node("contract_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received = {}
    try:
        pubs = {
            name: node.create_publisher(TOPICS[name].msg_type, name, TOPICS[name].qos)
            for name in SAMPLES
        }
        for name in SAMPLES:
            node.create_subscription(
                TOPICS[name].msg_type,
                "echo/" + name.lstrip("/"),
                lambda msg, name=name: received.setdefault(name, msg),
                qos.LATCHED,
            )
        deadline = time.monotonic() + 30.0
        while len(received) < len(SAMPLES) and time.monotonic() < deadline:
            for name, msg in SAMPLES.items():
                if name not in received:
                    pubs[name].publish(msg)
            executor.spin_once(timeout_sec=0.05)
            assert child.poll() is None, child.stdout.read().decode()
    finally:
        out, _ = interrupt(child, timeout_s=10)
        executor.shutdown()
        node.destroy_node()
    assert sorted(set(SAMPLES) - set(received)) == []
    for name, msg in SAMPLES.items():
        assert received[name] == msg, name
    assert child.returncode == 0, out.decode()
    assert b"Traceback" not in out
    # The typed conversions accept what came back over the wire.
    assert RobotState.from_msg(received[Topics.JOINT_STATES]).position[3] == pytest.approx(1.5)
    assert SeaSetpoint.from_msg(received[Topics.SEA_SETPOINTS]).effort.tolist() == [0.37, 0.28]
