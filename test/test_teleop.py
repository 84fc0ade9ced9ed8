"""Pure tests of the joystick mapping (crawler_control.teleop): every rule has a case."""

import math
from dataclasses import replace

import pytest

from crawler_control.teleop import EStopRequest, JoySample, JoyTeleop
from crawler_control.teleop_config import TeleopConfig
from crawler_msgs_py.messages import BodyCommand

LATCH, WITHDRAW, RESET = EStopRequest.LATCH, EStopRequest.WITHDRAW, EStopRequest.RESET

# Xbox-like layout: deadman LB=4, turbo RB=5, e-stop B=1, reset Back+Start=6+7, branch release A=0.
CFG = TeleopConfig(
    enable_button=4,
    enable_turbo_button=5,
    axis_linear_x=1,
    scale_linear_x=0.05,
    scale_linear_turbo_x=0.1,
    axis_angular_roll=3,
    scale_angular_roll=0.3,
    scale_angular_turbo_roll=0.6,
    e_stop_button=1,
    reset_e_stop_buttons=(6, 7),
    joy_timeout_s=0.5,
    branch_release_button=0,
    sea_controller_node="sea_torque_controller",
)
DEADMAN, TURBO, ESTOP, BACK, START, BRANCH = 4, 5, 1, 6, 7, 0
#: Only the deadman (button 0) and the crawl axis (0) in use.
MINIMAL = replace(
    CFG,
    enable_button=0,
    enable_turbo_button=-1,
    axis_linear_x=0,
    axis_angular_roll=-1,
    e_stop_button=-1,
    reset_e_stop_buttons=(),
    branch_release_button=-1,
)


def test_the_parameter_defaults_are_the_xbox_layout():
    assert TeleopConfig.from_params() == CFG
    assert TeleopConfig.from_params({"e_stop_button": -1}) == replace(CFG, e_stop_button=-1)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"axis_linear_x": 0}, "axis_linear_x: not a parameter"),
        ({"scale_linear.x": 5.0}, "above the maximum"),
        ({"e_stop_button": 6}, "must not contain"),
        ({"branch_release_button": 4}, "branch_release_button must not be the deadman"),
        ({"branch_release_button": 7}, "branch_release_button must not be"),
        ({"sea_controller_node": 3}, "expected str"),
    ],
)
def test_from_params_refuses_unknown_bad_and_inconsistent_values(values, match):
    with pytest.raises(ValueError, match=match):
        TeleopConfig.from_params(values)


def joy(t, lin=0.0, roll=0.0, pressed=(), n_axes=6, n_buttons=11, stamp=None, value=1):
    axes = [0.0] * n_axes
    if n_axes > 1:
        axes[1] = lin
    if n_axes > 3:
        axes[3] = roll
    buttons = [0] * n_buttons
    for b in pressed:
        buttons[b] = value
    return JoySample(t if stamp is None else stamp, tuple(axes), tuple(buttons))


class Driver:
    """Feeds samples at 20 Hz and records what would be published, asked of the bridge and of
    sea_torque_controller's branch release."""

    def __init__(self, cfg=CFG):
        self.core = JoyTeleop(cfg)
        self.t = 0.0
        self.published = []
        self.requests = []
        self.releases = []

    def record(self, out):
        if out.command is not None:
            self.published.append(out.command)
        if out.request is not None:
            self.requests.append(out.request)
        if out.branch_release is not None:
            self.releases.append(out.branch_release)
        return out

    def send(self, dt=0.05, **kw):
        self.t += dt
        return self.record(self.core.update(joy(self.t, **kw), self.t))

    def bridge(self, latched):
        """The bridge reports its latch on e_stop_state."""
        return self.record(self.core.bridge_state(latched))


@pytest.mark.parametrize(
    ("lin", "roll", "pressed", "expected"),
    [
        (1.0, 0.0, (DEADMAN,), (0.05, 0.0)),
        (-0.5, 0.0, (DEADMAN,), (-0.025, 0.0)),
        (1.0, 0.0, (DEADMAN, TURBO), (0.1, 0.0)),
        (0.0, 1.0, (DEADMAN,), (0.0, 0.3)),
        (0.0, -1.0, (DEADMAN, TURBO), (0.0, -0.6)),
        (0.5, 0.5, (DEADMAN,), (0.025, 0.15)),
    ],
)
def test_mapping_with_deadman(lin, roll, pressed, expected):
    d = Driver()
    out = d.send(lin=lin, roll=roll, pressed=pressed)
    assert out.command is not None
    assert (out.command.crawl_speed_mps, out.command.roll_rate_radps) == pytest.approx(expected)


@pytest.mark.parametrize("pressed", [(), (TURBO,), (BACK,)])
def test_no_motion_without_deadman(pressed):
    d = Driver()
    for _ in range(10):
        assert d.send(lin=1.0, roll=1.0, pressed=pressed).command is None
    assert d.published == []


def test_unused_axis_gives_zero_and_needs_no_index():
    cfg = MINIMAL
    core = JoyTeleop(cfg)
    out = core.update(JoySample(0.0, (1.0,), (1,)), 0.0)
    assert out.rejected is None
    assert out.command == BodyCommand(cfg.scale_linear_x, 0.0)


def test_release_sends_exactly_one_zero():
    d = Driver()
    for _ in range(5):
        d.send(lin=1.0, pressed=(DEADMAN,))
    for _ in range(10):
        d.send(lin=1.0)
    assert d.published[:5] == [BodyCommand(0.05, 0.0)] * 5
    assert d.published[5:] == [BodyCommand()]


def test_silence_stops_once_then_resumes_on_fresh_sample():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    assert d.core.tick(d.t + 0.49).command is None
    out = d.core.tick(d.t + 0.51)
    assert out.command == BodyCommand()
    assert d.core.timed_out
    assert d.core.tick(d.t + 1.0).command is None  # only one zero
    d.t += 1.0
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command == BodyCommand(0.05, 0.0)
    assert not d.core.timed_out


def test_silence_without_motion_publishes_nothing():
    d = Driver()
    d.send()
    assert d.core.tick(d.t + 5.0).command is None


@pytest.mark.parametrize(
    ("sample", "reason"),
    [
        (joy(0.05, n_axes=2), "joy.axes: 2 axes, the mapping needs 4"),
        (joy(0.05, n_buttons=4), "joy.buttons: 4 buttons, the mapping needs 8"),
        (joy(0.05, lin=math.nan, pressed=(DEADMAN,)), "joy.axes: non-finite value(s) at index [1]"),
        (joy(0.05, roll=math.inf, pressed=(DEADMAN,)), "non-finite value(s) at index [3]"),
        (joy(0.05, pressed=(DEADMAN,), stamp=-1.0), "stale"),
        (joy(0.05, pressed=(DEADMAN,), stamp=5.0), "stale"),
        (joy(0.05, pressed=(DEADMAN,), stamp=math.nan), "not finite"),
        # issue 10: a stick at 1e6 with the deadman and turbo held, a deadman value of -7
        (joy(0.05, lin=-1e6, pressed=(DEADMAN, TURBO)), "outside [-1, 1] at index [1]"),
        (joy(0.05, roll=1.0011, pressed=(DEADMAN,)), "outside [-1, 1] at index [3]"),
        (joy(0.05, pressed=(DEADMAN,), value=-7), "other than 0 or 1 at index [4]"),
        (joy(0.05, pressed=(DEADMAN, TURBO), value=2), "other than 0 or 1 at index [4, 5]"),
    ],
)
def test_malformed_or_stale_rejected_with_reason(sample, reason):
    core = JoyTeleop(CFG)
    out = core.update(sample, 0.05)
    assert out.command is None
    assert reason in out.rejected
    assert core.rejected_count == 1
    assert core.joy_age_s(1.0) is None  # never counted as a sign of life


def test_repeated_or_old_sample_rejected():
    core = JoyTeleop(CFG)
    s = joy(1.0, lin=1.0, pressed=(DEADMAN,))
    assert core.update(s, 1.0).command is not None
    again = core.update(s, 1.01)
    assert "repeated or out of order" in again.rejected
    older = core.update(joy(0.9, lin=1.0, pressed=(DEADMAN,)), 1.02)
    assert "repeated or out of order" in older.rejected


def test_rejected_flood_does_not_keep_robot_alive():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    start = d.t
    for i in range(1, 20):
        d.core.update(
            joy(start + 0.05 * i, lin=1.0, pressed=(DEADMAN,), n_axes=1), start + 0.05 * i
        )
    assert d.core.tick(start + 0.96).command == BodyCommand()


def test_axes_within_the_tolerance_are_used_clipped():
    d = Driver()
    out = d.send(lin=-1.0009, roll=1.0009, pressed=(DEADMAN, TURBO))
    assert out.rejected is None
    assert out.command == BodyCommand(-0.1, 0.6)  # never beyond the turbo scales


def test_e_stop_button_latches_at_once_and_asks_the_bridge():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    out = d.send(lin=1.0, pressed=(DEADMAN, ESTOP))
    assert out.e_stop and out.command == BodyCommand() and out.request is LATCH
    for _ in range(5):  # e-stop released, deadman still held: still latched, no motion
        out = d.send(lin=1.0, pressed=(DEADMAN,))
        assert out.e_stop and out.command is None and out.request is None
    assert d.requests == [LATCH]
    assert d.core.e_stop_reason == "e-stop button"


def test_a_pending_request_outlasts_an_older_clear_then_follows_the_bridge():
    """A clear published before the bridge heard the request changes nothing (also: a bridge
    restarted while latched starts clear, then latches again from teleop's standing request)."""
    d = Driver()
    d.send(pressed=(ESTOP,))
    d.bridge(False)  # published before the bridge heard the request
    assert d.core.e_stop
    d.bridge(True)  # the bridge latched: from now on its state decides
    d.send()
    d.bridge(False)  # cleared (by someone else's named reset)
    assert not d.core.e_stop
    # teleop's request stands (withdrawn only after its own reset): a bridge restarted later
    # would latch again from it
    assert d.requests == [LATCH]


@pytest.mark.parametrize(
    ("held_at_latch", "sequence", "reset"),
    [
        # fresh press of the whole combination asks for the reset
        ((), [(), (BACK, START)], True),
        # only half of the combination at a time
        ((), [(), (BACK,), (START,)], False),
        # combination already held when the e-stop latched: no fresh press, no reset
        ((BACK, START), [(BACK, START), (BACK, START)], False),
        # held, released, pressed again: a fresh press
        ((BACK, START), [(), (BACK, START)], True),
        # e-stop button still held during the combination: refused
        ((), [(ESTOP, BACK, START)], False),
    ],
)
def test_reset_combination_needs_a_fresh_press(held_at_latch, sequence, reset):
    d = Driver()
    d.send(pressed=(ESTOP, *held_at_latch))
    d.bridge(True)
    assert d.core.e_stop
    for pressed in sequence:
        d.send(pressed=pressed)
    assert d.requests == [LATCH] + ([RESET] if reset else [])
    assert d.core.e_stop  # only the bridge clears it


def test_reset_combination_repeated_or_autorepeated_asks_once():
    d = Driver()
    d.send(pressed=(ESTOP,))
    d.bridge(True)
    d.send()
    d.send(pressed=(BACK, START))
    same = joy(d.t, pressed=(BACK, START))  # the very same message delivered again
    assert "repeated" in d.core.update(same, d.t + 0.01).rejected
    for _ in range(5):  # joystick autorepeat: new stamps, combination still held
        d.send(pressed=(BACK, START))
    assert d.requests == [LATCH, RESET]


def test_cleared_at_the_bridge_then_the_deadman_must_be_released_once():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    d.send(lin=1.0, pressed=(DEADMAN, ESTOP))
    d.bridge(True)
    d.send(lin=1.0, pressed=(DEADMAN,))
    d.send(lin=1.0, pressed=(DEADMAN, BACK, START))
    assert d.requests == [LATCH, RESET]
    out = d.core.reset_answered(True)  # answered, the state not yet: still latched ...
    assert out.e_stop and out.request is WITHDRAW  # ... but teleop's own request is over
    out = d.bridge(False)
    assert not out.e_stop and out.request is None
    # deadman still held since before the e-stop: no motion until it is released once
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command is None
    assert d.send(lin=1.0).command is None
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command == BodyCommand(0.05, 0.0)


def test_a_restarted_teleop_asks_nothing_and_learns_the_latch_from_the_bridge():
    """Issue 10: teleop killed while latched and restarted. The new one must not clear the
    e-stop: it asks for nothing at start, and the bridge's latched state stops it."""
    d = Driver()
    assert not d.core.e_stop and d.requests == []
    out = d.bridge(True)  # the latched e_stop_state, delivered at subscription
    assert out.e_stop and out.request is None
    for _ in range(5):
        assert d.send(lin=1.0, pressed=(DEADMAN, TURBO)).command is None
    assert d.core.e_stop_reason == "latched at the bridge" and d.requests == []


def test_latched_by_someone_else_while_driving_stops_once():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    assert d.bridge(True).command == BodyCommand()
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command is None
    assert d.bridge(False).request is None and not d.core.e_stop


def test_a_failed_reset_keeps_the_pending_request():
    d = Driver()
    d.send(pressed=(ESTOP,))  # the bridge never answers (not running)
    d.send()
    d.send(pressed=(BACK, START))
    assert d.core.reset_answered(False).e_stop
    out = d.core.reset_answered(True)  # e.g. the bridge was not latched: the request is over
    assert not out.e_stop and out.request is WITHDRAW


def test_reconfigure_stops_motion():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    assert d.core.reconfigure(CFG).command == BodyCommand()
    assert not d.core.moving


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"enable_button": -1}, "deadman is mandatory"),
        ({"axis_linear_x": -2}, ">= -1"),
        ({"e_stop_button": 6, "reset_e_stop_buttons": (6, 7)}, "must not contain"),
        ({"joy_timeout_s": 0.0}, "joy_timeout_s"),
        ({"scale_linear_x": math.nan}, "finite"),
    ],
)
def test_bad_config_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        replace(CFG, **kwargs)


def test_reset_buttons_all_unused_disables_button_reset():
    cfg = replace(MINIMAL, axis_linear_x=1, e_stop_button=1, reset_e_stop_buttons=(-1, -1))
    core = JoyTeleop(cfg)
    assert core.update(JoySample(0.0, (0.0, 0.0, 0.0, 0.0), (0, 1)), 0.0).request is LATCH
    assert core.e_stop
    assert core.update(JoySample(0.1, (0.0, 0.0, 0.0, 0.0), (0, 0)), 0.1).request is None
    assert core.e_stop
    assert cfg.buttons_needed == 2


# -- the branch release button ---------------------------------------------------------------


def armed_driver():
    """Driving (deadman held, at rest), then the branch button pressed and released."""
    d = Driver()
    d.send(pressed=(DEADMAN,))
    out = d.send(pressed=(DEADMAN, BRANCH))
    assert out.branch_release is True and out.command == BodyCommand()  # at rest, still driving
    d.send(pressed=(DEADMAN,))
    assert d.releases == [True] and d.core.branch_release
    return d


def test_the_branch_button_arms_on_its_press_while_the_deadman_is_held():
    d = armed_driver()
    outs = [d.send(lin=1.0, pressed=(DEADMAN, BRANCH)).branch_release for _ in range(5)]
    assert outs == [True, None, None, None, None]  # a fresh press, then held or autorepeated
    d.send(lin=1.0, pressed=(DEADMAN, TURBO))
    d.send(lin=1.0, pressed=(DEADMAN, TURBO, BRANCH))  # pressed again: asked again
    assert d.releases == [True, True, True]
    assert d.published[-1] == BodyCommand(0.1, 0.0)  # driving is unchanged by the button


def test_releasing_the_deadman_ends_it_once():
    d = armed_driver()
    out = d.send(lin=1.0)
    assert out.command == BodyCommand() and out.branch_release is False
    for _ in range(3):
        assert d.send(lin=1.0).branch_release is None
    assert d.releases == [True, False] and not d.core.branch_release


@pytest.mark.parametrize("how", ["button", "bridge", "silence", "reconfigure"])
def test_the_e_stop_silence_or_a_reconfiguration_ends_it(how):
    d = armed_driver()
    out = {
        "button": lambda: d.send(pressed=(DEADMAN, ESTOP)),
        "bridge": lambda: d.bridge(True),  # latched by someone else
        "silence": lambda: d.record(d.core.tick(d.t + 0.6)),
        "reconfigure": lambda: d.record(d.core.reconfigure(CFG)),
    }[how]()
    assert out.command == BodyCommand() and out.branch_release is False
    assert d.releases == [True, False]


@pytest.mark.parametrize(
    "sequence",
    [
        [(BRANCH,), (BRANCH,)],  # no deadman
        [(BRANCH,), (DEADMAN, BRANCH)],  # the deadman comes after: no fresh press with it
        [(DEADMAN, ESTOP), (DEADMAN,), (DEADMAN, BRANCH)],  # e-stop latched
    ],
)
def test_no_arm_without_driving(sequence):
    d = Driver()
    for pressed in sequence:
        d.send(pressed=pressed)
    assert d.releases == [] and not d.core.branch_release


def test_no_arm_until_the_deadman_is_released_after_an_e_stop_clear():
    d = Driver()
    d.send(pressed=(DEADMAN, ESTOP))
    d.bridge(True)
    d.bridge(False)  # cleared, the deadman still held: no driving yet
    d.send(pressed=(DEADMAN, BRANCH))
    assert d.releases == []
    d.send()
    d.send(pressed=(DEADMAN,))
    assert d.send(pressed=(DEADMAN, BRANCH)).branch_release is True


def test_a_stop_without_teleops_release_ends_nothing():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    assert d.send().command == BodyCommand()
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, ESTOP))
    assert d.releases == []


def test_a_refused_arm_is_not_ended_unless_a_newer_one_is_pending():
    d = armed_driver()
    d.core.release_answered(False)  # refused (e.g. a climbing pipe) or no service
    assert not d.core.branch_release
    assert d.send().branch_release is None  # nothing of teleop's to end
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, BRANCH))
    d.send(pressed=(DEADMAN,))
    d.send(pressed=(DEADMAN, BRANCH))  # two arms asked, neither answered yet
    d.core.release_answered(False)  # the older one refused ...
    assert d.core.branch_release  # ... the newer may still be accepted
    d.core.release_answered(True)
    assert d.send().branch_release is False
    assert d.releases == [True, True, True, False]


def test_a_clock_reset_forgets_it():
    d = armed_driver()
    d.core.clock_reset()  # sea_torque_controller ended it on the same reset
    assert not d.core.branch_release
    assert d.core.update(joy(0.05), 0.05).branch_release is None


def test_the_branch_button_counts_in_the_buttons_needed():
    assert replace(CFG, branch_release_button=12).buttons_needed == 13
    assert replace(MINIMAL, branch_release_button=3).buttons_needed == 4
