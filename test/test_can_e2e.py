"""End-to-end protection, pure: the CRC, the counter in the frames, the receiver's check (counter
wrap, lost frames, repeats, replays, timeouts, recovery) and the host's position plausibility."""

import math

import pytest

from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.e2e import (
    COUNTER_SIGNAL,
    CRC_SIGNAL,
    E2EConfig,
    E2ELayout,
    E2EStats,
    E2EStatus,
    E2EStream,
    crc8,
)
from crawler_hw_bridge.host_rx import Feedback
from crawler_model.config import load_robot_file

CODEC = Codec.from_file()
OK, INIT = E2EStatus.OK, E2EStatus.INIT
REPEATED, WRONG = E2EStatus.REPEATED, E2EStatus.WRONG_SEQUENCE
CYCLE_S = 0.01


# --- the CRC and the frames -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("arbitration_id", "payload", "crc"),
    [  # the CRC-8/SAE-J1850 check vectors of the AUTOSAR CRC library, split as id + payload
        (0x0000, "0000", 0x59),
        (0x01F2, "83", 0x37),
        (0xAA0F, "0055", 0x79),
        (0xFF00, "5511", 0xB8),
        (0x2233, "55AABBCCDDEEFF", 0xCB),
        (0x6B92, "55", 0x8C),
        (0xFFFF, "FFFF", 0x74),
    ],
)
def test_crc_is_sae_j1850_over_the_id_little_endian_then_the_payload(arbitration_id, payload, crc):
    assert crc8(arbitration_id, bytes.fromhex(payload)) == crc


def _protected_messages():
    return [m for m in CODEC.db.messages if E2ELayout.of(m) is not None]


def _split(name: str) -> tuple[str, str]:
    board = next(b for b in (*CODEC.boards, HOST) if name.startswith(b + "_"))
    return board, name[len(board) + 1 :]


def test_commands_state_and_measurement_frames_are_protected_and_nothing_else():
    kinds = {_split(m.name)[1] for m in _protected_messages()}
    assert kinds == {
        "DriveCmd",
        "RollCmd",
        "SeaCmd",
        "SetState",
        "Heartbeat",  # the boards' (the host's carries its own rolling counter only)
        "DriveEncoder",
        "DriveVelCurrent",
        "RollFeedback",
        "SeaMotorFeedback",
        "JointEncoder",
        "ImuQuat",
        "ImuGyro",
        "ImuAccel",
    }
    assert not CODEC.protected(HOST, "Heartbeat") and not CODEC.protected(HOST, "EStop")
    for m in _protected_messages():  # 4-bit counter below the CRC in the last byte
        counter = m.get_signal_by_name(COUNTER_SIGNAL)
        crc = m.get_signal_by_name(CRC_SIGNAL)
        assert (counter.start, counter.length) == (8 * m.length - 12, 4), m.name
        assert (crc.start, crc.length) == (8 * m.length - 8, 8), m.name
        others = [s for s in m.signals if s not in (counter, crc)]
        assert max(s.start + s.length for s in others) <= counter.start, m.name


def test_the_counter_counts_per_id_and_wraps_at_16():
    codec = Codec.from_file()
    values = {"Torque": 0.1}
    counters = [codec.encode("SEA_J2", "SeaCmd", values) for _ in range(18)]
    other = codec.encode("SEA_J3", "SeaCmd", values)
    decoded = [codec.decode(e.arbitration_id, e.data).counter for e in counters]
    assert decoded == [*range(16), 0, 1]
    assert codec.decode(other.arbitration_id, other.data).counter == 0  # its own sequence
    assert codec.decode(*_encoded(codec, counter=9)).counter == 9  # an explicit counter


def _encoded(codec, counter=None):
    e = codec.encode("M1", "DriveEncoder", {"PosLeft": 1.0, "PosRight": -2.0}, counter=counter)
    return e.arbitration_id, e.data


@pytest.mark.parametrize("bit", range(64))
def test_any_single_bit_flip_fails_the_crc(bit):
    codec = Codec.from_file()
    arbitration_id, data = _encoded(codec)
    flipped = bytearray(data)
    flipped[bit // 8] ^= 1 << (bit % 8)
    assert codec.decode(arbitration_id, bytes(flipped)) is None
    assert codec.stats.bad_crc == 1 and codec.stats.rejected == 1


def test_a_frame_under_another_id_fails_the_crc():
    codec = Codec.from_file()
    _, data = _encoded(codec)
    m2 = codec.arbitration_id("M2", "DriveEncoder")  # same layout, another board
    assert codec.decode(m2, data) is None and codec.stats.bad_crc == 1


# --- the receiver's check ---------------------------------------------------------------------


def _stream(cyclic=True, max_delta=2, recovery=3) -> E2EStream:
    return E2EStream(E2EConfig(max_delta, recovery), 16, CYCLE_S, cyclic, E2EStats())


def _run(stream, frames):
    """``frames``: (counter, time in cycles); returns the statuses and validity after each."""
    out = []
    for counter, cycles in frames:
        status = stream.check(counter, cycles * CYCLE_S)
        out.append((status, stream.valid(cycles * CYCLE_S)))
    return out


_CODES = {"I": INIT, "O": OK, "R": REPEATED, "W": WRONG}


@pytest.mark.parametrize(
    ("frames", "statuses", "validity"),
    [
        # first frame, then in sequence across the wrap: valid once 3 were accepted in a row
        ([(13, 0), (14, 1), (15, 2), (0, 3), (1, 4)], "IOOOO", "--vvv"),
        # one frame lost: still OK; two lost: the stream timed out, the next is INIT
        ([(0, 0), (1, 1), (2, 2), (4, 4), (7, 7), (8, 8), (9, 9)], "IOOOIOO", "--vv--v"),
        # a repeat is rejected and the stream needs 3 in a row again
        ([(0, 0), (1, 1), (2, 2), (2, 2.5), (3, 3), (4, 4), (5, 5)], "IOOROOO", "--v---v"),
        # a replayed old frame (counter behind) between genuine ones: rejected, the reference kept
        ([(5, 0), (6, 1), (7, 2), (1, 2.5), (8, 3), (9, 4), (10, 5)], "IOOWOOO", "--v---v"),
        # a frame too far ahead is rejected, the genuine sequence carries on
        ([(0, 0), (1, 1), (2, 2), (9, 2.5), (3, 3)], "IOOWO", "--v--"),
    ],
    ids=["wrap", "lost", "repeat", "replay", "ahead"],
)
def test_cyclic_stream_check(frames, statuses, validity):
    """``frames``: (counter, time in cycles); statuses I/O/R/W; validity after each (v)."""
    expected = [(_CODES[c], v == "v") for c, v in zip(statuses, validity, strict=True)]
    assert _run(_stream(), frames) == expected


def test_a_replay_burst_keeps_the_stream_invalid_until_it_ends():
    stream = _stream()
    statuses = _run(stream, [(0, 0), (1, 1), (2, 2)])
    for k in range(3, 13):  # genuine frames every cycle, an old recording in between
        statuses += _run(stream, [(k % 16, k), ((k + 8) % 16, k + 0.5)])
    assert all(not valid for _, valid in statuses[4:])  # from the first replayed frame
    assert stream.stats.wrong_sequence == 10 and stream.stats.accepted == 13
    assert _run(stream, [(13, 13), (14, 14), (15, 15)])[-1] == (OK, True)


def test_a_silent_stream_times_out_and_resynchronises_on_any_counter():
    stream = _stream()
    _run(stream, [(3, 0), (4, 1), (5, 2)])
    assert stream.valid(0.02 + 2.4 * CYCLE_S) and not stream.valid(0.02 + 2.6 * CYCLE_S)
    assert _run(stream, [(12, 30), (13, 31), (14, 32)]) == [(INIT, False), (OK, False), (OK, True)]
    assert stream.stats.resyncs == 1


def test_event_frames_are_only_checked_for_repeats_and_time_out_like_the_heartbeat():
    stream = _stream(cyclic=False)
    assert [s for s, _ in _run(stream, [(0, 0), (7, 1), (7, 2), (8, 3)])] == [
        INIT,
        OK,
        REPEATED,
        OK,
    ]
    assert stream.check(8, 3 * CYCLE_S + stream.timeout_s + 0.001) is INIT  # sender restarted


def test_a_plausibility_check_rejects_without_moving_the_reference():
    stream = _stream()
    _run(stream, [(0, 0), (1, 1), (2, 2)])
    assert stream.check(3, 3 * CYCLE_S, plausible=lambda d: False) is E2EStatus.IMPLAUSIBLE
    assert stream.check(3, 3.1 * CYCLE_S) is OK  # the genuine frame with the same counter
    assert stream.stats.implausible == 1


@pytest.mark.parametrize(("max_delta", "recovery"), [(0, 3), (2, 0)])
def test_invalid_e2e_parameters_are_refused(max_delta, recovery):
    with pytest.raises(ValueError, match="invalid E2E"):
        E2EConfig(max_delta, recovery)


def test_the_dbc_carries_the_e2e_parameters():
    assert CODEC.e2e_config == E2EConfig(max_delta_counter=2, recovery_frames=3)


# --- the host's plausibility check ------------------------------------------------------------


def _feed(feedback, codec, board, kind, values, counter, now_s):
    e = codec.encode(board, kind, values, counter=counter)
    decoded = codec.decode(e.arbitration_id, e.data)
    status = feedback.check(decoded, now_s)
    if status in (OK, INIT):
        feedback.store(decoded)
    return status


@pytest.mark.parametrize(
    ("kind", "signal", "jump_rad", "status"),
    [
        ("DriveEncoder", "PosLeft", -4.0, E2EStatus.IMPLAUSIBLE),  # the replay attack's jump
        ("DriveEncoder", "PosLeft", 0.2, OK),  # 20 rad/s over 10 ms: fast, but possible
        ("JointEncoder", "Pos", 6.2, OK),  # -3.1 -> 3.1 rad: an absolute angle wraps at ±π
        ("JointEncoder", "Pos", 1.0, E2EStatus.IMPLAUSIBLE),
    ],
)
def test_a_position_that_jumps_faster_than_its_joint_can_move_is_implausible(
    kind, signal, jump_rad, status
):
    codec = Codec.from_file()
    feedback = Feedback(codec, load_robot_file().robot, (0.0, 0.0), ((1, 1), (0, 0), (0, 0)))
    board = "SEA_J2" if kind == "JointEncoder" else "M1"
    cycle_s = codec.cycle_time_s(board, kind)
    names = [s.name for s in codec.message(board, kind).signals if s.name not in ("Counter", "Crc")]
    start = dict.fromkeys(names, 0.0) | {signal: -3.1 if kind == "JointEncoder" else 5.0}
    for k in range(3):
        assert _feed(feedback, codec, board, kind, start, k, k * cycle_s) in (OK, INIT)
    moved = start | {signal: math.remainder(start[signal] + jump_rad, 2 * math.pi)}
    if kind == "DriveEncoder":
        moved[signal] = start[signal] + jump_rad
    assert _feed(feedback, codec, board, kind, moved, 3, 3 * cycle_s) is status
    kept = feedback.value(board, kind, signal)
    assert kept == pytest.approx(moved[signal] if status is OK else start[signal], abs=2e-3)
