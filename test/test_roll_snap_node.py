"""The roll snap in process: roll_alignment's ``roll_alignment/snap`` service aligns to the
nearest multiple of ``snap_step_rad`` from the newest IMU sample (refused while e-stopped or
without a fresh one), and teleop's ``roll_snap_button`` asks for it (a fake roll_alignment
here), cancelling it at the end of driving unless roll_alignment reported it over."""

import math

import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.teleop_node import TeleopNode
from crawler_msgs_py.names import Services, Topics
from test_control_nodes import SIM_TIME, Harness, imu, joy, make  # noqa: F401 (fixture)

pytestmark = pytest.mark.ros

DEADMAN, SNAP = 4, 2  # teleop_xbox.yaml: LB, X


def test_the_snap_aligns_to_the_nearest_quarter_turn(make):  # noqa: F811
    # pipe_axis the start pipe's (a run's vertical rise); the robot is in a horizontal pipe now
    h = make(RollAlignmentNode, [Parameter("pipe_axis", value=[0.0, 0.0, 1.0])])
    h.listen(Topics.ROLL_STATE, Topics.ROLL_COMMAND)
    h.connect(Topics.IMU, Topics.E_STOP_STATE)
    refused = h.call(Services.ROLL_SNAP)  # no IMU sample yet
    assert not refused.success and "no fresh imu" in refused.message
    h.publish(Topics.IMU, imu(h.t, math.radians(-81.5)))
    assert h.spin_until(lambda: h.node._imu is not None)
    response = h.call(Services.ROLL_SNAP)
    assert response.success and "-90.0°" in response.message and "-81.5°" in response.message
    assert h.node.core.target_rad == pytest.approx(-math.pi / 2)
    assert h.spin_until(
        lambda: [m.data for m in h.received[Topics.ROLL_STATE]][-1:] == ["aligning"]
    )
    rates = h.received[Topics.ROLL_COMMAND]
    for i in (1, 2):  # the first sample starts the alignment at rest, the second moves it
        h.set_time(1.0 + 0.01 * i)
        h.publish(Topics.IMU, imu(h.t, math.radians(-81.5)))
        assert h.spin_until(lambda n=i: len(rates) == n)
    assert rates[-1].data < 0.0  # toward -90° about the pipe it is in, not aborted
    assert h.node.core.phase.value == "aligning"
    h.set_time(1.5)  # the sample is 0.5 s old: stale
    stale = h.call(Services.ROLL_SNAP)
    assert not stale.success and "no fresh imu" in stale.message
    h.publish(Topics.IMU, imu(h.t, 0.2))
    assert h.spin_until(lambda: h.node._imu.stamp_s == pytest.approx(1.5))
    h.publish(Topics.E_STOP_STATE, Bool(data=True))
    assert h.spin_until(lambda: h.node.e_stop)
    latched = h.call(Services.ROLL_SNAP)
    assert not latched.success and "e-stop" in latched.message
    assert h.node.core.phase.value == "aborted"  # the e-stop ended the alignment; nothing new


class FakeRollAlignment:
    """roll_alignment's snap and cancel: records each call, answers ``success``."""

    def __init__(self, h, success=True):
        self.calls, self.success = [], success
        for name in (Services.ROLL_SNAP, Services.ROLL_CANCEL):
            h.probe.create_service(Trigger, name, lambda req, resp, n=name: self._serve(n, resp))

    def _serve(self, name, response):
        self.calls.append(name.rsplit("/", 1)[-1])
        response.success, response.message = self.success, "fake"
        return response


@pytest.fixture
def teleop(make):  # noqa: F811
    h = make(TeleopNode)
    h.listen(Topics.BODY_COMMAND)
    h.connect(Topics.JOY)
    return h


def send(h, t, pressed):
    h.set_time(t)
    n = len(h.received[Topics.BODY_COMMAND])
    h.publish(Topics.JOY, joy(h, 0.0, pressed))
    if DEADMAN in pressed:  # driving: a command per sample
        assert h.spin_until(lambda: len(h.received[Topics.BODY_COMMAND]) > n)


def test_the_press_asks_and_releasing_the_deadman_cancels(teleop):
    h, roll = teleop, FakeRollAlignment(teleop)
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, SNAP))
    assert h.spin_until(lambda: roll.calls == ["snap"])
    assert h.node.diagnostics()[0].values["roll_snap"] == "aligning"
    send(h, 1.15, ())  # the deadman released: the robot holds, and so does the roll
    assert h.spin_until(lambda: roll.calls == ["snap", "cancel"])
    assert h.node.diagnostics()[0].values["roll_snap"] == "off"


def test_a_snap_reported_over_is_not_cancelled(teleop):
    h, roll = teleop, FakeRollAlignment(teleop)
    h.connect(Topics.ROLL_STATE)
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, SNAP))
    assert h.spin_until(lambda: roll.calls == ["snap"] and h.node.core._s.snap.pending == 0)
    h.publish(Topics.ROLL_STATE, String(data="done"))
    assert h.spin_until(lambda: not h.node.core.roll_snap)
    send(h, 1.15, ())
    h.spin_until(lambda: False, timeout_s=0.3)
    assert roll.calls == ["snap"]


def test_a_refused_or_missing_snap_drives_on(teleop):
    h = teleop
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, SNAP))  # no roll_alignment: not available
    assert not h.node.core.roll_snap
    roll = FakeRollAlignment(h, success=False)  # e.g. no fresh IMU sample
    send(h, 1.15, (DEADMAN,))
    send(h, 1.2, (DEADMAN, SNAP))
    assert h.spin_until(lambda: roll.calls == ["snap"] and not h.node.core.roll_snap)
    send(h, 1.25, (DEADMAN,))  # still driving
    send(h, 1.3, ())
    h.spin_until(lambda: False, timeout_s=0.3)
    assert roll.calls == ["snap"]  # nothing of teleop's to cancel
