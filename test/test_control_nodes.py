"""In-process rclpy tests of the four controller nodes (sim time driven by the test).

Each node runs with ``use_sim_time`` in its own context, next to a probe node that publishes
``/clock`` and the inputs and records the outputs, all in one executor.

The nodes are thin shells around pure cores whose control laws are unit-tested elsewhere
(test_teleop.py, test_module_sync.py, test_roll_alignment.py, test_sea_control.py). These tests
check the wiring: a :class:`CoreSpy` stands in for the node's core and records every call, so a
test asserts that the node fed the core what arrived on its topics (at the node clock) and
published what the core returned; plus the node's own behaviour: topics and QoS, parameter
validation and application, rejection of malformed messages, services and diagnostics.
"""

import copy
import math
import time
from array import array
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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

from crawler_control.module_sync_node import NODE_SPECS as MODULE_SYNC_NODE_SPECS
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.roll_alignment import ROLL_ALIGNMENT_SPECS
from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.sea_config import sea_specs
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_control.teleop_config import TELEOP_SPECS
from crawler_control.teleop_node import TeleopNode
from crawler_model.config import RobotParams, config_dir, load_robot_file
from crawler_model.params import defaults
from crawler_msgs_py import qos
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import (
    BodyCommand,
    ImuState,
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
SEA_SPECS = sea_specs(RobotParams.from_yaml())
#: sea_torque_controller.yaml leaves out the defaults computed from robot.yaml.
SEA_HARDWARE = {
    "stiffness_nm_per_rad",
    "max_motor_torque_nm",
    "setpoint_rate_nm_per_s",
    "torque_limit_nm",
    "deflection_limit_rad",
}


@dataclass
class Call:
    method: str
    args: tuple
    result: Any = None
    error: BaseException | None = None


class CoreSpy:
    """Stands in for a node's pure core: forwards everything to it and records each method call
    with its arguments and what it returned (or raised)."""

    def __init__(self, core: Any) -> None:
        object.__setattr__(self, "core", core)
        object.__setattr__(self, "calls", [])

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self.core, name)
        if not callable(attr):
            return attr  # a property (status, phase, fault, ...): read through

        def record(*args: Any) -> Any:
            call = Call(name, args)
            self.calls.append(call)
            try:
                call.result = attr(*args)
            except BaseException as exc:
                call.error = exc
                raise
            return call.result

        return record

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self.core, name, value)

    def of(self, method: str) -> list[Call]:
        return [c for c in self.calls if c.method == method]


def spy_on(node: Any) -> CoreSpy:
    """Replace ``node.core`` by a spy on it (the callbacks look the core up at each call)."""
    spy = CoreSpy(node.core)
    node.core = spy
    return spy


def same(a: Any, b: Any) -> bool:
    """Equal joint commands (their fields are numpy arrays)."""
    return type(a) is type(b) and all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ("velocity", "effort")
    )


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

    def connect(self, *topics, count=1):
        """Create the probe's publishers of ``topics`` and wait until the node subscribes them,
        so that nothing published afterwards is lost."""
        for topic in topics:
            if topic not in self._pubs:
                spec = TOPICS[topic]
                self._pubs[topic] = self.probe.create_publisher(spec.msg_type, spec.name, spec.qos)
            self.wait_matched(topic, count)

    def spy(self):
        return spy_on(self.node)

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


@pytest.mark.parametrize(
    ("cls", "name", "value", "field"),
    [
        (TeleopNode, "scale_linear.x", 0.02, lambda c: c.scale_linear_x),
        (ModuleSyncNode, "drive.k_track", 2.5, lambda c: c.drive.k_track),
        (RollAlignmentNode, "k_p", 1.25, lambda c: c.k_p),
        (SeaTorqueControllerNode, "k_p", 3.5, lambda c: c.gains.k_p),
        # arrays arrive as array.array, as from `ros2 param set`
        (ModuleSyncNode, "load.share", array("d", [1.0, 1.5, 1.0]), lambda c: list(c.load_share)),
    ],
)
def test_good_runtime_parameter_applied(make, cls, name, value, field):
    h = make(cls)
    core = h.node.core
    expected = list(value) if isinstance(value, array) else value
    assert field(core.config) != expected
    assert h.node.set_parameters([Parameter(name, value=value)])[0].successful
    assert h.node.params[name] == expected
    assert h.node.core is core  # the running core is reconfigured, not replaced
    assert field(core.config) == expected


#: Per node: the contract topics it publishes and subscribes (besides /rosout,
#: /parameter_events and, with use_sim_time, /clock).
WIRING = {
    TeleopNode: (
        {Topics.BODY_COMMAND, Topics.E_STOP},
        {Topics.JOY, Topics.E_STOP_STATE, Topics.ROLL_STATE},
    ),
    ModuleSyncNode: (
        {Topics.MODULE_COMMANDS},
        {
            Topics.JOINT_STATES,
            Topics.BODY_COMMAND,
            Topics.ROLL_COMMAND,
            Topics.E_STOP_STATE,
            Topics.IMU,
        },
    ),
    RollAlignmentNode: (
        {Topics.ROLL_COMMAND, Topics.ROLL_STATE},
        {Topics.IMU, Topics.ROLL_TARGET, Topics.E_STOP_STATE},
    ),
    SeaTorqueControllerNode: (
        {Topics.SEA_COMMANDS, Topics.SEA_SETPOINTS},
        {Topics.JOINT_STATES, Topics.SEA_SETPOINTS, Topics.E_STOP_STATE, Topics.IMU},
    ),
}


def _absolute(topic):
    return topic if topic.startswith("/") else "/" + topic


@pytest.mark.parametrize("cls", list(WIRING))
def test_topics_are_wired_with_the_contract_types_and_qos(make, cls):
    h = make(cls)
    node, name = h.node, h.node.get_name()
    pubs, subs = WIRING[cls]
    pubs = {_absolute(t): t for t in (*pubs, Topics.DIAGNOSTICS)}
    subs = {_absolute(t): t for t in subs}

    def names(by_node):
        return {topic for topic, _ in by_node(name, node.get_namespace())}

    assert h.spin_until(
        lambda: (
            names(node.get_publisher_names_and_types_by_node) >= set(pubs)
            and names(node.get_subscriber_names_and_types_by_node) >= set(subs)
        )
    )
    assert names(node.get_publisher_names_and_types_by_node) - set(pubs) <= {
        "/rosout",
        "/parameter_events",
    }
    assert names(node.get_subscriber_names_and_types_by_node) - set(subs) <= {
        "/clock",
        "/parameter_events",
    }
    for endpoints, get_info in (
        (pubs, node.get_publishers_info_by_topic),
        (subs, node.get_subscriptions_info_by_topic),
    ):
        for full, topic in endpoints.items():
            (info,) = [i for i in get_info(full) if i.node_name == name]
            spec = TOPICS[topic]
            msg_type = spec.msg_type
            assert info.topic_type == f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            assert info.qos_profile.reliability == spec.qos.reliability, full
            assert info.qos_profile.durability == spec.qos.durability, full


@pytest.mark.parametrize(
    ("filename", "specs"),
    [
        ("teleop.yaml", TELEOP_SPECS),
        ("teleop_xbox.yaml", TELEOP_SPECS),
        ("teleop_ps.yaml", TELEOP_SPECS),
        ("module_sync.yaml", MODULE_SYNC_NODE_SPECS),
        ("roll_alignment.yaml", ROLL_ALIGNMENT_SPECS),
        ("sea_torque_controller.yaml", SEA_SPECS),
    ],
)
def test_config_files_hold_valid_parameters(filename, specs):
    flat = yaml_parameters(filename)
    table = {s.name: s for s in specs}
    assert set(flat) <= set(table)
    assert [table[k].check(v) for k, v in flat.items()] == [None] * len(flat)


def yaml_parameters(*filenames):
    """The node's ``ros__parameters`` in the files, flattened to dotted names, later files on
    top (as ``--params-file`` applies them)."""
    flat = {}

    def walk(prefix, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        else:
            flat[prefix] = value

    for filename in filenames:
        data = yaml.safe_load((config_dir() / filename).read_text())
        (key,) = data
        assert key.startswith("/**/"), f"{filename}: key it /**/<node> (namespaces)"
        walk("", data[key]["ros__parameters"])
    return flat


@pytest.mark.parametrize(
    ("filenames", "specs", "left_out"),
    [
        (["teleop.yaml", "teleop_xbox.yaml"], TELEOP_SPECS, set()),
        (["module_sync.yaml"], MODULE_SYNC_NODE_SPECS, set()),
        (["roll_alignment.yaml"], ROLL_ALIGNMENT_SPECS, set()),
        (["sea_torque_controller.yaml"], SEA_SPECS, SEA_HARDWARE),
    ],
)
def test_yaml_holds_every_parameter_at_its_default(filenames, specs, left_out):
    """The node's YAML (teleop: with the Xbox profile) is its parameter table's defaults: the
    table is the one source, the YAML what users run."""
    expected = {k: v for k, v in defaults(specs).items() if k not in left_out}
    assert yaml_parameters(*filenames) == expected
    assert [s.check(s.default) for s in specs] == [None] * len(specs)


def undocumented_parameters(node: str, specs, in_table: bool = True) -> list[str]:
    """The names of ``specs`` that docs/interfaces.md's "## Node: <node>" section does not list:
    as a table row's first cell (``in_table``), else anywhere in backquotes."""
    doc = (Path(__file__).parents[1] / "docs" / "interfaces.md").read_text()
    section = doc.split(f"## Node: {node}\n", 1)[1].split("\n## ", 1)[0]
    listed = "| `{}` |" if in_table else "`{}`"
    return [s.name for s in specs if listed.format(s.name) not in section]


@pytest.mark.parametrize(
    ("node", "specs"),
    [
        ("teleop", TELEOP_SPECS),
        ("module_sync", MODULE_SYNC_NODE_SPECS),
        ("roll_alignment", ROLL_ALIGNMENT_SPECS),
        ("sea_torque_controller", SEA_SPECS),
    ],
)
def test_interfaces_doc_lists_node_parameters(node, specs):
    assert undocumented_parameters(node, specs) == []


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


def joy(h, lin=0.0, pressed=(), n_axes=8, n_buttons=11, stamp=None, value=1):
    msg = Joy()
    msg.header.stamp = s_to_stamp(h.t if stamp is None else stamp)
    msg.axes = [0.0] * n_axes
    if n_axes > 1:
        msg.axes[1] = lin
    msg.buttons = [value if i in pressed else 0 for i in range(n_buttons)]
    return msg


def body(msgs):
    return [BodyCommand.from_msg(m) for m in msgs]


def test_teleop_publishes_what_the_core_returns_for_each_joy_and_tick(make):
    h = make(TeleopNode)
    spy = h.spy()
    h.listen(Topics.BODY_COMMAND)
    cmds = h.received[Topics.BODY_COMMAND]
    h.connect(Topics.JOY)
    sent = []

    def send(lin, pressed=()):
        msg = joy(h, lin, pressed)
        sent.append((msg, h.t))
        h.publish(Topics.JOY, msg)
        n = len(sent)
        assert h.spin_until(lambda: len(spy.of("update")) == n)

    for i in range(3):  # deadman held: a command per sample
        h.set_time(1.0 + 0.05 * (i + 1))
        send(1.0, (4,))
        assert h.spin_until(lambda n=i + 1: len(cmds) == n)
    h.set_time(1.2)
    send(1.0)  # deadman released: the core's one zero ...
    assert h.spin_until(lambda: len(cmds) == 4)
    for i in range(3):
        h.set_time(1.25 + 0.05 * i)
        send(1.0)
    assert len(cmds) == 4  # ... and nothing while the core returns no command
    h.set_time(2.0)
    send(1.0, (4,))
    assert h.spin_until(lambda: len(cmds) == 5)
    h.set_time(2.6)  # silence while driving: the watchdog tick's zero after joy_timeout_s
    assert h.spin_until(lambda: len(cmds) == 6)
    assert h.node.core.timed_out

    # The core got each Joy as it arrived, at the node clock ...
    updates = spy.of("update")
    assert [(c.args[0].stamp_s, c.args[1]) for c in updates] == [
        (pytest.approx(stamp_to_s(m.header.stamp)), pytest.approx(t)) for m, t in sent
    ]
    assert [(c.args[0].axes, c.args[0].buttons) for c in updates] == [
        (tuple(m.axes), tuple(m.buttons)) for m, _ in sent
    ]
    # ... and cmd_body carries exactly the commands it returned, from samples and ticks, in order.
    returned = [
        c.result.command
        for c in spy.calls
        if c.method in ("update", "tick") and c.result.command is not None
    ]
    assert body(cmds) == returned
    assert returned[0] != BodyCommand()  # driving
    (stopped,) = [c for c in spy.of("tick") if c.result.command is not None]
    assert stopped.args == (pytest.approx(2.6),)


def test_teleop_malformed_and_stale_joy_rejected(make):
    h = make(TeleopNode)
    spy = h.spy()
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
    # Every rejection the core reported is counted and its reason kept for the diagnostics.
    reasons = [c.result.rejected for c in spy.of("update") if c.result.rejected is not None]
    assert h.node.malformed_count == len(reasons) >= 3
    assert h.node.last_rejected == reasons[-1]
    assert h.node.diagnostics()[0].values["last_rejected"] == reasons[-1]


def test_teleop_rejects_out_of_range_axes_and_buttons(make):
    """Issue 10: a stick at -1e6 with deadman and turbo held (cmd_body was -100000 m/s), a
    deadman button reading -7 (counted as pressed): rejected like any malformed message."""
    h = make(TeleopNode)
    h.listen(Topics.BODY_COMMAND, Topics.DIAGNOSTICS)
    h.connect(Topics.JOY)
    h.publish(Topics.JOY, joy(h, -1e6, (4, 5)))
    assert h.spin_until(lambda: "outside [-1, 1]" in h.node.last_rejected)
    h.set_time(1.05)
    h.publish(Topics.JOY, joy(h, 1.0, (4,), value=-7))
    assert h.spin_until(lambda: "other than 0 or 1" in h.node.last_rejected)
    assert h.node.malformed_count == 2
    h.set_time(1.1)
    h.publish(Topics.JOY, joy(h, -1.0, (4, 5)))  # a sane sample: the turbo scale at most
    assert h.spin_until(lambda: h.received[Topics.BODY_COMMAND])
    assert body(h.received[Topics.BODY_COMMAND]) == [BodyCommand(-0.1, 0.0)]
    assert h.spin_until(
        lambda: any(d.values.get("rejected") == "2" for d in h.diagnostics()), timeout_s=5.0
    )


class FakeLatch:
    """The bridge's side of the e-stop for a teleop under test: e_stop_state (latched) and a
    reset_e_stop service that records who called it."""

    def __init__(self, h, success=True):
        from diagnostic_msgs.srv import AddDiagnostics

        self.h, self.calls, self.success = h, [], success
        h.probe.create_service(AddDiagnostics, Services.RESET_E_STOP, self._reset)

    def _reset(self, request, response):
        self.calls.append(request.load_namespace)
        response.success, response.message = self.success, "e-stop cleared"
        return response

    def state(self, latched):
        self.h.publish(Topics.E_STOP_STATE, Bool(data=latched))


def test_teleop_asks_the_bridge_and_follows_its_state(make):
    h = make(TeleopNode)
    latch = FakeLatch(h)
    h.listen(Topics.E_STOP, Topics.BODY_COMMAND, Topics.DIAGNOSTICS)
    e_stop = h.received[Topics.E_STOP]
    h.connect(Topics.JOY)
    latch.state(False)
    h.wait_matched(Topics.E_STOP_STATE)
    h.spin_until(lambda: False, timeout_s=0.3)
    assert e_stop == []  # nothing at start: no clear by (re)starting
    h.publish(Topics.JOY, joy(h, 0.0, (1,)))  # B: the e-stop button
    assert h.spin_until(lambda: e_stop and e_stop[-1].data is True)
    assert h.node.core.e_stop
    latch.state(True)  # the bridge latched
    assert h.spin_until(
        lambda: any(d.level == Level.WARN and "e-stop" in d.message for d in h.diagnostics())
    )
    h.set_time(1.1)
    h.publish(Topics.JOY, joy(h))
    h.set_time(1.2)
    h.publish(Topics.JOY, joy(h, 0.0, (6, 7)))  # Back + Start, a fresh press: ask the bridge
    assert h.spin_until(lambda: latch.calls)
    assert latch.calls == ["/teleop (reset buttons)"]
    assert h.node.core.e_stop  # until the bridge says it is clear
    latch.state(False)
    assert h.spin_until(lambda: not h.node.core.e_stop)
    assert h.spin_until(lambda: len(e_stop) == 2)
    assert [m.data for m in e_stop] == [True, False]  # the request, then withdrawn
    assert h.received[Topics.BODY_COMMAND] == []


def test_a_restarted_teleop_learns_the_latch_and_never_clears_it(make):
    """Issue 10: teleop killed while latched and restarted published false at start. Now the
    new teleop publishes nothing, takes the latched e_stop_state and does not drive."""
    h = make(TeleopNode)
    spy = h.spy()
    h.listen(Topics.E_STOP, Topics.BODY_COMMAND)
    h.publish(Topics.E_STOP_STATE, Bool(data=True))  # latched, as the bridge holds it
    h.wait_matched(Topics.E_STOP_STATE)
    assert h.spin_until(lambda: h.node.core.e_stop)
    h.connect(Topics.JOY)
    for i in range(3):
        h.set_time(1.0 + 0.05 * (i + 1))
        h.publish(Topics.JOY, joy(h, 1.0, (4, 5)))
    assert h.spin_until(lambda: len(spy.of("update")) == 3)
    assert [c.result.rejected for c in spy.of("update")] == [None] * 3
    assert h.received[Topics.BODY_COMMAND] == [] and h.received[Topics.E_STOP] == []
    assert h.node.diagnostics()[0].message == "e-stop latched (latched at the bridge)"


# -- module_sync ------------------------------------------------------------------------------


def joint_state(t, **overrides):
    state = RobotState.zeros(t).to_msg()
    for name, value in overrides.items():
        state.position[ALL_JOINTS.index(name)] = value
    return state


def module_cmds(h):
    return [ModuleCommand.from_msg(m) for m in h.received[Topics.MODULE_COMMANDS]]


def test_module_sync_feeds_the_core_and_answers_each_state_with_its_command(make):
    h = make(ModuleSyncNode)
    twin = copy.deepcopy(h.node.core)  # the same core, to be called directly
    spy = h.spy()
    h.listen(Topics.MODULE_COMMANDS)
    out = h.received[Topics.MODULE_COMMANDS]
    h.connect(Topics.JOINT_STATES, Topics.BODY_COMMAND)
    inputs = []
    for i in range(4):
        h.set_time(1.0 + 0.01 * i)
        cmd = BodyCommand(0.1, 0.2)
        h.publish(Topics.BODY_COMMAND, cmd.to_msg())
        assert h.spin_until(lambda n=i + 1: len(spy.of("set_body_command")) == n)
        state = joint_state(h.t, m1_drive_left=0.002 * i, m3_roll=-0.001 * i)
        h.publish(Topics.JOINT_STATES, state)
        assert h.spin_until(lambda n=i + 1: len(out) == n)
        inputs.append((h.t, cmd, RobotState.from_msg(state)))
    # The core got the body commands and states as published, at the node clock ...
    assert [c.args for c in spy.of("set_body_command")] == [(cmd, t) for t, cmd, _ in inputs]
    updates = spy.of("update")
    assert [c.args[1] for c in updates] == [t for t, _, _ in inputs]
    for call, (_, _, state) in zip(updates, inputs, strict=True):
        assert call.args[0].stamp_s == state.stamp_s
        assert np.array_equal(call.args[0].position, state.position)
    # ... and each state was answered with the command it returned, stamped with the state
    # (lockstep): the same as calling the core directly on those inputs.
    for msg, call, (t, cmd, state) in zip(out, updates, inputs, strict=True):
        assert stamp_to_s(msg.header.stamp) == pytest.approx(state.stamp_s)
        assert same(ModuleCommand.from_msg(msg), call.result)
        twin.set_body_command(cmd, t)
        assert same(ModuleCommand.from_msg(msg), twin.update(state, t))
    assert np.any(module_cmds(h)[-1].velocity != 0.0)  # it is crawling and rolling
    assert h.node.commands_sent == 4


def test_module_sync_takes_geometry_limits_and_load_from_robot_yaml(make):
    h = make(ModuleSyncNode)
    robot = RobotParams.from_yaml()
    data = load_robot_file().robot
    c = h.node.core.config
    assert (c.sprocket_radius_m, c.module_diameter_m, c.motors_per_module) == (
        robot.sprocket_radius_m,
        robot.module_diameter_m,
        robot.motors_per_module,
    )
    assert c.max_drive_speed_radps == data.drive.no_load_speed_radps
    assert c.max_roll_speed_radps == data.roll.no_load_speed_radps
    # Vertical (load.incline_deg 90) with the full feed-forward: the drives carry the weight.
    assert h.node.params["load.incline_deg"] == 90.0
    assert c.load_n == pytest.approx(robot.total_weight_n)
    assert h.node.set_parameters([Parameter("load.incline_deg", value=30.0)])[0].successful
    assert h.node.core.config.load_n == pytest.approx(robot.total_weight_n * 0.5)


def test_module_sync_roll_override_and_e_stop(make):
    h = make(ModuleSyncNode)
    spy = h.spy()
    h.listen(Topics.MODULE_COMMANDS)
    out = h.received[Topics.MODULE_COMMANDS]
    h.connect(Topics.JOINT_STATES, Topics.BODY_COMMAND, Topics.ROLL_COMMAND, Topics.E_STOP_STATE)
    h.set_time(1.01)
    h.publish(Topics.BODY_COMMAND, BodyCommand(0.0, 0.3).to_msg())
    h.publish(Topics.ROLL_COMMAND, Float64(data=-0.2))
    assert h.spin_until(lambda: spy.of("set_body_command") and spy.of("set_roll_override"))
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: out and stamp_to_s(out[-1].header.stamp) == 1.01)
    assert [c.args for c in spy.of("set_roll_override")] == [(-0.2, pytest.approx(1.01))]
    assert h.node.core.status.roll_owner == "roll_alignment"
    assert h.node.diagnostics()[0].values["roll_owner"] == "roll_alignment"
    assert same(module_cmds(h)[-1], spy.of("update")[-1].result)
    before = module_cmds(h)[-1]
    h.publish(Topics.E_STOP_STATE, Bool(data=True))  # the bridge's latch
    assert h.spin_until(lambda: spy.of("set_e_stop"))
    assert [c.args for c in spy.of("set_e_stop")] == [(True,)]
    h.publish(Topics.E_STOP, Bool(data=False))  # a rogue false on the request topic ...
    h.publish(Topics.BODY_COMMAND, BodyCommand(0.1, 0.0).to_msg())  # ... and a rogue cmd_body
    assert h.spin_until(lambda: len(spy.of("set_body_command")) == 2)
    assert [c.args for c in spy.of("set_e_stop")] == [(True,)]  # not followed: still latched
    h.set_time(1.02)
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: stamp_to_s(out[-1].header.stamp) == 1.02)
    last = module_cmds(h)[-1]
    assert same(last, spy.of("update")[-1].result)
    # the hold: zero speed, the weight feed-forward kept
    assert np.all(last.velocity == 0.0) and np.array_equal(last.effort, before.effort)
    assert h.node.diagnostics()[0].level is Level.WARN  # holding: e-stop latched


def test_module_sync_malformed_state_and_silence(make):
    h = make(ModuleSyncNode)
    spy = h.spy()
    h.listen(Topics.MODULE_COMMANDS, Topics.DIAGNOSTICS)
    out = h.received[Topics.MODULE_COMMANDS]
    h.connect(Topics.JOINT_STATES, Topics.BODY_COMMAND)
    bad = joint_state(h.t)
    bad.position[0] = math.nan
    h.publish(Topics.JOINT_STATES, bad)
    short = JointState(name=["m1_roll"], position=[0.0], velocity=[0.0], effort=[0.0])
    h.publish(Topics.JOINT_STATES, short)
    twist = BodyCommand(0.1, 0.0).to_msg()
    twist.linear.z = 1.0
    h.publish(Topics.BODY_COMMAND, twist)
    assert h.spin_until(lambda: h.node.malformed_count == 3)
    assert out == []
    assert spy.of("update") == [] and spy.of("set_body_command") == []  # the core saw none
    h.publish(Topics.JOINT_STATES, joint_state(h.t))
    assert h.spin_until(lambda: len(out) == 1)
    h.set_time(1.5)  # joint_states silent for 0.5 s > state_timeout_s
    assert h.spin_until(lambda: len(out) == 2)
    # The watchdog tick's safe command, published as the core returned it.
    (silent,) = [c for c in spy.of("tick") if c.result is not None]
    assert silent.args == (pytest.approx(1.5),)
    assert same(module_cmds(h)[-1], silent.result)
    assert np.all(module_cmds(h)[-1].velocity == 0.0)
    assert h.spin_until(lambda: any("joint_states silent" in d.message for d in h.diagnostics()))
    assert h.diagnostics()[-1].values["malformed"] == "3"


# -- roll_alignment ---------------------------------------------------------------------------


def imu(t, roll_rad):
    q = np.array([math.sin(roll_rad / 2), 0.0, 0.0, math.cos(roll_rad / 2)])  # about world x
    return ImuState(t, q, np.zeros(3), np.zeros(3)).to_msg()


def test_roll_alignment_engage_publish_cancel(make):
    h = make(RollAlignmentNode, [Parameter("pipe_axis", value=[1.0, 0.0, 0.0])])
    spy = h.spy()
    h.listen(Topics.ROLL_COMMAND, Topics.ROLL_STATE)
    rates = h.received[Topics.ROLL_COMMAND]
    assert h.spin_until(lambda: h.received[Topics.ROLL_STATE])  # the latched "idle" (depth 1)
    h.connect(Topics.IMU, Topics.ROLL_TARGET)
    h.publish(Topics.IMU, imu(h.t, 0.0))
    assert h.spin_until(lambda: len(spy.of("update")) == 1)
    assert spy.of("update")[0].result.rate_radps is None  # not engaged: nothing ...
    h.publish(Topics.ROLL_TARGET, Float64(data=math.pi / 2))
    assert h.spin_until(lambda: spy.of("engage"))
    assert rates == []  # ... is published
    assert [c.args for c in spy.of("engage")] == [(math.pi / 2, None)]  # about the configured axis
    sent = []
    for i in range(1, 5):
        h.set_time(1.0 + 0.01 * i)
        msg = imu(h.t, 0.1 * i)
        sent.append((h.t, ImuState.from_msg(msg)))
        h.publish(Topics.IMU, msg)
        assert h.spin_until(lambda n=i: len(rates) >= n)
    # Each IMU sample, as published and at the node clock, went to the core, and its rate out.
    engaged = spy.of("update")[1:]
    assert [c.args[1] for c in engaged] == [pytest.approx(t) for t, _ in sent]
    for call, (_, sample) in zip(engaged, sent, strict=True):
        assert call.args[0].stamp_s == pytest.approx(sample.stamp_s)
        assert np.array_equal(call.args[0].orientation, sample.orientation)
    assert [r.data for r in rates] == [c.result.rate_radps for c in engaged]
    assert rates[-1].data != 0.0  # aligning
    response = h.call(Services.ROLL_CANCEL)
    assert response.success
    (cancel,) = spy.of("cancel")
    assert cancel.result is True
    assert h.spin_until(lambda: len(rates) == 5)
    final = spy.calls[spy.calls.index(cancel) + 1]  # asked for at once: the final zero
    assert final.method == "tick" and final.result.rate_radps == rates[-1].data == 0.0
    n = len(rates)
    h.set_time(1.1)
    h.publish(Topics.IMU, imu(h.t, 0.0))
    assert h.spin_until(lambda: len(spy.of("update")) == 6)
    assert spy.of("update")[-1].result.rate_radps is None
    assert len(rates) == n  # handed back: silent
    assert not h.call(Services.ROLL_CANCEL).success
    # the phase on the latched roll_alignment/state (what the route follower waits for)
    phases = [m.data for m in h.received[Topics.ROLL_STATE]]
    assert phases == ["idle", "aligning", "cancelled"]


def test_roll_alignment_rejects_nan_target_and_bad_imu(make):
    h = make(RollAlignmentNode)
    spy = h.spy()
    h.publish(Topics.ROLL_TARGET, Float64(data=math.nan))
    h.wait_matched(Topics.ROLL_TARGET)
    assert h.spin_until(lambda: h.node.malformed_count == 1)
    bad = imu(h.t, 0.0)
    bad.orientation.w = 2.0  # not a unit quaternion
    h.publish(Topics.IMU, bad)
    h.wait_matched(Topics.IMU)
    assert h.spin_until(lambda: h.node.malformed_count == 2)
    assert h.node.core.phase.value == "idle"
    (engage,) = spy.of("engage")  # the core refused the target ...
    assert isinstance(engage.error, ValueError)
    assert spy.of("update") == []  # ... and never saw the bad sample


# -- sea_torque_controller ---------------------------------------------------------------------


def sea_state(t, deflection=(0.0, 0.0)):
    return joint_state(t, j2_sea_motor=deflection[0], j3_sea_motor=deflection[1])


def sea_cmds(h):
    return [SeaCommand.from_msg(m) for m in h.received[Topics.SEA_COMMANDS]]


def test_sea_tracks_topic_setpoint_trips_and_resets(make):
    h = make(
        SeaTorqueControllerNode,
        [Parameter("torque_limit_nm", value=0.5), Parameter("setpoint_source", value="topic")],
    )
    spy = h.spy()
    h.listen(Topics.SEA_COMMANDS, Topics.DIAGNOSTICS)
    out = h.received[Topics.SEA_COMMANDS]
    h.connect(Topics.SEA_SETPOINTS, Topics.JOINT_STATES)
    h.publish(Topics.SEA_SETPOINTS, SeaSetpoint(effort=[0.2, 0.1]).to_msg(1.0))
    assert h.spin_until(lambda: spy.of("set_setpoint"))
    (setpoint,) = spy.of("set_setpoint")
    assert np.array_equal(setpoint.args[0].effort, [0.2, 0.1])
    assert h.node.core.setpoint_nm == pytest.approx([0.2, 0.1])
    sent = []
    for i in range(4):
        h.set_time(1.0 + 0.001 * i)
        msg = sea_state(h.t, (0.01 * i, 0.005 * i))
        sent.append((h.t, RobotState.from_msg(msg)))
        h.publish(Topics.JOINT_STATES, msg)
        assert h.spin_until(lambda n=i + 1: len(out) == n)
    # Each state, as published and at the node clock, went to the core; its command came out,
    # stamped with the state (lockstep).
    updates = spy.of("update")
    assert [c.args[1] for c in updates] == [pytest.approx(t) for t, _ in sent]
    for msg, call, (_, state) in zip(out, updates, sent, strict=True):
        assert np.array_equal(call.args[0].position, state.position)
        assert stamp_to_s(msg.header.stamp) == pytest.approx(state.stamp_s)
        assert same(SeaCommand.from_msg(msg), call.result)
    tracking = sea_cmds(h)[-1]
    assert np.any(tracking.effort != 0.0)  # tracking
    h.set_time(1.004)
    h.publish(Topics.JOINT_STATES, sea_state(h.t, (0.6, 0.0)))  # 0.6 Nm > 0.5 Nm limit
    assert h.spin_until(lambda: h.node.core.fault is not None)
    assert h.spin_until(lambda: any(d.level == Level.ERROR for d in h.diagnostics()))
    assert h.spin_until(lambda: len(out) == 5)
    assert same(sea_cmds(h)[-1], spy.of("update")[-1].result)
    limit = h.node.core.config.limits.torque_limit_nm
    held = np.clip(tracking.effort, -limit, limit)
    assert np.array_equal(sea_cmds(h)[-1].effort, held)  # holding within the limit, not releasing
    assert not h.call("sea_torque_controller/reset_fault").success  # still over the limit
    h.set_time(1.005)
    h.publish(Topics.JOINT_STATES, sea_state(h.t))
    assert h.spin_until(lambda t=h.t: stamp_to_s(out[-1].header.stamp) == t)
    assert h.call("sea_torque_controller/reset_fault").success
    assert h.node.core.fault is None
    assert [c.result[0] for c in spy.of("reset_fault")] == [False, True]


def test_sea_rejects_malformed_setpoint_and_holds_on_silence(make):
    h = make(SeaTorqueControllerNode, [Parameter("setpoint_source", value="topic")])
    spy = h.spy()
    h.listen(Topics.SEA_COMMANDS)
    out = h.received[Topics.SEA_COMMANDS]
    h.connect(Topics.SEA_SETPOINTS, Topics.JOINT_STATES)
    bad = SeaSetpoint(effort=[0.2, 0.1]).to_msg(1.0)
    bad.name = ["j2", "j4"]
    h.publish(Topics.SEA_SETPOINTS, bad)
    assert h.spin_until(lambda: h.node.malformed_count == 1)
    assert spy.of("set_setpoint") == []  # rejected by the node: not a setpoint
    h.publish(Topics.SEA_SETPOINTS, SeaSetpoint(effort=[2.0, 0.1]).to_msg(1.0))  # over the limit
    assert h.spin_until(lambda: h.node.malformed_count == 2)
    (over,) = spy.of("set_setpoint")  # refused by the core, counted by the node
    assert isinstance(over.error, ValueError)
    assert h.node.core.setpoint_nm == pytest.approx([0.0, 0.0])
    h.publish(Topics.JOINT_STATES, sea_state(h.t))
    assert h.spin_until(lambda: len(out) == 1)
    h.set_time(1.2)  # silent for 0.2 s > state_timeout_s 0.05 s
    assert h.spin_until(lambda: len(out) == 2)
    (silent,) = [c for c in spy.of("tick") if c.result is not None]
    assert silent.args == (pytest.approx(1.2),)
    assert same(sea_cmds(h)[-1], silent.result)
    assert np.array_equal(sea_cmds(h)[-1].effort, SeaCommand.from_msg(out[0]).effort)  # held
    assert "silent" in h.node.core.status.safe


def test_sea_schedule_mode_publishes_the_scheduled_setpoints(make):
    h = make(
        SeaTorqueControllerNode,
        [
            Parameter("setpoint_source", value="schedule"),
            Parameter("schedule.mu", value=0.55),
        ],
    )
    h.listen(Topics.SEA_SETPOINTS)
    got = h.received[Topics.SEA_SETPOINTS]

    def scheduled():
        """The statics scheduler called directly on the node's schedule.* parameters."""
        p = h.node.params
        keys = ("diameter_m", "mu", "incline_deg", "roll_deg", "margin", "model")
        return scheduled_setpoints(h.node.robot, *(p[f"schedule.{k}"] for k in keys)).effort

    assert h.spin_until(lambda: len(got) >= 1)  # latched: arrives although published before
    sp = SeaSetpoint.from_msg(got[-1]).effort
    assert sp == pytest.approx(scheduled())
    assert sp == pytest.approx(h.node.core.setpoint_nm)
    assert h.node.set_parameters([Parameter("schedule.mu", value=0.7)])[0].successful
    assert h.spin_until(lambda: len(got) >= 2)
    new = SeaSetpoint.from_msg(got[-1]).effort
    assert h.node.params["schedule.mu"] == 0.7
    assert new == pytest.approx(scheduled()) and new == pytest.approx(h.node.core.setpoint_nm)
    assert new != pytest.approx(sp)  # the change was applied


def test_sea_follows_the_bridges_latch_not_the_request_topic(make):
    """Latched at the bridge, the SEAs hold their torque; a false on e_stop (the attack of
    issue 10) does not resume control, only the bridge's cleared state does."""
    h = make(SeaTorqueControllerNode, [Parameter("setpoint_source", value="topic")])
    spy = h.spy()
    h.listen(Topics.SEA_COMMANDS)
    out = h.received[Topics.SEA_COMMANDS]
    h.connect(Topics.SEA_SETPOINTS, Topics.JOINT_STATES, Topics.E_STOP_STATE)
    h.publish(Topics.JOINT_STATES, sea_state(h.t, (0.3, 0.3)))  # clamped at 0.3 Nm
    assert h.spin_until(lambda: len(out) == 1)
    assert SeaCommand.from_msg(out[0]).effort == pytest.approx([0.3, 0.3])  # holds, no setpoint
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    h.publish(Topics.E_STOP, Bool(data=False))  # (nothing here listens to the request topic)
    h.publish(Topics.SEA_SETPOINTS, SeaSetpoint(effort=[0.0, 0.0]).to_msg(1.0))
    assert h.spin_until(lambda: spy.of("set_e_stop") and spy.of("set_setpoint"))
    for i in range(1, 4):
        h.set_time(1.0 + 0.001 * i)
        h.publish(Topics.JOINT_STATES, sea_state(h.t, (0.3, 0.3)))
        assert h.spin_until(lambda n=i + 1: len(out) == n)
    assert [c.args for c in spy.of("set_e_stop")] == [(True,)]
    assert h.node.core.status.safe == "e-stop latched"
    assert all(SeaCommand.from_msg(m).effort == pytest.approx([0.3, 0.3]) for m in out)
    h.publish(Topics.E_STOP_STATE, Bool(data=False))  # cleared at the bridge
    assert h.spin_until(lambda: len(spy.of("set_e_stop")) == 2)
    assert spy.of("set_e_stop")[-1].args == (False,)


def test_roll_alignment_aborts_on_a_latched_e_stop_and_refuses_targets(make):
    h = make(RollAlignmentNode, [Parameter("pipe_axis", value=[1.0, 0.0, 0.0])])
    h.listen(Topics.ROLL_COMMAND)
    rates = h.received[Topics.ROLL_COMMAND]
    h.connect(Topics.IMU, Topics.ROLL_TARGET, Topics.E_STOP_STATE)
    h.publish(Topics.ROLL_TARGET, Float64(data=math.pi / 2))
    assert h.spin_until(lambda: h.node.core.phase.value == "aligning")
    for i in range(1, 3):
        h.set_time(1.0 + 0.01 * i)
        h.publish(Topics.IMU, imu(h.t, 0.0))
        assert h.spin_until(lambda n=i: len(rates) == n)
    assert rates[-1].data != 0.0  # aligning
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    assert h.spin_until(lambda: h.node.core.phase.value == "aborted")
    assert h.node.core.reason == "e-stop latched"
    assert h.spin_until(lambda: rates[-1].data == 0.0)  # the final 0: roll handed back, held
    h.publish(Topics.ROLL_TARGET, Float64(data=0.3))
    assert h.spin_until(lambda: h.node.malformed_count == 1)
    assert h.node.core.phase.value == "aborted"
    h.publish(Topics.E_STOP_STATE, Bool(data=False))
    assert h.spin_until(lambda: not h.node.e_stop)
    h.publish(Topics.ROLL_TARGET, Float64(data=0.3))  # after the reset: taken
    assert h.spin_until(lambda: h.node.core.phase.value == "aligning")


def test_all_nodes_compose_in_one_executor(ros_context):
    """The bringup's shape: every controller in one process and executor; joy → cmd_body →
    module_commands flows through teleop and module_sync."""
    nodes = [
        cls(context=ros_context, parameter_overrides=SIM_TIME)
        for cls in (TeleopNode, ModuleSyncNode, RollAlignmentNode, SeaTorqueControllerNode)
    ]
    teleop, sync = nodes[0], nodes[1]
    teleop_spy, sync_spy = spy_on(teleop), spy_on(sync)
    h = Harness(ros_context, teleop)
    try:
        for node in nodes[1:]:
            h.executor.add_node(node)
        h.set_time(1.0)
        assert h.spin_until(lambda: sync.get_clock().now().nanoseconds == 10**9)
        h.listen(Topics.MODULE_COMMANDS)
        out = h.received[Topics.MODULE_COMMANDS]
        h.connect(Topics.JOY)
        h.connect(Topics.JOINT_STATES, count=2)  # module_sync and sea_torque_controller
        assert h.spin_until(lambda: sync.count_publishers(Topics.BODY_COMMAND) >= 1)
        for i in range(1, 4):
            h.set_time(1.0 + 0.05 * i)
            h.publish(Topics.JOY, joy(h, 1.0, (4,)))
            assert h.spin_until(lambda n=i: len(sync_spy.of("set_body_command")) == n)
            h.publish(Topics.JOINT_STATES, joint_state(h.t))
            assert h.spin_until(lambda t=h.t: out and stamp_to_s(out[-1].header.stamp) == t)
        # What teleop's core made of the joystick is what module_sync's core was given ...
        driven = [c.result.command for c in teleop_spy.of("update")]
        assert [c.args[0] for c in sync_spy.of("set_body_command")] == driven
        assert driven[-1] != BodyCommand()
        # ... and module_sync published what its core made of that and the joint states.
        assert same(module_cmds(h)[-1], sync_spy.of("update")[-1].result)
        assert np.any(module_cmds(h)[-1].velocity != 0.0)
        names = sorted(n.get_name() for n in nodes)
        assert names == ["module_sync", "roll_alignment", "sea_torque_controller", "teleop"]
    finally:
        h.close()
        for node in nodes[1:]:
            node.destroy_node()


def test_a_callback_publishing_as_ctrl_c_takes_the_context_is_quiet(ros_context):
    """rclpy's signal thread shuts the context down while a callback publishes: that publish's
    RuntimeError is no fault (the executor would log it as FATAL). While the context is up the
    same error propagates."""
    node = ModuleSyncNode(context=ros_context)
    pub = node.create_publisher(Float64, "until_shutdown_probe", 1)
    guarded = node.until_shutdown(lambda msg: pub.publish(msg))
    guarded(Float64(data=1.0))  # the context is up: published

    def broken(_msg):
        raise RuntimeError("a fault")

    with pytest.raises(RuntimeError, match="a fault"):
        node.until_shutdown(broken)(Float64())
    rclpy.shutdown(context=ros_context)
    guarded(Float64(data=2.0))  # "publisher's context is invalid": swallowed
    node.destroy_node()
