"""``omnicrawler stiffness``: output, JSON contract, exit codes (every number in a range,
every output path checked first, Ctrl-C 130) and the sweep chart."""

import json
import os
import signal
import threading

import pytest

from crawler_bringup import cli

KEYS = {
    "model",
    "feasible",
    "theta_deg",
    "friction_n",
    "normal_n",
    "torque_nm",
    "stiffness_nm_per_deg",
}


def run(capsys, *argv):
    code = cli.main(["stiffness", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("model", ["freebody", "paper"])
@pytest.mark.parametrize("mu", ["0.7", "0.55"])
def test_json_design(capsys, model, mu):
    code, out, err = run(capsys, "--diameter", "0.075", "--mu", mu, "--model", model, "--json")
    assert code == 0 and err == ""
    data = json.loads(out)  # exactly one JSON object
    assert data.keys() >= KEYS
    assert data["model"] == model and data["feasible"] is True
    assert data["theta_deg"] == pytest.approx([114.62, 65.38], abs=0.01)
    assert len(data["friction_n"]) == len(data["normal_n"]) == 3
    assert len(data["torque_nm"]) == len(data["stiffness_nm_per_deg"]) == 4
    assert sum(data["friction_n"]) == pytest.approx(4.80690, abs=1e-6)
    assert min(data["torque_nm"]) >= 0


def test_paper_model_numbers_in_json(capsys):
    code, out, _ = run(capsys, "--mu", "0.7", "--model", "paper", "--json")
    assert code == 0
    assert json.loads(out)["torque_nm"] == pytest.approx([0.1132, 0.2004, 0.2308, 0.1123], abs=1e-4)


def test_human_table_has_units(capsys):
    code, out, err = run(capsys, "--diameter", "0.075", "--mu", "0.7")
    assert code == 0 and err == ""
    for text in ("θ1 = 114.62°", "θ2 = 65.38°", "F [N]", "N [N]", "τ [Nm]", "k [Nm/deg]", "J4"):
        assert text in out


def test_margin_option_scales(capsys):
    _, one, _ = run(capsys, "--mu", "0.55", "--json")
    _, two, _ = run(capsys, "--mu", "0.55", "--margin", "2", "--json")
    assert json.loads(two)["torque_nm"] == pytest.approx(
        [2 * t for t in json.loads(one)["torque_nm"]]
    )


def test_given_torques_reproduce_the_paper_table(capsys):
    code, out, _ = run(capsys, "--torques", "0.2359,0.3683,0.2760,0.1310", "--json")
    assert code == 0
    data = json.loads(out)
    assert [float(f"{k:.2g}") for k in data["stiffness_nm_per_deg"]] == [
        0.0096,
        0.0056,
        0.0042,
        0.0053,
    ]
    assert data["holding_mu"] == pytest.approx(0.475, abs=0.005)
    code, out, _ = run(capsys, "--torques", "0.2359,0.3683,0.2760,0.1310")
    assert code == 0 and "0.00958" in out and "μ ≥ 0.47" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--diameter", "0.05", "--mu", "0.7"], "diameter_m"),
        (["--diameter", "0.12", "--mu", "0.7"], "diameter_m"),
        (["--mu", "0"], "mu"),
        (["--mu", "-0.5"], "mu"),
        (["--mu", "abc"], "--mu"),
        (["--torques", "a,b,c,d"], "--torques"),
        (["--torques", "0.1,0.2,0.3"], "--torques"),
        (["--mu", "0.7", "--margin", "0.5"], "margin"),
        (["--torques", "0.1,0.2,0.3,0.4", "--margin", "0.9"], "margin"),
        (["--mu", "0.7", "--model", "adams"], "--model"),
        ([], "--mu"),
        (["--mu", "0.7", "--plot", "x.png"], "--plot"),
        (["--sweep", "--step-mm", "0"], "--step-mm: must be in [0.1, 100] mm"),
        (["--sweep", "--step-mm", "1e-9"], "--step-mm: must be in [0.1, 100] mm"),
        (["--sweep", "--mus", ",".join(["0.5"] * 21)], "--mus: at most 20 values"),
        (["--sweep", "--mus", "0.5,3"], "--mus: must be in (0, 2]"),
        (["--sweep", "--step-mm", "0.1", "--mus", "0.4,0.5,0.6,0.7,0.8,0.9"], "at most 2000"),
        (["--mu", "0.7", "--config", "/nonexistent/robot.yaml"], "not found"),
        (["--mu", "2.5"], "--mu: must be in (0, 2]"),
        (["--mu", "nan"], "--mu: must be in (0, 2]"),
        (["--mu", "0.7", "--incline-deg", "91"], "--incline-deg: must be in [-90, 90] deg"),
        (["--mu", "0.7", "--roll-deg", "-181"], "--roll-deg: must be in [-180, 180] deg"),
        (["--mu", "0.7", "--margin", "11"], "--margin: must be in [1, 10]"),
        (["--mu", "0.7", "--diameter", "0"], "--diameter: must be in (0, 1] m"),
        (["--torques", "0.1,0.2,1.5,0.1"], "J3 1.5 Nm beyond the joint torque limit ±1 Nm"),
        (["--torques", "0.6,0.6,0.6,0.6", "--margin", "2"], "joint torque limit"),
        (["--sweep", "--plot", "chart.txt"], "--plot: chart.txt: must end in .png"),
        (["--sweep", "--plot", "/proc/x.png"], "on a proc filesystem"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1
    assert needle in err


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda tmp: tmp, "is a directory"),  # an existing directory, not a file
        (lambda tmp: tmp / "dir.png", "is a directory"),
        (lambda tmp: tmp / "file.txt" / "chart.png", "is not a directory"),  # under a file
    ],
)
def test_sweep_plot_path_is_checked_before_the_sweep(capsys, tmp_path, make, needle):
    (tmp_path / "file.txt").write_text("")
    (tmp_path / "dir.png").mkdir()
    code, out, err = run(capsys, "--sweep", "--plot", str(make(tmp_path)))
    assert code == 2 and out == "" and err.count("\n") == 1 and needle in err


def test_ctrl_c_in_a_sweep_exits_130_with_one_line(capsys):
    """A real SIGINT to this process while the sweep solves (~1400 cases, seconds)."""
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        code, out, err = run(capsys, "--sweep", "--step-mm", "0.1", "--json")
    finally:
        timer.cancel()
    assert code == 130 and out == ""
    assert err == "omnicrawler: interrupted\n"


def test_no_subcommand_exits_2(capsys):
    assert cli.main([]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("model", ["freebody", "paper"])
def test_infeasible_exits_1_with_one_line(capsys, model):
    code, out, err = run(capsys, "--mu", "0.03", "--model", model)
    assert code == 1 and out == ""
    assert err.startswith("infeasible: needs μ ≥ ") and err.count("\n") == 1
    code, out, err = run(capsys, "--mu", "0.03", "--model", model, "--json")
    assert code == 1 and json.loads(out)["feasible"] is False
    assert err.startswith("infeasible: ")


def test_sweep_plot_is_written(capsys, tmp_path):
    chart = tmp_path / "sub" / "chart.png"
    code, out, err = run(capsys, "--sweep", "--plot", str(chart))
    assert code == 0 and err == ""
    assert chart.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert chart.stat().st_size > 20_000
    assert str(chart) in out


def test_sweep_table_and_json(capsys):
    code, out, _ = run(capsys, "--sweep", "--mus", "0.03,0.7")
    assert code == 0
    assert "μ = 0.03" in out and "μ = 0.7" in out and "D [mm]" in out
    assert "—" in out  # μ = 0.03 is infeasible everywhere
    code, out, _ = run(capsys, "--sweep", "--mus", "0.5", "--step-mm", "17.5", "--json")
    data = json.loads(out)
    assert data["diameters_m"] == pytest.approx([0.065, 0.0825, 0.1])
    assert len(data["torque_nm"]) == 3 and len(data["torque_nm"][0][0]) == 4


def test_registry_takes_more_subcommands(monkeypatch, capsys):
    calls = []

    def add(parser):
        parser.add_argument("--speed", type=float, default=0.1)

    def handler(args):
        calls.append(args.speed)
        return 0

    extra = cli.Subcommand("probe", "a later subcommand", add, handler)
    monkeypatch.setattr(cli, "SUBCOMMANDS", [*cli.SUBCOMMANDS, extra])
    assert cli.main(["probe", "--speed", "0.05"]) == 0
    assert calls == [0.05]
    assert cli.main(["stiffness", "--mu", "0.7", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"] is True


def test_help_returns_0(capsys):
    assert cli.main(["stiffness", "--help"]) == 0
    assert "--torques" in capsys.readouterr().out


@pytest.mark.parametrize(("model", "warned"), [("freebody", True), ("paper", False)])
def test_zero_torque_joints_are_flagged_as_not_a_design(capsys, model, warned):
    assert cli.main(["stiffness", "--diameter", "0.075", "--mu", "0.7", "--model", model]) == 0
    out = capsys.readouterr().out
    assert ("note: J1, J4 need no torque" in out) is warned


def test_wide_pipe_gives_a_torque_design_not_a_zero_torque_jam(capsys):
    """Ø100 mm, μ 0.7: without the grip condition the LP jams the chain at zero torque with
    opposed crawler forces; with it every module grips and the torques are not all zero."""
    code, out, _ = run(capsys, "--diameter", "0.1", "--mu", "0.7", "--json")
    data = json.loads(out)
    assert code == 0 and data["feasible"] is True
    assert sum(data["torque_nm"]) > 0.01
    assert min(data["friction_n"]) >= 0 and min(data["normal_n"]) >= 0.5
