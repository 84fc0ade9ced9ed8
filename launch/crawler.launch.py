"""Multi-process bringup on a ROS 2 install:

    ros2 launch omnicrawler crawler.launch.py backend:=sim scenario:=vertical_glossy
    ros2 launch omnicrawler crawler.launch.py backend:=hardware pad:=teleop_ps

One process per node, each with its YAML from share/omnicrawler/config. The pip-only quick start
composes the same nodes in one process instead (`omnicrawler run`).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import LaunchConfigurationEquals
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

CONFIG = PathJoinSubstitution([FindPackageShare("omnicrawler"), "config"])
BACKEND = LaunchConfiguration("backend")
USE_SIM_TIME = PythonExpression(["'", BACKEND, "' == 'sim'"])


def _config(name):
    return PathJoinSubstitution([CONFIG, name])


def _controller(executable, config):
    return Node(
        package="omnicrawler",
        executable=executable,
        name=executable,
        parameters=[_config(config), {"use_sim_time": USE_SIM_TIME}],
        output="screen",
    )


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument("backend", default_value="sim", choices=["sim", "hardware"]),
            DeclareLaunchArgument("scenario", default_value="vertical_acrylic"),
            DeclareLaunchArgument(
                "pad", default_value="teleop_xbox", description="pad profile YAML"
            ),
            Node(
                package="omnicrawler",
                executable="sim_bridge",
                name="sim_bridge",
                parameters=[
                    _config("sim_bridge.yaml"),
                    {"scenario": LaunchConfiguration("scenario")},
                ],
                output="screen",
                condition=LaunchConfigurationEquals("backend", "sim"),
            ),
            Node(
                package="omnicrawler",
                executable="hw_bridge",
                name="hw_bridge",
                parameters=[_config("hw_bridge.yaml")],
                output="screen",
                condition=LaunchConfigurationEquals("backend", "hardware"),
            ),
            Node(
                package="omnicrawler",
                executable="teleop",
                name="teleop",
                parameters=[
                    _config("teleop.yaml"),
                    PathJoinSubstitution([CONFIG, [LaunchConfiguration("pad"), ".yaml"]]),
                    {"use_sim_time": USE_SIM_TIME},
                ],
                output="screen",
            ),
            _controller("module_sync", "module_sync.yaml"),
            _controller("roll_alignment", "roll_alignment.yaml"),
            _controller("sea_torque_controller", "sea_torque_controller.yaml"),
        ]
    )
