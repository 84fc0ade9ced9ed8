"""Ctrl-C in a terminal reaches a launched node twice: from the terminal (the whole process
group) and from launch, which forwards it. The second SIGINT, arriving while the node puts out
its safe state and tears down, must not end it with a KeyboardInterrupt traceback; nor may
either land in a callback of the node's EventsExecutor (logged there as its error)."""

import os
import signal
import subprocess
import time

import pytest

from commands import executable, interrupt

pytestmark = [pytest.mark.ros, pytest.mark.multiprocess]


NODES = {
    "module_sync": [*executable("module_sync", "crawler_control.module_sync_node")],
    # the heaviest: the simulation steps (no controllers to wait for) and publishes at once
    "bridge": [
        *executable("bridge", "crawler_bridge.main"),
        *("--ros-args", "-p", "wait_for_controllers:=false"),
    ],
}


@pytest.mark.parametrize("gap_s", [0.0, 0.005, 0.02])
@pytest.mark.parametrize("name", sorted(NODES))
def test_a_node_exits_cleanly_on_two_sigints(name, gap_s):
    child = subprocess.Popen(
        NODES[name],
        env=dict(os.environ),  # conftest: loopback discovery and this run's ROS_DOMAIN_ID
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    time.sleep(3.0)  # imported, built and spinning (about 1 s here)
    assert child.poll() is None
    child.send_signal(signal.SIGINT)
    time.sleep(gap_s)
    _out, err = interrupt(child)  # the second SIGINT, then reaped (killed if it hangs)
    assert child.returncode == 0, err[-800:].decode()
    for word in (b"Traceback", b"KeyboardInterrupt", b"ERROR"):
        assert word not in err, err[-800:].decode()
