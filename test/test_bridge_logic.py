"""Pure decision logic of the bridge: watchdog, e-stop, arming, lockstep, pacing (no rclpy)."""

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
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand

MODULE = "module_commands"
SEA = "sea_commands"
MOVE = ModuleCommand(velocity=np.full(9, 4.0), effort=np.full(9, 0.05))  # with a feed-forward
TORQUE = SeaCommand(effort=[0.3, 0.2])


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
    gate = CommandGate(0.2)
    if module_rx_s is not None:
        gate.accept(MOVE, module_rx_s)
    if sea_rx_s is not None:
        gate.accept(TORQUE, sea_rx_s)
    assert _actuated(gate, now_s) == pytest.approx(expected)


def test_idle_streams_actuate_the_backends_idle_command_until_commanded_then_hold_the_last():
    idle = RobotCommand(sea=SeaCommand(effort=[0.37, 0.28]))
    gate = CommandGate(0.2, idle=idle)
    assert _actuated(gate, 5.0) == (0.0, 0.37)  # never commanded: the backend's idle
    gate.set_e_stop(True)
    assert _actuated(gate, 5.0) == (0.0, 0.37)  # an e-stop holds the idle clamping too
    gate.set_e_stop(False)
    gate.accept(TORQUE, 5.0)
    assert _actuated(gate, 5.1) == (0.0, 0.3)
    assert _actuated(gate, 5.3) == (0.0, 0.3)  # commands stopped: the last clamping holds
    gate.set_e_stop(True)
    assert _actuated(gate, 5.3) == (0.0, 0.3)
    gate.set_e_stop(False)
    assert _actuated(gate, 5.4) == (0.0, 0.3)  # still holding after the clear


def test_watchdog_trip_and_resume_are_reported_once():
    gate = CommandGate(0.2)
    gate.accept(MOVE, 0.0)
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
    gate = CommandGate(0.2)
    gate.accept(MOVE, 0.0)
    gate.accept(TORQUE, 0.0)
    assert gate.set_e_stop(True) and not gate.set_e_stop(True)
    gate.accept(MOVE, 0.05)  # commands during the e-stop do not move anything ...
    gate.accept(SeaCommand.zero(), 0.05)  # ... nor unclamp it
    held = gate.command(0.05)
    assert np.all(held.module.velocity == 0.0)  # drives and roll at zero speed ...
    assert np.all(held.module.effort == 0.05)  # ... still carrying the weight
    assert list(held.sea.effort) == [0.3, 0.2]  # the SEAs keep clamping
    assert gate.set_e_stop(False)
    assert _actuated(gate, 0.06) == (0.0, 0.3)  # still held: no stale command moves it
    gate.accept(MOVE, 0.07)
    assert _actuated(gate, 0.07) == (4.0, 0.3)


def test_disarm_is_the_one_release_and_rearm_needs_fresh_commands():
    gate = CommandGate(0.2)
    gate.accept(TORQUE, 0.0)
    gate.set_e_stop(True)
    assert gate.set_enabled(False)
    assert _actuated(gate, 0.0) == (0.0, 0.0)  # released, even under the e-stop
    gate.set_e_stop(False)
    assert gate.set_enabled(True)
    assert _actuated(gate, 0.01) == (0.0, 0.0)
    events = gate.drain_events()
    assert events[events.index("actuators disarmed: released") :] == [
        "actuators disarmed: released",
        "e-stop cleared: holding until fresh commands arrive",
        "actuators armed",
    ]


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
