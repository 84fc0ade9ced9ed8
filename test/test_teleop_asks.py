"""Pure tests of teleop's branch release and roll snap buttons (crawler_control.teleop): each
asks another node for something at a press while driving, and the end of driving ends it."""

from dataclasses import dataclass, replace

import pytest

from crawler_msgs_py.messages import BodyCommand
from teleop_driver import BRANCH, CFG, DEADMAN, ESTOP, MINIMAL, SNAP, TURBO, Driver, joy

# -- the branch release and roll snap buttons: asked at a press, ended with driving --------


@dataclass(frozen=True)
class Ask:
    button: int
    field: str  # in TeleopOutput
    standing: str  # JoyTeleop property
    answered: str  # JoyTeleop method
    log: str  # Driver list


ASKS = [
    Ask(BRANCH, "branch_release", "branch_release", "release_answered", "releases"),
    Ask(SNAP, "roll_snap", "roll_snap", "snap_answered", "snaps"),
]


@pytest.fixture(params=ASKS, ids=["branch_release", "roll_snap"])
def ask(request):
    return request.param


def asked(out, ask):
    return getattr(out, ask.field)


def armed_driver(ask):
    """Driving (deadman held, at rest), then the button pressed and released."""
    d = Driver()
    d.send(pressed=(DEADMAN,))
    out = d.send(pressed=(DEADMAN, ask.button))
    assert asked(out, ask) is True and out.command == BodyCommand()  # at rest, still driving
    d.send(pressed=(DEADMAN,))
    assert getattr(d, ask.log) == [True] and getattr(d.core, ask.standing)
    return d


def test_the_button_asks_on_its_press_while_the_deadman_is_held(ask):
    d = armed_driver(ask)
    outs = [asked(d.send(lin=1.0, pressed=(DEADMAN, ask.button)), ask) for _ in range(5)]
    assert outs == [True, None, None, None, None]  # a fresh press, then held or autorepeated
    d.send(lin=1.0, pressed=(DEADMAN, TURBO))
    d.send(lin=1.0, pressed=(DEADMAN, TURBO, ask.button))  # pressed again: asked again
    assert getattr(d, ask.log) == [True, True, True]
    assert d.published[-1] == BodyCommand(0.1, 0.0)  # driving is unchanged by the button


def test_the_two_buttons_are_independent():
    d = armed_driver(ASKS[0])
    assert d.send(pressed=(DEADMAN, SNAP)).roll_snap is True
    out = d.send()
    assert (out.branch_release, out.roll_snap) == (False, False)
    assert d.releases == [True, False] and d.snaps == [True, False]


def test_releasing_the_deadman_ends_it_once(ask):
    d = armed_driver(ask)
    out = d.send(lin=1.0)
    assert out.command == BodyCommand() and asked(out, ask) is False
    for _ in range(3):
        assert asked(d.send(lin=1.0), ask) is None
    assert getattr(d, ask.log) == [True, False] and not getattr(d.core, ask.standing)


@pytest.mark.parametrize("how", ["button", "bridge", "silence", "reconfigure"])
def test_the_e_stop_silence_or_a_reconfiguration_ends_it(how, ask):
    d = armed_driver(ask)
    out = {
        "button": lambda: d.send(pressed=(DEADMAN, ESTOP)),
        "bridge": lambda: d.bridge(True),  # latched by someone else
        "silence": lambda: d.record(d.core.tick(d.t + 0.6)),
        "reconfigure": lambda: d.record(d.core.reconfigure(CFG)),
    }[how]()
    assert out.command == BodyCommand() and asked(out, ask) is False
    assert getattr(d, ask.log) == [True, False]


@pytest.mark.parametrize(
    "sequence",
    [
        ["b", "b"],  # no deadman
        ["b", "db"],  # the deadman comes after: no fresh press with it
        ["de", "d", "db"],  # e-stop latched
    ],
)
def test_nothing_asked_without_driving(sequence, ask):
    d = Driver()
    keys = {"b": ask.button, "d": DEADMAN, "e": ESTOP}
    for step in sequence:
        d.send(pressed=tuple(keys[k] for k in step))
    assert getattr(d, ask.log) == [] and not getattr(d.core, ask.standing)


def test_nothing_asked_until_the_deadman_is_released_after_an_e_stop_clear(ask):
    d = Driver()
    d.send(pressed=(DEADMAN, ESTOP))
    d.bridge(True)
    d.bridge(False)  # cleared, the deadman still held: no driving yet
    d.send(pressed=(DEADMAN, ask.button))
    assert getattr(d, ask.log) == []
    d.send()
    d.send(pressed=(DEADMAN,))
    assert asked(d.send(pressed=(DEADMAN, ask.button)), ask) is True


def test_a_stop_without_teleops_request_ends_nothing():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    assert d.send().command == BodyCommand()
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, ESTOP))
    assert d.releases == [] and d.snaps == []


def test_a_refused_request_is_not_ended_unless_a_newer_one_is_pending(ask):
    d = armed_driver(ask)
    answered = getattr(d.core, ask.answered)
    answered(False)  # refused (e.g. a climbing pipe, no IMU) or no service
    assert not getattr(d.core, ask.standing)
    assert asked(d.send(), ask) is None  # nothing of teleop's to end
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, ask.button))
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, ask.button))  # two asked, neither answered yet
    answered(False)  # the older one refused ...
    assert getattr(d.core, ask.standing)  # ... the newer may still be accepted
    answered(True)
    assert asked(d.send(), ask) is False
    assert getattr(d, ask.log) == [True, True, True, False]


def test_a_clock_reset_forgets_the_release_but_not_the_snap():
    d = armed_driver(ASKS[0])
    d.send(pressed=(DEADMAN, SNAP))
    d.core.snap_answered(True)
    d.core.clock_reset()  # sea_torque_controller ended its release on the same reset
    assert not d.core.branch_release and d.core.roll_snap
    out = d.core.update(joy(0.05), 0.05)
    assert (out.branch_release, out.roll_snap) == (None, False)


@pytest.mark.parametrize("phase", ["done", "cancelled", "aborted: imu silent", "idle"])
def test_the_snap_is_over_when_roll_alignment_says_so(phase):
    d = armed_driver(ASKS[1])
    d.core.snap_answered(True)
    d.core.roll_state("aligning")  # its own start changes nothing
    assert d.core.roll_snap
    d.core.roll_state(phase)
    assert not d.core.roll_snap
    assert d.send().roll_snap is None  # over: the deadman's release cancels nothing


def test_a_state_before_the_answer_does_not_end_the_snap():
    d = armed_driver(ASKS[1])
    d.core.roll_state("done")  # an older alignment's end, seen before the snap was answered
    assert d.core.roll_snap
    d.core.snap_answered(True)
    assert d.send().roll_snap is False


@pytest.mark.parametrize("name", ["branch_release_button", "roll_snap_button"])
def test_the_buttons_count_in_the_buttons_needed(name):
    assert replace(CFG, **{name: 12}).buttons_needed == 13
    assert replace(MINIMAL, **{name: 3}).buttons_needed == 4
