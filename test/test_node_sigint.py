"""Ctrl-C in a terminal reaches a launched node twice: from the terminal (the whole process
group) and from launch, which forwards it. The second SIGINT, arriving while the node puts out
its safe state and tears down, must not end it with a KeyboardInterrupt traceback."""

import os
import signal
import subprocess
import time

import pytest

from commands import executable, interrupt

pytestmark = [pytest.mark.ros, pytest.mark.multiprocess]


@pytest.mark.parametrize("gap_s", [0.0, 0.005, 0.02])
def test_a_node_exits_cleanly_on_two_sigints(gap_s):
    child = subprocess.Popen(
        [*executable("module_sync", "crawler_control.module_sync_node")],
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
    assert b"Traceback" not in err, err[-800:].decode()
