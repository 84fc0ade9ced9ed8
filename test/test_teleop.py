"""Pure tests of the joystick mapping (crawler_control.teleop): every rule has a case."""

import math
from dataclasses import replace

import pytest

from crawler_control.teleop import EStopRequest, JoySample, JoyTeleop
from crawler_control.teleop_config import TeleopConfig
from crawler_msgs_py.messages import BodyCommand
from teleop_driver import BACK, CFG, DEADMAN, ESTOP, MINIMAL, START, TURBO, Driver, joy

LATCH, WITHDRAW, RESET = EStopRequest.LATCH, EStopRequest.WITHDRAW, EStopRequest.RESET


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
        ({"roll_snap_button": 5}, "roll_snap_button must not be the deadman"),
        ({"roll_snap_button": 0}, "roll_snap_button must not be .* the other"),
        ({"sea_controller_node": 3}, "expected str"),
    ],
)
def test_from_params_refuses_unknown_bad_and_inconsistent_values(values, match):
    with pytest.raises(ValueError, match=match):
        TeleopConfig.from_params(values)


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
