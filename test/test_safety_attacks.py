"""The safety attacks of issue 10 through the whole stack in the glossy vertical pipe (sim):

- after a teleop e-stop, teleop is killed and restarted, another node publishes false on
  ``e_stop`` and a rogue ``cmd_body``: the robot stays where it was stopped (it drove 0.34 m
  before the bridge owned the latch), until a named reset;
- start-up in either order (the bridge first: the robot fell out; the controllers first: it
  sagged), with the controllers on their own YAMLs as ``ros2 run`` starts them (no SEA
  setpoints anywhere): the robot holds.

The rules themselves are unit-tested in test_bridge_logic.py and test_teleop.py, the nodes in
test_bridge_node.py and test_control_nodes.py.
"""

import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.srv import AddDiagnostics
from geometry_msgs.msg import Twist
from rclpy.parameter import Parameter
from std_msgs.msg import Bool

from crawler_bringup.compose import Bringup
from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.plan import RunOptions, plan_run
from crawler_control.teleop_node import TeleopNode
from crawler_model.config import config_dir
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.topics import TOPICS
from node_stack import Stack

pytestmark = pytest.mark.ros

RATE = {"physics_hz": 240.0, "rate_hz": 240.0}


def test_a_rogue_clear_a_restarted_teleop_and_a_rogue_cmd_body_leave_the_robot_held():
    joy = load_joy_script(config_dir() / "joy_scripts" / "climb_then_e_stop.yaml")  # 2 s
    opts = RunOptions("vertical_glossy", joy_script=joy, duration_s=6.0, **RATE)
    bringup = Bringup(opts, plan_run(opts))
    try:
        assert bringup.wait_for_discovery()
        assert bringup.run(2.5, lambda _t: None)
        assert bringup.teleop.core.e_stop

        # kill -9 teleop (it stops dead: no shutdown, nothing published on the way out; its
        # endpoints stay in the graph, as until a dead process's DDS lease runs out) and start
        # a new one
        bringup.executor.remove_node(bringup.teleop)
        args = ["--ros-args", "--params-file", str(config_dir() / "teleop.yaml")]
        args += ["--params-file", str(config_dir() / "teleop_xbox.yaml")]
        teleop = bringup.add(
            TeleopNode(
                context=bringup.context,
                cli_args=args,
                parameter_overrides=[Parameter("use_sim_time", value=True)],
            )
        )
        # ... and a rogue node: one false on e_stop, then cmd_body at 0.1 m/s, 20 Hz
        rogue = bringup.add(rclpy.create_node("rogue", context=bringup.context))
        e_stop, cmd = TOPICS[Topics.E_STOP], TOPICS[Topics.BODY_COMMAND]
        clear = rogue.create_publisher(e_stop.msg_type, e_stop.name, e_stop.qos)
        drive = rogue.create_publisher(cmd.msg_type, cmd.name, cmd.qos)
        deadline = time.monotonic() + 5.0
        while not (teleop.core.e_stop and clear.get_subscription_count()):
            assert time.monotonic() < deadline
            bringup.executor.spin_once(timeout_sec=0.01)
        clear.publish(Bool(data=False))

        def rogue_drive():
            msg = Twist()
            msg.linear.x = 0.1
            drive.publish(msg)

        timer = rogue.create_timer(0.05, rogue_drive)
        assert bringup.run(3.0, lambda _t: None)
        t, x = np.array(bringup.monitor.t_s), np.array(bringup.monitor.axial_m)
        assert x[t <= 2.0][-1] > 0.12  # it was climbing
        assert np.ptp(x[t >= 2.5]) < 1e-3  # held: no slide, no rogue crawl
        assert teleop.core.e_stop  # the new teleop shows the latch it learned
        safety = next(d for d in bringup.bridge.diagnostics() if d.name.endswith("safety"))
        assert safety.level is Level.ERROR and safety.values["refused_clears"] == "1"
        assert safety.values["latched_by"] == "e_stop topic (publishers: /teleop)"

        # The one clear: a reset that says who clears it; every node follows the bridge.
        rogue.destroy_timer(timer)
        client = rogue.create_client(AddDiagnostics, Services.RESET_E_STOP)
        future = client.call_async(AddDiagnostics.Request(load_namespace="test operator"))
        bringup.executor.spin_until_future_complete(future, timeout_sec=5.0)
        assert future.result().success
        assert bringup.run(0.3, lambda _t: None)
        assert not teleop.core.e_stop
        assert bringup.module_sync.core.status.safe_reason is None
        assert bringup.sea.core.status.safe is None
        safety = next(d for d in bringup.bridge.diagnostics() if d.name.endswith("safety"))
        assert safety.level is Level.OK and safety.values["cleared_by"] == "test operator"
    finally:
        bringup.close()


@pytest.fixture
def stack(ros_context):
    made = Stack(ros_context)
    yield made
    made.close()


@pytest.mark.parametrize("wait", [True, False])
def test_a_bridge_started_first_holds_the_robot_until_the_controllers_command(stack, wait):
    """Alone, the bridge does not arm. By default its simulated time stands still until the
    controllers command (wait_for_controllers). Without that the robot holds on the sim's idle
    command (drives at zero speed on their velocity loops, the SEAs at their start preload)
    and settles by the loops' droop (10.7 mm); the controllers joining on their YAMLs alone
    (online SEA setpoints and load shares) keep it there — within 2 mm on a quiet machine; once
    in five runs on a loaded one (free-running at real time) the join took it 7.9 mm lower, then
    held. Before issue 10 the SEA controller tracked its zero default setpoint and the robot
    fell out of the pipe (-0.71 m)."""
    stack.start_bridge(wait_for_controllers=wait)
    if wait:
        stack.bridge.paused = False
        stack.spin(1.0)
        assert stack.bridge.now_s() == 0.0
    else:
        stack.run_to(1.0)
    assert stack.safety().message == (
        "waiting for the first commands on ['module_commands', 'sea_commands']: holding"
    )
    t, x = stack.x()
    alone = x[-1]
    assert -0.015 < alone <= 0.0  # held, not falling
    joined_s = stack.bridge.now_s()
    stack.start_controllers()
    stack.discover()
    stack.run_to(joined_s + 2.0)
    assert stack.safety().message == "armed"
    t, x = stack.x()
    after = x[t >= joined_s]
    if wait:  # no sag once they command
        assert after.min() > alone - 2e-3 and after.max() < 1e-3 and abs(x[-1] - alone) < 2e-3
        assert np.ptp(x) < 3e-3  # no droop: only the robot settling in the pipe (1.5 mm)
    else:  # held (module_sync's feed-forward may lift it a few mm while the boards' velocity
        # integrators, which carried the weight until then, unwind)
        assert after.min() > alone - 1e-2 and after.max() < 1e-3
        assert np.ptp(after[-50:]) < 5e-4  # and it stays


def test_controllers_started_first_do_not_sag_the_robot(stack):
    """Before issue 10: the robot slid out (the SEAs tracked zero before any setpoint)."""
    stack.start_controllers()
    stack.spin(0.5)
    stack.start_bridge()
    stack.discover()
    stack.run_to(2.0)
    assert stack.safety().message == "armed"
    _t, x = stack.x()
    assert np.ptp(x) < 3e-3  # the robot settling in the pipe (1.5 mm)
