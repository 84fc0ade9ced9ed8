"""The bridge node in-process over the real SimBackend (pybullet DIRECT, vertical Ø75 mm pipe).

Every test drives the bridge through the contract topics with a probe node on the same
executor and asserts what the robot physically did (encoder velocities, SEA motor torque) or
what the bridge reported on /diagnostics.
"""

import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from crawler_bridge.node import BridgeNode
from crawler_msgs_py.messages import (
    ContactTruth,
    Diagnostic,
    GroundTruthPose,
    ImuState,
    Level,
    ModuleCommand,
    RobotState,
    stamp_to_s,
)
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, SEA_MOTORS, Topics
from crawler_msgs_py.topics import TOPICS
from crawler_sim_bridge.backend import SimBackend
from fake_backend import FakeBackend

pytestmark = pytest.mark.ros

SPROCKET_RADPS = 4.0  # 0.1 m/s at the 25 mm sprocket
CRAWL = ModuleCommand(
    velocity=[SPROCKET_RADPS if n in DRIVE_JOINTS else 0.0 for n in MODULE_ACTUATORS]
)


class Probe:
    """A node on the bridge's executor: records every contract topic, publishes commands."""

    def __init__(self, context, executor):
        import rclpy

        self.node = rclpy.create_node("probe", context=context)
        executor.add_node(self.node)
        self.msgs: dict[str, list] = {name: [] for name in TOPICS}
        self.on_state = None
        for name, spec in TOPICS.items():
            self.node.create_subscription(
                spec.msg_type, spec.name, lambda m, n=name: self._got(n, m), spec.qos
            )
        self.pubs = {
            name: self.node.create_publisher(TOPICS[name].msg_type, name, TOPICS[name].qos)
            for name in (Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS, Topics.E_STOP)
        }

    def _got(self, name, msg):
        self.msgs[name].append(msg)
        if name == Topics.JOINT_STATES and self.on_state is not None:
            self.on_state(msg)

    def states(self) -> list[RobotState]:
        return [RobotState.from_msg(m) for m in self.msgs[Topics.JOINT_STATES]]

    def statuses(self, part: str) -> list[Diagnostic]:
        return [
            Diagnostic.from_msg(s)
            for arr in self.msgs[Topics.DIAGNOSTICS]
            for s in arr.status
            if s.name == f"omnicrawler/sim_bridge: {part}"
        ]


@pytest.fixture
def rig(ros_context):
    """Factory: (bridge, probe, executor) with the given bridge parameters; torn down after."""
    from rclpy.executors import SingleThreadedExecutor

    made = []

    def make(backend=None, **params):
        executor = SingleThreadedExecutor(context=ros_context)
        probe = Probe(ros_context, executor)
        bridge = BridgeNode(
            backend or SimBackend("vertical_acrylic"),
            node_name="sim_bridge",
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
            paused=True,
        )
        executor.add_node(bridge)
        made.append((bridge, probe, executor))
        spin_until(executor, lambda: bridge.count_subscribers(Topics.JOINT_STATES) >= 1, 5.0)
        return bridge, probe, executor

    yield make
    for bridge, probe, executor in made:
        bridge.shutdown()
        executor.shutdown()
        bridge.destroy_node()
        probe.node.destroy_node()


def spin_until(executor, condition, wall_s: float) -> bool:
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.01)
    return condition()


def last_level(probe: Probe, part: str) -> Level | None:
    statuses = probe.statuses(part)
    return statuses[-1].level if statuses else None


def drive_speed(state: RobotState) -> float:
    return float(np.mean(state.select(DRIVE_JOINTS, "velocity")))


def test_publishes_every_state_topic_with_the_contract_types(rig):
    bridge, probe, executor = rig(real_time_factor=1.0)
    bridge.end_time_s = 0.05
    bridge.paused = False
    assert spin_until(executor, lambda: bridge.now_s() >= 0.05 - 1e-9, 10.0)
    spin_until(executor, lambda: False, 0.1)
    for topic in (
        Topics.CLOCK,
        Topics.JOINT_STATES,
        Topics.IMU,
        Topics.GROUND_TRUTH_POSE,
        Topics.GROUND_TRUTH_CONTACTS,
        Topics.DIAGNOSTICS,
        Topics.ROBOT_DESCRIPTION,
    ):
        assert probe.msgs[topic], f"nothing on {topic}"
        assert all(isinstance(m, TOPICS[topic].msg_type) for m in probe.msgs[topic])
    states = probe.states()  # from_msg accepts them: every joint, finite
    stamps = np.array([s.stamp_s for s in states])
    # Paced: one state per cycle of 1/publish_rate_hz, and a subscriber on the same executor
    # gets every one of them.
    assert np.allclose(stamps, np.arange(51) * 1e-3, atol=1e-6)
    clocks = [stamp_to_s(m.clock) for m in probe.msgs[Topics.CLOCK]]
    assert clocks[-1] == pytest.approx(stamps[-1])
    ImuState.from_msg(probe.msgs[Topics.IMU][-1])
    pose = GroundTruthPose.from_msg(probe.msgs[Topics.GROUND_TRUTH_POSE][-1])
    contacts = ContactTruth.from_msg(probe.msgs[Topics.GROUND_TRUTH_CONTACTS][-1])
    assert contacts.normal_force_n.min() > 0.0  # clamped in the pipe
    assert np.hypot(*pose.position[:2]) < 0.0375  # inside the Ø75 mm pipe
    assert "<robot" in probe.msgs[Topics.ROBOT_DESCRIPTION][0].data
    parts = {Diagnostic.from_msg(s).name for s in probe.msgs[Topics.DIAGNOSTICS][0].status}
    assert {"omnicrawler/sim_bridge: watchdog", "omnicrawler/sim_bridge: loop"} <= parts
    assert any(p.startswith("omnicrawler/sim_backend") for p in parts)


def test_watchdog_zeroes_the_drives_command_timeout_after_the_last_command(rig):
    # Lockstep until the commands stop, then (after lockstep_timeout_s) free-running: the
    # bridge receives each command at the sim time of the state it answers.
    bridge, probe, executor = rig(
        mode="lockstep", lockstep_timeout_s=0.05, real_time_factor=0.0, command_timeout_s=0.2
    )
    last_command_s = 0.3
    sent = []

    def answer(msg):
        t = stamp_to_s(msg.header.stamp)
        if t < last_command_s:
            probe.pubs[Topics.MODULE_COMMANDS].publish(CRAWL.to_msg(t))
            sent.append(t)

    probe.on_state = answer
    bridge.end_time_s = 0.8
    bridge.paused = False
    assert spin_until(executor, lambda: bridge.now_s() >= 0.8 - 1e-9, 30.0)
    spin_until(executor, lambda: False, 0.1)
    states = probe.states()
    t = np.array([s.stamp_s for s in states])
    speed = np.array([drive_speed(s) for s in states])
    moving = (t > 0.2) & (t < last_command_s - 0.01)
    assert speed[moving].min() > 0.75 * SPROCKET_RADPS  # the commands drove the chains
    # The watchdog trips command_timeout_s after the last command: the first cycle starting
    # later than that actuates zero, and the WARN goes out at its end (two 1 ms cycles).
    trips = [
        stamp_to_s(arr.header.stamp)
        for arr in probe.msgs[Topics.DIAGNOSTICS]
        for st in arr.status
        if st.name.endswith("watchdog") and Diagnostic.from_msg(st).level is Level.WARN
    ]
    assert sent[-1] == pytest.approx(last_command_s - 1e-3)
    assert sent[-1] + 0.2 < trips[0] <= sent[-1] + 0.2 + 2e-3 + 1e-9
    # ... and the drives then stop.
    assert speed[t > trips[0] + 0.1].max() < 0.5 * SPROCKET_RADPS
    assert abs(speed[t > 0.7]).max() < 0.5
    watchdog = probe.statuses("watchdog")
    assert watchdog[0].level is Level.OK
    assert "module_commands" in next(d for d in watchdog if d.level is Level.WARN).message
    assert watchdog[-1].values["module_commands.timeouts"] == "1"


def test_e_stop_holds_the_safe_state_until_cleared(rig):
    from std_msgs.msg import Bool

    bridge, probe, executor = rig(real_time_factor=0.0)
    probe.on_state = lambda m: probe.pubs[Topics.MODULE_COMMANDS].publish(
        CRAWL.to_msg(stamp_to_s(m.header.stamp))
    )
    bridge.end_time_s = 0.25
    bridge.paused = False
    assert spin_until(executor, lambda: bridge.now_s() >= 0.25 - 1e-9, 20.0)
    before = probe.states()[-1]
    assert drive_speed(before) > 0.75 * SPROCKET_RADPS
    assert before.select(SEA_MOTORS, "effort").min() > 0.1  # SEAs hold their preload

    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: last_level(probe, "safety") is Level.ERROR, 5.0)
    n = len(probe.msgs[Topics.JOINT_STATES])
    bridge.end_time_s = 0.45  # commands keep coming: the e-stop must win
    assert spin_until(executor, lambda: bridge.now_s() >= 0.45 - 1e-9, 20.0)
    spin_until(executor, lambda: False, 0.05)
    during = probe.states()[n:]
    tail = [s for s in during if s.stamp_s > 0.35]
    # Drives commanded to zero speed (the chains may still be dragged as the unclamped robot
    # slides), SEA motors without torque.
    assert max(drive_speed(s) for s in tail) < 0.25 * SPROCKET_RADPS
    assert max(abs(s.select(SEA_MOTORS, "effort")).max() for s in tail) < 1e-9

    probe.pubs[Topics.E_STOP].publish(Bool(data=False))
    assert spin_until(executor, lambda: last_level(probe, "safety") is Level.OK, 5.0)
    bridge.end_time_s = 0.65
    assert spin_until(executor, lambda: bridge.now_s() >= 0.65 - 1e-9, 20.0)
    spin_until(executor, lambda: False, 0.05)
    assert drive_speed(probe.states()[-1]) > 0.5 * SPROCKET_RADPS  # fresh commands move it


class HookedSim(SimBackend):
    """Records the bridge's calls of the Backend safety hooks; fails on request."""

    def __init__(self, fail: bool = False) -> None:
        super().__init__("vertical_acrylic")
        self.calls: list[tuple[str, bool]] = []
        self.fail = fail

    def set_e_stop(self, latched: bool) -> None:
        self.calls.append(("e_stop", latched))
        if self.fail:
            raise RuntimeError("bus gone")

    def set_enabled(self, enabled: bool) -> None:
        self.calls.append(("enabled", enabled))


@pytest.mark.parametrize("fail", [False, True])
def test_e_stop_and_enable_reach_the_backend_hooks(rig, fail):
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool

    from crawler_msgs_py.names import Services

    backend = HookedSim(fail=fail)
    bridge, probe, executor = rig(backend=backend)
    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: backend.calls, 5.0)
    client = probe.node.create_client(SetBool, Services.ENABLE)
    future = client.call_async(SetBool.Request(data=False))
    assert spin_until(executor, future.done, 5.0) and future.result().success
    assert backend.calls == [("e_stop", True), ("enabled", False)]
    assert bridge.diagnostics()[1].level is Level.ERROR  # the gate latched it either way
    loop = next(d for d in bridge.diagnostics() if d.name.endswith("loop"))
    assert loop.values["backend_errors"] == ("1" if fail else "0")


@pytest.mark.parametrize(
    "bad",
    [
        {"name": ["m1_drive_left"], "velocity": [1.0]},  # missing joints
        {"name": list(MODULE_ACTUATORS), "velocity": [float("nan")] * 9},
        {"name": list(MODULE_ACTUATORS), "velocity": [1.0] * 8},  # wrong length
    ],
)
def test_malformed_commands_are_ignored_and_counted(rig, bad):
    from sensor_msgs.msg import JointState

    bridge, probe, executor = rig(real_time_factor=0.0, diagnostics_rate_hz=10.0)
    bridge.end_time_s = 0.1
    bridge.paused = False
    probe.pubs[Topics.MODULE_COMMANDS].publish(JointState(**bad))
    assert spin_until(
        executor,
        lambda: any(d.level is Level.WARN for d in probe.statuses("inputs")),
        5.0,
    )
    assert spin_until(executor, lambda: bridge.now_s() >= 0.1 - 1e-9, 10.0)
    spin_until(executor, lambda: False, 0.15)
    inputs = probe.statuses("inputs")
    assert inputs[-1].values["module_commands.malformed"] == "1"
    assert inputs[-1].level is Level.OK  # a one-off: back to OK at the next report
    assert probe.statuses("watchdog")[-1].values["module_commands.status"] == "idle"


def test_lockstep_steps_only_on_answers_and_falls_back_after_the_timeout(rig):
    bridge, probe, executor = rig(mode="lockstep", real_time_factor=0.0, lockstep_timeout_s=0.4)
    answers = []

    def answer(msg):
        t = stamp_to_s(msg.header.stamp)
        if probe.answering and t < 0.05 - 1e-9:
            answers.append(t)
            probe.pubs[Topics.MODULE_COMMANDS].publish(CRAWL.to_msg(t))

    probe.answering = False
    probe.on_state = answer
    bridge.paused = False
    spin_until(executor, lambda: False, 0.2)  # no answers yet: no step
    assert bridge.now_s() == 0.0 and bridge.cycles == 0
    assert probe.msgs[Topics.JOINT_STATES]
    probe.answering = True
    answer(probe.msgs[Topics.JOINT_STATES][-1])  # answer the state that is waiting
    assert spin_until(executor, lambda: bridge.now_s() >= 0.05 - 1e-9, 10.0)
    wall = time.monotonic()
    # One step per answer, none without: the answers stop at t = 0.049 s.
    spin_until(executor, lambda: False, 0.2)
    assert bridge.now_s() == pytest.approx(0.05) and bridge.cycles == 50 == len(answers)
    assert bridge.lockstep_stalls == 0
    # The fallback fires after lockstep_timeout_s of wall time and the bridge runs on.
    assert spin_until(executor, lambda: bridge.lockstep_stalls == 1, 5.0)
    assert time.monotonic() - wall >= 0.4 - 0.05
    assert spin_until(executor, lambda: bridge.now_s() > 0.1, 10.0)
    assert bridge.lockstep_stalls == 1  # the silent stream is not awaited again
    assert spin_until(
        executor,
        lambda: any(
            d.level is Level.WARN and "module_commands" in d.message for d in probe.statuses("loop")
        ),
        5.0,
    )


def test_runtime_parameters_are_validated(rig):
    bridge, _probe, _executor = rig()
    rejected = [
        Parameter("command_timeout_s", value=-1.0),
        Parameter("mode", value="fast"),
        Parameter("lockstep_topics", value=["joint_states"]),
        Parameter("publish_rate_hz", value=500.0),  # read-only
    ]
    for param in rejected:
        assert not bridge.set_parameters([param])[0].successful, param.name
    assert bridge.get_parameter("command_timeout_s").value == 0.2
    assert bridge.set_parameters([Parameter("command_timeout_s", value=0.5)])[0].successful
    assert bridge.params["command_timeout_s"] == 0.5


def _bridge_specs():
    from crawler_bridge.node import BACKEND_SPEC, BRIDGE_SPECS
    from crawler_hw_bridge.backend import can_specs
    from crawler_sim_bridge.plugin import SIM_SPECS

    return (BACKEND_SPEC, *BRIDGE_SPECS, *SIM_SPECS, *can_specs())


def test_yaml_holds_every_parameter_at_its_default():
    from crawler_model.config import load_yaml

    values = load_yaml("bridge.yaml")["bridge"]["ros__parameters"]
    assert values == {s.name: s.default for s in _bridge_specs()}


def test_interfaces_doc_lists_every_parameter():
    doc = (Path(__file__).parents[1] / "docs" / "interfaces.md").read_text()
    section = doc.split("## Node: bridge\n", 1)[1].split("\n## ", 1)[0]
    assert [s.name for s in _bridge_specs() if f"`{s.name}`" not in section] == []


def test_the_backend_parameter_picks_the_registered_backend(ros_context):
    from crawler_model.config import config_dir
    from crawler_sim_bridge.backend import SimBackend

    yaml_args = ["--ros-args", "--params-file", str(config_dir() / "bridge.yaml")]
    node = BridgeNode(context=ros_context, cli_args=[*yaml_args, "-p", "scenario:=horizontal"])
    try:
        assert isinstance(node.backend, SimBackend)
        assert node.params["scenario"] == "horizontal" and node.params["mode"] == "free_run"
        assert node.backend.scenario.name == "horizontal"
        assert not node.has_parameter("interface")  # only the chosen backend's parameters
        assert not node.set_parameters([Parameter("backend", value="can")])[0].successful
    finally:
        node.shutdown()
        node.destroy_node()
    with pytest.raises(ValueError, match="gazebo"):
        BridgeNode(context=ros_context, cli_args=[*yaml_args, "-p", "backend:=gazebo"])


def test_a_backend_that_fails_to_start_is_stopped(ros_context):
    class Broken(FakeBackend):
        def start(self):
            raise OSError("no bus")

    backend = Broken()
    with pytest.raises(OSError, match="no bus"):
        BridgeNode(backend, context=ros_context)
    assert backend.stopped


def test_snapshot_service_renders_a_png(ros_context, tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from crawler_msgs_py.names import Services

    node = BridgeNode(
        context=ros_context,
        parameter_overrides=[Parameter("snapshot_dir", value=str(tmp_path))],
        paused=True,
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    client = node.create_client(Trigger, Services.SNAPSHOT)
    try:
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 30.0)
        response = future.result()
        assert response.success, response.message
        png = tmp_path / Path(response.message).name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    finally:
        executor.shutdown()
        node.shutdown()
        node.destroy_node()
