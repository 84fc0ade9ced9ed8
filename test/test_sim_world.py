"""Pipe geometry, scenario files, the generated URDF and the robot model read from config."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet
import pytest
from pybullet_utils import bullet_client

from crawler_model.config import RobotParams, config_dir, load_robot_file, load_yaml
from crawler_model.pipes import PipePath, plan_world, ring_pieces
from crawler_model.scenario import ScenarioError, load_scenario, scenario_names
from crawler_msgs_py.names import Frames
from crawler_sim_bridge.model import SimModel
from crawler_sim_bridge.urdf import urdf_text
from crawler_sim_bridge.world import build_pipe

SCENARIOS = (
    "vertical_acrylic",
    "vertical_glossy",
    "horizontal",
    "diameter_step",
    "bend_90",
    "t_junction",
)


def test_straight_taper_and_bend_frames() -> None:
    path = PipePath.build(
        [0, 0, 0],
        [0, 0, 1],
        0.1,
        [
            {"straight": {"length_m": 1.0}},
            {"taper": {"length_m": 0.1, "to_diameter_m": 0.06}},
            {"bend": {"angle_deg": 90, "radius_m": 0.2, "toward": [1, 0, 0]}},
        ],
    )
    assert path.length_m == pytest.approx(1.1 + 0.2 * math.pi / 2)
    c, t, _, r = path.frame_at(0.5)
    assert c == pytest.approx([0, 0, 0.5]) and t == pytest.approx([0, 0, 1]) and r == 0.05
    assert path.frame_at(1.05)[3] == pytest.approx(0.04)  # halfway down the cone
    c, t, n, r = path.frame_at(path.length_m)
    assert c == pytest.approx([0.2, 0, 1.3]) and t == pytest.approx([1, 0, 0]) and r == 0.03
    assert abs(n @ t) < 1e-9  # the ring reference stays normal to the axis through the bend
    s, dist = path.project([0.21, 0.0, 1.3])
    assert s == pytest.approx(path.length_m) and dist == pytest.approx(0.01)
    s, dist = path.project([0.01, 0.0, 0.4])
    assert s == pytest.approx(0.4) and dist == pytest.approx(0.01)


@pytest.mark.parametrize(
    ("segment", "message"),
    [
        ({"spiral": {}}, "unknown segment"),
        ({"straight": {"length_m": -1}}, "length_m"),
        ({"bend": {"angle_deg": 90, "radius_m": 0.2, "toward": [0, 0, 1]}}, "parallel"),
        ({"bend": {"angle_deg": 90, "radius_m": 0.01, "toward": [1, 0, 0]}}, "exceed"),
    ],
)
def test_bad_segments_are_named(segment: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PipePath.build([0, 0, 0], [0, 0, 1], 0.075, [segment])


def test_ring_pieces_put_the_inner_faces_at_the_radius() -> None:
    path = PipePath.build([0, 0, 0], [0, 0, 1], 0.075, [{"straight": {"length_m": 1.0}}])
    pieces = ring_pieces(path.stations(5.0), facets=32, thickness_m=0.005)
    assert len(pieces) == 32
    radii = [np.hypot(*piece.inner_center[:2]) for piece in pieces]
    assert radii == pytest.approx([0.0375] * 32, abs=1e-9)


def test_t_junction_opens_both_pipes() -> None:
    sc = load_scenario("t_junction")
    main, branch = sc.paths
    world = plan_world(sc.paths, facets=32, thickness_m=0.005, bend_segment_deg=5.0)
    at = main.project(branch.frame_at(0.0)[0])[0]
    # No wall piece of the main pipe covers the branch opening (its top at the junction) ...
    top = main.frame_at(at)[0] + np.array([0.0, 0.0, 0.0375])
    assert min(np.linalg.norm(p.inner_center - top) for p in world.pieces) > 0.02
    # ... and no branch piece lies inside the main pipe.
    assert all(main.project(p.inner_center)[1] > 0.0375 - 1e-6 for p in world.pieces)
    assert world.inside(main.frame_at(at)[0] + [0, 0, 0.2])  # up the branch
    assert not world.inside([0.95, 0.2, 0.3])  # beside the main pipe


def test_pipe_builds_one_body_per_piece() -> None:
    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    try:
        world = plan_world(load_scenario("bend_90").paths, 32, 0.005, 5.0)
        ids = build_pipe(client, world, friction=1.0)
        assert len(ids) == len(world.pieces) == 32 * (1 + 18 + 1)
        assert client.getNumBodies() == len(ids)
    finally:
        client.disconnect()


def test_all_scenarios_load_with_expectations() -> None:
    assert set(SCENARIOS) <= set(scenario_names())
    for name in SCENARIOS:
        sc = load_scenario(name)
        # diameter_step has no open-loop expectation (its robot needs the SEAs on)
        assert sc.mu > 0 and (name == "diameter_step" or sc.expect.get("stays_in_pipe_s", 0) > 0)
        assert 0.065 - 1e-9 <= sc.start_diameter_m <= 0.100 + 1e-9
    assert load_scenario("vertical_glossy").mu == pytest.approx(0.55)
    assert load_scenario("diameter_step").main.frame_at(1e9)[3] == pytest.approx(0.0325)


def test_scenario_by_path_and_errors(tmp_path) -> None:
    with pytest.raises(ScenarioError, match=r"valid: .*vertical_acrylic"):
        load_scenario("no_such_pipe")
    text = load_scenario("horizontal").source.read_text()  # type: ignore[union-attr]
    mine = tmp_path / "mine.yaml"
    mine.write_text(text.replace("friction_mu: 0.7", "friction_mu: 0.4"))
    assert load_scenario(mine).mu == pytest.approx(0.4)
    mine.write_text(text.replace("friction_mu: 0.7", "friction_mu: -1"))
    with pytest.raises(ScenarioError, match="friction_mu"):
        load_scenario(mine)
    mine.write_text(text.replace("axial_position_m: 0.8", "axial_position_m: 9"))
    with pytest.raises(ScenarioError, match="axial_position_m"):
        load_scenario(mine)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("friction_mu: 0.7", "friction_mu: fast", r"friction_mu: Input should be a valid"),
        ("friction_mu: 0.7", "friction_mu: -1", r"scenario\.friction_mu: Input should be greater"),
        ("radius_m: 0.2", "radius_m: 0.01", r"segments\[1\]\.bend\.radius_m: must exceed"),
        ("toward: [1.0, 0.0, 0.0]", "toward: [1.0]", r"segments\[1\]\.bend\.toward\[1\]"),
        ("- straight: {length_m: 0.6}", "- spiral: {}", r"segments\[2\]: unknown keys"),
        ("holds: true", "hold: true", r"scenario\.expect: unknown keys \['hold'\]"),
        ("    diameter_m: 0.075\n", "", r"missing key scenario\.pipe\.diameter_m"),
        ("roll_deg: 0.0", "roll_deg: true", r"scenario\.robot\.roll_deg: expected a number"),
    ],
)
def test_scenario_errors_name_the_file_and_the_field(tmp_path, old, new, needle) -> None:
    text = load_scenario("bend_90").source.read_text()  # type: ignore[union-attr]
    assert old in text
    mine = tmp_path / "mine.yaml"
    mine.write_text(text.replace(old, new))
    with pytest.raises(ScenarioError, match=rf"mine\.yaml: .*{needle}"):
        load_scenario(mine)


def test_robot_yaml_errors_name_the_file_and_the_key(tmp_path) -> None:
    text = (config_dir() / "robot.yaml").read_text()
    bad = tmp_path / "robot.yaml"
    bad.write_text(
        text.replace("mass_kg: 0.150", "mass_kg: -0.150").replace(
            "solver_iterations: 50", "solver_iteration: 50"
        )
    )
    with pytest.raises(ValueError) as err:
        RobotParams.from_yaml(bad)
    reasons = str(err.value).split("; ")
    assert reasons == [
        f"{bad}: robot.module.mass_kg: Input should be greater than 0 (got -0.15)",
        f"{bad}: missing key simulation.solver_iterations",
        f"{bad}: simulation: unknown keys ['solver_iteration']",
    ]


def test_checked_in_urdf_is_the_generated_one() -> None:
    checked_in = Path(__file__).parents[1] / "urdf" / "omnicrawler.urdf"
    assert checked_in.read_text(encoding="utf-8") == urdf_text(SimModel.from_yaml()), (
        "urdf/omnicrawler.urdf is stale: python -m crawler_sim_bridge.urdf -o urdf/omnicrawler.urdf"
    )


def test_urdf_masses_and_joints_follow_table_one() -> None:
    params = RobotParams.from_yaml()
    root = ET.fromstring(urdf_text(SimModel.from_yaml()))
    mass = sum(float(m.get("value")) for m in root.iter("mass"))
    assert mass == pytest.approx(3 * params.module_mass_kg + 2 * params.link_mass_kg, rel=1e-5)
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert set(joints) == {"j1", "j2", "j3", "j4", "m1_roll", "m2_roll", "m3_roll", "imu_joint"}
    spacing = float(joints["j1"].find("origin").get("xyz").split()[0])
    assert spacing == pytest.approx(params.link_length_m)
    assert float(joints["j2"].find("origin").get("xyz").split()[0]) == pytest.approx(
        params.module_length_m / 2
    )


def test_urdf_has_imu_link_fixed_at_base_link_origin() -> None:
    # The simulated IMU reads base_link's pose: imu_link sits on it, with no mass of its own
    # (pybullet would give a link without <inertial> 1 kg).
    root = ET.fromstring(urdf_text(SimModel.from_yaml()))
    links = {link.get("name"): link for link in root.iter("link")}
    assert float(links[Frames.IMU].find("inertial/mass").get("value")) < 1e-5
    (joint,) = [j for j in root.iter("joint") if j.find("child").get("link") == Frames.IMU]
    assert joint.get("type") == "fixed"
    assert joint.find("parent").get("link") == Frames.BASE
    origin = joint.find("origin")
    assert [float(v) for v in (origin.get("xyz") + " " + origin.get("rpy")).split()] == [0.0] * 6


def test_sim_model_validates_the_mapping_as_the_robot_file(tmp_path) -> None:
    data = load_yaml("robot.yaml")
    model = SimModel.from_file(load_robot_file())
    assert SimModel.from_dict(data) == model == SimModel.from_yaml()
    data["simulation"]["pipe"]["facets"] = 4
    with pytest.raises(
        ValueError, match=r"^robot\.yaml: simulation\.pipe\.facets: Input should be greater"
    ):
        SimModel.from_dict(data)
    text = (config_dir() / "robot.yaml").read_text()
    bad = tmp_path / "robot.yaml"
    bad.write_text(text.replace("yoke_mass_kg: 0.005", "yoke_mass_kg: 0.2"))
    with pytest.raises(ValueError, match=rf"^{re.escape(str(bad))}: simulation\.yoke_mass_kg: "):
        SimModel.from_yaml(bad)


def test_model_reads_actuator_data() -> None:
    model = SimModel.from_yaml()
    assert model.drive.saturation_torque_nm == pytest.approx(1.0)  # Table I
    assert model.robot.traction_limit_n == pytest.approx(80.0)
    assert model.chassis_mass_kg + model.sim.yoke_mass_kg == pytest.approx(0.150)
    assert model.sea.motor.counts_per_rev == pytest.approx(12 * 986.41)
