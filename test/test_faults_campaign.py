"""The fault campaign's fast rows (``bench/faults.py``, docs/safety.md "Fault campaign") through
the whole stack climbing ``vertical_glossy`` at 0.1 m/s: each fault is detected on
``/diagnostics`` and the robot is held (or, for rejected inputs, climbs on unharmed); plus the
campaign's pure row logic."""

import re
import sys
from pathlib import Path

import pytest

from crawler_bringup.fault_campaign import (
    FaultRow,
    Outcome,
    detection,
    make_row,
    markdown,
    status,
)
from crawler_msgs_py.diagnostics import Diagnostic, Level

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
faults = pytest.importorskip("faults")

HZ = 240.0


def _diag(name: str, level: Level, message: str = "") -> Diagnostic:
    return Diagnostic(f"omnicrawler/bridge: {name}", level, message)


def test_detection_is_the_first_matching_status_at_or_after_the_injection():
    log = [
        (1.0, [_diag("watchdog", Level.WARN, "old")]),
        (2.1, [_diag("watchdog", Level.OK, "fresh")]),
        (2.2, [_diag("watchdog", Level.WARN, "no commands: holding")]),
    ]
    assert detection(log, status("bridge: watchdog"), 2.0) == (2.2, "no commands: holding")
    assert detection(log, status("bridge: watchdog", Level.ERROR), 2.0) == (None, "")


def test_a_row_measures_the_hold_from_the_detection_and_the_recovery_by_the_climb():
    t = [i * 0.1 for i in range(41)]  # climbs to 2 s, held to 3 s, climbs again
    x = [0.1 * min(s, 2.0) + 0.1 * max(s - 3.0, 0.0) for s in t]
    held = make_row("f", "sim", t, x, Outcome(1.8, 2.0, "holding", 3.0, (3.2, 4.0)))
    assert held.ok and held.drift_mm == 0.0 and held.run_on_mm == 20.0
    assert held.recovered == "yes" and held.detect_after_s == 0.2
    never = make_row("f", "sim", t, x, Outcome(1.8, None, "", 3.0, None))
    assert not never.ok and never.recovered == "no"
    rides = make_row("f", "sim", t, x, Outcome(0.0, 0.1, "", 2.0, None), holds=False)
    assert rides.drift_mm == 0.0  # on the 0.1 m/s path
    slid = FaultRow("g", "sim", True, 0.1, "held", 7.5, "no")
    assert not slid.ok and "**7.5**" in markdown([held, slid])


@pytest.mark.ros
def test_a_rogue_e_stop_clear_and_cmd_body_leave_the_robot_held_until_a_named_reset():
    row = faults.rogue_clear(HZ)
    assert row.detected and row.safe_state.startswith("e-stop latched: holding")
    assert row.drift_mm < 5.0 and "refused clears 1" in row.note
    assert row.recovered == "after reset"


@pytest.mark.ros
def test_a_silent_module_commands_stream_is_detected_and_held():
    row = faults.silence("module_commands", HZ)
    assert row.detected and "module_commands" in row.safe_state and "holding" in row.safe_state
    assert row.drift_mm < 5.0 and row.recovered == "yes"


@pytest.mark.ros
def test_a_bus_off_holds_every_board_and_a_re_enable_climbs_again():
    row = faults.can_fault("bus_off", HZ)
    assert row.detected and "BUS_OFF" in row.safe_state and "FAULT" in row.safe_state
    assert row.drift_mm < 5.0 and row.recovered == "after re-enable"


@pytest.mark.ros
def test_nan_and_short_controller_inputs_are_rejected_counted_and_move_nothing():
    row = faults.malformed(HZ, faults.CONTROLLER_INPUTS)
    assert row.detected and "counted" in row.safe_state
    counts = {
        k: int(v) for k, v in re.findall(r"(cmd_body at module_sync|joy at teleop) (\d+)", row.note)
    }
    assert counts["cmd_body at module_sync"] > 0 and counts["joy at teleop"] > 0
    assert row.drift_mm < 5.0 and row.recovered == "yes"  # climbed on, on its path
