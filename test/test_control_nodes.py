"""In-process rclpy tests of the four controller nodes (sim time driven by the test).

Each node runs with ``use_sim_time`` in its own context, next to a probe node that publishes
``/clock`` and the inputs and records the outputs, all in one executor.
"""

import math
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger

from crawler_control.module_sync_node import MODULE_SYNC_SPECS, ModuleSyncNode
from crawler_control.roll_alignment_node import ROLL_ALIGNMENT_SPECS, RollAlignmentNode
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode, sea_specs
from crawler_control.teleop_node import TELEOP_SPECS, TeleopNode
from crawler_model.config import config_dir, load_yaml
from crawler_msgs_py import qos
from crawler_msgs_py.messages import (
    BodyCommand,
    Diagnostic,
    ImuState,
    Level,
    ModuleCommand,
    RobotState,
    SeaCommand,
    SeaSetpoint,
    s_to_stamp,
    stamp_to_s,
)
from crawler_msgs_py.names import ALL_JOINTS, Services, Topics
from crawler_msgs_py.topics import TOPICS

pytestmark = pytest.mark.ros

SIM_TIME = [Parameter("use_sim_time", value=True)]


class Harness:
    """The node under test + a probe node, one executor, sim time set by the test."""

    def __init__(self, context, node):
        self.node = node
        self.probe = rclpy.create_node("probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self.executor.add_node(self.probe)
        self._clock = self.probe.create_publisher(Clock, "/clock", qos.CLOCK)
        self._pubs = {}
        self.received = defaultdict(list)
        self.t = 0.0

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()

    def listen(self, *topics):
        for topic in topics:
            spec = TOPICS[topic]
            self.probe.create_subscription(
                spec.msg_type, spec.name, lambda m, t=topic: self.received[t].append(m), spec.qos
            )

    def publish(self, topic, msg):
        if topic not in self._pubs:
            spec = TOPICS[topic]
            self._pubs[topic] = self.probe.create_publisher(spec.msg_type, spec.name, spec.qos)
        self._pubs[topic].publish(msg)

    def spin_until(self, predicate, timeout_s=3.0):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def set_time(self, t):
        """Advance sim time to ``t`` and wait until the node's clock shows it."""
        self.t = t
        target = round(t * 1e9)

        def seen():
            self._clock.publish(Clock(clock=s_to_stamp(t)))
            return self.node.get_clock().now().nanoseconds == target

        assert self.spin_until(seen), f"node clock did not reach {t} s"

    def wait_matched(self, topic, count=1):
        """Until ``topic`` (published by the probe) reaches ``count`` subscriptions."""
        assert self.spin_until(lambda: self._pubs[topic].get_subscription_count() >= count)

    def call(self, srv_name, srv_type=Trigger, request=None):
        client = self.probe.create_client(srv_type, srv_name)
        assert self.spin_until(client.service_is_ready)
        future = client.call_async(request or srv_type.Request())
        assert self.spin_until(future.done)
        return future.result()

    def diagnostics(self):
        return [Diagnostic.from_msg(s) for m in self.received[Topics.DIAGNOSTICS] for s in m.status]


@pytest.fixture
def make(ros_context):
    made = []

    def build(cls, overrides=(), **kw):
        node = cls(context=ros_context, parameter_overrides=[*SIM_TIME, *overrides], **kw)
        harness = Harness(ros_context, node)
        harness.set_time(1.0)
        made.append(harness)
        return harness

    yield build
    for h in made:
        h.close()


# -- parameters -------------------------------------------------------------------------------


def _specs(node):
    return node.specs


@pytest.mark.parametrize(
    "cls", [TeleopNode, ModuleSyncNode, RollAlignmentNode, SeaTorqueControllerNode]
)
def test_parameters_declared_with_descriptors(make, cls):
    h = make(cls)
    for spec in _specs(h.node):
        desc = h.node.describe_parameter(spec.name)
        assert desc.description == spec.description
        assert desc.read_only == spec.read_only
        if spec.lo is not None and isinstance(spec.default, float):
            assert desc.floating_point_range[0].from_value == spec.lo
        if spec.lo is not None and isinstance(spec.default, int):
            assert desc.integer_range[0].from_value == spec.lo


@pytest.mark.parametrize(
    ("cls", "bad", "reason"),
    [
        (TeleopNode, Parameter("scale_linear.x", value=5.0), "out of range"),
        (TeleopNode, Parameter("reset_e_stop_buttons", value=[1, 7]), "must not contain"),
        (ModuleSyncNode, Parameter("drive.k_track", value=-1.0), "out of range"),
        (ModuleSyncNode, Parameter("slip.recover_ratio", value=0.1), "hysteresis"),
        (ModuleSyncNode, Parameter("state_timeout_s", value=0.2), "read-only"),
        (RollAlignmentNode, Parameter("pipe_axis", value=[0.0, 0.0, 0.0]), "non-zero"),
        (RollAlignmentNode, Parameter("pipe_axis", value=[1.0, 0.0]), "3 values"),
        (SeaTorqueControllerNode, Parameter("k_p", value=-5.0), "out of range"),
        (SeaTorqueControllerNode, Parameter("setpoint_source", value="magic"), "not one of"),
        (SeaTorqueControllerNode, Parameter("schedule.mu", value=0.1), "not below"),
    ],
)
def test_bad_runtime_parameter_rejected(make, cls, bad, reason):
    overrides = []
    if bad.name == "schedule.mu":
        overrides = [Parameter("setpoint_source", value="schedule")]
    h = make(cls, overrides)
    before = h.node.get_parameter(bad.name).value
    result = h.node.set_parameters([bad])[0]
    assert not result.successful
    assert reason in result.reason
    assert h.node.get_parameter(bad.name).value == before


def test_good_runtime_parameter_applied(make):
    h = make(TeleopNode)
    assert h.node.set_parameters([Parameter("scale_linear.x", value=0.02)])[0].successful
    assert h.node.core.config.scale_linear_x == 0.02


@pytest.mark.parametrize(
    ("filename", "specs"),
    [
        ("teleop.yaml", TELEOP_SPECS),
        ("teleop_xbox.yaml", TELEOP_SPECS),
        ("teleop_ps.yaml", TELEOP_SPECS),
        ("module_sync.yaml", MODULE_SYNC_SPECS),
        ("roll_alignment.yaml", ROLL_ALIGNMENT_SPECS),
        ("sea_torque_controller.yaml", sea_specs(load_yaml("robot.yaml")["robot"])),
    ],
)
def test_config_files_hold_valid_parameters(filename, specs):
    data = yaml.safe_load((config_dir() / filename).read_text())
    (node_name,) = data
    flat = {}

    def walk(prefix, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        else:
            flat[prefix] = value

    walk("", data[node_name]["ros__parameters"])
    table = {s.name: s for s in specs}
    assert set(flat) <= set(table)
    assert [table[k].check(v) for k, v in flat.items()] == [None] * len(flat)


@pytest.mark.parametrize(
    ("node", "specs"),
    [
        ("teleop", TELEOP_SPECS),
        ("module_sync", MODULE_SYNC_SPECS),
        ("roll_alignment", ROLL_ALIGNMENT_SPECS),
        ("sea_torque_controller", sea_specs(load_yaml("robot.yaml")["robot"])),
    ],
)
def test_interfaces_doc_lists_node_parameters(node, specs):
    doc = (Path(__file__).parents[1] / "docs" / "interfaces.md").read_text()
    section = doc.split(f"## Node: {node}\n", 1)[1].split("\n## ", 1)[0]
    assert [s.name for s in specs if f"| `{s.name}` |" not in section] == []


@pytest.mark.parametrize(
    ("cls", "files", "expected"),
    [
        (TeleopNode, ["teleop.yaml", "teleop_ps.yaml"], {"reset_e_stop_buttons": [8, 9]}),
        (TeleopNode, ["teleop.yaml", "teleop_xbox.yaml"], {"scale_linear_turbo.x": 0.1}),
        (ModuleSyncNode, ["module_sync.yaml"], {"drive.k_couple": 8.0}),
        (RollAlignmentNode, ["roll_alignment.yaml"], {"tolerance_rad": 0.01745}),
        (SeaTorqueControllerNode, ["sea_torque_controller.yaml"], {"schedule.model": "freebody"}),
    ],
)
def test_node_starts_from_its_yaml(ros_context, cls, files, expected):
    args = ["--ros-args"] + [a for f in files for a in ("--params-file", str(config_dir() / f))]
    node = cls(context=ros_context, cli_args=args)
    try:
        for name, value in expected.items():
            assert node.get_parameter(name).value == value
    finally:
        node.destroy_node()


# -- teleop -----------------------------------------------------------------------------------


def joy(h, lin=0.0, pressed=(), n_axes=8, n_buttons=11, stamp=None):
    msg = Joy()
    msg.header.stamp = s_to_stamp(h.t if stamp is None else stamp)
    msg.axes = [0.0] * n_axes
    if n_axes > 1:
        msg.axes[1] = lin
    msg.buttons = [1 if i in pressed else 0 for i in range(n_buttons)]
    return msg


def body(msgs):
    return [BodyCommand.from_msg(m) for m in msgs]


def test_teleop_deadman_release_and_silence(make):
    h = make(TeleopNode)
    h.listen(Topics.BODY_COMMAND, Topics.E_STOP)
    cmds = h.received[Topics.BODY_COMMAND]
    h.publish(Topics.JOY, joy(h, 1.0, (4,)))
    h.wait_matched(Topics.JOY)
    for i in range(3):
        h.set_time(1.0 + 0.05 * (i + 1))
        h.publish(Topics.JOY, joy(h, 1.0, (4,)))
        n = len(cmds)
        assert h.spin_until(lambda n=n: len(cmds) > n)
    assert body(cmds)[-1] == BodyCommand(0.05, 0.0)
    h.set_time(1.2)
    h.publish(Topics.JOY, joy(h, 1.0))  # deadman released
    assert h.spin_until(lambda: body(cmds)[-1] == BodyCommand())
    n = len(cmds)
    for i in range(3):
        h.set_time(1.25 + 0.05 * i)
        h.publish(Topics.JOY, joy(h, 1.0))
    h.spin_for(0.2)
    assert len(cmds) == n  # exactly one zero
    # silence while driving: one zero after joy_timeout_s
    h.set_time(2.0)
    h.publish(Topics.JOY, joy(h, 1.0, (4,)))
    assert h.spin_until(lambda: body(cmds)[-1] == BodyCommand(0.05, 0.0))
    h.set_time(2.6)
    assert h.spin_until(lambda: body(cmds)[-1] == BodyCommand())
    assert h.node.core.timed_out


def test_teleop_malformed_and_stale_joy_rejected(make):
    h = make(TeleopNode)
    h.listen(Topics.BODY_COMMAND)
    h.publish(Topics.JOY, joy(h, 1.0, (4,), n_axes=1))
    h.wait_matched(Topics.JOY)
    h.publish(Topics.JOY, joy(h, 1.0, (4,), n_axes=1))
    assert h.spin_until(lambda: h.node.core.rejected_count >= 1)
    assert "axes" in h.node.last_rejected
    h.set_time(5.0)
    h.publish(Topics.JOY, joy(h, 1.0, (4,), stamp=1.0))  # stamped 4 s ago
    assert h.spin_until(lambda: "stale" in h.node.last_rejected)
    msg = joy(h, 1.0, (4,))
    msg.axes[1] = float("nan")
    h.publish(Topics.JOY, msg)
    assert h.spin_until(lambda: "non-finite" in h.node.last_rejected)
    assert h.received[Topics.BODY_COMMAND] == []
    h.publish(Topics.JOY, joy(h, 1.0, (4,)))  # still alive
    assert h.spin_until(lambda: len(h.received[Topics.BODY_COMMAND]) == 1)


def test_teleop_e_stop_latch_and_reset(make):
    h = make(TeleopNode)
    h.listen(Topics.E_STOP, Topics.DIAGNOSTICS)
    e_stop = h.received[Topics.E_STOP]
    assert h.spin_until(lambda: e_stop and e_stop[-1].data is False)  # latched initial state
    h.publish(Topics.JOY, joy(h, 0.0, (1,)))  # B: e-stop
    h.wait_matched(Topics.JOY)
    assert h.spin_until(lambda: e_stop[-1].data is True)
    h.set_time(1.1)
    h.publish(Topics.JOY, joy(h))
    h.spin_for(0.1)
    assert e_stop[-1].data is True  # releasing the button does not clear it
    assert h.spin_until(
        lambda: any(d.level == Level.WARN and "e-stop" in d.message for d in h.diagnostics())
    )
    assert h.call(Services.RESET_E_STOP).success
    assert h.spin_until(lambda: e_stop[-1].data is False)
    assert h.call(Services.E_STOP).success
    assert h.spin_until(lambda: e_stop[-1].data is True)
    h.set_time(1.2)
    h.publish(Topics.JOY, joy(h, 0.0, (6, 7)))  # Back + Start, a fresh press
    assert h.spin_until(lambda: e_stop[-1].data is False)


# -- module_sync ------------------------------------------------------------------------------


def joint_state(t, **overrides):
    state = RobotState.zeros(t).to_msg()
    for name, value in overrides.items():
        state.position[ALL_JOINTS.index(name)] = value
    return state


def module_cmds(h):
    return [ModuleCommand.from_msg(m) for m in h.received[Topics.MODULE_COMMANDS]]


def test_module_sync_answers_each_state_and_follows_cmd_body(make):
    h = make(ModuleSyncNode)
    h.listen(Topics.MODULE_COMMANDS)
    out = h.received[Topics.MODULE_COMMANDS]
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    h.wait_matched(Topics.JOINT_STATES)
    h.publish(Topics.BODY_COMMAND, BodyCommand(0.1, 0.2).to_msg())
    h.wait_matched(Topics.BODY_COMMAND)
    h.spin_for(0.05)
    for i in range(1, 4):
        h.set_time(1.0 + 0.01 * i)
        h.publish(Topics.BODY_COMMAND, BodyCommand(0.1, 0.2).to_msg())
        h.spin_for(0.02)
        h.publish(Topics.JOINT_STATES, joint_state(h.t))
        assert h.spin_until(lambda t=h.t: out and stamp_to_s(out[-1].header.stamp) == t)
    cmd = module_cmds(h)[-1]
    # the joints stand still, so the position loop adds k_track x the reference's lead (3 steps)
    rate, roll = 0.1 / 0.025, -1.5 * 0.2
    assert cmd.velocity[:6] == pytest.approx([rate + 4.0 * 3 * 0.01 * rate] * 6)
    assert cmd.velocity[6:] == pytest.approx([roll + 4.0 * 3 * 0.01 * roll] * 3)
    assert cmd.effort[:6] == pytest.approx([h.node.robot.total_weight_n * 0.025 / 6] * 6)


def test_module_sync_roll_override_and_e_stop(make):
    h = make(ModuleSyncNode)
    h.listen(Topics.MODULE_COMMANDS)
    out = h.received[Topics.MODULE_COMMANDS]
    for topic, msg in (
        (Topics.JOINT_STATES, joint_state(h.t)),
        (Topics.BODY_COMMAND, BodyCommand(0.0, 0.3).to_msg()),
        (Topics.ROLL_COMMAND, Float64(data=-0.2)),
        (Topics.E_STOP, Bool(data=False)),
    ):
        h.publish(topic, msg)
        h.wait_matched(topic)
    h.set_time(1.01)
    h.publish(Topics.BODY_COMMAND, BodyCommand(0.0, 0.3).to_msg())
    h.publish(Topics.ROLL_COMMAND, Float64(data=-0.2))
    h.spin_for(0.05)
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: out and stamp_to_s(out[-1].header.stamp) == 1.01)
    assert module_cmds(h)[-1].velocity[6:] == pytest.approx([0.3] * 3, abs=0.05)
    assert h.node.core.status.roll_owner == "roll_alignment"
    h.publish(Topics.E_STOP, Bool(data=True))
    h.spin_for(0.05)
    h.set_time(1.02)
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: stamp_to_s(out[-1].header.stamp) == 1.02)
    last = module_cmds(h)[-1]
    assert np.all(last.velocity == 0.0) and np.all(last.effort == 0.0)


def test_module_sync_malformed_state_and_silence(make):
    h = make(ModuleSyncNode)
    h.listen(Topics.MODULE_COMMANDS, Topics.DIAGNOSTICS)
    out = h.received[Topics.MODULE_COMMANDS]
    bad = joint_state(h.t)
    bad.position[0] = math.nan
    h.publish(Topics.JOINT_STATES, bad)
    h.wait_matched(Topics.JOINT_STATES)
    short = JointState(name=["m1_roll"], position=[0.0], velocity=[0.0], effort=[0.0])
    h.publish(Topics.JOINT_STATES, short)
    h.publish(Topics.BODY_COMMAND, BodyCommand(0.1, 0.0).to_msg())
    h.wait_matched(Topics.BODY_COMMAND)
    twist = BodyCommand(0.1, 0.0).to_msg()
    twist.linear.z = 1.0
    h.publish(Topics.BODY_COMMAND, twist)
    assert h.spin_until(lambda: h.node.malformed_count >= 3)
    assert out == []
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: len(out) == 1)
    h.set_time(1.5)  # joint_states silent for 0.5 s > state_timeout_s
    assert h.spin_until(lambda: len(out) == 2)
    assert np.all(module_cmds(h)[-1].velocity == 0.0)
    assert h.spin_until(lambda: any("joint_states silent" in d.message for d in h.diagnostics()))


# -- roll_alignment ---------------------------------------------------------------------------


def imu(t, roll_rad):
    q = np.array([math.sin(roll_rad / 2), 0.0, 0.0, math.cos(roll_rad / 2)])  # about world x
    return ImuState(t, q, np.zeros(3), np.zeros(3)).to_msg()


def test_roll_alignment_engage_publish_cancel(make):
    h = make(RollAlignmentNode, [Parameter("pipe_axis", value=[1.0, 0.0, 0.0])])
    h.listen(Topics.ROLL_COMMAND)
    rates = h.received[Topics.ROLL_COMMAND]
    h.publish(Topics.IMU, imu(h.t, 0.0))
    h.wait_matched(Topics.IMU)
    h.spin_for(0.05)
    assert rates == []  # not engaged: nothing
    h.publish(Topics.ROLL_TARGET, Float64(data=math.pi / 2))
    h.wait_matched(Topics.ROLL_TARGET)
    h.spin_for(0.05)
    for i in range(1, 5):
        h.set_time(1.0 + 0.01 * i)
        h.publish(Topics.IMU, imu(h.t, 0.0))
        assert h.spin_until(lambda n=i: len(rates) >= n)
    assert rates[-1].data > 0.0
    response = h.call(Services.ROLL_CANCEL)
    assert response.success
    assert h.spin_until(lambda: rates[-1].data == 0.0)
    n = len(rates)
    h.set_time(1.1)
    h.publish(Topics.IMU, imu(h.t, 0.0))
    h.spin_for(0.05)
    assert len(rates) == n  # handed back: silent
    assert not h.call(Services.ROLL_CANCEL).success


def test_roll_alignment_rejects_nan_target_and_bad_imu(make):
    h = make(RollAlignmentNode)
    h.publish(Topics.ROLL_TARGET, Float64(data=math.nan))
    h.wait_matched(Topics.ROLL_TARGET)
    assert h.spin_until(lambda: h.node.malformed_count == 1)
    bad = imu(h.t, 0.0)
    bad.orientation.w = 2.0  # not a unit quaternion
    h.publish(Topics.IMU, bad)
    h.wait_matched(Topics.IMU)
    assert h.spin_until(lambda: h.node.malformed_count == 2)
    assert h.node.core.phase.value == "idle"


# -- sea_torque_controller ---------------------------------------------------------------------


def sea_state(t, deflection=(0.0, 0.0)):
    return joint_state(t, j2_sea_motor=deflection[0], j3_sea_motor=deflection[1])


def sea_cmds(h):
    return [SeaCommand.from_msg(m) for m in h.received[Topics.SEA_COMMANDS]]


def test_sea_tracks_topic_setpoint_trips_and_resets(make):
    h = make(SeaTorqueControllerNode, [Parameter("torque_limit_nm", value=0.5)])
    h.listen(Topics.SEA_COMMANDS, Topics.DIAGNOSTICS)
    out = h.received[Topics.SEA_COMMANDS]
    h.publish(Topics.SEA_SETPOINTS, SeaSetpoint(effort=[0.2, 0.1]).to_msg(1.0))
    h.wait_matched(Topics.SEA_SETPOINTS)
    h.publish(Topics.JOINT_STATES, sea_state(h.t))
    h.wait_matched(Topics.JOINT_STATES)
    assert h.spin_until(lambda: h.node.core.setpoint_nm[0] == 0.2)
    for i in range(1, 4):
        h.set_time(1.0 + 0.001 * i)
        h.publish(Topics.JOINT_STATES, sea_state(h.t))
        assert h.spin_until(lambda t=h.t: out and stamp_to_s(out[-1].header.stamp) == t)
    assert sea_cmds(h)[-1].effort[0] > 0.0  # pushing toward 0.2 Nm
    h.set_time(1.004)
    h.publish(Topics.JOINT_STATES, sea_state(h.t, (0.6, 0.0)))  # 0.6 Nm > 0.5 Nm limit
    assert h.spin_until(lambda: h.node.core.fault is not None)
    assert h.spin_until(lambda: any(d.level == Level.ERROR for d in h.diagnostics()))
    assert h.spin_until(lambda: np.all(sea_cmds(h)[-1].effort == 0.0))
    assert not h.call("sea_torque_controller/reset_fault").success  # still over the limit
    h.set_time(1.005)
    h.publish(Topics.JOINT_STATES, sea_state(h.t))
    assert h.spin_until(lambda t=h.t: stamp_to_s(out[-1].header.stamp) == t)
    assert h.call("sea_torque_controller/reset_fault").success
    assert h.node.core.fault is None


def test_sea_rejects_malformed_setpoint_and_goes_safe_on_silence(make):
    h = make(SeaTorqueControllerNode)
    h.listen(Topics.SEA_COMMANDS)
    out = h.received[Topics.SEA_COMMANDS]
    bad = SeaSetpoint(effort=[0.2, 0.1]).to_msg(1.0)
    bad.name = ["j2", "j4"]
    h.publish(Topics.SEA_SETPOINTS, bad)
    h.wait_matched(Topics.SEA_SETPOINTS)
    assert h.spin_until(lambda: h.node.malformed_count == 1)
    h.publish(Topics.SEA_SETPOINTS, SeaSetpoint(effort=[2.0, 0.1]).to_msg(1.0))  # over the limit
    assert h.spin_until(lambda: h.node.malformed_count == 2)
    assert h.node.core.setpoint_nm == pytest.approx([0.0, 0.0])
    h.publish(Topics.JOINT_STATES, sea_state(h.t))
    h.wait_matched(Topics.JOINT_STATES)
    assert h.spin_until(lambda: len(out) == 1)
    h.set_time(1.2)  # silent for 0.2 s > state_timeout_s 0.05 s
    assert h.spin_until(lambda: len(out) == 2)
    assert np.all(sea_cmds(h)[-1].effort == 0.0)
    assert "silent" in h.node.core.status.safe


def test_sea_schedule_mode_publishes_setpoints(make):
    h = make(
        SeaTorqueControllerNode,
        [
            Parameter("setpoint_source", value="schedule"),
            Parameter("schedule.mu", value=0.55),
        ],
    )
    h.listen(Topics.SEA_SETPOINTS)
    got = h.received[Topics.SEA_SETPOINTS]
    assert h.spin_until(lambda: len(got) >= 1)  # latched: arrives although published before
    sp = SeaSetpoint.from_msg(got[-1]).effort
    assert sp == pytest.approx(h.node.core.setpoint_nm)
    assert np.all(sp > 0.0)
    assert h.node.set_parameters([Parameter("schedule.mu", value=0.7)])[0].successful
    assert h.spin_until(lambda: len(got) >= 2)
    assert np.all(SeaSetpoint.from_msg(got[-1]).effort < sp)  # more friction, less torque


def test_all_nodes_compose_in_one_executor(ros_context):
    """The bringup's shape: every controller in one process and executor; joy → cmd_body →
    module_commands flows through teleop and module_sync."""
    nodes = [
        cls(context=ros_context, parameter_overrides=SIM_TIME)
        for cls in (TeleopNode, ModuleSyncNode, RollAlignmentNode, SeaTorqueControllerNode)
    ]
    teleop, sync = nodes[0], nodes[1]
    h = Harness(ros_context, teleop)
    try:
        for node in nodes[1:]:
            h.executor.add_node(node)
        h.set_time(1.0)
        assert h.spin_until(lambda: sync.get_clock().now().nanoseconds == 10**9)
        h.listen(Topics.MODULE_COMMANDS)
        out = h.received[Topics.MODULE_COMMANDS]
        h.publish(Topics.JOY, joy(h, 1.0, (4,)))
        h.wait_matched(Topics.JOY)
        h.publish(Topics.JOINT_STATES, joint_state(h.t))
        h.wait_matched(Topics.JOINT_STATES, count=2)  # module_sync and sea_torque_controller
        for i in range(1, 4):
            h.set_time(1.0 + 0.05 * i)
            h.publish(Topics.JOY, joy(h, 1.0, (4,)))
            h.spin_for(0.03)
            h.publish(Topics.JOINT_STATES, joint_state(h.t))
            assert h.spin_until(lambda t=h.t: out and stamp_to_s(out[-1].header.stamp) == t)
        # teleop full stick = 0.05 m/s = 2 rad/s of sprocket rate (+ the position-loop lead)
        assert module_cmds(h)[-1].velocity[0] >= 0.05 / 0.025
        names = sorted(n.get_name() for n in nodes)
        assert names == ["module_sync", "roll_alignment", "sea_torque_controller", "teleop"]
    finally:
        h.close()
        for node in nodes[1:]:
            node.destroy_node()
