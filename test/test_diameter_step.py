"""Issue 9 §5: the robot of config/run.yaml, SEAs on, through the Ø100 → Ø65 mm cone of
``diameter_step`` and back, driven through the whole stack by a joy script (one process,
pybullet, lockstep)."""

import pytest

from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_model.config import RobotParams
from crawler_model.scenario import load_scenario

pytestmark = pytest.mark.slow


def test_all_modules_pass_the_cone_going_up_and_come_back_down() -> None:
    scenario = load_scenario("diameter_step")
    joy = load_joy_script("config/joy_scripts/up_and_down.yaml")
    result = execute(RunOptions(scenario="diameter_step", sea="on", joy_script=joy, duration_s=21))
    report, rec = result.report, result.monitor.recorder
    assert not report["fell"], report["faults"]
    assert not any(f.startswith("lost wall contact") for f in report["faults"])
    x = rec.array("axial_m", rec.has("axial_m"))
    robot = RobotParams.from_yaml()
    # base_link is module 2's centre: module 3's lower end is 1.5 modules + 1 link below it
    half_length_m = 1.5 * robot.module_length_m + robot.link_length_m
    cone_top_m = 0.9 + 0.04  # the scenario's Ø100 straight, then the cone
    start_m = scenario.start_s_m
    assert start_m + x.max() - half_length_m > cone_top_m  # module 3 is in Ø65 mm
    assert start_m + x[-1] + half_length_m < 0.9  # module 1 is back in Ø100 mm
