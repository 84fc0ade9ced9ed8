"""Every controller started on its shipped YAML alone (as `ros2 run` starts it: no parameter the
launch file or `omnicrawler run` derives from the pipe), the sim bridge in a shipped scenario:
the robot holds at rest and a roll target is reached — in a horizontal and a vertical
glossy pipe alike (issue 12: the YAMLs fitted only the vertical Ø75 mm pipe; in `horizontal`
the drives crept and roll alignment aborted)."""

import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from crawler_bridge.node import BridgeNode
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.odometry_node import OdometryNode
from crawler_control.roll_alignment import Phase
from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_control.teleop_node import TeleopNode
from crawler_model.config import config_dir
from crawler_msgs_py import qos
from crawler_msgs_py.messages import ContactTruth, Level
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

CONTROLLERS = (
    (TeleopNode, ("teleop.yaml", "teleop_xbox.yaml")),
    (ModuleSyncNode, ("module_sync.yaml",)),
    (RollAlignmentNode, ("roll_alignment.yaml",)),
    (SeaTorqueControllerNode, ("sea_torque_controller.yaml",)),
    (OdometryNode, ("odometry.yaml",)),
)


@pytest.mark.ros
@pytest.mark.parametrize("scenario", ["horizontal", "vertical_glossy"])  # incline_45: alike
def test_nodes_on_their_yamls_alone_hold_and_align_in_any_pipe(ros_context, scenario):
    executor = SingleThreadedExecutor(context=ros_context)
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node

    bridge_params = {
        "scenario": scenario,
        "physics_hz": 240.0,
        "publish_rate_hz": 240.0,
        "real_time_factor": 0.0,
        "mode": "lockstep",
        "lockstep_topics": ["module_commands", "sea_commands"],
    }
    bridge = add(
        BridgeNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in bridge_params.items()],
            paused=True,
        )
    )
    for cls, files in CONTROLLERS:
        args = ["--ros-args"] + [a for f in files for a in ("--params-file", str(config_dir() / f))]
        sim_time = [Parameter("use_sim_time", value=True)]
        add(cls(context=ros_context, cli_args=args, parameter_overrides=sim_time))
    probe = add(rclpy.create_node("probe", context=ros_context))
    axial = []
    spec = TOPICS[Topics.GROUND_TRUTH_CONTACTS]
    probe.create_subscription(
        spec.msg_type,
        spec.name,
        lambda m: axial.append(ContactTruth.from_msg(m).axial_position_m),
        spec.qos,
    )
    target = probe.create_publisher(Float64, Topics.ROLL_TARGET, qos.LATCHED)
    roll = next(n for n in nodes if isinstance(n, RollAlignmentNode))

    def run_to(t_s):
        deadline = time.monotonic() + 120.0
        while bridge.now_s() < t_s:
            assert time.monotonic() < deadline, "the stack did not reach the end"
            executor.spin_once(timeout_sec=0.01)

    try:
        end = time.monotonic() + 1.0  # discovery
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        bridge.paused = False
        run_to(2.0)
        assert abs(axial[-1] - axial[0]) < 2e-3 and np.ptp(axial) < 2e-3  # held at rest
        bridge.paused = True  # sim time waits until the target has arrived (no race with DDS)
        target.publish(Float64(data=0.5))
        deadline = time.monotonic() + 10.0
        while roll.core.phase is not Phase.ALIGNING and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        bridge.paused = False
        run_to(6.0)
        assert roll.core.phase is Phase.DONE, roll.core.reason
        assert abs(math.degrees(roll.core.error_rad)) < 2.0
        assert abs(axial[-1] - axial[0]) < 2e-3  # and still there
        warnings = [
            d.name
            for n in nodes
            if n is not bridge and hasattr(n, "diagnostics")
            for d in n.diagnostics()
            if d.level is not Level.OK
        ]
        assert warnings == []
    finally:
        bridge.shutdown()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
