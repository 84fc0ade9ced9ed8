"""The bridge node over the real SimBackend (pybullet DIRECT, vertical Ø75 mm pipe): only what
needs the physics.

What the bridge writes and publishes (gating, watchdog, e-stop, lockstep, diagnostics) is tested
over a FakeBackend in test_bridge_node.py; here the robot must really move when commanded over
the contract topics and really stop in the safe state, the sim's sample must reach every topic,
the ``backend`` parameter must build the sim from the registry, and the snapshot service must
render a picture.
"""

from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from crawler_bridge.node import BridgeNode
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import ImuState, ModuleCommand, RobotState, stamp_to_s
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, SEA_MOTORS, Topics
from crawler_sim_bridge.backend import SimBackend
from fake_backend import BridgeRig, spin_until

pytestmark = pytest.mark.ros

SPROCKET_RADPS = 4.0  # 0.1 m/s at the 25 mm sprocket
CRAWL = ModuleCommand(
    velocity=[SPROCKET_RADPS if n in DRIVE_JOINTS else 0.0 for n in MODULE_ACTUATORS]
)


@pytest.fixture
def rig(ros_context):
    """Factory: (bridge, probe, executor) over a fresh SimBackend, armed by the module stream
    alone (the one the probe commands), time running before that; torn down after."""
    rigs = BridgeRig(ros_context)

    def make(**params):
        params.setdefault("arm_streams", [Topics.MODULE_COMMANDS])
        params.setdefault("wait_for_controllers", False)  # (time runs before any command)
        return rigs.make(SimBackend("vertical_acrylic"), **params)

    yield make
    rigs.close()


def run_to(bridge, probe, executor, t_s: float) -> None:
    """Step to backend time ``t_s``, then let the probe take the last states."""
    bridge.end_time_s = t_s
    bridge.paused = False
    assert spin_until(executor, lambda: bridge.now_s() >= t_s - 1e-9, 20.0)
    states = probe.msgs[Topics.JOINT_STATES]
    spin_until(executor, lambda: stamp_to_s(states[-1].header.stamp) >= t_s - 1e-9, 1.0)


def drive_speed(state: RobotState) -> float:
    return float(np.mean(state.select(DRIVE_JOINTS, "velocity")))


def test_the_sim_fills_every_state_topic(rig):
    bridge, probe, executor = rig(real_time_factor=0.0)
    run_to(bridge, probe, executor, 0.05)
    assert spin_until(
        executor,
        lambda: probe.msgs[Topics.GROUND_TRUTH_CONTACTS] and probe.msgs[Topics.ROBOT_DESCRIPTION],
        5.0,
    )
    RobotState.from_msg(probe.msgs[Topics.JOINT_STATES][-1])  # every joint, finite
    ImuState.from_msg(probe.msgs[Topics.IMU][-1])
    pose = GroundTruthPose.from_msg(probe.msgs[Topics.GROUND_TRUTH_POSE][-1])
    contacts = ContactTruth.from_msg(probe.msgs[Topics.GROUND_TRUTH_CONTACTS][-1])
    assert contacts.normal_force_n.min() > 0.0  # clamped in the pipe
    assert np.hypot(*pose.position[:2]) < 0.0375  # inside the Ø75 mm pipe
    assert "<robot" in probe.msgs[Topics.ROBOT_DESCRIPTION][0].data
    parts = {Diagnostic.from_msg(s).name for s in probe.msgs[Topics.DIAGNOSTICS][0].status}
    assert any(p.startswith("omnicrawler/sim_backend") for p in parts)


def test_commands_move_the_robot_and_the_safe_state_stops_it(rig):
    """Over the contract topics: commanded, the chains turn; when the commands stop, the
    watchdog stops the drives; commanded again, they turn again; e-stopped, the robot is held
    (drives at zero speed, the SEAs clamping) and does not slide; cleared (the named reset),
    fresh commands move the robot again."""
    from std_msgs.msg import Bool

    bridge, probe, executor = rig(real_time_factor=0.0, command_timeout_s=0.1)
    sent = []

    def answer(msg):
        t = stamp_to_s(msg.header.stamp)
        if probe.answering:
            probe.pubs[Topics.MODULE_COMMANDS].publish(CRAWL.to_msg(t))
            sent.append(t)

    probe.answering = True
    probe.on_state = answer

    def states_after(t_s):
        return [s for s in probe.states() if s.stamp_s > t_s]

    run_to(bridge, probe, executor, 0.25)
    before = probe.states()[-1]
    assert drive_speed(before) > 0.75 * SPROCKET_RADPS  # the commands drive the chains
    assert before.select(SEA_MOTORS, "effort").min() > 0.1  # SEAs hold their preload

    probe.answering = False  # the commands stop: the watchdog holds the drives ...
    trip_s = sent[-1] + 0.1
    run_to(bridge, probe, executor, trip_s + 0.25)
    assert max(drive_speed(s) for s in states_after(trip_s + 0.1)) < 0.5 * SPROCKET_RADPS
    assert max(abs(drive_speed(s)) for s in states_after(trip_s + 0.2)) < 0.5

    probe.answering = True  # ... until commands come again
    run_to(bridge, probe, executor, trip_s + 0.5)
    assert drive_speed(probe.states()[-1]) > 0.75 * SPROCKET_RADPS

    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.ERROR, 5.0)
    latched_s = bridge.now_s()
    n_truth = len(probe.msgs[Topics.GROUND_TRUTH_CONTACTS])
    run_to(bridge, probe, executor, latched_s + 0.15)  # commands keep coming: the e-stop wins
    tail = states_after(latched_s + 0.1)
    # Held: drives at zero speed, the SEA motors keep their clamping torque, the robot stays.
    assert max(abs(drive_speed(s)) for s in tail) < 0.05 * SPROCKET_RADPS
    assert min(s.select(SEA_MOTORS, "effort").min() for s in tail) > 0.1
    truth = probe.msgs[Topics.GROUND_TRUTH_CONTACTS][n_truth + 1 :]  # (sensor QoS: sampled)
    axial = [ContactTruth.from_msg(m).axial_position_m for m in truth]
    assert len(axial) >= 3 and max(axial) - min(axial) < 0.5e-3, axial

    assert probe.reset_e_stop(executor, "test").success
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.OK, 5.0)
    run_to(bridge, probe, executor, bridge.now_s() + 0.2)
    assert drive_speed(probe.states()[-1]) > 0.5 * SPROCKET_RADPS  # fresh commands move it


def test_the_backend_parameter_picks_the_registered_backend(ros_context):
    from crawler_model.config import config_dir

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
