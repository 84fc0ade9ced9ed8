"""Multi-process bringup on a ROS 2 install:

    ros2 launch omnicrawler crawler.launch.py backend:=sim scenario:=vertical_glossy
    ros2 launch omnicrawler crawler.launch.py backend:=sim scenario:=vertical_glossy sea:=off
    ros2 launch omnicrawler crawler.launch.py backend:=can pad:=teleop_ps
    ros2 launch omnicrawler crawler.launch.py backend:=can-emulated

One ``bridge`` executable serves every backend; ``backend:=`` is passed to it as its parameter.

One process per node, each with its YAML from share/omnicrawler/config, then the pipe-dependent
parameters that `omnicrawler run` derives from the scenario (config/run.yaml: SEA setpoints
scheduled for the pipe, module_sync's load share and incline, the roll alignment's pipe axis),
so the launched stack is the one the pip-only bringup tests. On hardware the scenario names the
pipe being climbed. In sim, start the joystick driver with ``use_sim_time:=true`` (teleop
rejects Joy messages stamped far from its clock).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def _nodes(context):
    from crawler_bringup.plan import RunOptions, plan_run

    backend, scenario, pad, sea = (
        LaunchConfiguration(name).perform(context) for name in ("backend", "scenario", "pad", "sea")
    )
    sim = backend != "can"
    plan = plan_run(RunOptions(scenario, backend=backend, sea=sea))
    config = PathJoinSubstitution([FindPackageShare("omnicrawler"), "config"])

    def node(executable, *yamls, **overrides):
        derived = {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in plan.params.get(executable, {}).items()
        }
        return Node(
            package="omnicrawler",
            executable=executable,
            name=executable,
            parameters=[
                *(PathJoinSubstitution([config, y]) for y in yamls),
                {**derived, **overrides},
            ],
            output="screen",
        )

    clock = {"use_sim_time": sim}  # the sim bridge is the clock itself
    # the bridge holds the robot until every controller has commanded
    arm = ["module_commands"] + (["sea_commands"] if sea == "on" else [])
    nodes = [
        node("bridge", "bridge.yaml", backend=backend, scenario=scenario, sea=sea, arm_streams=arm)
        if sim
        else node("bridge", "bridge.yaml", "bridge_can.yaml", backend=backend),
        node("teleop", "teleop.yaml", f"{pad}.yaml", **clock),
        node("module_sync", "module_sync.yaml", **clock),
        node("roll_alignment", "roll_alignment.yaml", **clock),
        node("odometry", "odometry.yaml", **clock),
    ]
    if sea == "on":
        nodes.append(node("sea_torque_controller", "sea_torque_controller.yaml", **clock))
    return nodes


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "backend", default_value="sim", choices=["sim", "can", "can-emulated"]
            ),
            DeclareLaunchArgument("scenario", default_value="vertical_acrylic"),
            DeclareLaunchArgument(
                "pad", default_value="teleop_xbox", description="pad profile YAML"
            ),
            DeclareLaunchArgument("sea", default_value="on", choices=["on", "off"]),
            OpaqueFunction(function=_nodes),
        ]
    )
