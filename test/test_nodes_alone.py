"""Every controller started on its shipped YAML alone (as `ros2 run` starts it: no parameter the
launch file or `omnicrawler run` derives from the pipe), the sim bridge in a shipped scenario:
the robot holds at rest and a roll target is reached — in a horizontal and a vertical
glossy pipe alike (issue 12: the YAMLs fitted only the vertical Ø75 mm pipe; in `horizontal`
the drives crept and roll alignment aborted)."""

import math
import time

import numpy as np
import pytest
from std_msgs.msg import Float64

from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.odometry_node import OdometryNode
from crawler_control.roll_alignment import Phase
from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_control.teleop_node import TeleopNode
from crawler_msgs_py import qos
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.names import Topics
from node_stack import Stack

CONTROLLERS = (
    (TeleopNode, ("teleop.yaml", "teleop_xbox.yaml")),
    (ModuleSyncNode, ("module_sync.yaml",)),
    (RollAlignmentNode, ("roll_alignment.yaml",)),
    (SeaTorqueControllerNode, ("sea_torque_controller.yaml",)),
    (OdometryNode, ("odometry.yaml",)),
)


@pytest.fixture
def stack(ros_context):
    made = Stack(ros_context)
    yield made
    made.close()


@pytest.mark.ros
@pytest.mark.parametrize("scenario", ["horizontal", "vertical_glossy"])  # incline_45: alike
def test_nodes_on_their_yamls_alone_hold_and_align_in_any_pipe(stack, scenario):
    lockstep = ["module_commands", "sea_commands"]
    stack.start_bridge(
        scenario=scenario, real_time_factor=0.0, mode="lockstep", lockstep_topics=lockstep
    )
    controllers = stack.start_controllers(CONTROLLERS)
    roll = next(n for n in controllers if isinstance(n, RollAlignmentNode))
    target = stack.probe.create_publisher(Float64, Topics.ROLL_TARGET, qos.LATCHED)
    stack.spin(1.0)  # discovery
    stack.run_to(2.0)
    _t, axial = stack.x()
    assert abs(axial[-1] - axial[0]) < 2e-3 and np.ptp(axial) < 2e-3  # held at rest
    stack.bridge.paused = True  # sim time waits until the target has arrived (no race with DDS)
    target.publish(Float64(data=0.5))
    deadline = time.monotonic() + 10.0
    while roll.core.phase is not Phase.ALIGNING and time.monotonic() < deadline:
        stack.executor.spin_once(timeout_sec=0.01)
    stack.run_to(6.0)
    assert roll.core.phase is Phase.DONE, roll.core.reason
    assert abs(math.degrees(roll.core.error_rad)) < 2.0
    _t, axial = stack.x()
    assert abs(axial[-1] - axial[0]) < 2e-3  # and still there
    warnings = [d.name for n in controllers for d in n.diagnostics() if d.level is not Level.OK]
    assert warnings == []
