"""teleop's branch release and roll snap buttons in process. The branch release's press asks
``<sea_controller_node>/branch_release`` (a fake sea_torque_controller here) for true, the end of
driving for false; the roll snap's press asks ``roll_alignment/snap`` (a fake roll_alignment),
the end of driving ``roll_alignment/cancel`` unless roll_alignment reported the alignment over.
A refused or missing service is logged and teleop drives on."""

import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from crawler_control.teleop_node import TeleopNode
from crawler_msgs_py.names import Services, Topics
from test_control_nodes import SIM_TIME, Harness, joy

pytestmark = pytest.mark.ros

DEADMAN, BRANCH, SNAP = 4, 0, 2  # teleop_xbox.yaml: LB, A, X


class FakeSea:
    """sea_torque_controller's ~/branch_release: records each request, answers ``success``."""

    def __init__(self, h, success=True):
        self.calls, self.success = [], success
        h.probe.create_service(SetBool, "sea_torque_controller/branch_release", self._serve)

    def _serve(self, request, response):
        self.calls.append(request.data)
        response.success, response.message = self.success, "fake"
        return response


@pytest.fixture
def make(ros_context):
    made = []

    def build(**params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        h = Harness(
            ros_context,
            TeleopNode(context=ros_context, parameter_overrides=[*SIM_TIME, *overrides]),
        )
        made.append(h)
        h.set_time(1.0)
        h.listen(Topics.BODY_COMMAND)
        h.connect(Topics.JOY)
        return h

    yield build
    for h in made:
        h.close()


def send(h, t, pressed):
    h.set_time(t)
    n = len(h.received[Topics.BODY_COMMAND])
    h.publish(Topics.JOY, joy(h, 0.0, pressed))
    if DEADMAN in pressed:  # driving: a command per sample
        assert h.spin_until(lambda: len(h.received[Topics.BODY_COMMAND]) > n)


def test_the_press_arms_and_releasing_the_deadman_ends_it(make):
    h = make()
    sea = FakeSea(h)
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, BRANCH))
    assert h.spin_until(lambda: sea.calls == [True])
    assert h.node.diagnostics()[0].values["branch_release"] == "asked"
    send(h, 1.15, (DEADMAN,))
    send(h, 1.2, ())  # the deadman released: the one zero, and the end of the release
    assert h.spin_until(lambda: sea.calls == [True, False])
    assert h.node.diagnostics()[0].values["branch_release"] == "off"


def test_a_refused_arm_is_never_ended(make):
    h = make()
    sea = FakeSea(h, success=False)  # e.g. a climbing pipe
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, BRANCH))
    assert h.spin_until(lambda: sea.calls == [True] and not h.node.core.branch_release)
    send(h, 1.15, (DEADMAN,))  # still driving
    send(h, 1.2, ())
    h.spin_until(lambda: False, timeout_s=0.3)
    assert sea.calls == [True]


def test_the_service_of_the_named_node_and_none_there_drives_on(make):
    h = make(sea_controller_node="other_sea")
    sea = FakeSea(h)  # at the default name: not the one asked
    assert h.node._release.srv_name == "other_sea/branch_release"  # relative
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, BRANCH))
    assert not h.node.core.branch_release  # not available: nothing of teleop's to end
    send(h, 1.15, (DEADMAN,))  # driving goes on
    send(h, 1.2, ())
    h.spin_until(lambda: False, timeout_s=0.3)
    assert sea.calls == []
    assert h.node.get_parameter("sea_controller_node").value == "other_sea"
    (result,) = h.node.set_parameters([Parameter("sea_controller_node", value="sea")])
    assert not result.successful  # read-only: the client is made at start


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


def test_the_press_asks_and_releasing_the_deadman_cancels(make):
    h = make()
    roll = FakeRollAlignment(h)
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, SNAP))
    assert h.spin_until(lambda: roll.calls == ["snap"])
    assert h.node.diagnostics()[0].values["roll_snap"] == "aligning"
    send(h, 1.15, ())  # the deadman released: the robot holds, and so does the roll
    assert h.spin_until(lambda: roll.calls == ["snap", "cancel"])
    assert h.node.diagnostics()[0].values["roll_snap"] == "off"


def test_a_snap_reported_over_is_not_cancelled(make):
    h = make()
    roll = FakeRollAlignment(h)
    h.connect(Topics.ROLL_STATE)
    send(h, 1.05, (DEADMAN,))
    send(h, 1.1, (DEADMAN, SNAP))
    assert h.spin_until(lambda: roll.calls == ["snap"] and h.node.core._s.snap.pending == 0)
    h.publish(Topics.ROLL_STATE, String(data="done"))
    assert h.spin_until(lambda: not h.node.core.roll_snap)
    send(h, 1.15, ())
    h.spin_until(lambda: False, timeout_s=0.3)
    assert roll.calls == ["snap"]


def test_a_refused_or_missing_snap_drives_on(make):
    h = make()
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
