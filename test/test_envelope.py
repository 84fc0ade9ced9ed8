"""``omnicrawler envelope``: the grid, the cells' scenarios and run arguments, the outcome of a
run, the free-body prediction (pure), argument errors, and real cells in parallel (locally, on
an in-process Dask cluster) and Ctrl-C."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from commands import executable
from crawler_bringup import cli
from crawler_bringup.domain import lowest_free_domain
from crawler_bringup.envelope import (
    OUTCOMES,
    Cell,
    FreeBodyModel,
    Outcome,
    Prediction,
    Robot,
    RunSettings,
    agrees,
    classify,
    grid,
    record,
    summarise,
)
from crawler_bringup.envelope_plot import plot_envelope
from crawler_model.design import Pipe
from crawler_model.scenario import load_scenario

SEA = Robot.parse("sea@0.55")
SPRINGS = Robot.parse("springs")
SETTINGS = RunSettings()  # 1 s hold + 3 s climb at 0.1 m/s: 0.3 m


def test_the_full_grid_is_every_combination_once():
    cells = grid()
    assert len(cells) == 4 * 4 * 3 * 2 * 3 == len(set(cells))
    assert {c.robot.name for c in cells} == {"sea@0.55", "sea@0.7", "springs"}
    assert cells[0] == Cell(65.0, 0.45, 0.0, 0.0, SEA)  # robot-major, μ fastest


@pytest.mark.parametrize(
    ("text", "args"),
    [
        ("springs", ("--sea", "off")),
        ("sea@0.55", ("--sea", "on", "--design-mu", "0.55")),
        ("sea@0.7", ("--sea", "on", "--design-mu", "0.7")),
    ],
)
def test_robots_become_run_options(text, args):
    robot = Robot.parse(text)
    assert robot.name == text and robot.run_args == args


@pytest.mark.parametrize("text", ["sea", "sea@", "sea@0", "sea@-1", "sea@nan", "spring", "x@1"])
def test_bad_robots_are_refused(text):
    with pytest.raises(ValueError, match="'springs' or 'sea@MU'"):
        Robot.parse(text)


@pytest.mark.parametrize(("incline", "roll"), [(0.0, 0.0), (45.0, 90.0), (90.0, 0.0)])
def test_a_cells_scenario_file_is_a_straight_pipe_at_its_incline_and_roll(tmp_path, incline, roll):
    cell = Cell(85.0, 0.55, incline, roll, SEA)
    path = tmp_path / f"{cell.stem}.yaml"
    path.write_text(yaml.safe_dump(cell.scenario_data()))
    scenario = load_scenario(str(path))  # the shipped scenarios' format, by path
    pipe = Pipe.of(scenario)
    assert pipe.diameter_m == pytest.approx(0.085)
    assert pipe.incline_deg == pytest.approx(incline)
    assert pipe.roll_deg == roll and pipe.mu == 0.55
    assert scenario.main.length_m == pytest.approx(2.0)


def test_the_run_arguments_are_omnicrawler_runs(tmp_path):
    cell = Cell(100.0, 0.9, 45.0, 90.0, SEA)
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(cell.scenario_data()))
    args = cli.build_parser().parse_args(SETTINGS.run_args(cell, str(path)))
    assert (args.mu, args.sea, args.design_mu, args.json) == (0.9, "on", 0.55, True)
    assert (args.settle, args.duration, args.speed) == (1.0, 4.0, 0.1)
    assert args.physics_hz == args.rate == 240.0


def _report(**fields):
    report = {
        "climbed_m": 0.29,
        "mean_speed_mps": 0.1,
        "max_slip_m": 0.002,
        "fell": False,
        "faults": [],
        "sea_setpoints_nm": None,
        "verdict": "HOLDS and climbs",
        "wall_time_s": 3.0,
        "lockstep_stalls": 0,
    }
    return json.dumps({"scenario": "x", **report, **fields})


@pytest.mark.parametrize(
    ("returncode", "stdout", "stderr", "outcome"),
    [
        (0, _report(), "", "holds"),
        (0, _report(max_slip_m=0.029), "", "holds"),  # 29 mm of a 0.3 m climb: < 10 %
        (0, _report(max_slip_m=0.031), "", "slips"),
        (0, _report(mean_speed_mps=0.079), "", "slips"),  # < 80 % of 0.1 m/s
        (0, _report(mean_speed_mps=-0.01), "", "slips"),
        (0, _report(fell=True), "", "falls"),
        (0, _report(faults=["lost wall contact at t = 1.000 s"]), "", "falls"),
        (
            0,
            _report(faults=["ERROR: omnicrawler/sim_backend: pipe: robot left the pipe"]),
            "",
            "falls",
        ),  # buckled out of a level pipe: it cannot fall 5 cm there
        (1, "", "pybullet build time\ninfeasible: needs μ ≥ 0.085 (...)\n", "refused"),
        (1, "", "omnicrawler run: error: backend 'sim' did not start: X\n", "error"),
        (2, "", "omnicrawler run: error: bad\n", "error"),
        (0, "not json", "", "error"),
        (0, json.dumps({"fell": False}), "", "error"),
    ],
)
def test_the_outcome_of_a_run(returncode, stdout, stderr, outcome):
    result = classify(returncode, stdout, stderr, SETTINGS)
    assert result.outcome == outcome
    if outcome == "refused":
        assert result.message.startswith("infeasible: needs μ ≥ 0.085")
    if outcome in ("holds", "slips", "falls"):
        assert result.report is not None and "scenario" not in result.report


@pytest.fixture(scope="module")
def model():
    return FreeBodyModel()


def test_the_sea_robot_is_predicted_to_hold_down_to_its_design_mu_over_the_margin(model):
    # run.yaml sea_online: design μ 0.55, margin 1.2 → the clamping is sized for μ 0.458
    held = model.predict(Cell(75.0, 0.55, 90.0, 0.0, SEA))
    assert held.outcome == "holds" and held.holding_mu == pytest.approx(0.55 / 1.2, rel=1e-3)
    assert held.grip_margin == pytest.approx(1.2, rel=1e-3)
    assert held.torque_nm[1:3] == pytest.approx((0.1816, 0.3259), abs=1e-3)  # docs/bringup.md
    assert model.predict(Cell(75.0, 0.45, 90.0, 0.0, SEA)).outcome == "slips"


def test_the_spring_robot_is_predicted_as_docs_control_md_measured_it(model):
    # springs of run.yaml in Ø75 mm vertical: free-body holding μ 0.569 (held at 0.58 in sim)
    slides = model.predict(Cell(75.0, 0.55, 90.0, 0.0, SPRINGS))
    assert slides.outcome == "slips" and slides.holding_mu == pytest.approx(0.569, abs=1e-3)
    assert model.predict(Cell(75.0, 0.7, 90.0, 0.0, SPRINGS)).outcome == "holds"


def test_an_infeasible_design_case_is_predicted_refused(model):
    refused = model.predict(Cell(75.0, 0.9, 90.0, 0.0, Robot.parse("sea@0.1")))
    assert refused.outcome == "refused" and refused.message.startswith("infeasible: needs μ ≥")
    assert refused.grip_margin is None and refused.torque_nm is None


@pytest.mark.parametrize(
    ("outcome", "predicted", "expected"),
    [
        ("holds", "holds", True),
        ("slips", "slips", True),
        ("falls", "slips", True),  # the model does not tell slipping from falling
        ("falls", "holds", False),
        ("holds", "slips", False),
        ("refused", "refused", True),
        ("error", "holds", None),
    ],
)
def test_agreement_with_the_model(outcome, predicted, expected):
    assert agrees(outcome, Prediction(predicted, 0.5, 1.0, None)) is expected


def _records():
    cells = grid([75.0, 100.0], [0.55, 0.9], [90.0], [0.0], [SPRINGS])
    outcomes = ["falls", "holds", "falls", "falls"]
    predictions = [
        Prediction("slips", 0.569, 0.967, None),
        Prediction("holds", 0.569, 1.58, None),
        Prediction("slips", 0.70, 0.78, None),
        Prediction("holds", 0.70, 1.28, None),
    ]
    return [
        record(c, Outcome(o, ""), p) for c, o, p in zip(cells, outcomes, predictions, strict=True)
    ]


def test_the_summary_counts_outcomes_and_lists_disagreements():
    summary = summarise(_records(), ["springs"])["springs"]
    assert {o: summary[o] for o in OUTCOMES} == {
        "holds": 1,
        "slips": 0,
        "falls": 3,
        "refused": 0,
        "error": 0,
    }
    assert summary["disagreements"] == ["Ø100 mm, μ 0.9, 90°, roll 0°: falls, model holds"]


def test_the_heat_map_is_a_png(tmp_path):
    result = {
        "grid": {
            "diameters_mm": [75.0, 100.0],
            "mus": [0.55, 0.9],
            "inclines_deg": [90.0],
            "rolls_deg": [0.0],
            "robots": ["springs"],
        },
        "run": {"settle_s": 1.0, "duration_s": 4.0, "speed_mps": 0.1, "physics_hz": 240.0},
        "cells": _records(),
    }
    path = plot_envelope(result, tmp_path / "envelope.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_concurrent_cells_lease_distinct_ros_domains():
    with lowest_free_domain(90) as first, lowest_free_domain(90) as second:
        assert first != second and min(first, second) >= 90
    with lowest_free_domain(90) as again:
        assert again == first  # released


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--diameters-mm", "60"], "outside the robot's range 65..100 mm"),
        (["--mus", "0.5,x"], "--mus: could not convert"),
        (["--mus", "0"], "--mus 0: must be in (0, 2]"),
        (["--inclines-deg", "120"], "must be in [-90, 90]"),
        (["--robots", "sea@0.55,gecko"], "robot 'gecko'"),
        (["--duration", "1", "--settle", "1"], "must exceed --settle"),
        (["--speed", "0"], "must be > 0"),
        (["--workers", "0"], "must be an integer >= 1"),
        (["--domain-base", "101", "--workers", "2"], "more than the 1 domain ids"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "exclude each other"),
        (["--json", "no/such/dir/out.json"], "does not exist"),
        (["--plot", "envelope.jpg"], "must end in .png"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_before_running(argv, needle, capsys):
    assert cli.main(["envelope", *argv]) == 2
    captured = capsys.readouterr()
    assert needle in captured.err and captured.err.count("\n") == 1 and captured.out == ""


def _by_cell(out):
    return {(c["diameter_mm"], c["incline_deg"], c["robot"]): c for c in out["cells"]}


@pytest.mark.ros
@pytest.mark.multiprocess
def test_real_cells_in_two_workers(tmp_path, capsys):
    out_json, png = tmp_path / "envelope.json", tmp_path / "envelope.png"
    argv = ["envelope", "--diameters-mm", "75,100", "--mus", "0.9", "--inclines-deg", "45,90"]
    argv += ["--rolls-deg", "0", "--robots", "springs", "--workers", "2"]
    assert cli.main([*argv, "--json", str(out_json), "--plot", str(png)]) == 0
    assert "| springs |" in capsys.readouterr().out  # the summary table
    out = json.loads(out_json.read_text())
    assert out["workers"] == 2 and len(out["cells"]) == 4
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cells = _by_cell(out)
    assert all(c["outcome"] in ("holds", "slips", "falls") for c in cells.values())
    vertical = cells[(75.0, 90.0, "springs")]  # the paper's design pipe, more friction
    assert vertical["outcome"] == "holds" and vertical["agrees"] is True
    assert vertical["run"]["climbed_m"] > 0.25 and not vertical["run"]["fell"]
    assert vertical["model"]["grip_margin"] > 1.0
    # the springs wound up in Ø100 mm: the free-body model says they hold at μ 0.9, the
    # simulated chain leaves the pipe (docs/control.md "The envelope")
    wide = cells[(100.0, 90.0, "springs")]
    assert wide["outcome"] == "falls" and wide["model"]["outcome"] == "holds"
    assert wide["agrees"] is False
    disagreements = out["summary"]["springs"]["disagreements"]
    assert "Ø100 mm, μ 0.9, 90°, roll 0°: falls, model holds" in disagreements


@pytest.mark.ros
@pytest.mark.multiprocess
def test_cells_on_a_dask_cluster(capsys):
    distributed = pytest.importorskip("distributed")
    argv = ["envelope", "--diameters-mm", "75", "--mus", "0.9", "--inclines-deg", "90"]
    argv += ["--rolls-deg", "0", "--robots", "sea@0.1,sea@0.55"]
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        assert cli.main([*argv, "--scheduler", cluster.scheduler_address]) == 0
    out = json.loads(capsys.readouterr().out)  # no --json: the JSON on stdout
    assert out["scheduler"] == cluster.scheduler_address and out["workers"] is None
    cells = _by_cell(out)
    refused = cells[(75.0, 90.0, "sea@0.1")]  # no SEA torque holds μ 0.1 / 1.2 vertically
    assert refused["outcome"] == "refused" and refused["agrees"] is True
    assert refused["message"].startswith("infeasible: needs μ ≥")
    clamped = cells[(75.0, 90.0, "sea@0.55")]
    assert clamped["outcome"] == "holds" and clamped["agrees"] is True
    assert clamped["run"]["sea_setpoints_nm"] == pytest.approx([0.1816, 0.3259], abs=1e-3)


@pytest.mark.ros
@pytest.mark.multiprocess
def test_ctrl_c_exits_130_with_one_line_and_leaves_no_run_behind(tmp_path):
    env = dict(os.environ, TMPDIR=str(tmp_path))  # the cells' scenario files go here
    child = subprocess.Popen(
        [*executable("omnicrawler", "crawler_bringup.cli"), "envelope", "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not any(tmp_path.glob("omnicrawler-envelope-*")) and time.monotonic() < deadline:
            time.sleep(0.1)  # until the first cell runs
        time.sleep(1.0)
        child.send_signal(signal.SIGINT)  # the parent only, not its process group
        out, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 130, err.decode()
    assert out == b"" and err.decode().count("\n") == 1 and b"interrupted after" in err
    left = [p for p in Path("/proc").glob("[0-9]*") if _cmdline(p).find(str(tmp_path)) >= 0]
    assert left == []


def _cmdline(proc: Path) -> str:
    try:
        return (proc / "cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""
