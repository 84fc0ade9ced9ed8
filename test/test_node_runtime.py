"""`spin_node` in a process of its own: the EventsExecutor spins the node; Ctrl-C (once or twice,
at any moment), a shutdown from inside, bad parameters and a failing start each end the process
with its exit code and nothing logged as an error."""

import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.multiprocess]

NODE = """
import sys, time
import rclpy
from rclpy.node import Node
from crawler_control.node_runtime import spin_node

class Busy(Node):
    '''A 1 kHz timer doing Python work, so that a signal arrives while a callback runs.'''

    def __init__(self, stop_after=None):
        super().__init__("runtime_probe")
        self.ticks = 0
        self.stop_after = stop_after
        self.create_timer(0.001, self.tick)

    def tick(self):
        self.ticks += 1
        if self.ticks == 1:
            print("spinning", type(self.executor).__name__, flush=True)
        sum(i * i for i in range(200))
        if self.ticks == self.stop_after:
            rclpy.shutdown()  # the context shut down from elsewhere than a signal

    def shutdown(self):
        print("safe state", flush=True)

def slow():
    print("building", flush=True)
    time.sleep(30)

def bad():
    raise ValueError("parameter 'rate_hz' must be > 0")

def broken():
    raise OSError("no such interface")

make = {"busy": Busy, "stops": lambda: Busy(stop_after=50), "slow": slow, "bad": bad,
        "broken": broken}[sys.argv[1]]
sys.exit(spin_node(make, ["probe"]))
"""


def _start(kind: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", NODE, kind],
        env=dict(os.environ),  # conftest: loopback discovery and this run's ROS_DOMAIN_ID
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(child: subprocess.Popen) -> tuple[str, str]:
    try:
        return child.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        child.kill()
        return child.communicate()


def _assert_quiet(err: str) -> None:
    for word in ("Traceback", "KeyboardInterrupt", "ERROR", "Exception"):
        assert word not in err, err[-1500:]


# (s after the first callback, s between the two SIGINTs or None for one)
TIMINGS = [(0.0, None), (0.0, 0.0), (0.002, 0.001), (0.05, None), (0.05, 0.005), (0.3, 0.02)]


@pytest.mark.parametrize(("delay_s", "gap_s"), TIMINGS)
def test_ctrl_c_while_spinning_runs_the_safe_state_and_exits_0_quietly(delay_s, gap_s):
    child = _start("busy")
    first = child.stdout.readline()
    assert first.split() == ["spinning", "EventsExecutor"], first + _finish(child)[1]
    time.sleep(delay_s)
    child.send_signal(signal.SIGINT)
    if gap_s is not None:
        time.sleep(gap_s)
        child.send_signal(signal.SIGINT)
    out, err = _finish(child)
    assert child.returncode == 0, err[-1500:]
    assert "safe state" in out
    _assert_quiet(err)


def test_the_context_shut_down_from_elsewhere_ends_the_spin_cleanly():
    child = _start("stops")
    out, err = _finish(child)
    assert child.returncode == 0, err[-1500:]
    assert "safe state" in out
    _assert_quiet(err)


def test_ctrl_c_while_the_node_is_built_exits_0_quietly_before_it_spins():
    child = _start("slow")
    assert child.stdout.readline().strip() == "building"
    child.send_signal(signal.SIGINT)
    out, err = _finish(child)
    assert child.returncode == 0, err[-1500:]
    assert err == "" and "spinning" not in out


@pytest.mark.parametrize(
    ("kind", "code", "line"),
    [
        ("bad", 2, "error: parameter 'rate_hz' must be > 0\n"),
        ("broken", 1, "error: no such interface\n"),
    ],
)
def test_a_failing_start_is_one_line_and_its_exit_code(kind, code, line):
    child = _start(kind)
    _out, err = _finish(child)
    assert (child.returncode, err) == (code, line)
