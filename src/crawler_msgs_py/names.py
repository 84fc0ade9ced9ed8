"""Joint, topic, service and frame names of the contract.

Module 1 is the front module (the top one when climbing a vertical pipe); joints J1..J4 run
from front to rear: J1 module 1 - link 1, J2 link 1 - module 2, J3 module 2 - link 2,
J4 link 2 - module 3. J1/J4 are preloaded torsion springs, J2/J3 series elastic actuators.

Topic names are relative so that a robot can be put in a namespace; ``/clock`` and
``/diagnostics`` are absolute by ROS convention.
"""

from __future__ import annotations

MODULES: tuple[str, ...] = ("m1", "m2", "m3")

#: Crawler chain drives, sprocket angle in rad, two synchronous motors per module.
DRIVE_JOINTS: tuple[str, ...] = tuple(
    f"{m}_drive_{side}" for m in MODULES for side in ("left", "right")
)
#: Roll actuators: each spins its module about the module's own axis (rad).
ROLL_JOINTS: tuple[str, ...] = tuple(f"{m}_roll" for m in MODULES)
#: Module-link joints, joint-side angle in rad (the joint encoder for J2/J3).
PASSIVE_JOINTS: tuple[str, ...] = ("j1", "j2", "j3", "j4")
#: The SEA joints; their JointState effort is the spring torque estimate k_s (θm/N − θj), Nm.
SEA_JOINTS: tuple[str, ...] = ("j2", "j3")
#: SEA motors, angle at the gearbox output (motor encoder / gear ratio N), rad.
SEA_MOTORS: tuple[str, ...] = ("j2_sea_motor", "j3_sea_motor")

#: Every measured joint, in the canonical order used by RobotState arrays.
ALL_JOINTS: tuple[str, ...] = DRIVE_JOINTS + ROLL_JOINTS + PASSIVE_JOINTS + SEA_MOTORS
#: Actuators commanded on Topics.MODULE_COMMANDS, in this order.
MODULE_ACTUATORS: tuple[str, ...] = DRIVE_JOINTS + ROLL_JOINTS


class Topics:
    """Topic names (see docs/interfaces.md for types, rates, units and QoS)."""

    CLOCK = "/clock"
    DIAGNOSTICS = "/diagnostics"
    JOINT_STATES = "joint_states"
    IMU = "imu"
    BODY_COMMAND = "cmd_body"
    MODULE_COMMANDS = "module_commands"
    SEA_COMMANDS = "sea_commands"
    SEA_SETPOINTS = "sea_setpoints"
    ROLL_TARGET = "roll_target"
    #: Body roll rate from roll_alignment while engaged; module_sync lets it replace the roll of
    #: cmd_body while it is fresh (see docs/control.md, "Arbitration").
    ROLL_COMMAND = "roll_alignment/cmd_roll"
    #: roll_alignment's phase (idle / aligning / done / cancelled / aborted[: reason]), latched.
    ROLL_STATE = "roll_alignment/state"
    #: The route follower's progress (diagnostic_msgs/DiagnosticStatus: state, segment,
    #: distance along the route as key/values), latched.
    ROUTE_PROGRESS = "route_follower/progress"
    #: Requests to latch the e-stop (true; anyone may). false is no request: it never clears.
    E_STOP = "e_stop"
    #: The bridge's e-stop latch (the one authority), latched: what every node follows.
    E_STOP_STATE = "e_stop_state"
    JOY = "joy"
    ROBOT_DESCRIPTION = "robot_description"
    GROUND_TRUTH_POSE = "ground_truth/pose"
    GROUND_TRUTH_CONTACTS = "ground_truth/contacts"
    #: base_link in odom (REP-105) from the drive encoders and the IMU (the odometry node).
    ODOM = "odom"
    #: The odometry's signed distance along the pipe since its start, m (+ toward module 1).
    ODOM_DISTANCE = "odom/distance"
    #: tf2_msgs/TFMessage: the odometry's odom → base_link, only where tf2_msgs is installed
    #: (so not in crawler_msgs_py.topics.TOPICS).
    TF = "/tf"
    #: visualization_msgs/MarkerArray, latched: the simulated pipe in ``odom`` for RViz (the
    #: simulated backends only; not in crawler_msgs_py.topics.TOPICS, no controller uses it).
    PIPE_MARKERS = "pipe_markers"


class Services:
    """Service names."""

    ENABLE = "enable"  # std_srvs/SetBool: arm (True) / disarm (False) the actuators
    # The bridge's e-stop latch, diagnostic_msgs/AddDiagnostics: ``load_namespace`` names the
    # caller (logged, on /diagnostics); the response carries success and a message.
    E_STOP = "e_stop"  # latch the e-stop (anyone; the name may be empty)
    RESET_E_STOP = "reset_e_stop"  # the only way to clear a latched e-stop (the name is required)
    ROLL_CANCEL = "roll_alignment/cancel"  # std_srvs/Trigger
    ROLL_SNAP = "roll_alignment/snap"  # std_srvs/Trigger
    ROUTE_START = "route_follower/start"  # std_srvs/Trigger: start (or resume) the route
    ROUTE_PAUSE = "route_follower/pause"  # std_srvs/Trigger: hold; start resumes
    ROUTE_CANCEL = "route_follower/cancel"  # std_srvs/Trigger: give the route up and hold
    SNAPSHOT = "snapshot"  # std_srvs/Trigger: render the sim scene to PNG (message = path)


class Frames:
    """Frame ids (REP-103: x forward, y left, z up; SI units)."""

    WORLD = "world"  # fixed, z up, gravity along -z
    ODOM = "odom"  # REP-105: world's axes, origin where base_link started; continuous, drifts
    BASE = "base_link"  # robot body: origin on module 2's axis, x along it toward module 1
    IMU = "imu_link"  # coincides with base_link
