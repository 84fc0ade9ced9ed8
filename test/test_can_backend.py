"""CanBackend against the firmware emulator: safety rules and every fault-injection hook.

The plant is the EchoPlant of can_rig.py (commands in, integrated positions out — not physics):
these tests are about what crosses the bus and when. The safe state holds (zero speed, the
feed-forward and SEA torques kept); only an explicit disable releases. That the hold keeps the
robot in a vertical pipe is test_can_hold.py's.
"""

import itertools
import math
from collections import defaultdict
from dataclasses import replace

import can
import numpy as np
import pytest

from can_rig import HELD, MOVE, TORQUES, Rig, same_command
from crawler_hw_bridge.backend import CanBackend
from crawler_hw_bridge.bus import BusHealth
from crawler_hw_bridge.codec import Codec, Decoded
from crawler_hw_bridge.enums import BoardState, ConfigKey, Fault
from crawler_hw_bridge.errors import CanTimeoutError
from crawler_hw_bridge.firmware import EmulatedBoard
from crawler_hw_bridge.wiring import BOARDS, torque_constants
from crawler_model.config import load_robot_file
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import ALL_JOINTS

J = {n: i for i, n in enumerate(ALL_JOINTS)}


@pytest.fixture
def rig():
    r = Rig()
    r.command = MOVE
    yield r
    r.close()


# --- start-up ---------------------------------------------------------------------------------


def test_boards_are_configured_then_enabled_and_commands_reach_the_plant(rig):
    rig.run(0.3)
    assert set(rig.states().values()) == {BoardState.ENABLED}
    for board in rig.emulator.boards.values():  # the host's watchdog settings were applied
        assert board.config[ConfigKey.HEARTBEAT_TIMEOUT] == pytest.approx(0.3)
        assert board.config[ConfigKey.SETPOINT_TIMEOUT] == pytest.approx(0.1)
    last = rig.plant.commands[-1][1]
    assert np.allclose(last.module.velocity, 2.0) and np.allclose(last.sea.effort, [0.3, -0.2])
    state = rig.backend.read().state
    assert state.position[J["m1_drive_left"]] == pytest.approx(
        rig.plant.position[J["m1_drive_left"]], abs=0.025
    )  # 10 ms feedback cycle at 2 rad/s
    current = rig.backend.codec.message("SEA_J2", "SeaMotorFeedback").get_signal_by_name("Current")
    effort_step = current.scale * torque_constants()["sea"]  # the DBC's current resolution
    assert state.effort[J["j2_sea_motor"]] == pytest.approx(0.3, abs=effort_step / 2)
    assert all(d.level is Level.OK for d in rig.backend.diagnostics())


def test_host_heartbeat_goes_out_every_100_ms_with_a_rolling_counter(rig):
    rig.run(1.0)
    beats = rig.seen("Host", "Heartbeat")
    times = np.array([t for t, _ in beats])
    assert len(beats) == 10
    assert np.allclose(np.diff(times), 0.1, atol=0.006)
    counters = [int(v["Counter"]) for _, v in beats]
    assert counters == list(range(1, 11))


def test_no_board_is_enabled_before_every_board_reported_ready():
    rig = Rig()
    try:
        rig.command = MOVE
        rig.emulator.drop_board("SEA_J3")
        rig.run(0.5)
        assert rig.states()["SEA_J3"] is BoardState.READY  # alive but off the bus
        assert all(s is BoardState.READY for b, s in rig.states().items() if b != "SEA_J3")
        assert not rig.seen("M1", "SetState") and not rig.backend.armed
        assert all(np.all(c.module.velocity == 0) for _, c in rig.plant.commands)
        assert "SEA_J3" in rig.diag("safety").message
        rig.emulator.drop_board("SEA_J3", False)
        rig.run(0.2)
        assert set(rig.states().values()) == {BoardState.ENABLED}
        assert rig.plant_velocity("m1_drive_left") == 2.0
    finally:
        rig.close()


def test_wait_ready_returns_once_all_boards_are_ready_and_names_the_missing_ones():
    rig = Rig({"auto_enable": False})
    try:
        rig.emulator.drop_board("M3")
        with pytest.raises(CanTimeoutError, match=r"not ready after 0.3 s: \{'M3': 'silent'\}"):
            rig.backend.wait_ready(0.3, elapse=rig.emulator.step)
        rig.emulator.drop_board("M3", False)
        rig.backend.wait_ready(0.3, elapse=rig.emulator.step)
        assert all(link.ready for link in rig.backend.boards.values())
        assert set(rig.states().values()) == {BoardState.READY}  # auto_enable off
    finally:
        rig.close()


# --- staleness --------------------------------------------------------------------------------


def test_a_silent_board_goes_stale_is_sent_the_hold_and_holds_until_re_enabled(rig):
    rig.run(0.3)
    t_drop = rig.plant.t
    rig.emulator.drop_board("M2")
    rig.run(0.2)
    link = rig.backend.boards["M2"]
    assert link.stale and link.lost and rig.backend.stale_boards == ["M2"]
    diag = rig.diag("board M2")
    assert diag.level is Level.STALE and "stale" in diag.message
    assert rig.diag("safety").level is Level.ERROR
    m2_cmds = [v for t, v in rig.seen("M2", "DriveCmd", since=t_drop + 0.06)]
    assert m2_cmds and all(v["VelLeft"] == 0.0 for v in m2_cmds)  # the hold, sent anyway
    assert all(v["TorqueFfLeft"] == pytest.approx(0.1) for v in m2_cmds)
    m1_cmds = [v for t, v in rig.seen("M1", "DriveCmd", since=t_drop + 0.06)]
    assert m1_cmds and all(v["VelLeft"] == 0.0 for v in m1_cmds)  # one chain: all boards hold
    held = rig.backend.read().state.position[J["m2_drive_left"]]
    rig.run(0.1)
    assert rig.backend.read().state.position[J["m2_drive_left"]] == held  # last value kept
    # back on the bus: its firmware watchdog had latched; it holds until re-enabled
    rig.emulator.drop_board("M2", False)
    rig.run(0.3)
    assert rig.states()["M2"] is BoardState.FAULT and not link.stale
    assert rig.emulator.boards["M2"].fault is Fault.SETPOINT_TIMEOUT  # 0.1 s, before heartbeat
    assert "FAULT" in rig.diag("board M2").message and "holding" in rig.diag("board M2").message
    assert rig.plant_velocity("m2_drive_left") == 0.0
    rig.backend.set_enabled(True)
    rig.run(0.2)
    assert rig.states()["M2"] is BoardState.ENABLED and not link.lost
    assert rig.plant_velocity("m2_drive_left") == 2.0
    assert rig.plant_velocity("m1_drive_left") == 2.0  # and the others with it
    assert np.allclose(rig.torques_since(t_drop), TORQUES)  # never released on the way


def test_board_reboot_is_reconfigured_and_needs_re_enable(rig):
    rig.run(0.3)
    board = rig.emulator.boards["M3"]
    rig.emulator.boards["M3"] = EmulatedBoard(
        "M3",
        rig.emulator.codec,
        torque_constants(),
        rig.plant.t,
        boot_time_s=0.05,
        heartbeat_timeout_s=1.0,
        setpoint_timeout_s=1.0,
    )
    rig.run(0.3)
    new = rig.emulator.boards["M3"]
    assert new.config[ConfigKey.HEARTBEAT_TIMEOUT] == pytest.approx(0.3)  # re-sent after BOOT
    assert new.state is BoardState.READY and rig.backend.boards["M3"].lost
    assert board is not new
    rig.backend.set_enabled(True)
    rig.run(0.1)
    assert new.state is BoardState.ENABLED


# --- e-stop -----------------------------------------------------------------------------------


def test_e_stop_frame_at_once_repeated_while_latched_and_released_by_reset(rig):
    rig.run(0.3)
    t0 = rig.plant.t
    rig.backend.set_e_stop(True)
    first = rig.seen("Host", "EStop", since=t0 - 1e-9)
    assert first and first[0][1]["Active"] == "STOP" and first[0][0] == pytest.approx(t0)
    rig.run(0.5)
    stops = [t for t, v in rig.seen("Host", "EStop", since=t0 - 1e-9) if v["Active"] == "STOP"]
    assert len(stops) == 5 and np.allclose(np.diff(stops), 0.1, atol=0.006)
    assert set(rig.states().values()) == {BoardState.ESTOP}
    assert same_command(rig.plant.commands[-1][1], HELD)  # the boards hold
    assert rig.diag("safety").level is Level.ERROR
    assert rig.diag("safety").message == "e-stop latched: holding"
    rig.backend.set_e_stop(False)
    rig.run(0.2)
    assert rig.seen("Host", "EStop", since=t0 + 0.5)[0][1]["Active"] == "RELEASE"
    assert set(rig.states().values()) == {BoardState.ENABLED}
    assert rig.plant_velocity("m3_roll") == 2.0
    # e-stop, release (ESTOP -> READY, holding) and re-enable (from the hold): never released
    assert np.allclose(rig.torques_since(t0), TORQUES)


def test_stop_sends_the_e_stop_frame_and_the_boards_hold_without_the_host(rig):
    rig.run(0.3)
    rig.backend.stop()
    rig.emulator.receive_pending()
    assert rig.seen("Host", "EStop")[-1][1]["Active"] == "STOP"
    assert set(rig.states().values()) == {BoardState.ESTOP}
    rig.backend.stop()  # idempotent
    rig.run(1.0, host=False)
    assert set(rig.states().values()) == {BoardState.ESTOP}
    assert same_command(rig.plant.commands[-1][1], HELD)


def test_a_new_session_releases_boards_left_in_e_stop_but_never_an_external_e_stop(rig):
    rig.run(0.3)
    t_stop = rig.plant.t
    rig.backend.stop()
    rig.emulator.receive_pending()
    rig.backend = CanBackend(  # a new host session on the same (e-stopped) boards
        rig.backend.config, open_bus=rig.emulator.host_bus_opener(), clock=rig.plant.now_s
    )
    rig.backend.start()
    rig.run(0.3)
    assert set(rig.states().values()) == {BoardState.ENABLED}
    assert np.allclose(rig.torques_since(t_stop), TORQUES)  # held across the two sessions
    rig.run(1.0)  # outside the release window an e-stop from elsewhere on the bus holds
    other = can.Bus(interface="virtual", channel=rig.channel)
    try:
        other.send(can.Message(arbitration_id=0, data=b"\x01", is_extended_id=False))
        rig.run(0.5)
        assert set(rig.states().values()) == {BoardState.ESTOP}
        assert all(link.lost for link in rig.backend.boards.values())
    finally:
        other.shutdown()


def test_a_new_session_without_auto_enable_keeps_the_boards_holding_until_a_disable(rig):
    rig.run(0.3)
    rig.backend.stop()
    rig.emulator.receive_pending()
    rig.backend = CanBackend(
        replace(rig.backend.config, auto_enable=False),
        open_bus=rig.emulator.host_bus_opener(),
        clock=rig.plant.now_s,
    )
    rig.backend.start()
    rig.run(0.3)
    assert set(rig.states().values()) == {BoardState.READY}  # e-stop released, not enabled
    assert same_command(rig.plant.commands[-1][1], HELD)  # not enabling is no release
    assert rig.diag("safety").message == "disabled (enable to arm)"
    rig.backend.set_enabled(False)
    rig.run(0.1)
    assert same_command(rig.plant.commands[-1][1], RobotCommand.zero())
    assert "released" in rig.diag("safety").message


# --- the explicit release ---------------------------------------------------------------------


def test_disable_is_the_one_release_also_during_an_e_stop(rig):
    rig.run(0.3)
    rig.backend.set_e_stop(True)
    rig.run(0.2)
    assert same_command(rig.plant.commands[-1][1], HELD)
    t0 = rig.plant.t
    rig.backend.set_enabled(False)
    rig.run(0.1)
    assert set(rig.states().values()) == {BoardState.ESTOP}
    assert same_command(
        rig.plant.commands[-1][1], RobotCommand.zero()
    )  # SetState(IDLE) dropped the hold
    assert rig.diag("safety").message == "e-stop latched"  # no longer holding
    assert {v["Request"] for _, v in rig.seen("SEA_J2", "SetState", since=t0 - 1e-9)} == {"IDLE"}
    sent = rig.seen("SEA_J2", "SeaCmd", since=t0 + 0.01)
    assert sent and all(v["Torque"] == 0.0 for _, v in sent)  # zeros once disabled
    rig.backend.set_e_stop(False)
    rig.run(0.2)
    assert set(rig.states().values()) == {BoardState.READY}
    assert same_command(rig.plant.commands[-1][1], RobotCommand.zero())
    rig.backend.set_enabled(True)
    rig.run(0.2)
    assert set(rig.states().values()) == {BoardState.ENABLED}
    assert same_command(rig.plant.commands[-1][1], MOVE)
    rig.backend.set_enabled(False)  # from ENABLED: IDLE -> READY, off
    rig.run(0.1)
    assert set(rig.states().values()) == {BoardState.READY}
    assert same_command(rig.plant.commands[-1][1], RobotCommand.zero())


def test_a_board_fault_that_cannot_hold_releases_that_board_only(rig):
    rig.run(0.3)
    rig.emulator.fail_board("SEA_J2", Fault.OVERCURRENT)
    rig.run(0.1)
    last = rig.plant.commands[-1][1]
    assert np.array_equal(last.sea.effort, [0.0, -0.2])  # SEA_J2 released, SEA_J3 carries on
    assert rig.backend.boards["SEA_J2"].lost
    assert "FAULT OVERCURRENT" in rig.diag("board SEA_J2").message
    assert "released until re-enabled" in rig.diag("board SEA_J2").message
    rig.backend.set_enabled(True)
    rig.run(0.1)
    assert rig.states()["SEA_J2"] is BoardState.ENABLED
    assert np.array_equal(rig.plant.commands[-1][1].sea.effort, [0.3, -0.2])


# --- commands and bad frames ------------------------------------------------------------------


def test_commands_outside_the_dbc_ranges_are_clamped_and_reported(rig):
    rig.command = RobotCommand(
        ModuleCommand(velocity=np.full(9, 50.0), effort=np.full(9, -3.0)),
        SeaCommand(effort=np.array([5.0, -5.0])),
    )
    rig.run(0.3)
    last = rig.plant.commands[-1][1]
    assert np.allclose(last.module.velocity[:6], 12.0) and np.allclose(
        last.module.velocity[6:], 3.62
    )
    assert np.allclose(last.module.effort[:6], -1.0) and np.allclose(last.module.effort[6:], -0.245)
    assert np.allclose(last.sea.effort, [1.0, -1.0])
    clamps = rig.backend.clamps
    assert clamps[("M1_DriveCmd", "VelLeft")] > 10 and clamps[("SEA_J3_SeaCmd", "Torque")] > 10
    diag = rig.diag("protocol")
    assert diag.level is Level.WARN and diag.values["clamped.M1_DriveCmd.VelLeft"] != "0"


def test_unknown_ids_wrong_dlc_and_bad_crc_on_the_bus_are_counted_and_ignored(rig):
    rig.run(0.3)
    other = can.Bus(interface="virtual", channel=rig.channel)
    hb = rig.backend.codec.arbitration_id("M1", "Heartbeat")
    try:
        for arbitration_id, data in [
            (0x7FF, b"\x00" * 8),
            (0x3E1, b"\x01"),
            (hb, b"\x04\x00"),
            (hb, b"\x04\x00\x00\x00\x00\x00"),
            (hb, b"\x04\x00\x00\x01\x00"),  # ESTOP, counter 1, CRC 0: not its CRC
        ]:
            other.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False))
        rig.run(0.1)
    finally:
        other.shutdown()
    stats = rig.backend.codec.stats
    assert (stats.unknown_id, stats.bad_dlc, stats.bad_crc) == (2, 2, 1)
    assert (
        rig.backend.boards["M1"].state is BoardState.ENABLED
    )  # the bad heartbeats changed nothing
    assert rig.diag("protocol").level is Level.WARN
    assert rig.emulator.boards["M1"].rx_errors == 3  # the board saw the bad frames too


# --- the firmware watchdog --------------------------------------------------------------------


CODEC = Codec.from_file()
_COUNTERS = defaultdict(itertools.count)  # kind -> the host's E2E counter


def _board(**kw):
    args = {"boot_time_s": 0.05, "heartbeat_timeout_s": 0.3, "setpoint_timeout_s": 0.1} | kw
    return EmulatedBoard("SEA_J2", CODEC, torque_constants(), 0.0, **args)


def _frame(kind, **values):
    """A decoded host frame to SEA_J2 (protected kinds carry the next E2E counter)."""
    board = "SEA_J2" if kind not in ("Heartbeat", "EStop") else "Host"
    counter = next(_COUNTERS[kind]) % 16 if CODEC.protected(board, kind) else None
    return Decoded(board, kind, values, counter)


def _enable(board, t):
    """Heartbeat, a valid (E2E) setpoint stream, then ENABLE at ``t``."""
    board.receive(_frame("Heartbeat", Counter=1), t)
    n = CODEC.e2e_config.recovery_frames
    for k in range(n):
        board.receive(_frame("SeaCmd", Torque=0.0), t - 0.005 * (n - 1 - k))
    board.tick(t)
    board.receive(_frame("SetState", Request="ENABLE"), t)
    assert board.state is BoardState.ENABLED


def _sea_torque(board):
    return board.outputs()["j2_sea_motor"]["effort"]


@pytest.mark.parametrize(
    ("feed_heartbeat", "feed_setpoint", "fault", "trip_s"),
    [(False, True, Fault.HEARTBEAT_TIMEOUT, 0.3), (True, False, Fault.SETPOINT_TIMEOUT, 0.1)],
)
@pytest.mark.parametrize("clear", ["ENABLE", "IDLE"])
def test_watchdog_trips_holds_and_latches_until_an_explicit_request(
    feed_heartbeat, feed_setpoint, fault, trip_s, clear
):
    board = _board()
    _enable(board, 0.1)
    reports, t, tripped_at = [], 0.1, None
    while t < 1.0:
        t = round(t + 0.005, 6)
        if feed_heartbeat:
            board.receive(_frame("Heartbeat", Counter=2), t)
        if feed_setpoint:
            board.receive(_frame("SeaCmd", Torque=0.5), t)
        reports += board.tick(t)
        if reports and tripped_at is None:
            tripped_at = t
    assert board.fault is fault and len(reports) == 1  # reported once, on entry
    assert reports[0][0] == "FaultReport" and reports[0][1]["Code"] is fault
    assert tripped_at - 0.1 == pytest.approx(trip_s, abs=0.006)
    # the host is lost: the board holds its last torque setpoint
    expected_hold = 0.5 if feed_setpoint else 0.0  # never fed: the zero it was enabled with
    assert board.holding and _sea_torque(board) == expected_hold
    # the host resumes: heartbeats and setpoints neither clear the latch nor change the hold
    for _ in range(5):
        t += 0.005
        board.receive(_frame("Heartbeat", Counter=3), t)
        board.receive(_frame("SeaCmd", Torque=0.7), t)
        board.tick(t)
    assert board.state is BoardState.FAULT and _sea_torque(board) == expected_hold
    board.receive(_frame("SetState", Request=clear), t)
    assert board.fault is Fault.NONE and not board.holding
    if clear == "IDLE":  # the explicit release
        assert board.state is BoardState.READY and _sea_torque(board) == 0.0
        board.receive(_frame("SetState", Request="ENABLE"), t)
        assert board.state is BoardState.ENABLED and _sea_torque(board) == 0.0  # from zero
    else:  # the re-enable: resumes from the hold
        assert board.state is BoardState.ENABLED and _sea_torque(board) == expected_hold
    board.receive(_frame("SeaCmd", Torque=0.7), t)
    assert _sea_torque(board) == 0.7


def test_e_stop_holds_its_release_keeps_the_hold_and_idle_releases_in_any_state():
    board = _board()
    _enable(board, 0.1)
    board.receive(_frame("SeaCmd", Torque=0.4), 0.1)
    board.receive(_frame("EStop", Active="STOP"), 0.11)
    board.receive(_frame("SeaCmd", Torque=0.9), 0.12)  # ignored: the hold is what was applied
    assert board.state is BoardState.ESTOP and _sea_torque(board) == 0.4
    board.receive(_frame("EStop", Active="RELEASE"), 0.13)
    assert board.state is BoardState.READY and _sea_torque(board) == 0.4  # still holding
    board.receive(_frame("SetState", Request="ENABLE"), 0.14)
    assert board.state is BoardState.ENABLED and _sea_torque(board) == 0.4  # from the hold
    board.receive(_frame("EStop", Active="STOP"), 0.15)
    board.receive(_frame("SetState", Request="IDLE"), 0.16)  # disabled during the e-stop
    assert board.state is BoardState.ESTOP and _sea_torque(board) == 0.0
    board.receive(_frame("EStop", Active="RELEASE"), 0.17)
    assert board.state is BoardState.READY and _sea_torque(board) == 0.0
    assert not board.holding
    # an e-stop of a board that was never enabled holds nothing
    idle = _board()
    idle.receive(_frame("EStop", Active="STOP"), 0.01)
    assert idle.state is BoardState.ESTOP and _sea_torque(idle) == 0.0


@pytest.mark.parametrize(
    ("fault", "holds"),
    [(Fault.OVERCURRENT, False), (Fault.ENCODER, False), (Fault.SETPOINT_TIMEOUT, True)],
)
def test_a_fault_of_the_board_itself_releases_unless_it_is_a_watchdog_fault(fault, holds):
    board = _board()
    _enable(board, 0.1)
    board.receive(_frame("SeaCmd", Torque=0.4), 0.1)
    kind, report = board.fail(fault, 0.12)
    assert (kind, report["Code"], board.state) == ("FaultReport", fault, BoardState.FAULT)
    assert board.holding is holds and _sea_torque(board) == (0.4 if holds else 0.0)


def test_a_board_refuses_enable_without_a_fresh_host_heartbeat_and_during_boot():
    board = _board()
    board.receive(_frame("SetState", Request="ENABLE"), 0.01)
    assert board.state is BoardState.BOOT
    board.tick(0.06)
    board.receive(_frame("SetState", Request="ENABLE"), 0.06)
    assert board.state is BoardState.READY  # never heard the host
    board.receive(_frame("EStop", Active="STOP"), 0.07)
    board.receive(_frame("Heartbeat", Counter=1), 0.07)
    board.receive(_frame("SetState", Request="ENABLE"), 0.07)
    assert board.state is BoardState.ESTOP
    board.receive(_frame("EStop", Active="RELEASE"), 0.08)
    assert board.state is BoardState.READY


def test_host_silence_trips_every_board_into_a_hold_and_the_host_sees_the_latched_faults(rig):
    rig.run(0.3)
    t0 = rig.plant.t
    rig.run(0.2, host=False)
    assert {b.fault for b in rig.emulator.boards.values()} == {Fault.SETPOINT_TIMEOUT}
    assert all(same_command(c, HELD) for _, c in rig.plant.commands[-10:])
    rig.run(0.2)
    assert set(rig.states().values()) == {BoardState.FAULT}
    assert all(link.lost for link in rig.backend.boards.values())
    assert all(link.fault_reports == 1 for link in rig.backend.boards.values())
    assert all(
        same_command(c, HELD) for _, c in rig.plant.commands[-10:]
    )  # the host does not release
    rig.backend.set_enabled(True)
    rig.run(0.2)
    assert set(rig.states().values()) == {BoardState.ENABLED}  # ENABLE cleared the latches
    requests = {v["Request"] for _, v in rig.seen("M1", "SetState", since=t0)}
    assert requests == {"ENABLE"}  # no IDLE: the latch is cleared without a release
    assert rig.plant_velocity("m1_drive_left") == 2.0
    assert np.allclose(rig.torques_since(t0), TORQUES)  # held throughout, never released


# --- fault injection --------------------------------------------------------------------------


def test_delayed_frames_lag_the_plant_and_a_long_delay_goes_stale(rig):
    rig.run(0.3)
    rig.emulator.delay_frames("M1", 0.03)
    rig.run(0.3)
    assert not rig.backend.boards["M1"].stale  # 30 ms < rx_timeout 50 ms
    lag = (
        rig.plant.position[J["m1_drive_left"]]
        - rig.backend.read().state.position[J["m1_drive_left"]]
    )
    assert 2.0 * 0.029 <= lag <= 2.0 * 0.045  # 2 rad/s × (delay + up to one 10 ms cycle)
    rig.emulator.delay_frames("M1", 0.2)
    rig.run(0.4)
    assert rig.backend.boards["M1"].stale_events == 1 and rig.backend.boards["M1"].lost
    assert rig.emulator.stats.delayed > 0


def test_corrupted_payloads_are_rejected_and_total_corruption_goes_stale(rig):
    rig.run(0.3)
    rig.emulator.corrupt_payloads("SEA_J2", 0.5)
    rig.run(0.5)
    stats = rig.backend.codec.stats
    assert stats.bad_dlc + stats.out_of_range + stats.unknown_id > 20
    state = rig.backend.read().state
    assert np.all(np.isfinite(state.position)) and np.all(np.isfinite(state.effort))
    assert rig.diag("protocol").level is Level.WARN
    rig.emulator.corrupt_payloads("SEA_J2", 1.0)
    rig.run(0.2)
    assert rig.backend.boards["SEA_J2"].stale
    assert rig.emulator.stats.corrupted > 0


def test_a_flood_of_unknown_frames_is_counted_and_the_boards_stay_fresh(rig):
    rig.run(0.3)
    rig.emulator.flood(20_000.0, 0.5)
    rig.run(0.6)
    assert rig.backend.codec.stats.unknown_id == rig.emulator.stats.flood >= 9_900
    assert rig.backend.stale_boards == [] and set(rig.states().values()) == {BoardState.ENABLED}
    assert rig.backend.read().state.position[J["m2_roll"]] == pytest.approx(
        rig.plant.position[J["m2_roll"]], abs=0.025
    )


def test_forced_bus_off_is_detected_reported_and_recovered_with_backoff(rig):
    rig.run(0.3)
    t0 = rig.plant.t
    rig.emulator.force_bus_off(0.5)
    rig.run(0.05)
    bus = rig.backend.bus
    assert bus.health is BusHealth.BUS_OFF
    assert rig.diag("bus").level is Level.ERROR and "BUS_OFF" in rig.diag("bus").message
    attempts = []
    while rig.plant.t < t0 + 2.0:
        before = bus.stats.reopen_attempts
        rig.run(0.005)
        if bus.stats.reopen_attempts > before:
            attempts.append(rig.plant.t - t0)
    assert bus.health is BusHealth.ACTIVE and bus.stats.bus_off_events >= 2
    gaps = np.diff(attempts)
    assert attempts[0] == pytest.approx(0.1, abs=0.011)
    assert np.all(gaps[1:] >= 1.9 * gaps[:-1] - 0.011)  # back-off doubles while it fails
    assert attempts[-1] >= 0.5  # it was re-opened after the fault was over
    # the boards lost the host for > 0.1 s: latched SETPOINT_TIMEOUT, holding until re-enabled
    assert set(rig.states().values()) == {BoardState.FAULT}
    assert all(link.lost for link in rig.backend.boards.values())
    assert same_command(rig.plant.commands[-1][1], HELD)
    rig.backend.set_enabled(True)
    rig.run(0.2)
    assert set(rig.states().values()) == {BoardState.ENABLED}
    assert rig.diag("bus").level is Level.OK
    assert np.allclose(rig.torques_since(t0), TORQUES)


def test_spring_estimates_take_the_typed_robot_section():
    from crawler_hw_bridge.config import CanConfig

    robot = load_robot_file().robot
    springs = robot.springs.model_copy(update={"stiffness_nm_per_deg": (0.01, 0.0, 0.0, 0.02)})
    config = CanConfig.from_params({"spring_reference_rad": [1.0, 1.0]})
    default = CanBackend(config).read().state.effort  # nothing received: every joint at 0 rad
    mine = CanBackend(config, robot=robot.model_copy(update={"springs": springs})).read()
    k = robot.springs.stiffness_nm_per_deg
    # tau = preload - k (q - reference) with k in Nm/rad, at q = 0, reference 1 rad
    assert (default[J["j1"]], default[J["j4"]]) == pytest.approx(
        (math.degrees(k[0]), math.degrees(k[-1]))
    )
    assert (mine.state.effort[J["j1"]], mine.state.effort[J["j4"]]) == pytest.approx(
        (math.degrees(0.01), math.degrees(0.02))
    )


def test_diagnostics_before_start_and_backend_values_are_finite():
    rig = Rig()
    try:
        names = [d.name for d in rig.backend.diagnostics()]
        assert {f"omnicrawler/can: board {b}" for b in BOARDS} <= set(names)
        assert all(math.isfinite(v) for v in rig.backend.read().state.position)
    finally:
        rig.close()
