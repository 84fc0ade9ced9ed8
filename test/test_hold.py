"""The safe state holds a climbing robot: through the whole stack in the glossy vertical pipe
(μ 0.55, SEAs clamping), an e-stop mid-climb and controllers that stop publishing leave the
robot where it was (ground-truth drift < 5 mm over 10 s); only a disarm releases it."""

import numpy as np
import pytest
import rclpy
from std_srvs.srv import SetBool

from crawler_bringup.compose import Bringup
from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.plan import RunOptions, plan_run
from crawler_bringup.run import execute
from crawler_model.config import config_dir
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.names import Services

pytestmark = pytest.mark.ros

RATE = {"physics_hz": 240.0, "rate_hz": 240.0}
HOLD_S = 10.0
DRIFT_M = 5e-3


def drift_m(t: np.ndarray, x: np.ndarray, from_s: float) -> float:
    """Largest axial excursion (m) from ``from_s`` on."""
    held = x[t >= from_s]
    assert t[-1] - from_s >= HOLD_S - 0.05
    return float(np.ptp(held))


@pytest.mark.parametrize("backend", ["sim", "can-emulated"])
def test_e_stop_mid_climb_holds_the_robot(backend):
    joy = load_joy_script(config_dir() / "joy_scripts" / "climb_then_e_stop.yaml")  # e-stop: 2 s
    result = execute(
        RunOptions(
            "vertical_glossy", backend=backend, duration_s=2.2 + HOLD_S, joy_script=joy, **RATE
        )
    )
    t, x = np.array(result.monitor.t_s), np.array(result.monitor.axial_m)
    assert x[t <= 2.0][-1] > 0.12  # it was climbing (0.1 m/s from 0.5 s)
    assert drift_m(t, x, 2.2) < DRIFT_M
    assert not result.report["fell"]
    assert any("e-stop latched: holding" in f for f in result.report["faults"])


def test_controllers_that_stop_publishing_leave_the_robot_held_until_disarmed():
    """The module_sync and sea_torque_controller nodes leave the executor (a crash): their last
    commands run on for the bridge's command_timeout_s (0.2 s), then the watchdog holds them;
    the `enable` service then releases."""
    opts = RunOptions("vertical_glossy", speed_mps=0.1, settle_s=0.2, **RATE)
    bringup = Bringup(opts, plan_run(opts))
    try:
        assert bringup.wait_for_discovery()
        assert bringup.run(1.0, lambda _t: None)
        for node in (bringup.module_sync, bringup.sea):
            bringup.executor.remove_node(node)
        crashed_s = bringup.bridge.now_s()
        assert bringup.run(HOLD_S + 0.5, lambda _t: None)
        t, x = np.array(bringup.monitor.t_s), np.array(bringup.monitor.axial_m)
        assert x[t <= crashed_s][-1] > 0.05  # it was climbing
        held_s = crashed_s + bringup.bridge.params["command_timeout_s"] + 0.3  # tripped, braked
        assert drift_m(t, x, held_s) < DRIFT_M
        (watchdog,) = [d for d in bringup.bridge.diagnostics() if d.name.endswith("watchdog")]
        assert watchdog.level is Level.WARN and "holding" in watchdog.message

        # The one explicit release: disarm. The SEAs let go and the robot slides down.
        user = rclpy.create_node("user", context=bringup.context)
        bringup.add(user)
        client = user.create_client(SetBool, Services.ENABLE)
        future = client.call_async(SetBool.Request(data=False))
        bringup.executor.spin_until_future_complete(future, timeout_sec=5.0)
        assert future.result().success
        released_s = bringup.bridge.now_s()
        assert bringup.run(1.0, lambda _t: None)
        t, x = np.array(bringup.monitor.t_s), np.array(bringup.monitor.axial_m)
        assert x[-1] < x[t <= released_s][-1] - 0.05
    finally:
        bringup.close()
