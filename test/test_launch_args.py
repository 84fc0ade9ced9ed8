"""The launch file's arguments (crawler_bringup.launch_args, pure) and config/omnicrawler.rviz;
the launch file itself where launch and launch_ros are installed (a ROS install, not CI)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

from crawler_bringup.launch_args import (
    RVIZ_TOPICS,
    TOOLS,
    clock_remappings,
    launch_arguments,
    optional_tools,
    pad_profiles,
    resolve_launch,
    rviz_remappings,
)
from crawler_model.config import config_dir
from crawler_msgs_py.names import Frames, Topics

ROOT = Path(__file__).parents[1]
PADS = pad_profiles(config_dir())


def _values(**given: str) -> dict[str, str]:
    return {a.name: given.get(a.name, a.default) for a in launch_arguments(PADS)}


def test_the_shipped_pads_are_the_pad_choices() -> None:
    assert PADS == ("teleop_ps", "teleop_xbox")
    (pad,) = [a for a in launch_arguments(PADS) if a.name == "pad"]
    assert pad.choices == PADS and pad.default in PADS


def test_every_argument_is_described_and_its_default_allowed() -> None:
    arguments = launch_arguments(PADS)
    names = [a.name for a in arguments]
    assert len(names) == len(set(names))
    assert {"namespace", "use_sim_time", "gui", "sea", "pad", "backend", "joy", "rviz"} <= set(
        names
    )
    assert {"interface", "channel", "bitrate"} <= set(names)
    for a in arguments:
        assert len(a.description) > 20, a.name
        assert a.choices is None or a.default in a.choices, a.name
    resolve_launch(_values(), PADS)  # the defaults are valid together


@pytest.mark.parametrize(
    ("backend", "sim_time"), [("sim", True), ("can-emulated", True), ("can", False)]
)
def test_use_sim_time_follows_the_backend_unless_given(backend, sim_time) -> None:
    settings = resolve_launch(_values(backend=backend), PADS)
    assert settings.use_sim_time is sim_time and settings.notes == ()
    forced = resolve_launch(_values(backend=backend, use_sim_time=str(not sim_time).lower()), PADS)
    assert forced.use_sim_time is not sim_time
    assert "use_sim_time" in forced.notes[0]  # said, not refused


def test_the_can_arguments_reach_the_bridge_typed_on_the_real_bus_only() -> None:
    can = resolve_launch(
        _values(backend="can", interface="virtual", channel="can1", bitrate="500000"), PADS
    )
    assert can.bridge_can == {"interface": "virtual", "channel": "can1", "bitrate": 500_000}
    assert type(can.bridge_can["bitrate"]) is int
    sim = resolve_launch(_values(backend="sim", channel="can1"), PADS)
    assert sim.bridge_can == {}
    assert sim.notes == ("channel:=can1 ignored: no CAN bus",)


@pytest.mark.parametrize(
    ("given", "reason"),
    [
        ({"pad": "teleop_gamecube"}, r"^pad:='teleop_gamecube': expected one of \['teleop_ps'"),
        ({"backend": "gazebo"}, r"^backend:='gazebo'"),
        ({"joy": "yes"}, r"^joy:='yes': expected one of \['true', 'false'\]"),
        ({"bitrate": "fast"}, r"^bitrate:='fast': expected int"),
        ({"bitrate": "2000000"}, r"^bitrate:='2000000': bitrate: 2000000 is above the maximum"),
        ({"namespace": "1robot"}, r"^namespace:='1robot': expected names"),
        ({"namespace": "robot 1"}, r"^namespace:='robot 1'"),
        ({"realtime_priority": "100"}, r"^realtime_priority:='100': expected 0 \(off\)"),
        ({"realtime_priority": "-1"}, r"^realtime_priority:='-1'"),
        ({"realtime_priority": "high"}, r"^realtime_priority:='high'"),
    ],
)
def test_bad_values_are_refused_in_one_line(given, reason) -> None:
    with pytest.raises(ValueError, match=reason):
        resolve_launch(_values(**given), PADS)


@pytest.mark.parametrize(
    ("given", "prefix"), [("0", None), ("1", "chrt -f 1"), ("99", "chrt -f 99")]
)
def test_a_realtime_priority_prefixes_chrt(given, prefix) -> None:
    settings = resolve_launch(_values(realtime_priority=given), PADS)
    assert settings.realtime_priority == int(given) and settings.prefix == prefix


@pytest.mark.parametrize(
    ("given", "namespace"), [("", ""), ("robot1", "robot1"), ("/fleet/robot1/", "fleet/robot1")]
)
def test_the_namespace_is_normalised(given, namespace) -> None:
    assert resolve_launch(_values(namespace=given), PADS).namespace == namespace


def test_optional_tools_start_where_installed_and_say_so_where_not() -> None:
    settings = resolve_launch(_values(joy="true", rviz="true"), PADS)
    start, missing = optional_tools(settings, lambda _pkg: True)
    assert start == ["robot_state_publisher", "joy", "rviz"] and missing == []
    start, missing = optional_tools(settings, lambda pkg: pkg == "rviz2")
    assert start == ["rviz"]
    assert missing == [
        "robot_state_publisher not started: ROS package robot_state_publisher is not installed "
        "(ros-jazzy-robot-state-publisher)",
        "joy_node not started: ROS package joy is not installed (ros-jazzy-joy)",
    ]
    start, missing = optional_tools(resolve_launch(_values(), PADS), lambda _pkg: False)
    assert start == [] and len(missing) == 1  # joy and rviz were not asked for


def test_rviz_shows_the_contract_topics_with_their_qos() -> None:
    config = yaml.safe_load((ROOT / "config" / "omnicrawler.rviz").read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == Frames.ODOM
    displays = {d["Class"].split("/")[-1]: d for d in manager["Displays"]}
    assert {"RobotModel", "TF", "Odometry", "MarkerArray"} <= set(displays)
    topics = {
        "RobotModel": displays["RobotModel"]["Description Topic"],
        "Odometry": displays["Odometry"]["Topic"],
        "MarkerArray": displays["MarkerArray"]["Topic"],
    }
    assert {t["Value"] for t in topics.values()} == {f"/{t}" for t in RVIZ_TOPICS}
    assert topics["Odometry"]["Value"] == f"/{Topics.ODOM}"
    # odom is published best effort (SENSOR): a reliable subscription would never match
    assert topics["Odometry"]["Reliability Policy"] == "Best Effort"
    # the latched topics: a volatile subscription would miss the one message
    assert topics["RobotModel"]["Durability Policy"] == "Transient Local"
    assert topics["MarkerArray"]["Durability Policy"] == "Transient Local"


def test_rviz_topics_and_the_clock_are_remapped_into_the_namespace() -> None:
    assert rviz_remappings("") == [] and clock_remappings("") == []
    assert clock_remappings("robot1") == [("/clock", "/robot1/clock")]
    assert ("/pipe_markers", "/robot1/pipe_markers") in rviz_remappings("robot1")
    assert len(rviz_remappings("robot1")) == len(RVIZ_TOPICS)


# -- the launch file itself: only where launch, launch_ros and an installed omnicrawler exist --


@pytest.fixture
def launch_file():
    pytest.importorskip("launch")
    pytest.importorskip("launch_ros", reason="launch_ros is not installed (a ROS install)")
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        get_package_share_directory("omnicrawler")
    except PackageNotFoundError:
        pytest.skip("omnicrawler is not installed in an ament prefix (colcon build)")
    spec = importlib.util.spec_from_file_location(
        "crawler_launch", ROOT / "launch" / "crawler.launch.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _launched(module, **given: str):
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    description = module.generate_launch_description()
    context = LaunchContext()
    for entity in description.entities:
        if isinstance(entity, DeclareLaunchArgument):
            context.launch_configurations[entity.name] = given.get(
                entity.name, entity.default_value[0].text
            )
    (opaque,) = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    return description, opaque.execute(context)


def test_the_launch_file_declares_the_table(launch_file) -> None:
    from launch.actions import DeclareLaunchArgument

    description = launch_file.generate_launch_description()
    declared = {e.name: e for e in description.entities if isinstance(e, DeclareLaunchArgument)}
    table = {a.name: a for a in launch_arguments(PADS)}
    assert set(declared) == set(table)
    assert all(declared[n].description.startswith(table[n].description) for n in table)


def test_a_realtime_priority_runs_the_bridge_and_controllers_under_chrt(
    launch_file, monkeypatch
) -> None:
    import subprocess

    from launch import LaunchContext
    from launch.utilities import perform_substitutions
    from launch_ros.actions import Node

    def prefixes(**given: str) -> set[str]:
        _, actions = _launched(launch_file, **given)
        ours = [a for a in actions if isinstance(a, Node) and a.node_package == "omnicrawler"]
        assert {"bridge", "module_sync", "sea_torque_controller"} <= {
            n.node_executable for n in ours
        }
        context = LaunchContext()
        return {perform_substitutions(context, n.process_description.prefix) for n in ours}

    assert prefixes() == {""}  # the default: ros2 launch's own --launch-prefix, if any
    checked = []
    ok = subprocess.CompletedProcess([], 0)
    monkeypatch.setattr(launch_file.subprocess, "run", lambda cmd: checked.append(cmd) or ok)
    assert prefixes(realtime_priority="50") == {"chrt -f 50"}
    assert checked == [["chrt", "-f", "50", "true"]]  # tried before anything starts
    refused = subprocess.CompletedProcess([], 1)
    monkeypatch.setattr(launch_file.subprocess, "run", lambda cmd: refused)
    with pytest.raises(RuntimeError, match=r"realtime_priority:=50: this user may not"):
        prefixes(realtime_priority="50")


def test_the_launch_file_puts_every_node_in_the_namespace(launch_file) -> None:
    from launch.actions import LogInfo
    from launch_ros.actions import Node

    _, actions = _launched(launch_file, namespace="robot1", joy="true")
    nodes = [a for a in actions if isinstance(a, Node)]
    executables = {n.node_executable for n in nodes}
    assert {"bridge", "teleop", "module_sync", "roll_alignment", "odometry"} <= executables
    assert {n._Node__node_namespace for n in nodes} == {"robot1"}
    logged = " ".join(s.text for a in actions if isinstance(a, LogInfo) for s in a.msg)
    for tool in ("joy", "robot_state_publisher"):
        package, executable = TOOLS[tool]
        assert (executable in executables) != (f"package {package} is not installed" in logged)
