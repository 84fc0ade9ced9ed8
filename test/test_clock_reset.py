"""A restarted simulation sets every node's clock back: each controller node resets its timed
state (the cores' ``clock_reset``) and follows the new clock, instead of rejecting every input
stamped before the old time (issue 12: teleop rejected every Joy, module_sync stopped
answering until sim time passed the old value)."""

import numpy as np
import pytest

from crawler_control.module_sync import ModuleSync
from crawler_control.module_sync_config import ModuleSyncConfig
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.odometry_node import OdometryNode
from crawler_control.roll_alignment import Phase, RollAlignment, RollAlignmentConfig
from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.sea_config import SeaConfig
from crawler_control.sea_control import SeaTorqueController
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_control.teleop import JoySample, JoyTeleop
from crawler_control.teleop_config import TeleopConfig
from crawler_control.teleop_node import TeleopNode
from crawler_model.config import RobotParams
from crawler_msgs_py.messages import BodyCommand, ImuState, RobotState, SeaSetpoint
from crawler_msgs_py.names import Topics
from test_control_nodes import joint_state, joy, make  # noqa: F401 (a fixture)

ROBOT = RobotParams.from_yaml()
LEVEL = np.array([0.0, 0.0, 0.0, 1.0])


def _imu(t_s):
    return ImuState(t_s, LEVEL, np.zeros(3), np.array([0.0, 0.0, 9.81]))


NODES = [TeleopNode, ModuleSyncNode, RollAlignmentNode, SeaTorqueControllerNode, OdometryNode]


@pytest.fixture
def started(make):  # noqa: F811 (the fixture imported above)
    """``make`` of test_control_nodes (a node on sim time with a probe), its clock at 5 s."""

    def build(cls):
        harness = make(cls)
        harness.set_time(5.0)
        return harness

    return build


# -- the cores ----------------------------------------------------------------------------------


def test_teleop_core_takes_the_new_clocks_joy_after_a_reset():
    config = TeleopConfig.from_params()
    core = JoyTeleop(config)
    pressed = tuple(1 if i == config.enable_button else 0 for i in range(11))
    sample = JoySample(5.0, (0.0,) * 8, pressed)
    assert core.update(sample, 5.0).rejected is None
    old = JoySample(0.55, (0.0,) * 8, pressed)
    assert "not newer" in core.update(old, 0.55).rejected
    core.clock_reset()
    assert core.update(old, 0.55).rejected is None


def test_module_sync_core_answers_the_new_clock_after_a_reset():
    core = ModuleSync(ModuleSyncConfig.from_params(None, ROBOT))
    assert np.all(core.update(RobotState.zeros(5.0), 5.0).velocity == 0.0)
    core.set_body_command(BodyCommand(0.05, 0.0), 0.5)
    assert np.all(core.update(RobotState.zeros(0.5), 0.5).velocity == 0.0)  # stuck in the past
    core.clock_reset()
    core.set_body_command(BodyCommand(0.05, 0.0), 0.5)
    assert np.any(core.update(RobotState.zeros(0.5), 0.5).velocity > 0.0)  # crawls


def test_sea_core_takes_the_new_clocks_states_after_a_reset():
    core = SeaTorqueController(SeaConfig.from_params(None, ROBOT))
    first = core.update(RobotState.zeros(5.0), 5.0).effort.copy()
    core.set_setpoint(SeaSetpoint(effort=np.array([0.3, 0.3])))
    assert np.array_equal(core.update(RobotState.zeros(0.5), 0.5).effort, first)  # stuck
    core.clock_reset()
    core.update(RobotState.zeros(0.5), 0.5)  # resumes from the measured torque, as after a gap
    assert core.status.safe is None
    assert not np.array_equal(core.update(RobotState.zeros(0.51), 0.51).effort, first)


def test_an_alignment_under_way_starts_again_after_a_reset():
    core = RollAlignment(RollAlignmentConfig.from_params({"pipe_axis": [1.0, 0.0, 0.0]}))
    core.engage(0.5)
    core.update(_imu(5.0), 5.0)
    core.clock_reset()
    assert core.phase is Phase.ALIGNING and core.target_rad == pytest.approx(0.5)
    assert core.update(_imu(0.5), 0.5).rate_radps is not None


# -- the nodes ----------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", NODES)
def test_every_node_notices_the_clock_going_back(started, cls):
    h = started(cls)
    h.set_time(6.0)  # forward: no reset
    assert h.node.clock_resets == 0
    h.set_time(0.5)
    assert h.spin_until(lambda: h.node.clock_resets == 1)


def test_teleop_takes_joy_again_after_the_simulation_restarted(started):
    h = started(TeleopNode)
    h.listen(Topics.BODY_COMMAND)
    cmds = h.received[Topics.BODY_COMMAND]
    h.connect(Topics.JOY)
    h.publish(Topics.JOY, joy(h, 1.0, (4,)))
    assert h.spin_until(lambda: len(cmds) == 1)
    h.set_time(0.5)
    h.publish(Topics.JOY, joy(h, 1.0, (4,)))
    assert h.spin_until(lambda: len(cmds) == 2)
    assert BodyCommand.from_msg(cmds[-1]).crawl_speed_mps > 0.0


def test_module_sync_answers_again_after_the_simulation_restarted(started):
    h = started(ModuleSyncNode)
    h.listen(Topics.MODULE_COMMANDS)
    out = h.received[Topics.MODULE_COMMANDS]
    h.connect(Topics.JOINT_STATES)
    h.publish(Topics.JOINT_STATES, joint_state(5.0))
    assert h.spin_until(lambda: len(out) == 1)
    h.set_time(0.5)
    assert h.spin_until(lambda: h.node.clock_resets == 1)
    h.publish(Topics.JOINT_STATES, joint_state(0.5))
    assert h.spin_until(lambda: len(out) >= 2)
    assert h.node.core.status.safe_reason is None
