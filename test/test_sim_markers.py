"""The pipe as RViz markers (crawler_sim_bridge.markers): geometry in odom, no rclpy."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from crawler_model.pipes import PipePath
from crawler_model.scenario import load_scenario, scenario_names
from crawler_sim_bridge.markers import TAPER_PIECES, pipe_markers, z_to


def _walls(markers, path="pipe"):
    return [m for m in markers if m.ns == f"{path}/wall"]


def _axis(markers, path="pipe"):
    (axis,) = [m for m in markers if m.ns == f"{path}/axis"]
    return np.array(axis.points)


@pytest.mark.parametrize(
    "direction", [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, -0.4, 0.866), (0, 1e-12, -1)]
)
def test_z_to_turns_z_onto_the_direction(direction) -> None:
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    turned = Rotation.from_quat(z_to(d)).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(turned, d, atol=1e-9)


def test_straight_pipe_is_one_cylinder_shifted_by_the_start() -> None:
    path = PipePath.build(
        [0.0, 0.0, 0.1], [0, 0, 1], 0.075, [{"straight": {"length_m": 2.0}}], "pipe"
    )
    origin = np.array([0.02, 0.0, 0.9])
    markers = pipe_markers([path], origin, 5.0)
    (wall,) = _walls(markers)
    assert wall.kind == "cylinder"
    assert wall.scale == pytest.approx((0.075, 0.075, 2.0))
    assert wall.position == pytest.approx((-0.02, 0.0, 1.1 - 0.9))
    np.testing.assert_allclose(
        Rotation.from_quat(wall.orientation).apply([0, 0, 1]), [0, 0, 1], atol=1e-12
    )
    np.testing.assert_allclose(_axis(markers), [[-0.02, 0, -0.8], [-0.02, 0, 1.2]], atol=1e-12)


def test_bend_is_cut_every_bend_segment_and_follows_the_arc() -> None:
    pieces = [
        {"straight": {"length_m": 0.9}},
        {"bend": {"angle_deg": 90.0, "radius_m": 0.2, "toward": [1, 0, 0]}},
        {"straight": {"length_m": 0.6}},
    ]
    path = PipePath.build([0, 0, 0], [0, 0, 1], 0.075, pieces, "pipe")
    markers = pipe_markers([path], [0, 0, 0], 10.0)
    walls = _walls(markers)
    assert len(walls) == 1 + 9 + 1
    assert [m.id for m in walls] == list(range(len(walls)))
    chord = 2 * 0.2 * math.sin(math.radians(5.0))  # each 10° piece spans this chord
    assert [m.scale[2] for m in walls[1:-1]] == pytest.approx([chord] * 9)
    # the last piece runs along world x, at the bend's end
    np.testing.assert_allclose(
        Rotation.from_quat(walls[-1].orientation).apply([0, 0, 1]), [1, 0, 0], atol=1e-9
    )
    np.testing.assert_allclose(walls[-1].position, [0.2 + 0.3, 0, 0.9 + 0.2], atol=1e-9)
    # every wall cylinder's centre lies on (a chord of) the centre line
    for m in walls:
        assert path.project(m.position)[1] < 0.2 * (1 - math.cos(math.radians(5.0))) + 1e-9


def test_taper_is_drawn_in_pieces_of_decreasing_diameter() -> None:
    pieces = [
        {"straight": {"length_m": 0.9}},
        {"taper": {"length_m": 0.04, "to_diameter_m": 0.065}},
        {"straight": {"length_m": 0.8}},
    ]
    path = PipePath.build([0, 0, 0], [0, 0, 1], 0.1, pieces, "pipe")
    walls = _walls(pipe_markers([path], [0, 0, 0], 5.0))
    assert len(walls) == TAPER_PIECES + 2
    diameters = [m.scale[0] for m in walls]
    assert diameters[0] == pytest.approx(0.1) and diameters[-1] == pytest.approx(0.065)
    assert all(a > b for a, b in itertools.pairwise(diameters))
    assert sum(m.scale[2] for m in walls) == pytest.approx(path.length_m)


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_draws_each_of_its_pipes_around_the_robot(name) -> None:
    scenario = load_scenario(name)
    centre, _, _, radius = scenario.main.frame_at(scenario.start_s_m)
    markers = pipe_markers(scenario.paths, centre, 5.0)
    for path in scenario.paths:
        walls = _walls(markers, path.name)
        assert walls and all(m.scale[0] > 0 and m.scale[2] > 0 for m in walls)
        assert sum(m.scale[2] for m in walls) == pytest.approx(path.length_m, rel=0.01)
        assert len(_axis(markers, path.name)) == len(walls) + 1
    # the origin given (here the pipe's centre at the start) is on the drawn centre line
    axis = _axis(markers)
    nearest = min(_distance_to_segment(np.zeros(3), a, b) for a, b in itertools.pairwise(axis))
    assert nearest < 0.05 * radius  # on the centre line (a bend: on its chords)


def _distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    u = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + u * (b - a))))


@pytest.mark.ros
def test_the_sim_bridge_latches_the_pipe_in_odom(ros_context):
    # A subscriber that joins after the publish still gets the pipe (transient local).
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from visualization_msgs.msg import Marker, MarkerArray

    from crawler_bridge.node import BridgeNode
    from crawler_model.config import config_dir
    from crawler_msgs_py import qos
    from crawler_msgs_py.names import Frames, Topics
    from fake_backend import spin_until

    args = ["--ros-args", "--params-file", str(config_dir() / "bridge.yaml")]
    bridge = BridgeNode(context=ros_context, cli_args=[*args, "-p", "scenario:=bend_90"])
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(bridge)
    listener = Node("rviz_like", context=ros_context)
    got: list[MarkerArray] = []
    try:
        spin_until(executor, lambda: False, 0.3)  # the bridge publishes before anyone listens
        listener.create_subscription(MarkerArray, Topics.PIPE_MARKERS, got.append, qos.LATCHED)
        executor.add_node(listener)
        assert spin_until(executor, lambda: got, 5.0)
    finally:
        executor.shutdown()
        bridge.shutdown()
        bridge.destroy_node()
        listener.destroy_node()
    (array,) = got
    first, *markers = array.markers
    assert first.action == Marker.DELETEALL
    assert {m.header.frame_id for m in markers} == {Frames.ODOM}
    walls = [m for m in markers if m.type == Marker.CYLINDER]
    assert len(walls) == 1 + 18 + 1  # straight, the bend every 5°, straight
    # odom's origin is base_link's start: (D - d)/2 off the axis, 0.45 m up the vertical run
    (axis,) = [m for m in markers if m.type == Marker.LINE_STRIP]
    start = np.array([axis.points[0].x, axis.points[0].y, axis.points[0].z])
    np.testing.assert_allclose(start, [(0.075 - 0.050) / 2, 0.0, -0.45], atol=1e-9)
