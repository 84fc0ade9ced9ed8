"""The pipe network of issue 13: swept branches in the scenario format and the world, the
operator's joy scripts (their rolls timed at teleop's turbo rate, the branch release pressed
before the roll into the branch), and short runs of them through the whole stack (240 Hz). The
full passes are in bench/pipe_network_joy.py."""

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.monitor import ClimbMonitor
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_model.config import read_yaml, resolve_config
from crawler_model.pipes import plan_world
from crawler_model.scenario import ScenarioError, load_scenario

ROOT = Path(__file__).parents[1]
RATE = {"physics_hz": 240.0, "rate_hz": 240.0}
SCRIPTS = ROOT / "config" / "joy_scripts"
#: script -> the rolls (deg, in order) it commands at teleop's turbo scale: quarter turns, but
#: network_branch's choice, which rolls from where the horizontal run's drift left the robot
#: (≈ -170°) short of -90°, where the roll snap takes over
ROLLS = {
    "bend_90_roll_through": [-90.0],
    "t_junction_branch": [-90.0],
    "t_junction_straight": [],
    "network_straight": [-90.0],
    "network_branch": [-90.0, 70.0],
}


def test_a_branch_is_a_straight_length_or_segments_not_both(tmp_path) -> None:
    text = load_scenario("t_junction").source.read_text()  # type: ignore[union-attr]
    mine = tmp_path / "mine.yaml"
    mine.write_text(text.replace("length_m: 0.4", "length_m: 0.4\n      segments: []"))
    with pytest.raises(ScenarioError, match="branches"):
        load_scenario(mine)
    mine.write_text(text.replace("      length_m: 0.4\n", ""))
    with pytest.raises(ScenarioError, match="exactly one of length_m / segments"):
        load_scenario(mine)
    swept = load_scenario("pipe_network").paths[1]
    assert [seg.kind for seg in swept.segments] == ["bend", "straight"]
    assert swept.length_m == pytest.approx(0.2 * math.pi / 2 + 0.7)


@pytest.mark.parametrize("name", ["pipe_network", "t_junction_swept", "pipe_bend_across"])
def test_the_network_scenarios_load_with_the_robot_in_the_pipe(name: str) -> None:
    sc = load_scenario(name)
    assert sc.mu == pytest.approx(0.7) and sc.start_diameter_m == pytest.approx(0.075)
    assert sc.expect["stays_in_pipe_s"] > 0
    # The whole chain (±0.27 m about base_link) starts in a straight piece of the main pipe.
    back, front = (sc.main.frame_at(sc.start_s_m + ds)[1] for ds in (-0.27, 0.27))
    assert back == pytest.approx(front)


def test_the_swept_branch_opens_the_main_pipe_over_its_entry_only() -> None:
    sc = load_scenario("pipe_network")
    main, branch = sc.paths
    world = plan_world(sc.paths, facets=32, thickness_m=0.005, bend_segment_deg=5.0)
    at = main.project(branch.frame_at(0.0)[0])[0]
    assert at == pytest.approx(1.914, abs=1e-6)

    def gap_mm(ds: float) -> float:  # nearest wall piece to the main pipe's +y wall, mm
        wall = main.frame_at(at + ds)[0] + np.array([0.0, 0.0375, 0.0])
        return 1000 * min(np.linalg.norm(p.inner_center - wall) for p in world.pieces)

    assert gap_mm(-0.05) < 3.0  # closed before the junction
    assert min(gap_mm(ds) for ds in (0.08, 0.1, 0.12, 0.15)) > 15.0  # the swept entry
    assert gap_mm(0.2) < 3.0  # closed again past the crotch (0.17 m on)
    assert world.inside(branch.frame_at(0.6)[0])  # in the branch's straight, beside the main
    assert branch.frame_at(branch.length_m)[0] == pytest.approx([1.1, 0.9, 1.1], abs=1e-3)
    assert not world.inside([1.3, 0.2, 1.1])  # between the branch and the main pipe


@pytest.mark.parametrize("name", sorted(ROLLS))
def test_each_roll_of_a_script_is_as_planned_at_the_turbo_rate(name: str) -> None:
    teleop = read_yaml(resolve_config("teleop.yaml"))["/**/teleop"]["ros__parameters"]
    rate = teleop["scale_angular_turbo"]["roll"]  # rad/s with deadman + turbo
    steps = load_joy_script(SCRIPTS / f"{name}.yaml").steps
    rolls = []
    for step, nxt in itertools.pairwise(steps):
        axes = dict(step.axes)
        if "roll" in axes:
            assert {"deadman", "turbo"} <= set(step.buttons)
            assert "crawl" not in axes  # rolling at rest
            rolls.append(math.degrees(axes["roll"] * rate * (nxt.t_s - step.t_s)))
    assert rolls == pytest.approx(ROLLS[name], abs=0.1)
    assert not dict(steps[-1].axes)  # everything released at the end


@pytest.mark.parametrize("name", sorted(ROLLS))
def test_the_branch_scripts_arm_the_release_at_rest_before_the_roll_into_the_branch(
    name: str,
) -> None:
    steps = load_joy_script(SCRIPTS / f"{name}.yaml").steps
    presses = [i for i, s in enumerate(steps) if "branch" in s.buttons]  # the role, any pad
    if not name.endswith("branch"):
        assert presses == []
        return
    (i,) = presses  # one fresh press: the step before it has the button released
    last_roll = max(j for j, s in enumerate(steps) if "roll" in dict(s.axes))
    assert "deadman" in steps[i].buttons and not dict(steps[i].axes)  # at rest, driving
    assert all("crawl" not in dict(s.axes) for s in steps[i:last_roll])  # then the roll
    assert all("deadman" in s.buttons for s in steps[i:-1])  # held until the end


def test_network_branch_snaps_the_roll_at_rest_after_the_stick_and_before_driving() -> None:
    steps = load_joy_script(SCRIPTS / "network_branch.yaml").steps
    (i,) = [i for i, s in enumerate(steps) if "snap" in s.buttons]  # one fresh press
    last_roll = max(j for j, s in enumerate(steps) if "roll" in dict(s.axes))
    first_drive = min(j for j, s in enumerate(steps) if j > i and "crawl" in dict(s.axes))
    assert last_roll < i < first_drive
    assert all(
        not dict(s.axes) and "deadman" in s.buttons for s in steps[last_roll + 1 : first_drive]
    )
    # roll_alignment has time to finish: ≤ 45° at ≤ 0.4 rad/s, then 0.3 s settled
    assert steps[first_drive].t_s - steps[i].t_s >= math.radians(45.0) / 0.4 + 0.3


def test_the_route_keeps_one_position_per_stamp() -> None:
    monitor = ClimbMonitor(0.1)
    monitor.add_pose(1.0, (0.0, 0.0, 0.1))
    monitor.add_pose(1.0, (9.0, 9.0, 9.0))  # repeated stamp
    monitor.add_pose(0.5, (9.0, 9.0, 9.0))  # older
    monitor.add_pose(2.0, (0.0, 0.0, 0.2))
    assert monitor.route_m.tolist() == [[0.0, 0.0, 0.1], [0.0, 0.0, 0.2]]


def _run(scenario: str, script: str, duration_s: float, **kw):
    joy = load_joy_script(SCRIPTS / f"{script}.yaml")
    result = execute(RunOptions(scenario, duration_s=duration_s, joy_script=joy, **RATE, **kw))
    report = result.report
    assert report["lockstep_stalls"] == 0
    assert not [f for f in report["faults"] if f.startswith("ERROR")], report["faults"]
    return report, result.monitor.route_m


@pytest.mark.ros
def test_the_operator_climbs_and_rolls_the_robot_into_the_bend_plane_before_the_bend() -> None:
    # The first 5.1 s of bend_90_roll_through: 0.1 m up, then roll -90° at rest.
    report, route = _run("pipe_bend_across", "bend_90_roll_through", 5.1)
    assert report["climbed_m"] == pytest.approx(0.1, abs=0.01)
    assert not report["fell"] and report["max_slip_m"] < 0.015
    # base_link (module 2's centre) sits (D - d)/2 off the axis toward wall B: started across
    # the bend plane (toward -y), it ends in it (toward -x: modules 1/3 toward the bend's inner
    # wall, +x); 5° of open-loop roll error allowed.
    assert math.degrees(math.atan2(route[0, 1], route[0, 0])) == pytest.approx(-90.0, abs=1.0)
    end = math.degrees(math.atan2(route[-1, 1], route[-1, 0]))
    assert abs(math.remainder(end - 180.0, 360.0)) < 5.0, route[-1]
    assert route[-1, 2] < 0.9 - 0.27  # module 1 still below the bend


@pytest.mark.ros
def test_straight_on_across_the_swept_entry_with_the_zig_zag_plane_across_it() -> None:
    # 8 s of t_junction_straight: module 1 and module 2 cross the opening (0.95 .. 1.12 m).
    report, route = _run("t_junction_swept", "t_junction_straight", 8.0, backend="can-emulated")
    assert report["climbed_m"] == pytest.approx(0.75, abs=0.03)
    assert report["max_slip_m"] < 0.015 and not report["fell"]
    assert route[-1, 0] > 1.15  # base_link past the opening
    assert np.abs(route[:, 1]).max() < 0.005  # never drawn toward the branch (+y)
