"""Multi-process bringup on a ROS 2 install:

    ros2 launch omnicrawler crawler.launch.py backend:=sim scenario:=vertical_glossy
    ros2 launch omnicrawler crawler.launch.py backend:=sim scenario:=vertical_glossy sea:=off
    ros2 launch omnicrawler crawler.launch.py joy:=true pad:=teleop_ps rviz:=true
    ros2 launch omnicrawler crawler.launch.py backend:=can channel:=can1 namespace:=robot1
    ros2 launch omnicrawler crawler.launch.py backend:=can-emulated
    ros2 launch omnicrawler crawler.launch.py --show-args

One ``bridge`` executable serves every backend; ``backend:=`` is passed to it as its parameter.
The arguments and their checks are `crawler_bringup.launch_args` (pure, tested without launch).

One process per node, each with its YAML from share/omnicrawler/config (keyed ``/**/<node>``,
so they apply under ``namespace:=``), then the pipe-dependent parameters that `omnicrawler run`
derives from the scenario (config/run.yaml: SEA setpoints scheduled for the pipe, module_sync's
load share and incline, the roll alignment's pipe axis), so the launched stack is the one the
pip-only bringup tests. On hardware the scenario names the pipe being climbed. Besides the
stack: robot_state_publisher (the shipped URDF, ``joint_states`` → /tf), and on request
``joy_node`` (``joy:=true``) and RViz (``rviz:=true``), each only where its package is
installed (else one line). The bridge exiting ends the launch.
"""

import gc
import subprocess
from pathlib import Path

from ament_index_python.packages import (
    PackageNotFoundError,
    get_package_prefix,
    get_package_share_directory,
)
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    Shutdown,
)
from launch.event_handlers import OnProcessExit
from launch_ros.actions import Node

from crawler_bringup.launch_args import (
    clock_remappings,
    launch_arguments,
    optional_tools,
    pad_profiles,
    resolve_launch,
    rviz_remappings,
)

PACKAGE = "omnicrawler"
SHARE = Path(get_package_share_directory(PACKAGE))
CONFIG = SHARE / "config"


def _installed(package):
    try:
        get_package_prefix(package)
    except PackageNotFoundError:
        return False
    return True


def _may_use(prefix):
    """True if ``prefix`` (chrt -f N) runs a command for this user here."""
    try:
        return subprocess.run([*prefix.split(), "true"]).returncode == 0
    except OSError:  # no chrt
        return False


def _nodes(context):
    from crawler_bringup.plan import RunOptions, plan_run

    pads = pad_profiles(CONFIG)
    values = {a.name: context.launch_configurations[a.name] for a in launch_arguments(pads)}
    try:
        s = resolve_launch(values, pads)
    except ValueError as exc:
        raise RuntimeError(f"crawler.launch.py: {exc}") from None
    plan = plan_run(RunOptions(s.scenario, backend=s.backend, sea=s.sea))
    # scipy & co. stay loaded until exit: out of the collector's sight, so that the collections
    # at exit do not walk them (the launch exits ~0.4 s sooner after Ctrl-C)
    gc.freeze()
    if s.prefix is not None and not _may_use(s.prefix):
        raise RuntimeError(
            f"crawler.launch.py: realtime_priority:={s.realtime_priority}: this user may not "
            "use SCHED_FIFO (chrt failed or is missing; grant CAP_SYS_NICE or an rtprio limit)"
        )
    clock = {"use_sim_time": s.use_sim_time}

    def node(executable, *yamls, **overrides):
        derived = {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in plan.params.get(executable, {}).items()
        }
        return Node(
            package=PACKAGE,
            executable=executable,
            name=executable,
            namespace=s.namespace,
            parameters=[*(str(CONFIG / y) for y in yamls), {**derived, **overrides}],
            remappings=clock_remappings(s.namespace),
            output="screen",
            prefix=s.prefix,
            exec_name=executable,  # the log label even behind a prefix ("[bridge-1]")
        )

    # the bridge holds the robot until every controller has commanded
    arm = ["module_commands"] + (["sea_commands"] if s.sea == "on" else [])
    if s.backend == "can":
        bridge = node("bridge", "bridge.yaml", "bridge_can.yaml", backend="can", **s.bridge_can)
    else:  # the simulated bridge is the clock itself (use_sim_time false)
        bridge = node(
            "bridge",
            "bridge.yaml",
            backend=s.backend,
            scenario=s.scenario,
            sea=s.sea,
            gui=s.gui,
            arm_streams=arm,
        )
    actions = [LogInfo(msg=f"crawler.launch.py: {note}") for note in s.notes]
    actions += [
        bridge,
        node("teleop", "teleop.yaml", f"{s.pad}.yaml", **clock),
        node("module_sync", "module_sync.yaml", **clock),
        node("roll_alignment", "roll_alignment.yaml", **clock),
        node("odometry", "odometry.yaml", **clock),
    ]
    if s.sea == "on":
        actions.append(node("sea_torque_controller", "sea_torque_controller.yaml", **clock))

    start, missing = optional_tools(s, _installed)
    actions += [LogInfo(msg=f"crawler.launch.py: {line}") for line in missing]
    tools = {
        # joint_states -> /tf of the URDF's joints (imu_link on /tf_static)
        "robot_state_publisher": lambda: Node(
            package="robot_state_publisher",
            executable="robot_state_publisher",
            namespace=s.namespace,
            parameters=[
                {
                    "robot_description": (SHARE / "urdf" / f"{PACKAGE}.urdf").read_text(),
                    **clock,
                }
            ],
            remappings=clock_remappings(s.namespace),
            output="screen",
        ),
        # publishes the relative joy topic, so it meets teleop's in the namespace
        "joy": lambda: Node(
            package="joy",
            executable="joy_node",
            namespace=s.namespace,
            parameters=[clock],
            remappings=clock_remappings(s.namespace),
            output="screen",
        ),
        # config/omnicrawler.rviz names its topics absolute: moved into the namespace here
        "rviz": lambda: Node(
            package="rviz2",
            executable="rviz2",
            namespace=s.namespace,
            arguments=["-d", str(CONFIG / "omnicrawler.rviz")],
            parameters=[clock],
            remappings=rviz_remappings(s.namespace) + clock_remappings(s.namespace),
            output="screen",
        ),
    }
    actions += [tools[name]() for name in start]

    def bridge_exited(event, launch_context):
        if launch_context.is_shutdown:
            return None
        reason = f"the bridge exited (code {event.returncode})"
        return [LogInfo(msg=f"crawler.launch.py: {reason}: shutting down"), Shutdown(reason=reason)]

    actions.append(RegisterEventHandler(OnProcessExit(target_action=bridge, on_exit=bridge_exited)))
    return actions


def generate_launch_description():
    arguments = launch_arguments(pad_profiles(CONFIG))
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(
                    a.name,
                    default_value=a.default,
                    description=a.description,
                    **({"choices": list(a.choices)} if a.choices else {}),
                )
                for a in arguments
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
