"""The topic table of the contract: name, message type and QoS of every topic.

Nodes create their publishers and subscriptions from this table, the multi-process test
exchanges every entry over DDS, and a test checks that docs/interfaces.md lists each one.
"""

from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Joy
from std_msgs.msg import Bool, Float64, Float64MultiArray, String

from crawler_msgs_py import qos
from crawler_msgs_py.names import Topics


@dataclass(frozen=True)
class TopicSpec:
    name: str
    msg_type: type
    qos: QoSProfile


TOPICS: dict[str, TopicSpec] = {
    spec.name: spec
    for spec in (
        TopicSpec(Topics.CLOCK, Clock, qos.CLOCK),
        TopicSpec(Topics.DIAGNOSTICS, DiagnosticArray, qos.DIAGNOSTICS),
        TopicSpec(Topics.JOINT_STATES, JointState, qos.SENSOR),
        TopicSpec(Topics.IMU, Imu, qos.SENSOR),
        TopicSpec(Topics.BODY_COMMAND, Twist, qos.COMMAND),
        TopicSpec(Topics.MODULE_COMMANDS, JointState, qos.COMMAND),
        TopicSpec(Topics.SEA_COMMANDS, JointState, qos.COMMAND),
        TopicSpec(Topics.SEA_SETPOINTS, JointState, qos.LATCHED),
        TopicSpec(Topics.ROLL_TARGET, Float64, qos.LATCHED),
        TopicSpec(Topics.ROLL_COMMAND, Float64, qos.COMMAND),
        TopicSpec(Topics.ROLL_STATE, String, qos.LATCHED),
        TopicSpec(Topics.ROUTE_PROGRESS, DiagnosticStatus, qos.LATCHED),
        TopicSpec(Topics.E_STOP, Bool, qos.LATCHED),
        TopicSpec(Topics.E_STOP_STATE, Bool, qos.LATCHED),
        TopicSpec(Topics.JOY, Joy, qos.SENSOR),
        TopicSpec(Topics.ROBOT_DESCRIPTION, String, qos.LATCHED),
        TopicSpec(Topics.GROUND_TRUTH_POSE, PoseStamped, qos.SENSOR),
        TopicSpec(Topics.GROUND_TRUTH_CONTACTS, Float64MultiArray, qos.SENSOR),
        TopicSpec(Topics.ODOM, Odometry, qos.SENSOR),
        TopicSpec(Topics.ODOM_DISTANCE, Float64, qos.SENSOR),
    )
}
