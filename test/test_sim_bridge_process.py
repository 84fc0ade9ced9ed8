"""``bridge`` (backend sim) as its own process: joint states and /clock arrive over DDS, SIGINT
exits 0."""

import os
import subprocess
import time

import pytest

from commands import executable, interrupt
from crawler_msgs_py.messages import RobotState, stamp_to_s
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

pytestmark = [pytest.mark.ros, pytest.mark.multiprocess]


def test_sim_bridge_process_publishes_and_exits_cleanly_on_sigint(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    env = dict(os.environ)  # conftest: loopback discovery and this run's ROS_DOMAIN_ID
    # No controllers here: by default sim time would stand still until they command
    # (test_bridge_node.py); this test is about the process, so the bridge steps at once.
    args = ["-p", "real_time_factor:=2.0", "-p", "wait_for_controllers:=false"]
    child = subprocess.Popen(
        [*executable("bridge", "crawler_bridge.main"), "--ros-args", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    node = rclpy.create_node("sim_bridge_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got: dict[str, list] = {Topics.JOINT_STATES: [], Topics.CLOCK: []}
    for name in got:
        spec = TOPICS[name]
        node.create_subscription(spec.msg_type, spec.name, got[name].append, spec.qos)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and min(len(v) for v in got.values()) < 50:
            executor.spin_once(timeout_sec=0.05)
            assert child.poll() is None, child.stderr.read().decode()
    finally:
        out, err = interrupt(child)
        executor.shutdown()
        node.destroy_node()
    assert len(got[Topics.JOINT_STATES]) >= 50 and len(got[Topics.CLOCK]) >= 50
    states = [RobotState.from_msg(m) for m in got[Topics.JOINT_STATES]]
    assert states[-1].stamp_s > states[0].stamp_s  # sim time advances
    clocks = [stamp_to_s(m.clock) for m in got[Topics.CLOCK]]
    assert clocks == sorted(clocks) and clocks[-1] > 0.0
    assert child.returncode == 0, err.decode()
    assert b"Traceback" not in err and b"Traceback" not in out
