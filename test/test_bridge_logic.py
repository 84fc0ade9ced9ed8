"""Pure decision logic of the bridge: watchdog, e-stop authority, arming, clamping, lockstep,
pacing (no rclpy)."""

import math

import numpy as np
import pytest

from crawler_bridge.logic import (
    CommandGate,
    Decision,
    Lockstep,
    Pacer,
    StreamStatus,
)
from crawler_bridge.safety import CommandLimits, EStopLatch, measured_hold
from crawler_model.config import load_robot_file
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, RobotState, SeaCommand
from crawler_msgs_py.names import ALL_JOINTS

MODULE = "module_commands"
SEA = "sea_commands"
MOVE = ModuleCommand(velocity=np.full(9, 4.0), effort=np.full(9, 0.05))  # with a feed-forward
TORQUE = SeaCommand(effort=[0.3, 0.2])
LIMITS = CommandLimits.from_robot(load_robot_file().robot)


def gate_of(timeout_s=0.2, idle=None, arm_streams=(MODULE,), limits=None):
    """A gate armed by the module stream alone (the watchdog and e-stop tables do not need
    the SEA stream to arm them)."""
    return CommandGate(timeout_s, idle, arm_streams=arm_streams, limits=limits)


def _actuated(gate, now_s):
    cmd = gate.command(now_s)
    return cmd.module.velocity[0], cmd.sea.effort[0]


@pytest.mark.parametrize(
    ("module_rx_s", "sea_rx_s", "now_s", "expected"),
    [
        (None, None, 0.0, (0.0, 0.0)),  # nothing commanded yet: the (zero) idle command
        (0.0, 0.0, 0.2, (4.0, 0.3)),  # exactly at the timeout: still fresh
        (0.0, 0.0, 0.2001, (0.0, 0.3)),  # just past it: both hold (no motion, SEAs clamping)
        (0.0, 0.15, 0.3, (0.0, 0.3)),  # per stream: the silent one only
        (0.15, 0.0, 0.3, (4.0, 0.3)),
    ],
)
def test_watchdog_table(module_rx_s, sea_rx_s, now_s, expected):
    gate = gate_of(arm_streams=())
    if module_rx_s is not None:
        gate.accept(MOVE, module_rx_s)
    if sea_rx_s is not None:
        gate.accept(TORQUE, sea_rx_s)
    assert _actuated(gate, now_s) == pytest.approx(expected)


def test_idle_streams_actuate_the_backends_idle_command_until_commanded_then_hold_the_last():
    idle = RobotCommand(sea=SeaCommand(effort=[0.37, 0.28]))
    gate = gate_of(idle=idle, arm_streams=())
    assert _actuated(gate, 5.0) == (0.0, 0.37)  # never commanded: the backend's idle
    gate.latch_e_stop("test", 5.0)
    assert _actuated(gate, 5.0) == (0.0, 0.37)  # an e-stop holds the idle clamping too
    gate.reset_e_stop("test", 5.0)
    gate.accept(TORQUE, 5.0)
    assert _actuated(gate, 5.1) == (0.0, 0.3)
    assert _actuated(gate, 5.3) == (0.0, 0.3)  # commands stopped: the last clamping holds
    gate.latch_e_stop("test", 5.3)
    assert _actuated(gate, 5.3) == (0.0, 0.3)
    gate.reset_e_stop("test", 5.3)
    assert _actuated(gate, 5.4) == (0.0, 0.3)  # still holding after the clear


def test_watchdog_trip_and_resume_are_reported_once():
    gate = gate_of()
    gate.accept(MOVE, 0.0)
    gate.drain_events()  # armed
    gate.command(0.1)
    assert gate.status(MODULE) is StreamStatus.ACTIVE and gate.status(SEA) is StreamStatus.IDLE
    gate.command(0.3)
    gate.command(0.4)
    events = gate.drain_events()
    assert len(events) == 1 and events[0].startswith("module_commands: no command")
    assert gate.timeouts(MODULE) == 1 and gate.status(MODULE) is StreamStatus.TIMED_OUT
    gate.accept(MOVE, 0.5)
    assert _actuated(gate, 0.5)[0] == 4.0
    assert gate.drain_events() == ["module_commands: commands resumed"]


def test_e_stop_holds_until_cleared_and_clearing_needs_fresh_commands():
    gate = gate_of()
    gate.accept(MOVE, 0.0)
    gate.accept(TORQUE, 0.0)
    assert gate.latch_e_stop("e_stop topic", 0.0) and not gate.latch_e_stop("again", 0.01)
    assert gate.latch.latched_by == "e_stop topic"  # the first latch's record stays
    gate.accept(MOVE, 0.05)  # commands during the e-stop do not move anything ...
    gate.accept(SeaCommand.zero(), 0.05)  # ... nor unclamp it
    held = gate.command(0.05)
    assert np.all(held.module.velocity == 0.0)  # drives and roll at zero speed ...
    assert np.all(held.module.effort == 0.05)  # ... still carrying the weight
    assert list(held.sea.effort) == [0.3, 0.2]  # the SEAs keep clamping
    assert gate.reset_e_stop("operator", 0.06) == (True, "e-stop cleared by operator")
    assert _actuated(gate, 0.06) == (0.0, 0.3)  # still held: no stale command moves it
    gate.accept(MOVE, 0.07)
    assert _actuated(gate, 0.07) == (4.0, 0.3)


@pytest.mark.parametrize(
    ("steps", "latched", "record"),
    [
        # anyone latches; only a named reset clears
        ([("latch", "teleop"), ("reset", "jane")], False, ("teleop", "jane", 1, 1, 0)),
        # an unnamed reset is refused and counted
        ([("latch", "teleop"), ("reset", "  ")], True, ("teleop", "", 1, 0, 1)),
        # a false on the topic is no request at all: counted, nothing else
        ([("latch", "teleop"), ("false", "")], True, ("teleop", "", 1, 0, 1)),
        # a reset of a clear latch succeeds and changes nothing
        ([("reset", "jane")], False, ("", "", 0, 0, 0)),
        # a second latch keeps the first latch's record; unnamed latches are allowed
        (
            [("latch", ""), ("latch", "teleop"), ("reset", "jane"), ("latch", "x")],
            True,
            ("x", "jane", 2, 1, 0),
        ),
    ],
)
def test_e_stop_latch_table(steps, latched, record):
    latch = EStopLatch()
    for i, (step, who) in enumerate(steps):
        if step == "latch":
            latch.latch(who, float(i))
        elif step == "reset":
            latch.reset(who, float(i))
        else:
            latch.ignore_clear()
    assert latch.latched is latched
    by = "unnamed caller" if record[0] == "" and latch.latches else record[0]
    assert (latch.latched_by, latch.cleared_by, latch.latches, latch.resets, latch.refusals) == (
        by,
        *record[1:],
    )
    assert latch.values()["refused_clears"] == str(record[4])


def test_only_a_named_reset_clears_the_gate_and_it_says_who():
    """The attack of issue 10: after an e-stop anything may publish false on e_stop and a rogue
    cmd_body. The gate has no way to clear but the named reset; until it, commands hold."""
    gate = gate_of()
    gate.accept(MOVE, 0.0)
    gate.latch_e_stop("teleop", 0.0)
    gate.latch.ignore_clear()  # the rogue false
    gate.accept(MOVE, 0.1)  # the rogue's commands keep coming
    assert gate.e_stop and _actuated(gate, 0.1)[0] == 0.0
    assert gate.reset_e_stop("", 0.2) == (False, "refused: name who clears the e-stop")
    assert gate.e_stop and _actuated(gate, 0.2)[0] == 0.0
    assert gate.reset_e_stop("jane", 0.3)[0] and not gate.e_stop
    events = gate.drain_events()
    assert events[-2:] == [
        "e-stop reset refused: name who clears the e-stop",
        "e-stop cleared by jane: holding until fresh commands arrive",
    ]
    assert gate.latch.values()["cleared_by"] == "jane"
    assert gate.latch.values()["cleared_at_s"] == "0.300"


def test_disarm_is_the_one_release_and_rearm_needs_fresh_commands():
    gate = gate_of(arm_streams=(MODULE, SEA))
    gate.accept(MOVE, 0.0)
    gate.accept(TORQUE, 0.0)
    gate.latch_e_stop("teleop", 0.0)
    assert gate.set_enabled(False)
    assert _actuated(gate, 0.0) == (0.0, 0.0)  # released, even under the e-stop
    gate.reset_e_stop("jane", 0.0)
    assert gate.set_enabled(True)
    assert _actuated(gate, 0.01) == (0.0, 0.0)  # nothing held any more: idle (zero)
    gate.accept(MOVE, 0.02)  # enabled, not armed: the SEA stream has not commanded again
    assert not gate.armed and _actuated(gate, 0.02) == (0.0, 0.0)
    gate.accept(TORQUE, 0.03)
    assert gate.armed and _actuated(gate, 0.03) == (4.0, 0.3)
    events = gate.drain_events()
    assert events[events.index("actuators disarmed: released") :] == [
        "actuators disarmed: released",
        "e-stop cleared by jane: holding until fresh commands arrive",
        "actuators enabled: holding until ('module_commands', 'sea_commands') command",
        "armed: every command stream has commanded ('module_commands', 'sea_commands')",
    ]


@pytest.mark.parametrize(
    ("commands", "armed", "expected"),
    [
        ([], False, (0.0, 0.37)),  # nothing yet: the idle hold (the sim's start preload)
        ([MODULE], False, (0.0, 0.37)),  # drives commanded, SEAs not: everything holds
        ([SEA], False, (0.0, 0.3)),  # SEAs commanded, drives not: held (their torque kept)
        ([SEA, MODULE], True, (4.0, 0.3)),  # every controller has commanded: armed
    ],
)
def test_the_bridge_arms_only_after_every_stream_has_commanded(commands, armed, expected):
    gate = gate_of(
        idle=RobotCommand(sea=SeaCommand(effort=[0.37, 0.28])), arm_streams=(MODULE, SEA)
    )
    for stream in commands:
        gate.accept(MOVE if stream == MODULE else TORQUE, 0.0)
    assert gate.armed is armed
    assert gate.waiting_for == tuple(s for s in (MODULE, SEA) if s not in commands)
    assert _actuated(gate, 0.01) == pytest.approx(expected)
    # the held drives keep their weight feed-forward
    assert np.all(gate.command(0.01).module.effort == (0.05 if MODULE in commands else 0.0))


def test_commands_are_clamped_to_the_robots_limits_and_counted():
    gate = gate_of(limits=LIMITS)
    wild = ModuleCommand(velocity=np.full(9, -1e5), effort=np.full(9, 3.0))
    clipped = gate.accept(wild, 0.0)
    cmd = gate.command(0.0)
    assert np.all(cmd.module.velocity[:6] == -LIMITS.drive_speed_radps)  # 12 rad/s, no-load
    assert np.all(cmd.module.velocity[6:] == -LIMITS.roll_speed_radps)
    assert np.all(cmd.module.effort[:6] == LIMITS.drive_torque_nm)
    assert np.all(cmd.module.effort[6:] == LIMITS.roll_torque_nm)
    assert len(clipped) == 18 and clipped[0] == "m1_drive_left.velocity -1e+05 -> -12"
    assert gate.accept(SeaCommand(effort=[5.0, -0.2]), 0.0) == ("j2_sea_motor.effort 5 -> 1",)
    assert list(gate.command(0.0).sea.effort) == [LIMITS.sea_torque_nm, -0.2]
    within = ModuleCommand(velocity=np.r_[np.full(6, 4.0), np.full(3, 1.0)])
    assert gate.accept(within, 0.0) == ()  # within the limits: untouched
    assert gate.command(0.0).module == within
    assert (gate.clamped(MODULE), gate.clamped(SEA)) == (1, 1)


def test_the_limits_are_robot_yamls_actuators():
    robot = load_robot_file().robot
    expected = CommandLimits(
        robot.drive.no_load_speed_radps,
        robot.drive.saturation_torque_nm,
        robot.roll.no_load_speed_radps,
        robot.roll.saturation_torque_nm,
        robot.sea.no_load_speed_radps,
        robot.sea.saturation_torque_nm,
    )
    assert expected == LIMITS
    assert (LIMITS.drive_speed_radps, LIMITS.sea_torque_nm) == (12.0, 1.0)


def test_a_backend_without_an_idle_command_holds_the_measured_spring_torque():
    effort = np.zeros(len(ALL_JOINTS))
    effort[ALL_JOINTS.index("j2")], effort[ALL_JOINTS.index("j3")] = 0.31, 7.0
    state = RobotState(0.0, np.zeros(len(ALL_JOINTS)), np.zeros(len(ALL_JOINTS)), effort)
    hold = measured_hold(state, LIMITS)
    assert list(hold.sea.effort) == [0.31, LIMITS.sea_torque_nm]  # within the torque limit
    assert np.all(hold.module.velocity == 0.0) and np.all(hold.module.effort == 0.0)


def test_gate_rejects_unknown_arm_streams():
    with pytest.raises(ValueError, match="not command streams"):
        CommandGate(0.2, arm_streams=["joint_states"])


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan])
def test_gate_rejects_bad_timeout(bad):
    with pytest.raises(ValueError, match="timeout"):
        CommandGate(bad)


def test_lockstep_waits_for_every_stream_then_steps():
    lock = Lockstep([MODULE, SEA], timeout_s=0.5)
    lock.published(1.0, wall_s=10.0)
    assert lock.decide(10.1) is Decision.WAIT
    assert lock.answer(MODULE, 1.0)
    assert lock.waiting == (SEA,) and lock.decide(10.2) is Decision.WAIT
    assert lock.answer(SEA, 0.0)  # unstamped: received after the publication counts
    assert lock.decide(10.2) is Decision.STEP
    lock.published(1.001, wall_s=10.3)
    assert lock.decide(10.3) is Decision.WAIT  # answers are per published state


@pytest.mark.parametrize(
    ("stamp_s", "answers"),
    [(1.0, True), (1.5, True), (1.0 - 1e-7, True), (0.999, False), (0.0, True)],
)
def test_lockstep_stamp_rule(stamp_s, answers):
    lock = Lockstep([MODULE], timeout_s=0.5)
    lock.published(1.0, wall_s=0.0)
    assert lock.answer(MODULE, stamp_s) is answers
    assert (lock.decide(0.0) is Decision.STEP) is answers


def test_lockstep_stall_steps_anyway_and_skips_the_dead_stream_until_it_answers():
    lock = Lockstep([MODULE, SEA], timeout_s=0.5)
    lock.published(0.0, wall_s=0.0)
    lock.answer(MODULE, 0.0)
    assert lock.decide(0.49) is Decision.WAIT
    assert lock.decide(0.5) is Decision.STALL
    assert lock.stalls == 1 and lock.absent == {SEA} and lock.awaited == (MODULE,)
    lock.published(0.001, wall_s=0.6)
    lock.answer(SEA, 0.0005)  # stale: neither an answer nor a sign of life
    assert lock.absent == {SEA}
    lock.answer(MODULE, 0.001)
    assert lock.decide(0.6) is Decision.STEP  # no second timeout for the dead stream
    lock.published(0.002, wall_s=0.7)
    lock.answer(SEA, 0.002)  # it is back: awaited again
    assert lock.absent == set() and lock.decide(0.7) is Decision.WAIT


def test_lockstep_with_every_stream_absent_free_runs():
    lock = Lockstep([MODULE], timeout_s=0.1)
    lock.published(0.0, wall_s=0.0)
    assert lock.decide(0.2) is Decision.STALL
    lock.published(0.001, wall_s=0.2)
    assert lock.awaited == () and lock.decide(0.2) is Decision.STEP


def test_lockstep_rejects_unknown_streams():
    with pytest.raises(ValueError, match="not command streams"):
        Lockstep(["joint_states"], timeout_s=0.5)


def test_pacer_holds_the_real_time_factor():
    pacer = Pacer(rtf=2.0)
    assert pacer.allowed(wall_s=100.0, backend_s=0.0)
    assert not pacer.allowed(100.0, 0.001)  # ahead of 2 × 0 s
    assert pacer.allowed(100.0005, 0.001)  # 2 × 0.5 ms of wall time
    assert not pacer.allowed(100.0005, 0.0011)


def test_pacer_moves_its_reference_instead_of_bursting_when_behind():
    pacer = Pacer(rtf=1.0, max_lag_s=0.05)
    pacer.allowed(0.0, 0.0)
    assert pacer.allowed(1.0, 0.01)  # 0.99 s behind: re-anchored
    assert pacer.overruns == 1
    assert not pacer.allowed(1.0, 0.011)  # from the new reference, ahead again


def test_pacer_zero_is_as_fast_as_possible():
    pacer = Pacer(0.0)
    assert all(pacer.allowed(0.0, t) for t in (0.0, 10.0, 1e6))


@pytest.mark.parametrize("bad", [-1.0, math.inf, math.nan])
def test_pacer_rejects_bad_rtf(bad):
    with pytest.raises(ValueError, match="real-time factor"):
        Pacer(bad)
