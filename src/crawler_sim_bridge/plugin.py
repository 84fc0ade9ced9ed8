"""The ``sim`` backend of ``ros2 run omnicrawler bridge``: the pybullet `SimBackend`, its
parameters, the ``snapshot`` service and the pipe on ``pipe_markers`` (`attach_pipe_markers`).

Parameters: config/bridge.yaml. ``gui:=true`` opens the pybullet GUI when a display exists
(``DISPLAY`` set), else it warns and stays headless. The robot's springs come from
config/run.yaml (`crawler_model.design`), so a bridge started by hand simulates the robot that
``omnicrawler run`` and the launch file simulate.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from geometry_msgs.msg import Point
from rclpy.logging import get_logger
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from crawler_bridge.registry import BackendPlugin
from crawler_model.config import RobotParams
from crawler_model.design import load_run, plant_joints
from crawler_model.params import ParamSpec
from crawler_model.scenario import load_scenario
from crawler_msgs_py import qos
from crawler_msgs_py.names import Frames, Services, Topics
from crawler_sim_bridge.backend import SimBackend
from crawler_sim_bridge.markers import PipeMarker, pipe_markers
from crawler_sim_bridge.model import SimModel
from crawler_sim_bridge.world import start_pose

#: Parameters of the pybullet plant (read-only: they shape the world at start).
PLANT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "scenario",
        "vertical_acrylic",
        "pipe world: a name from config/scenarios/ or a path to a scenario YAML",
        read_only=True,
    ),
    ParamSpec("physics_hz", 1000.0, "physics rate, Hz", lo=50.0, hi=10000.0, read_only=True),
    ParamSpec("gui", False, "open the pybullet GUI (needs a display)", read_only=True),
    ParamSpec(
        "mu",
        -1.0,
        "wall friction coefficient; < 0: the scenario's value",
        lo=-1.0,
        hi=5.0,
        read_only=True,
    ),
)
#: Parameters of the ``sim`` backend.
SIM_SPECS: tuple[ParamSpec, ...] = (
    *PLANT_SPECS,
    ParamSpec(
        "sea",
        "on",
        "J2/J3 as SEAs ('on') or as the spring-only robot's passive springs ('off')",
        read_only=True,
        choices=("on", "off"),
    ),
    ParamSpec("snapshot_dir", "", "directory for snapshot PNGs ('' = the current directory)"),
)


def make_plant(
    params: Mapping[str, Any], warn: Callable[[str], None] = lambda _text: None
) -> SimBackend:
    """The pybullet robot configured from the plant parameters (and ``sea``, default 'on').

    Raises ValueError (bad scenario or value), ImportError (pybullet not installed).
    """
    gui = bool(params["gui"])
    if gui and not os.environ.get("DISPLAY"):
        warn("gui:=true but no DISPLAY: running headless")
        gui = False
    mu = None if params["mu"] < 0 else params["mu"]
    scenario = load_scenario(params["scenario"])
    joints = plant_joints(RobotParams.from_yaml(), load_run(), scenario, params.get("sea", "on"))
    return SimBackend(
        scenario=scenario,
        physics_hz=params["physics_hz"],
        gui=gui,
        mu=mu,
        joints=joints,
    )


def _attach_snapshot(node: Any) -> None:
    def snapshot(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        directory = Path(node.params["snapshot_dir"] or ".")
        path = directory / f"snapshot_{node.now_s():010.4f}s.png"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            node.backend.snapshot(str(path))
        except Exception as exc:  # a render failure is reported, not raised
            response.success, response.message = False, f"snapshot failed: {exc}"
        else:
            response.success, response.message = True, str(path.resolve())
        return response

    node.create_service(Trigger, Services.SNAPSHOT, snapshot)


def marker_array(markers: list[PipeMarker], frame_id: str = Frames.ODOM) -> MarkerArray:
    """``markers`` as a MarkerArray in ``frame_id`` (stamp 0: RViz draws them at once), led by
    a DELETEALL so that a new array replaces an old one."""
    out = [Marker(action=Marker.DELETEALL)]
    kinds = {"cylinder": Marker.CYLINDER, "line_strip": Marker.LINE_STRIP}
    for m in markers:
        msg = Marker(ns=m.ns, id=m.id, type=kinds[m.kind], action=Marker.ADD)
        msg.header.frame_id = frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = m.position
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = m.orientation
        msg.scale.x, msg.scale.y, msg.scale.z = m.scale
        msg.color.r, msg.color.g, msg.color.b, msg.color.a = m.rgba
        msg.points = [Point(x=x, y=y, z=z) for x, y, z in m.points]
        out.append(msg)
    return MarkerArray(markers=out)


def attach_pipe_markers(node: Any) -> None:
    """Publish the scenario's pipe once, latched, on ``pipe_markers`` in ``odom`` (the world's
    axes, origin at the robot's start position: `crawler_sim_bridge.markers`)."""
    publisher = node.create_publisher(MarkerArray, Topics.PIPE_MARKERS, qos.LATCHED)

    def publish_once() -> None:  # the node's parameters exist once it spins
        timer.cancel()
        scenario = load_scenario(node.params["scenario"])
        model = SimModel.from_yaml()
        _, start = start_pose(scenario, scenario.start_diameter_m, model.robot.module_diameter_m)
        markers = pipe_markers(scenario.paths, start, model.sim.bend_segment_deg)
        publisher.publish(marker_array(markers))

    timer = node.create_timer(0.0, publish_once)


def _attach(node: Any) -> None:
    _attach_snapshot(node)
    attach_pipe_markers(node)


PLUGIN = BackendPlugin(
    specs=SIM_SPECS,
    make=lambda params: make_plant(params, get_logger("bridge").warning),
    attach=_attach,
    extra="sim",
)
