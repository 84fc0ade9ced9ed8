"""Pure tests of the joystick mapping (crawler_control.teleop): every rule has a case."""

import math
from dataclasses import replace

import pytest

from crawler_control.teleop import JoySample, JoyTeleop, TeleopConfig
from crawler_msgs_py.messages import BodyCommand

# Xbox-like layout: deadman LB=4, turbo RB=5, e-stop B=1, reset Back+Start=6+7.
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
)
DEADMAN, TURBO, ESTOP, BACK, START = 4, 5, 1, 6, 7
#: Only the deadman (button 0) and the crawl axis (0) in use.
MINIMAL = replace(
    CFG,
    enable_button=0,
    enable_turbo_button=-1,
    axis_linear_x=0,
    axis_angular_roll=-1,
    e_stop_button=-1,
    reset_e_stop_buttons=(),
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
    ],
)
def test_from_params_refuses_unknown_bad_and_inconsistent_values(values, match):
    with pytest.raises(ValueError, match=match):
        TeleopConfig.from_params(values)


def joy(t, lin=0.0, roll=0.0, pressed=(), n_axes=6, n_buttons=11, stamp=None):
    axes = [0.0] * n_axes
    if n_axes > 1:
        axes[1] = lin
    if n_axes > 3:
        axes[3] = roll
    buttons = [0] * n_buttons
    for b in pressed:
        buttons[b] = 1
    return JoySample(t if stamp is None else stamp, tuple(axes), tuple(buttons))


class Driver:
    """Feeds samples at 20 Hz and records what would be published."""

    def __init__(self, cfg=CFG):
        self.core = JoyTeleop(cfg)
        self.t = 0.0
        self.published = []

    def send(self, dt=0.05, **kw):
        self.t += dt
        out = self.core.update(joy(self.t, **kw), self.t)
        if out.command is not None:
            self.published.append(out.command)
        return out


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


def test_e_stop_button_latches_and_zeroes():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    out = d.send(lin=1.0, pressed=(DEADMAN, ESTOP))
    assert out.e_stop and out.command == BodyCommand()
    for _ in range(5):  # e-stop released, deadman still held: still latched, no motion
        out = d.send(lin=1.0, pressed=(DEADMAN,))
        assert out.e_stop and out.command is None


@pytest.mark.parametrize(
    ("held_at_latch", "sequence", "cleared"),
    [
        # fresh press of the whole combination clears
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
def test_reset_combination_needs_a_fresh_press(held_at_latch, sequence, cleared):
    d = Driver()
    d.send(pressed=(ESTOP, *held_at_latch))
    assert d.core.e_stop
    for pressed in sequence:
        d.send(pressed=pressed)
    assert d.core.e_stop is (not cleared)


def test_reset_combination_repeated_or_autorepeated_does_not_reset():
    d = Driver()
    d.send(pressed=(ESTOP,))
    d.send()
    combo = d.send(pressed=(BACK, START))
    assert not combo.e_stop
    d.core.latch_e_stop("service")
    same = joy(d.t, pressed=(BACK, START))  # the very same message delivered again
    assert "repeated" in d.core.update(same, d.t + 0.01).rejected
    for _ in range(5):  # joystick autorepeat: new stamps, combination still held
        d.send(pressed=(BACK, START))
    assert d.core.e_stop


def test_service_reset_and_rearm():
    d = Driver()
    d.send(lin=1.0, pressed=(DEADMAN,))
    out = d.core.latch_e_stop("service")
    assert out.e_stop and out.command == BodyCommand()
    assert d.core.e_stop_reason == "service"
    ok, _ = d.core.reset_e_stop()
    assert ok and not d.core.e_stop
    # deadman still held since before the e-stop: no motion until it is released once
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command is None
    assert d.send(lin=1.0).command is None
    assert d.send(lin=1.0, pressed=(DEADMAN,)).command == BodyCommand(0.05, 0.0)


def test_service_reset_refused_while_button_held():
    d = Driver()
    d.send(pressed=(ESTOP,))
    ok, message = d.core.reset_e_stop()
    assert not ok and "still pressed" in message
    assert d.core.e_stop
    d.send()
    assert d.core.reset_e_stop()[0]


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
    core.update(JoySample(0.0, (0.0, 0.0, 0.0, 0.0), (0, 1)), 0.0)
    assert core.e_stop
    core.update(JoySample(0.1, (0.0, 0.0, 0.0, 0.0), (0, 0)), 0.1)
    assert core.e_stop
    assert cfg.buttons_needed == 2
