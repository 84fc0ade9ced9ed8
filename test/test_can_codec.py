"""The CAN protocol as data: the DBC's consistency, codec round trips, clamping, rejection, load.
(The E2E counter and CRC: test_can_e2e.py.)"""

import math
import re
from pathlib import Path

import pytest

from crawler_hw_bridge.busload import bus_load, frame_bits, schedule
from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.e2e import COUNTER_SIGNAL, CRC_SIGNAL, E2ELayout
from crawler_hw_bridge.enums import BoardState, ConfigKey, EStopAction, Fault, Request
from crawler_hw_bridge.errors import CanInitError
from crawler_hw_bridge.wiring import BOARDS, WIRING, torque_constants
from crawler_model.config import load_robot_file, node_parameters

CODEC = Codec.from_file()
MESSAGES = sorted(CODEC.db.messages, key=lambda m: m.frame_id)
ROOT = Path(__file__).parents[1]


def _split(name: str) -> tuple[str, str]:
    for board in (*CODEC.boards, HOST):
        if name.startswith(board + "_"):
            return board, name[len(board) + 1 :]
    raise AssertionError(name)


def _values(message, fraction: float) -> dict:
    """Signal values at ``fraction`` of each range (enumerations: a choice by fraction), without
    the E2E signals (the codec fills them)."""
    out = {}
    for sig in message.signals:
        if E2ELayout.of(message) is not None and sig.name in (COUNTER_SIGNAL, CRC_SIGNAL):
            continue
        if sig.choices:
            names = [str(v) for v in sig.choices.values()]
            out[sig.name] = names[int(fraction * (len(names) - 1))]
        else:
            out[sig.name] = sig.minimum + fraction * (sig.maximum - sig.minimum)
    return out


# --- the DBC ----------------------------------------------------------------------------------


def test_ids_follow_node_id_shift_5_or_cmd_and_are_unique_11_bit():
    ids = [m.frame_id for m in MESSAGES]
    assert len(ids) == len(set(ids))
    for m in MESSAGES:
        board, _ = _split(m.name)
        node = 0 if board == HOST else CODEC.node_ids[board]
        assert m.frame_id >> 5 == node and m.frame_id <= 0x7FF and not m.is_extended_frame


def test_e_stop_is_the_highest_priority_frame_and_a_broadcast():
    estop = CODEC.message(HOST, "EStop")
    assert estop.frame_id == 0 == min(m.frame_id for m in MESSAGES)
    assert set(estop.receivers) == set(BOARDS)


@pytest.mark.parametrize("board", BOARDS)
def test_every_board_has_heartbeat_fault_config_and_state_frames(board):
    for kind in ("Heartbeat", "FaultReport", "SetState", "ConfigSet", "ConfigAck"):
        assert CODEC.has(board, kind), kind
    assert CODEC.cycle_time_s(board, "Heartbeat") == pytest.approx(0.1)


def test_every_wired_signal_exists_with_a_unit():
    for w in WIRING:
        for ref in (w.position, w.velocity, w.current, w.command_velocity, w.command_effort):
            if ref is not None:
                sig = CODEC.message(w.board, ref.kind).get_signal_by_name(ref.signal)
                assert sig.unit in ("rad", "rad/s", "A", "Nm"), (w.joint, ref)


def test_cyclic_frames_carry_cycle_times_and_event_frames_none():
    for m in MESSAGES:
        if m.send_type in ("Cyclic", "IfActive"):
            assert m.cycle_time and m.cycle_time > 0, m.name
        else:
            assert not m.cycle_time, m.name


def test_scaling_matches_the_encoders_and_limits_of_robot_yaml():
    robot = load_robot_file().robot

    def factor(board, kind, signal):
        return CODEC.message(board, kind).get_signal_by_name(signal).scale

    cpr = {
        g: getattr(robot, g).encoder_counts_per_motor_rev * getattr(robot, g).gear_ratio
        for g in ("drive", "roll", "sea")
    }
    assert factor("M1", "DriveEncoder", "PosLeft") == pytest.approx(2 * math.pi / cpr["drive"])
    assert factor("M1", "RollFeedback", "Pos") == pytest.approx(2 * math.pi / cpr["roll"])
    assert factor("SEA_J2", "SeaMotorFeedback", "Pos") == pytest.approx(2 * math.pi / cpr["sea"])
    joint_cpr = robot.springs.joint_encoder_counts_per_rev
    assert factor("SEA_J2", "JointEncoder", "Pos") == pytest.approx(2 * math.pi / joint_cpr)
    assert CODEC.signal_range("M1", "DriveCmd", "VelLeft")[1] == robot.drive.no_load_speed_radps
    assert (
        CODEC.signal_range("M1", "DriveCmd", "TorqueFfLeft")[1] == robot.drive.saturation_torque_nm
    )
    assert CODEC.signal_range("M1", "RollCmd", "Vel")[1] == robot.roll.no_load_speed_radps
    assert CODEC.signal_range("M1", "RollCmd", "TorqueFf")[1] == robot.roll.saturation_torque_nm
    assert CODEC.signal_range("SEA_J2", "SeaCmd", "Torque")[1] == robot.sea.saturation_torque_nm
    kt = torque_constants()
    # the current range covers each motor's saturation torque
    for board, kind, signal, group in (
        ("M1", "DriveVelCurrent", "CurrentLeft", "drive"),
        ("M1", "RollFeedback", "Current", "roll"),
        ("SEA_J2", "SeaMotorFeedback", "Current", "sea"),
    ):
        assert (
            CODEC.signal_range(board, kind, signal)[1] * kt[group]
            >= getattr(robot, group).saturation_torque_nm
        )


def test_torque_constants_come_from_the_typed_robot_section():
    robot = load_robot_file().robot
    assert torque_constants() == {
        "drive": robot.drive.torque_constant_nm_per_a,
        "roll": robot.roll.torque_constant_nm_per_a,
        "sea": robot.sea.torque_constant_nm_per_a,
    }
    sea = robot.sea.model_copy(update={"torque_constant_nm_per_a": 2.0})
    assert torque_constants(robot.model_copy(update={"sea": sea}))["sea"] == 2.0


@pytest.mark.parametrize(
    ("signal", "enum"),
    [
        ("State", BoardState),
        ("Fault", Fault),
        ("Request", Request),
        ("Active", EStopAction),
        ("Key", ConfigKey),
    ],
)
def test_code_enumerations_are_dbc_choices(signal, enum):
    choices = {
        str(v) for m in MESSAGES for s in m.signals if s.name == signal for v in s.choices.values()
    }
    assert {e.value for e in enum} <= choices


# --- round trip -------------------------------------------------------------------------------


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.5, 1.0])
def test_round_trip_every_frame(message, fraction):
    board, kind = _split(message.name)
    values = _values(message, fraction)
    encoded = CODEC.encode(board, kind, values)
    assert encoded.clamps == () and len(encoded.data) == message.length
    assert encoded.arbitration_id == message.frame_id
    decoded = CODEC.decode(encoded.arbitration_id, encoded.data)
    assert (decoded.board, decoded.kind) == (board, kind)
    assert set(decoded.values) == set(values)
    for sig in message.signals:
        if sig.name not in values:
            continue
        if sig.choices:
            assert decoded.values[sig.name] == values[sig.name]
        else:  # quantised to the DBC resolution (encoder counts for positions)
            assert decoded.values[sig.name] == pytest.approx(values[sig.name], abs=sig.scale / 2)


def test_positions_are_quantised_to_whole_counts():
    step = CODEC.message("M1", "DriveEncoder").get_signal_by_name("PosLeft").scale
    encoded = CODEC.encode("M1", "DriveEncoder", {"PosLeft": 1.2345, "PosRight": -7.0})
    decoded = CODEC.decode(encoded.arbitration_id, encoded.data).values
    for key in ("PosLeft", "PosRight"):
        counts = decoded[key] / step
        assert counts == pytest.approx(round(counts), abs=1e-6)
    assert decoded["PosLeft"] == pytest.approx(1.2345, abs=step / 2)


# --- clamping ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("requested", "applied"),
    [(50.0, 12.0), (-50.0, -12.0), (math.nan, 0.0), (math.inf, 0.0), (11.999, 11.999)],
)
def test_out_of_range_commands_are_clamped_and_reported(requested, applied):
    codec = Codec.from_file()
    values = {"VelLeft": requested, "VelRight": 1.0, "TorqueFfLeft": 0.0, "TorqueFfRight": 0.0}
    encoded = codec.encode("M2", "DriveCmd", values)
    decoded = codec.decode(encoded.arbitration_id, encoded.data).values
    step = codec.message("M2", "DriveCmd").get_signal_by_name("VelLeft").scale
    assert decoded["VelLeft"] == pytest.approx(applied, abs=step / 2)
    clamped = applied != requested
    assert [c.signal for c in encoded.clamps] == (["VelLeft"] if clamped else [])
    assert codec.stats.clamped == int(clamped)
    if clamped:
        assert encoded.clamps[0].applied == pytest.approx(applied)
        assert encoded.clamps[0].message == "M2_DriveCmd"


def test_encode_with_missing_signal_is_a_programming_error():
    with pytest.raises(KeyError, match="VelRight"):
        CODEC.encode("M1", "DriveCmd", {"VelLeft": 0.0, "TorqueFfLeft": 0, "TorqueFfRight": 0})


# --- rejection --------------------------------------------------------------------------------


def _heartbeat() -> tuple[int, bytes]:
    e = CODEC.encode("M3", "Heartbeat", {"State": "READY", "Fault": "NONE", "RxErrors": 0})
    return e.arbitration_id, e.data


def _with_crc(board: str, kind: str, raw: dict) -> tuple[int, bytes]:
    """A frame of raw signal values (any, in or out of range) that carries its correct CRC."""
    message = CODEC.message(board, kind)
    arbitration_id = CODEC.arbitration_id(board, kind)
    data = bytearray(message.encode(raw | {"Counter": 0, "Crc": 0}, scaling=False, strict=False))
    layout = E2ELayout.of(message)
    data[layout.crc_byte] = layout.crc(arbitration_id, data)
    return arbitration_id, bytes(data)


@pytest.mark.parametrize(
    ("frame", "counter"),
    [
        (lambda: (0x7FF, bytes(8)), "unknown_id"),  # not in the DBC
        (lambda: (0x3E0 | 0x01, bytes(4)), "unknown_id"),  # heartbeat of an unknown node 31
        (lambda: (_heartbeat()[0], _heartbeat()[1][:3]), "bad_dlc"),
        (lambda: (_heartbeat()[0], _heartbeat()[1] + b"\0"), "bad_dlc"),
        (lambda: (_heartbeat()[0], bytes([1, 0, 0, 0, 0])), "bad_crc"),
        (  # State 9: no choice
            lambda: _with_crc("M3", "Heartbeat", {"State": 9, "Fault": 0, "RxErrors": 0}),
            "out_of_range",
        ),
        (  # 8191 * 0.004 = 32.764 rad/s > DBC maximum 30
            lambda: _with_crc(
                "M1",
                "DriveVelCurrent",
                {"VelLeft": 8191, "VelRight": 0, "CurrentLeft": 0, "CurrentRight": 0},
            ),
            "out_of_range",
        ),
    ],
)
def test_invalid_frames_are_counted_and_ignored(frame, counter):
    codec = Codec.from_file()
    arbitration_id, data = frame()
    assert codec.decode(arbitration_id, data) is None
    assert getattr(codec.stats, counter) == 1
    assert codec.stats.rejected == 1 and codec.stats.decoded == 0


@pytest.mark.parametrize("flag", ["is_extended_id", "is_remote_frame", "is_error_frame"])
def test_non_data_frames_are_counted_and_ignored(flag):
    codec = Codec.from_file()
    arbitration_id, data = _heartbeat()
    assert codec.decode(arbitration_id, data, **{flag: True}) is None
    assert codec.stats.not_data == 1


# --- node ids ---------------------------------------------------------------------------------


def test_node_ids_can_rebase_a_board_keeping_layout_and_cmd_id():
    codec = Codec.from_file(node_ids={"M2": 17})
    encoded = codec.encode("M2", "Heartbeat", {"State": "BOOT", "Fault": "NONE", "RxErrors": 0})
    assert encoded.arbitration_id == 17 << 5 | (CODEC.arbitration_id("M2", "Heartbeat") & 0x1F)
    assert codec.decode(encoded.arbitration_id, encoded.data).board == "M2"
    assert codec.decode(CODEC.arbitration_id("M2", "Heartbeat"), encoded.data) is None


@pytest.mark.parametrize(
    ("node_ids", "match"),
    [
        ({"M1": 0}, "outside"),
        ({"M1": 64}, "outside"),
        ({"M1": 2}, "duplicate"),
        ({"M9": 9}, "unknown board"),
    ],
)
def test_invalid_node_ids_are_rejected(node_ids, match):
    with pytest.raises(CanInitError, match=match):
        Codec.from_file(node_ids=node_ids)


def test_default_node_ids_of_bridge_yaml_match_the_dbc():
    yaml_ids = node_parameters("bridge.yaml", "bridge")["node_ids"]
    assert dict(zip(BOARDS, yaml_ids, strict=True)) == CODEC.node_ids


def test_a_dbc_missing_a_state_name_is_refused(tmp_path):
    text = (ROOT / "config" / "omnicrawler.dbc").read_text()
    broken = tmp_path / "broken.dbc"
    broken.write_text(text.replace(' 2 "ENABLED"', ' 2 "ON"'))
    with pytest.raises(CanInitError, match="ENABLED"):
        Codec.from_file(broken)


def test_a_missing_dbc_is_an_init_error(tmp_path):
    with pytest.raises(CanInitError, match="cannot load"):
        Codec.from_file(tmp_path / "none.dbc")


# --- bus load ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("dlc", "worst", "nominal"), [(0, 55, 47), (1, 65, 55), (2, 75, 63), (4, 95, 79), (8, 135, 111)]
)
def test_frame_bits_with_and_without_worst_case_stuffing(dlc, worst, nominal):
    assert frame_bits(dlc) == worst
    assert frame_bits(dlc, worst_case_stuffing=False) == nominal


def test_the_schedule_stays_below_70_percent_of_1_mbit_and_docs_state_its_load():
    worst = bus_load(schedule(CODEC), CODEC.bitrate)
    nominal = bus_load(schedule(CODEC, worst_case_stuffing=False), CODEC.bitrate)
    assert CODEC.bitrate == 1_000_000
    assert nominal < worst <= 0.70
    doc = (ROOT / "docs" / "can_protocol.md").read_text()
    stated = re.search(r"worst case[^\n]*?\*\*(\d+\.\d) %\*\*", doc)
    assert stated is not None, "docs/can_protocol.md must state the worst-case load"
    assert float(stated.group(1)) == pytest.approx(100 * worst, abs=0.05)
