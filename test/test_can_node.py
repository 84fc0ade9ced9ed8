"""The bridge node on the CAN backends: parameters, e-stop topic and enable service reach the
boards, SIGINT sends the e-stop frame, a CAN error at start is one line and exit code 1."""

import os
import signal
import subprocess
import time
from pathlib import Path

import can
import pytest

from commands import executable
from crawler_hw_bridge.canlog import replay
from crawler_hw_bridge.config import CAN_SPECS, CanConfig
from crawler_hw_bridge.enums import BoardState
from crawler_model.config import node_parameters

ROOT = Path(__file__).parents[1]
BRIDGE = executable("bridge", "crawler_bridge.main")


def test_every_can_parameter_is_in_the_yaml_the_spec_table_and_the_docs():
    yaml_params = node_parameters("bridge.yaml", "bridge")
    specs = {s.name: s for s in CAN_SPECS}
    assert set(specs) == set(CanConfig.__dataclass_fields__)
    docs = (ROOT / "docs" / "interfaces.md").read_text()
    section = docs[docs.index("### Backends `can` and `can-emulated`") :]
    for name, spec in specs.items():
        assert spec.default == yaml_params[name] and spec.description and spec.read_only
        assert f"`{name}`" in section, name
    assert CanConfig.from_params({}).channel == yaml_params["channel"]


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"node_ids": [1, 2, 3]}, "node_ids: expected 5"),
        ({"rx_timeout_s": 0.0}, "rx_timeout_s"),
        ({"reopen_backoff_initial_s": 5.0, "reopen_backoff_max_s": 1.0}, "backoff"),
        ({"bitrate": "fast"}, "bitrate"),
    ],
)
def test_bad_can_parameters_are_refused(params, match):
    with pytest.raises(ValueError, match=match):
        CanConfig.from_params(params)


@pytest.mark.ros
def test_e_stop_topic_and_enable_service_reach_the_boards(ros_context):
    import rclpy
    from diagnostic_msgs.srv import AddDiagnostics
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool

    from crawler_bridge.node import BridgeNode
    from crawler_msgs_py.names import Services, Topics
    from crawler_msgs_py.topics import TOPICS

    node = BridgeNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("backend", value="can-emulated"),
            Parameter("publish_rate_hz", value=200.0),
            Parameter("real_time_factor", value=0.0),
            Parameter("wait_for_controllers", value=False),  # no controllers here: time runs
        ],
    )
    user = rclpy.create_node("user", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(user)
    spy = can.Bus(interface="virtual", channel=node.backend.emulator.channel)
    boards = node.backend.emulator.boards

    def spin_until(condition, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            executor.spin_once(timeout_sec=0.01)
        return False

    try:
        assert node.get_parameter("channel").value.startswith("can")  # declared with defaults
        assert spin_until(lambda: {b.state for b in boards.values()} == {BoardState.ENABLED})
        spec = TOPICS[Topics.E_STOP]
        pub = user.create_publisher(spec.msg_type, spec.name, spec.qos)
        pub.publish(Bool(data=True))

        def saw_stop():
            while (msg := spy.recv(timeout=0.0)) is not None:
                if msg.arbitration_id == 0 and msg.data[0] == 1:
                    return True
            return False

        assert spin_until(saw_stop)
        assert spin_until(lambda: {b.state for b in boards.values()} == {BoardState.ESTOP})
        pub.publish(Bool(data=False))  # clears nothing: the boards stay stopped ...
        spin_until(lambda: False, 0.3)
        assert {b.state for b in boards.values()} == {BoardState.ESTOP}
        reset = user.create_client(AddDiagnostics, Services.RESET_E_STOP)  # ... until the reset
        answer = reset.call_async(AddDiagnostics.Request(load_namespace="test"))
        assert spin_until(answer.done) and answer.result().success
        assert spin_until(lambda: {b.state for b in boards.values()} == {BoardState.ENABLED})
        client = user.create_client(SetBool, Services.ENABLE)
        future = client.call_async(SetBool.Request(data=False))
        assert spin_until(future.done) and future.result().success
        assert spin_until(lambda: {b.state for b in boards.values()} == {BoardState.READY})
        assert node.backend.can.enable_requested is False
    finally:
        spy.shutdown()
        node.shutdown()
        executor.shutdown()
        user.destroy_node()
        node.destroy_node()
    assert {b.state for b in boards.values()} == {BoardState.ESTOP}  # shutdown sent it


def _env() -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


@pytest.mark.ros
@pytest.mark.multiprocess
def test_sigint_sends_the_e_stop_frame_and_exits_cleanly(tmp_path):
    log = tmp_path / "bus.asc"
    proc = subprocess.Popen(
        [
            *BRIDGE,
            "--ros-args",
            "-p",
            "backend:=can-emulated",
            "-p",
            "publish_rate_hz:=200.0",
            "-p",
            f"log_file:={log}",
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30.0
        # the 0.5 s bench start-up logs ~100 kB: wait until the node has been spinning a while
        while time.monotonic() < deadline and (not log.exists() or log.stat().st_size < 300_000):
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert "every board ready" in err  # it was running, not starting
    frames = list(replay(log))
    last = frames[-1].decoded
    assert (last.board, last.kind, last.values["Active"]) == ("Host", "EStop", "STOP")
    assert not frames[-1].message.is_rx


@pytest.mark.ros
@pytest.mark.multiprocess
def test_a_can_error_at_start_is_one_line_and_exit_code_1():
    result = subprocess.run(
        [*BRIDGE, "--ros-args", "-p", "backend:=can", "-p", "interface:=no-such-interface"],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    error_lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert error_lines == [
        'error: cannot open CAN bus: Unknown interface type "no-such-interface" (interface '
        "'no-such-interface', channel 'can0', 1000000 bit/s: the bridge parameters interface, "
        "channel, bitrate)"
    ]
