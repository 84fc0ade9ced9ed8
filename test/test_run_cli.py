"""``omnicrawler run``: the climb summary (pure), argument errors, and real runs (in process and
as a process: JSON, plot, SIGINT with the bag closed)."""

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from commands import executable
from crawler_bringup.cli import main
from crawler_bringup.monitor import ClimbMonitor, TorqueTracking, verdict
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.ground_truth import ContactTruth

ROOT = Path(__file__).parents[1]
FIELDS = {
    "scenario": str,
    "backend": str,
    "sim_time_s": float,
    "climbed_m": float,
    "mean_speed_mps": float,
    "max_slip_m": float,
    "fell": bool,
    "faults": list,
}


def _feed(monitor: ClimbMonitor, t, x, slip=0.0, normal=2.0):
    for ti, xi in zip(t, x, strict=True):
        monitor.add_contacts(
            ContactTruth(xi, np.full(3, normal), np.zeros(3), np.full(3, slip)), float(ti)
        )


@pytest.mark.parametrize(
    ("speed", "path", "fell"),
    [
        (0.1, lambda t: 0.1 * t, False),  # climbs as commanded
        (0.1, lambda t: np.minimum(0.1 * t, 0.05) - np.maximum(0.0, t - 0.5) * 0.2, True),
        (0.1, lambda t: -0.04 * t, False),  # slid back 4 cm: below the 5 cm threshold
        (0.0, lambda t: -0.2 * t, True),  # holding, but slides down 20 cm
        (-0.1, lambda t: -0.1 * t, False),  # descends as commanded
        (-0.1, lambda t: -0.2 * t, True),  # descends twice as fast: lost grip
    ],
)
def test_fell_table(speed, path, fell):
    monitor = ClimbMonitor(speed)
    t = np.linspace(0.0, 1.0, 1001)
    _feed(monitor, t, path(t))
    report = monitor.report()
    assert report["fell"] is fell
    assert report["climbed_m"] == pytest.approx(path(t)[-1], abs=1e-6)
    assert any(f.startswith("fell") for f in report["faults"]) is fell


@pytest.mark.parametrize(
    ("descent_mps", "fell"),
    [(-0.1, False), (-0.2, True)],  # comes back down as commanded / twice as fast: lost grip
)
def test_fell_follows_the_operators_commands(descent_mps, fell):
    """A joy-script run (no constant speed): up 0.5 m, then commanded back down at 0.1 m/s."""
    monitor = ClimbMonitor(0.0)
    monitor.command(0.1)
    t = np.linspace(0.0, 5.0, 501)
    _feed(monitor, t, 0.1 * t)
    monitor.command(-0.1)
    t2 = np.linspace(5.01, 10.0, 500)
    _feed(monitor, t2, 0.5 + descent_mps * (t2 - 5.0))
    assert monitor.report()["fell"] is fell


def test_slip_is_the_integral_of_the_slip_velocity_and_the_mean_speed_the_net_rate():
    monitor = ClimbMonitor(0.1)
    t = np.linspace(0.0, 2.0, 201)
    _feed(monitor, t, 0.05 * t, slip=0.05)
    report = monitor.report()
    assert report["max_slip_m"] == pytest.approx(0.1, rel=1e-6)
    assert report["mean_speed_mps"] == pytest.approx(0.05, rel=1e-6)


def test_lost_contact_counts_only_after_contact_was_made_and_lasting():
    monitor = ClimbMonitor(0.1)
    _feed(monitor, [0.0], [0.0], normal=0.0)  # before the first step: no contact yet
    _feed(monitor, np.arange(1, 20) * 1e-3, np.zeros(19))
    _feed(monitor, 0.02 + np.arange(50) * 1e-3, np.zeros(50), normal=0.0)  # 50 ms gap
    assert not any("contact" in f for f in monitor.faults())
    _feed(monitor, 0.07 + np.arange(200) * 1e-3, np.zeros(200), normal=0.0)
    assert "lost wall contact at t = 0.020 s" in monitor.faults()


def test_torque_tracking_counts_from_the_first_setpoint():
    tracking = TorqueTracking()
    tracking.add(0.0, (5.0, 5.0))  # before any setpoint: not counted
    assert tracking.rms_error_nm() is None
    tracking.set_setpoint((0.2, 0.3))
    for t, torques in ((0.1, (0.2, 0.3)), (0.2, (0.23, 0.26)), (0.3, (0.17, 0.34))):
        tracking.add(t, torques)
    expected = [np.sqrt(0.0018 / 3), np.sqrt(0.0032 / 3)]
    assert tracking.rms_error_nm() == pytest.approx(expected, abs=1e-6)  # rounded to µNm
    assert tracking.setpoints[0][0] == 0.0


@pytest.mark.parametrize(
    ("fields", "start"),
    [
        ({"fell": True, "climbed_m": -0.8}, "SLIPS"),
        ({"faults": ["lost wall contact at t = 1.000 s"]}, "LOST THE WALL"),
        ({"climbed_m": 0.0004}, "HOLDS: net +0.4 mm"),
        ({"climbed_m": 0.5, "mean_speed_mps": 0.1}, "HOLDS and climbs +0.500 m at +0.1000"),
        ({"climbed_m": -0.2, "mean_speed_mps": -0.1}, "HOLDS and descends -0.200 m"),
        (
            {"climbed_m": -0.02, "peak_m": 0.9},
            "HOLDS and descends -0.020 m (up to +0.900 m and back)",
        ),
    ],
)
def test_verdict_table(fields, start):
    report = {"fell": False, "faults": [], "climbed_m": 0.0, "mean_speed_mps": 0.0}
    report |= {"max_slip_m": 0.001, **fields}
    assert verdict(report).startswith(start)


def test_warnings_and_errors_from_diagnostics_become_faults_once():
    monitor = ClimbMonitor(0.1)
    for t in (1.0, 2.0):
        monitor.add_diagnostic(Diagnostic("omnicrawler/x: a", Level.WARN, f"late {t}"), t)
    monitor.add_diagnostic(Diagnostic("omnicrawler/x: b", Level.OK, "fine"), 1.0)
    assert "WARN: omnicrawler/x: a: late 1.0" in monitor.faults()
    assert not any("x: b" in f for f in monitor.faults())


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--scenario", "no_such_pipe"], "valid: bend_90, diameter_step"),
        (["--duration", "-1"], "--duration: must be in [0, 86400] s"),
        (["--speed", "nan"], "--speed: must be in [-0.3, 0.3] m/s"),
        (["--backend", "gazebo"], "choose from 'sim', 'can', 'can-emulated'"),
        (["--scenario", "missing/file.yaml"], "unknown scenario"),
        (["--sea", "maybe"], "choose from 'on', 'off'"),
        (["--joy-script", "no/such/script.yaml"], "cannot read joy script"),
        (["--log", "."], "exists; a bag is never overwritten"),
        (["--sea", "off", "--backend", "can"], "simulated backends only"),
        (["--route", "nowhere"], "unknown route 'nowhere'; shipped: bend_90"),
        (
            ["--route", "bend_90", "--roll-target-deg", "10"],
            "--route: the route follower drives and rolls: not with --roll-target-deg",
        ),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_a_design_case_no_sea_torque_can_hold_is_refused_before_starting(capsys):
    assert main(["run", "--design-mu", "0.1", "--duration", "0.1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "infeasible: " in err and "needs μ ≥" in err


def _run(args, **kwargs):
    return subprocess.Popen(
        [*executable("omnicrawler", "crawler_bringup.cli"), "run", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=dict(os.environ),  # conftest: loopback discovery and this run's domain id
        **kwargs,
    )


@pytest.mark.ros
@pytest.mark.multiprocess
def test_run_json_climbs_and_writes_the_plot(tmp_path):
    scenario = tmp_path / "my_pipe.yaml"  # a user's own scenario file, by path
    shutil.copy(ROOT / "config" / "scenarios" / "vertical_acrylic.yaml", scenario)
    plot = tmp_path / "climb.png"
    child = _run(["--scenario", str(scenario), "--duration", "1.0", "--json", "--plot", str(plot)])
    out, err = child.communicate(timeout=60)
    assert child.returncode == 0, err.decode()
    report = json.loads(out)  # exactly one JSON object on stdout: pybullet's prints are not
    for key, kind in FIELDS.items():
        assert isinstance(report[key], kind), key
    assert report["scenario"] == "my_pipe" and report["backend"] == "sim"
    assert report["sim_time_s"] == pytest.approx(1.0)
    assert 0.09 < report["climbed_m"] < 0.11  # closed loop at 0.1 m/s
    assert report["fell"] is False
    assert report["lockstep_stalls"] == 0
    assert report["sea"] == "on" and len(report["torque_rms_error_nm"]) == 2
    assert max(report["torque_rms_error_nm"]) < 0.02
    assert report["loop_rate_hz"] > 0 and report["executor"] == "EventsExecutor"
    assert report["verdict"].startswith("HOLDS and climbs")
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _wait_until_stepping(bag: Path, child, states: int = 300, timeout_s: float = 90.0) -> None:
    """Until the run's bag (its metadata.yaml, kept current while it runs) holds ``states``
    joint states."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and child.poll() is None:
        try:
            info = yaml.safe_load((bag / "metadata.yaml").read_text())
            topics = info["rosbag2_bagfile_information"]["topics_with_message_count"]
        except (OSError, TypeError, KeyError):
            topics = []
        count = {t["topic_metadata"]["name"]: t["message_count"] for t in topics}
        if count.get("joint_states", 0) >= states:
            return
        time.sleep(0.1)
    raise AssertionError(f"the run did not step within {timeout_s} s")


@pytest.mark.ros
@pytest.mark.multiprocess
def test_run_sigint_ends_early_with_a_summary_and_exit_130_and_a_closed_bag(tmp_path):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "bag"
    child = _run(["--duration", "60", "--json", "--log", str(bag)])
    try:
        _wait_until_stepping(bag, child)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 130, err.decode()
    report = json.loads(out)
    assert "interrupted" in report["faults"]
    assert 0.0 < report["sim_time_s"] < 60.0
    assert b"Traceback" not in err
    with Reader(bag) as reader:  # metadata.yaml written: flushed and closed
        counts = {c.topic: c.msgcount for c in reader.connections if c.msgcount}
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    assert counts == report["log_messages"]
    assert report["publish_rate_hz"] == 200.0  # the default: robot.yaml control_rates.sea_hz
    assert counts["joint_states"] >= round(report["sim_time_s"] * report["publish_rate_hz"])


@pytest.mark.ros
@pytest.mark.multiprocess
def test_a_second_sigint_aborts_with_exit_130_and_no_traceback(tmp_path):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "bag"
    child = _run(["--duration", "60", "--json", "--log", str(bag)])
    try:
        _wait_until_stepping(bag, child)
        child.send_signal(signal.SIGINT)
        time.sleep(0.02)
        child.send_signal(signal.SIGINT)
        _out, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 130, err.decode()
    assert b"Traceback" not in err
    with Reader(bag) as reader:  # closed, or as of its last checkpoint
        assert sum(1 for c, _t, _d in reader.messages() if c.topic == "joint_states") >= 300


@pytest.mark.ros
def test_lockstep_runs_are_deterministic():
    from crawler_bringup.plan import RunOptions
    from crawler_bringup.run import execute

    opts = RunOptions("vertical_acrylic", 0.1, 0.3)
    first, second = execute(opts), execute(opts)
    assert first.completed and second.completed
    assert first.report["lockstep_stalls"] == second.report["lockstep_stalls"] == 0
    assert len(first.monitor.t_s) == len(second.monitor.t_s) == 61  # every state: 0.3 s at 200 Hz
    assert first.monitor.axial_m == second.monitor.axial_m  # bit for bit
    assert first.monitor.axial_m[-1] > 0.01


def test_ground_truth_is_dated_by_its_cycles_state_whichever_arrives_first():
    def sample(x):
        return ContactTruth(x, np.full(3, 2.0), np.zeros(3), np.zeros(3))

    monitor = ClimbMonitor(0.1)
    monitor.add_contacts(sample(0.0))  # before any state: waits
    monitor.set_time(0.0)
    monitor.set_time(0.001)  # state first ...
    monitor.add_contacts(sample(0.1))  # ... then its ground truth
    monitor.add_contacts(sample(0.2))  # ground truth of the next cycle first ...
    monitor.set_time(0.002)  # ... then its state
    assert monitor.t_s == [0.0, 0.001, 0.002] and monitor.axial_m == [0.0, 0.1, 0.2]


@pytest.mark.ros
def test_zero_duration_runs_nothing_and_returns():
    from crawler_bringup.plan import RunOptions
    from crawler_bringup.run import execute

    opts = RunOptions("horizontal", 0.1, 0.0)
    result = execute(opts)
    assert result.completed and result.report["sim_time_s"] == 0.0
