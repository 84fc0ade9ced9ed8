"""Alarms that mean something: the sim's traction status warns on slip that matters (windowed
slip distance, not instantaneous slip), ``max_slip_m`` stops at the loss of the wall, and a
nominal run reports no faults while a robot sliding out of the pipe reports the slip.

Runs at 240 Hz physics and loop, 3 s each."""

import numpy as np
import pytest

from crawler_bringup.monitor import ClimbMonitor
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_sim_bridge.actuation import SLIP_WARN_M, SLIP_WINDOW_S, SlipWindow

RATE = {"physics_hz": 240.0, "rate_hz": 240.0, "duration_s": 3.0}
TRACTION_WARN = "WARN: omnicrawler/sim_backend: traction: slipping"


def test_slip_window_sums_the_slip_distance_of_the_last_window_only():
    window = SlipWindow(3, window_s=0.5, dt_s=0.01)
    for _ in range(10):  # 0.1 s at 0.1 m/s on m1, backwards at 0.05 m/s on m3
        window.push([0.1, 0.0, -0.05])
    assert window.slip_m == pytest.approx([0.01, 0.0, 0.005])
    for _ in range(45):  # 0.45 s of grip: the first 0.05 s of slip left the window
        window.push([0.0, 0.0, 0.0])
    assert window.slip_m == pytest.approx([0.005, 0.0, 0.0025])


def test_a_settling_transient_stays_below_the_warning_and_a_creep_does_not():
    dt = 1 / 240
    settle, creep = SlipWindow(3, SLIP_WINDOW_S, dt), SlipWindow(3, SLIP_WINDOW_S, dt)
    for _ in range(round(0.07 / dt)):  # 9 mm in 70 ms: the worst nominal start
        settle.push([0.009 / 0.07] * 3)
    for _ in range(round(2.0 / dt)):  # 20 mm/s for 2 s
        creep.push([0.02] * 3)
    assert max(settle.slip_m) < SLIP_WARN_M < min(creep.slip_m)


def test_max_slip_stops_counting_once_the_wall_contact_is_lost():
    monitor = ClimbMonitor(0.1)
    t = np.arange(400) * 1e-3
    for ti in t:  # slips at 0.1 m/s; the robot leaves the wall at 0.1 s
        normal = 2.0 if ti < 0.1 else 0.0
        monitor.add_contacts(
            ContactTruth(0.0, np.full(3, normal), np.zeros(3), np.full(3, 0.1)), float(ti)
        )
    report = monitor.report()
    assert "lost wall contact at t = 0.100 s" in report["faults"]
    assert report["max_slip_m"] == pytest.approx(0.01, abs=2e-4)  # 0.1 s of slip, not 0.4 s


@pytest.mark.ros
@pytest.mark.parametrize(
    ("scenario", "sea"),
    [("vertical_acrylic", "off"), ("vertical_glossy", "on"), ("horizontal", "on")],
)
def test_nominal_climbs_report_no_faults(scenario, sea):
    r = execute(RunOptions(scenario, sea=sea, **RATE)).report
    assert r["faults"] == [], r
    assert not r["fell"] and r["climbed_m"] > 0.25, r
    assert r["max_slip_m"] < SLIP_WARN_M, r  # the start-up settle: a few mm
    assert r["verdict"].startswith("HOLDS and climbs")


@pytest.mark.ros
def test_spring_only_robot_sliding_out_at_055_raises_the_traction_warning():
    r = execute(RunOptions("vertical_glossy", sea="off", **RATE)).report
    assert r["fell"] and r["verdict"].startswith("SLIPS"), r
    assert any(f.startswith(TRACTION_WARN) for f in r["faults"]), r["faults"]
    assert any(f.startswith("lost wall contact") for f in r["faults"]), r["faults"]
    # counted until it left the wall: the slide (0.8 m) plus the tracks' climb, not the spin after
    assert 0.8 < r["max_slip_m"] < 1.5, r
