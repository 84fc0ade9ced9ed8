"""Messages filled in place (``to_msg(msg=...)``, ``s_to_stamp(t, stamp)``) equal fresh ones,
and the bridge and the controller nodes publish one reused message per topic."""

from types import SimpleNamespace

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from crawler_bridge.publishers import BridgePublishers
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_msgs_py import ALL_JOINTS, MODULE_ACTUATORS
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import (
    ImuState,
    ModuleCommand,
    RobotState,
    SeaCommand,
    SeaSetpoint,
    s_to_stamp,
)
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

N = len(ALL_JOINTS)


def _state(k: float) -> RobotState:
    return RobotState(1.0 + k, np.arange(N) * k, np.full(N, k), -np.arange(N) * k)


def _imu(k: float) -> ImuState:
    q = np.array([0.0, np.sin(k), 0.0, np.cos(k)])
    return ImuState(1.0 + k, q, np.array([k, 0.0, -k]), np.array([0.0, k, 9.81]))


def _pose(k: float) -> GroundTruthPose:
    return GroundTruthPose(1.0 + k, np.array([k, 2 * k, 3 * k]), np.array([0.0, 0.0, 0.0, 1.0]))


def _contacts(k: float) -> ContactTruth:
    return ContactTruth(k, np.full(3, 10 * k), np.arange(3) * k, np.full(3, -k))


@pytest.mark.parametrize("make", [_state, _imu, _pose, _contacts])
def test_filled_in_place_equals_a_fresh_message(make):
    msg = make(0.25).to_msg()
    filled = make(0.5).to_msg(msg)
    assert filled is msg
    assert filled == make(0.5).to_msg()


@pytest.mark.parametrize(
    ("cls", "n"), [(ModuleCommand, len(MODULE_ACTUATORS)), (SeaCommand, 2), (SeaSetpoint, 2)]
)
def test_command_filled_in_place_equals_a_fresh_message(cls, n):
    msg = _state(0.25).to_msg()  # another stream's message: names, position, other lengths
    cmd = cls(velocity=np.arange(n) * 0.5, effort=-np.arange(n) * 0.1)
    filled = cmd.to_msg(3.5, msg)
    assert filled is msg
    assert filled == cmd.to_msg(3.5)
    assert len(filled.position) == 0
    assert cls.from_msg(filled).effort.tolist() == pytest.approx(cmd.effort.tolist())


def test_stamp_filled_in_place():
    stamp = Time(sec=7, nanosec=9)
    assert s_to_stamp(2.75, stamp) is stamp
    assert stamp == s_to_stamp(2.75)


def test_from_msg_equals_the_constructor_and_owns_its_arrays():
    state = _state(0.5)
    msg = state.to_msg()
    back = RobotState.from_msg(msg)
    for attr in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(back, attr), getattr(state, attr))
    msg.position[0] = 99.0  # the message reused for the next cycle
    assert back.position[0] == state.position[0]
    cmd = SeaCommand.from_msg(SeaCommand(effort=[0.1, 0.2]).to_msg())
    assert cmd.effort.tolist() == [0.1, 0.2]
    assert cmd.velocity.tolist() == [0.0, 0.0]


class _Wire:
    """A publisher that keeps what each publish put on the wire, and the message object."""

    def __init__(self) -> None:
        self.sent: list[tuple[object, bytes]] = []

    def publish(self, msg: object) -> None:
        self.sent.append((msg, serialize_message(msg)))


def test_bridge_reuses_one_message_per_topic():
    wires: dict[str, _Wire] = {}

    def create_publisher(msg_type, name, qos):
        return wires.setdefault(name, _Wire())

    node = SimpleNamespace(
        create_publisher=create_publisher, context=SimpleNamespace(ok=lambda: True)
    )
    outputs = BridgePublishers(node)
    samples = [
        BackendSample(state=_state(k), imu=_imu(k), pose=_pose(k), contacts=_contacts(k))
        for k in (0.25, 0.5)
    ]
    for k, sample in zip((0.25, 0.5), samples, strict=True):
        outputs.publish_sample(sample, clock_s=1.0 + k)
    parts = {
        Topics.JOINT_STATES: lambda s: s.state,
        Topics.IMU: lambda s: s.imu,
        Topics.GROUND_TRUTH_POSE: lambda s: s.pose,
        Topics.GROUND_TRUTH_CONTACTS: lambda s: s.contacts,
    }
    for topic, part in parts.items():
        spec = TOPICS[topic]
        (first, wire0), (second, wire1) = wires[spec.name].sent
        assert first is second
        for sample, wire in zip(samples, (wire0, wire1), strict=True):
            assert deserialize_message(wire, spec.msg_type) == part(sample).to_msg()
    clock = TOPICS[Topics.CLOCK]
    stamps = [deserialize_message(w, clock.msg_type).clock for _, w in wires[clock.name].sent]
    assert stamps == [s_to_stamp(1.25), s_to_stamp(1.5)]


def test_controller_reuses_one_command_message_per_publisher(ros_context):
    node = ModuleSyncNode(context=ros_context)
    try:
        wire = _Wire()
        n = len(MODULE_ACTUATORS)
        commands = [ModuleCommand(velocity=np.full(n, v)) for v in (0.5, -0.25)]
        for stamp_s, cmd in zip((1.0, 1.005), commands, strict=True):
            node.publish_command(wire, cmd, stamp_s)
        (first, wire0), (second, wire1) = wire.sent
        assert first is second
        assert deserialize_message(wire0, JointState) == commands[0].to_msg(1.0)
        assert deserialize_message(wire1, JointState) == commands[1].to_msg(1.005)
    finally:
        node.destroy_node()
