"""Test-wide settings: DDS stays on loopback and every run gets its own ROS domain."""

import os

# Must be set before rclpy is imported anywhere in the session.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest


@pytest.fixture
def ros_context():
    """An initialised rclpy context of its own, shut down after the test."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def interrupt(child, timeout_s: float = 15.0) -> tuple[bytes, bytes]:
    """Ctrl-C a spawned ROS process and reap it (killed if it ignores SIGINT); (stdout, stderr)."""
    import signal
    import subprocess

    child.send_signal(signal.SIGINT)
    try:
        out, err = child.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        child.kill()
        out, err = child.communicate()
    return out or b"", err or b""
