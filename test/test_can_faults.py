"""Bus faults hold the robot, on both sides of the bus (python-can ``virtual`` bus, the fault bus
of the emulator, the EchoPlant of can_rig.py — not physics; test_can_hold.py has the physics).

The boards hold (HOLD: zero speed, torques kept) as soon as their command frames stop or fail
the E2E check, and come back by themselves once the frames are valid again; the host holds a
board whose frames are invalid, and every board while the bus is (reported) off. A forged
bus-off error frame drops nothing; replayed stale frames are rejected and reported.
"""

import can
import numpy as np
import pytest

from can_rig import HELD, MOVE, TORQUES, Rig, same_command
from crawler_hw_bridge.bus import CAN_ERR_BUSOFF, BusHealth
from crawler_hw_bridge.codec import Codec, Decoded
from crawler_hw_bridge.enums import BoardState, Fault
from crawler_hw_bridge.firmware import EmulatedBoard
from crawler_hw_bridge.wiring import torque_constants
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.names import ALL_JOINTS

J = {n: i for i, n in enumerate(ALL_JOINTS)}
CODEC = Codec.from_file()
RECOVERY = CODEC.e2e_config.recovery_frames
#: A stream is invalid after max_delta + 1/2 cycles without a frame (DriveCmd/RollCmd: 25 ms),
#: seen at the next 5 ms exchange.
HOLD_WITHIN_S = (CODEC.e2e_config.max_delta_counter + 0.5) * 0.01 + 0.005


@pytest.fixture
def rig():
    r = Rig()
    r.command = MOVE
    r.run(0.3)  # configured, enabled, commands at the plant
    yield r
    r.close()


def _first_transitions_since(rig, t0):
    return {
        name: next(t for t in board.transitions if t.time_s >= t0)
        for name, board in rig.emulator.boards.items()
    }


# --- the boards' HOLD -------------------------------------------------------------------------


def test_a_bus_off_holds_every_board_within_three_command_cycles(rig):
    t0 = rig.plant.t
    rig.emulator.force_bus_off(0.5)
    rig.run(1.0)
    first = _first_transitions_since(rig, t0)
    assert {t.new for t in first.values()} == {BoardState.HOLD}
    assert max(t.time_s for t in first.values()) - t0 <= HOLD_WITHIN_S
    held = [c for t, c in rig.plant.commands if t > t0 + HOLD_WITHIN_S]
    assert held and all(same_command(c, HELD) for c in held)  # zero speed, torques kept
    # 0.5 s is longer than the setpoint watchdog: latched, held until re-enabled
    assert set(rig.states().values()) == {BoardState.FAULT}
    assert all(link.lost for link in rig.backend.boards.values())
    assert np.allclose(rig.torques_since(t0), TORQUES)


def test_a_short_outage_holds_and_the_boards_come_back_by_themselves(rig):
    t0 = rig.plant.t
    rig.run(0.05, host=False)  # the host is silent for less than the setpoint watchdog
    assert set(rig.states().values()) == {BoardState.HOLD}
    assert same_command(rig.plant.commands[-1][1], HELD)
    rig.run(0.1)
    assert set(rig.states().values()) == {BoardState.ENABLED}  # no re-enable needed
    assert rig.plant_velocity("m1_drive_left") == 2.0
    assert not any(link.lost for link in rig.backend.boards.values())
    assert all(  # never faulted on the way
        t.new in (BoardState.HOLD, BoardState.ENABLED)
        for board in rig.emulator.boards.values()
        for t in board.transitions
        if t.time_s >= t0
    )
    assert np.allclose(rig.torques_since(t0), TORQUES)


def test_a_forged_bus_off_error_frame_is_reported_and_drops_nothing(rig):
    t0 = rig.plant.t
    forger = can.Bus(interface="virtual", channel=rig.channel)
    try:
        forger.send(can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, dlc=8))
        rig.run(0.2)
    finally:
        forger.shutdown()
    bus = rig.backend.bus
    assert (bus.stats.bus_off_reports, bus.stats.bus_off_refuted) == (1, 1)
    assert bus.stats.bus_off_events == 0 and bus.health is BusHealth.ACTIVE
    diag = rig.diag("bus")
    assert diag.level is Level.WARN and "refuted" in diag.message
    assert all(same_command(c, MOVE) for t, c in rig.plant.commands if t >= t0)
    assert all(t.time_s < t0 for b in rig.emulator.boards.values() for t in b.transitions)


def test_replayed_command_frames_hold_the_board_until_its_stream_is_valid_again(rig):
    recorded = [m for _, d, m in rig.frames if d and (d.board, d.kind) == ("SEA_J2", "SeaCmd")]
    t0 = rig.plant.t
    rig.command = MOVE.hold()  # the commands change; the recording is stale
    rig.run(0.1)
    attacker = can.Bus(interface="virtual", channel=rig.channel)
    board = rig.emulator.boards["SEA_J2"]
    errors = board.rx_errors
    try:
        for msg in recorded[:20]:
            attacker.send(msg)
            rig.run(0.005)
    finally:
        attacker.shutdown()
    assert any(t.new is BoardState.HOLD for t in board.transitions if t.time_s >= t0)
    assert board.rx_errors > errors  # the board counted the rejected frames
    rig.run(0.1)
    assert board.state is BoardState.ENABLED and not rig.backend.boards["SEA_J2"].lost
    assert np.allclose(rig.torques_since(t0)[:, -2:], MOVE.sea.effort)  # clamped throughout


# --- the host's hold --------------------------------------------------------------------------


def test_replayed_stale_drive_encoder_frames_are_rejected_reported_and_move_nothing(rig):
    recorded = [m for _, d, m in rig.frames if d and (d.board, d.kind) == ("M1", "DriveEncoder")]
    rig.run(2.0)  # the drives moved on by 4 rad: the recording is stale
    host = rig.backend
    before = host.feedback.e2e.stats["M1"].rejected
    t0 = rig.plant.t
    attacker = can.Bus(interface="virtual", channel=rig.channel)
    positions, m1_held, diags = [], [], []
    try:
        for msg in recorded:  # one stale frame between the genuine ones every 5 ms
            attacker.send(msg)
            rig.run(0.005)
            positions.append(host.read().state.position[J["m1_drive_left"]])
            m1_held.append(not host.board_active("M1"))
            diags.append(rig.diag("board M1"))
    finally:
        attacker.shutdown()
    assert host.feedback.e2e.stats["M1"].rejected - before == len(recorded)  # every one
    steps = np.diff(positions)
    assert np.all(steps >= -1e-9) and np.all(steps <= 2.0 * 0.01 + 1e-6)  # no jump, ever
    assert all(m1_held)  # the host sent M1 the hold while its frames were being replayed
    m1_commands = [v for t, v in rig.seen("M1", "DriveCmd", since=t0 + 0.01)]
    assert m1_commands and all(v["VelLeft"] == 0.0 for v in m1_commands)
    m2_commands = [v for t, v in rig.seen("M2", "DriveCmd", since=t0 + 0.01)]
    assert m2_commands and all(v["VelLeft"] == 0.0 for v in m2_commands)  # one chain: all hold
    assert all(d.level is Level.WARN and "invalid" in d.message for d in diags)
    assert int(diags[-1].values["e2e.wrong_sequence"]) + int(
        diags[-1].values["e2e.implausible"]
    ) + int(diags[-1].values["e2e.repeated"]) == len(recorded)
    assert rig.diag("protocol").level is Level.WARN
    safety = rig.diag("safety")
    assert safety.level is Level.WARN and "['M1']" in safety.message
    rig.run(0.1)  # the replay is over: valid again after a few genuine frames
    assert host.board_active("M1") and rig.plant_velocity("m1_drive_left") == 2.0
    assert rig.diag("board M1").level is Level.OK and not host.boards["M1"].lost


# --- the firmware's HOLD, frame by frame ------------------------------------------------------


class _Host:
    """Feeds one module board (M1) the host's frames, with E2E counters as a host sets them."""

    def __init__(self) -> None:
        self.board = EmulatedBoard(
            "M1",
            CODEC,
            torque_constants(),
            0.0,
            boot_time_s=0.0,
            heartbeat_timeout_s=0.3,
            setpoint_timeout_s=0.1,
        )
        self.counters = {"DriveCmd": 0, "RollCmd": 0, "SetState": 0}
        self.reports: list = []

    def send(self, kind: str, t: float, counter: int | None = None, **values) -> None:
        board = "Host" if kind in ("Heartbeat", "EStop") else "M1"
        if CODEC.protected(board, kind) and counter is None:
            counter = self.counters[kind]
            self.counters[kind] = (counter + 1) % 16
        self.board.receive(Decoded(board, kind, values, counter), t)
        self.tick(t)

    def tick(self, t: float) -> None:
        self.reports += self.board.tick(t)

    def heartbeat(self, t: float) -> None:
        self.send("Heartbeat", t, Counter=1)

    def cycle(self, t: float, vel: float = 1.0) -> None:
        """One 10 ms cycle of module setpoints, with a host heartbeat."""
        self.heartbeat(t)
        self.send("DriveCmd", t, VelLeft=vel, VelRight=vel, TorqueFfLeft=0.2, TorqueFfRight=0.2)
        self.send("RollCmd", t, Vel=vel / 2, TorqueFf=0.05)

    def enable(self) -> float:
        """Valid setpoint streams, then ENABLE; returns the time of the last cycle, s."""
        for k in range(RECOVERY):
            self.cycle(0.01 * k)
        t = 0.01 * RECOVERY
        self.send("SetState", t, Request="ENABLE")
        self.cycle(t)
        assert self.board.state is BoardState.ENABLED
        return t

    def drive_left(self) -> tuple[float, float]:
        """(velocity, torque) the board applies to m1_drive_left."""
        out = self.board.outputs()["m1_drive_left"]
        return out["velocity"], out["effort"]


def test_command_frames_that_stop_hold_the_board_and_it_resumes_by_itself():
    host = _Host()
    t = host.enable()
    assert host.drive_left() == (1.0, 0.2)
    host.tick(t + 0.02)  # two frames missed: tolerated
    assert host.board.state is BoardState.ENABLED
    host.tick(t + 0.026)  # a third: HOLD, zero speed, the feed-forward kept, nothing latched
    assert host.board.state is BoardState.HOLD and host.board.holding
    assert host.drive_left() == (0.0, 0.2) and host.reports == []
    t += 0.03
    for k in range(RECOVERY):  # the frames come back
        assert host.board.state is BoardState.HOLD
        host.cycle(t + 0.01 * k, vel=2.0)
        assert host.drive_left()[0] == 0.0  # not applied before the stream is valid
    assert host.board.state is BoardState.ENABLED and not host.board.holding
    host.cycle(t + 0.01 * RECOVERY, vel=2.0)
    assert host.drive_left() == (2.0, 0.2)
    assert host.board.fault is Fault.NONE and host.reports == []


@pytest.mark.parametrize("offset", [0, -5, 7], ids=["repeated", "old", "ahead"])
def test_a_repeated_old_or_skipping_command_frame_holds_the_board_at_once(offset):
    host = _Host()
    t = host.enable()
    errors = host.board.rx_errors
    last = (host.counters["DriveCmd"] - 1) % 16
    host.send(
        "DriveCmd",
        t + 0.005,
        counter=(last + offset) % 16,
        VelLeft=5.0,
        VelRight=5.0,
        TorqueFfLeft=0.9,
        TorqueFfRight=0.9,
    )
    assert host.board.state is BoardState.HOLD
    assert host.drive_left() == (0.0, 0.2)  # the rejected frame's values were not applied
    assert host.board.rx_errors == errors + 1


def test_a_hold_that_outlasts_the_setpoint_watchdog_latches_holding():
    host = _Host()
    t = host.enable()
    k = 1
    while host.board.state is not BoardState.FAULT:
        host.heartbeat(t + 0.005 * k)  # heartbeats go on, setpoints do not
        k += 1
    assert host.board.fault is Fault.SETPOINT_TIMEOUT and 0.1 < 0.005 * k <= 0.11
    assert [r[1]["Code"] for r in host.reports] == [Fault.SETPOINT_TIMEOUT]
    assert host.board.holding and host.drive_left() == (0.0, 0.2)
    for j in range(2 * RECOVERY):  # valid frames again do not clear the latch
        host.cycle(t + 0.005 * k + 0.01 * j, vel=2.0)
    assert host.board.state is BoardState.FAULT and host.drive_left() == (0.0, 0.2)


def test_an_e_stop_in_hold_keeps_holding_and_idle_releases():
    host = _Host()
    t = host.enable()
    host.tick(t + 0.03)
    assert host.board.state is BoardState.HOLD
    host.send("EStop", t + 0.031, Active="STOP")
    assert host.board.state is BoardState.ESTOP and host.drive_left() == (0.0, 0.2)
    other = _Host()
    u = other.enable()
    other.tick(u + 0.03)
    other.send("SetState", u + 0.031, Request="IDLE")
    assert other.board.state is BoardState.READY and other.drive_left() == (0.0, 0.0)


def test_a_frame_under_the_boards_own_id_from_another_node_is_ignored():
    host = _Host()
    t = host.enable()
    heard = host.board.last_heartbeat_s
    errors = host.board.rx_errors
    own = Decoded("M1", "Heartbeat", {"State": "ENABLED", "Fault": "NONE", "RxErrors": 0}, 3)
    host.board.receive(own, t + 0.2)  # not the host's heartbeat: feeds no watchdog
    assert host.board.last_heartbeat_s == heard and host.board.rx_errors == errors + 1
