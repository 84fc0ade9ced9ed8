"""The contract's dataclasses: round trips, and every kind of malformed input rejected by name."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from crawler_msgs_py import (
    ALL_JOINTS,
    MODULE_ACTUATORS,
    SEA_JOINTS,
    SEA_MOTORS,
    MalformedMessageError,
)
from crawler_msgs_py.backend import BACKENDS, Backend
from crawler_msgs_py.diagnostics import Diagnostic, Level, diagnostic_array
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import (
    BodyCommand,
    ImuState,
    ModuleCommand,
    RobotState,
    SeaCommand,
    SeaSetpoint,
    roll_about_axis,
    s_to_stamp,
    stamp_to_s,
)

N = len(ALL_JOINTS)


def _state_msg(**overrides) -> JointState:
    msg = RobotState(1.5, np.arange(N) * 0.1, np.ones(N), -np.ones(N)).to_msg()
    for key, value in overrides.items():
        setattr(msg, key, value)
    return msg


def test_robot_state_round_trip_and_reordering():
    state = RobotState(12.25, np.arange(N) * 0.1, np.ones(N), np.linspace(-1, 1, N))
    msg = state.to_msg()
    back = RobotState.from_msg(msg)
    assert back.stamp_s == pytest.approx(12.25)
    np.testing.assert_allclose(back.position, state.position)
    # Any order of names is accepted and mapped back onto the canonical order.
    perm = list(reversed(range(N)))
    msg.name = [msg.name[i] for i in perm]
    msg.position = [msg.position[i] for i in perm]
    msg.velocity = [msg.velocity[i] for i in perm]
    msg.effort = [msg.effort[i] for i in perm]
    np.testing.assert_allclose(RobotState.from_msg(msg).effort, state.effort)
    assert back.select(["j3", "j1"]).tolist() == pytest.approx(
        [state.position[ALL_JOINTS.index("j3")], state.position[ALL_JOINTS.index("j1")]]
    )


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"position": [0.0] * (N - 1)}, "joint_states.position: expected"),
        ({"velocity": [0.0] * (N + 1)}, "joint_states.velocity: expected"),
        ({"effort": []}, "joint_states.effort: expected"),
        ({"name": [*ALL_JOINTS[:-1], "j9"]}, "unknown joint name(s) ['j9']"),
        ({"name": [*ALL_JOINTS[:-1], ALL_JOINTS[0]]}, "duplicate joint name(s)"),
        ({"name": list(ALL_JOINTS[:-1])}, "missing joint(s) ['j3_sea_motor']"),
        ({"position": [math.nan] + [0.0] * (N - 1)}, "non-finite value(s) at index [0]"),
        ({"velocity": [0.0] * (N - 1) + [math.inf]}, "joint_states.velocity: non-finite"),
    ],
)
def test_robot_state_rejects_malformed(overrides, needle):
    with pytest.raises(MalformedMessageError) as err:
        RobotState.from_msg(_state_msg(**overrides))
    assert needle in str(err.value)


def test_robot_state_missing_joint_is_named():
    msg = JointState(name=list(ALL_JOINTS[1:]), position=[0.0] * (N - 1))
    msg.velocity, msg.effort = list(msg.position), list(msg.position)
    with pytest.raises(MalformedMessageError, match=r"missing joint\(s\) \['m1_drive_left'\]"):
        RobotState.from_msg(msg)


@pytest.mark.parametrize(
    ("cls", "names", "required"),
    [
        (ModuleCommand, MODULE_ACTUATORS, "velocity"),
        (SeaCommand, SEA_MOTORS, "effort"),
        (SeaSetpoint, SEA_JOINTS, "effort"),
    ],
)
def test_joint_commands_round_trip_and_required_fields(cls, names, required):
    n = len(names)
    cmd = cls(velocity=np.linspace(-1, 1, n), effort=np.linspace(0, 0.5, n))
    back = cls.from_msg(cmd.to_msg())
    np.testing.assert_allclose(back.velocity, cmd.velocity)
    np.testing.assert_allclose(back.effort, cmd.effort)
    assert cls.zero().to_msg().name == list(names)
    msg = cmd.to_msg()
    setattr(msg, required, [])
    with pytest.raises(MalformedMessageError, match=f"{required}: expected {n} values"):
        cls.from_msg(msg)
    optional = "effort" if required == "velocity" else "velocity"
    msg = cmd.to_msg()
    setattr(msg, optional, [])  # an empty optional field means zero
    assert not np.any(getattr(cls.from_msg(msg), optional))


@pytest.mark.parametrize(
    ("mutate", "needle"),
    [
        (lambda m: setattr(m, "name", ["j2_sea_motor"]), "missing joint(s) ['j3_sea_motor']"),
        (lambda m: setattr(m, "name", ["j2_sea_motor", "j2"]), "unknown joint name(s) ['j2']"),
        (lambda m: setattr(m, "effort", [0.1, math.nan]), "sea_commands.effort: non-finite"),
        (lambda m: setattr(m, "effort", [0.1]), "sea_commands.effort: expected 2 values"),
        (lambda m: setattr(m, "position", [0.0, 0.0]), "sea_commands.position: must be empty"),
    ],
)
def test_sea_command_rejects_malformed(mutate, needle):
    msg = SeaCommand(effort=[0.1, 0.2]).to_msg()
    mutate(msg)
    with pytest.raises(MalformedMessageError) as err:
        SeaCommand.from_msg(msg)
    assert needle in str(err.value)


def test_body_command():
    msg = BodyCommand(0.1, -0.5).to_msg()
    assert (msg.linear.x, msg.angular.x) == (0.1, -0.5)
    assert BodyCommand.from_msg(msg) == BodyCommand(0.1, -0.5)
    bad = Twist()
    bad.linear.x = math.nan
    with pytest.raises(MalformedMessageError, match="non-finite"):
        BodyCommand.from_msg(bad)
    sideways = Twist()
    sideways.linear.y = 0.2
    with pytest.raises(MalformedMessageError, match=r"only linear\.x"):
        BodyCommand.from_msg(sideways)


def test_imu_round_trip_and_bad_quaternion():
    imu = ImuState(
        3.0, np.array([0, 0, math.sin(0.25), math.cos(0.25)]), np.zeros(3), np.array([0, 0, 9.81])
    )
    back = ImuState.from_msg(imu.to_msg())
    np.testing.assert_allclose(back.orientation, imu.orientation)
    msg = Imu()
    msg.orientation.w = 0.5
    with pytest.raises(MalformedMessageError, match="quaternion norm"):
        ImuState.from_msg(msg)


def test_ground_truth_round_trips():
    contacts = ContactTruth(0.25, np.array([3.0, 6.0, 3.1]), np.array([1.6, 1.6, 1.6]), np.zeros(3))
    back = ContactTruth.from_msg(contacts.to_msg())
    assert back.axial_position_m == 0.25
    np.testing.assert_allclose(back.normal_force_n, contacts.normal_force_n)
    with pytest.raises(MalformedMessageError, match="expected 10 values"):
        ContactTruth.from_msg(Float64MultiArray(data=[0.0] * 9))
    pose = GroundTruthPose(1.0, np.array([0, 0, 0.3]), np.array([0, 0, 0, 1.0]))
    np.testing.assert_allclose(GroundTruthPose.from_msg(pose.to_msg()).position, pose.position)


def test_diagnostics_round_trip_and_bad_level():
    diag = Diagnostic(
        "omnicrawler/bridge: watchdog", Level.ERROR, "commands stale", {"age_s": "0.3"}
    )
    assert Diagnostic.from_msg(diag.to_msg()) == diag
    with pytest.raises(MalformedMessageError, match=r"diagnostics\.level"):
        Diagnostic.from_msg(DiagnosticStatus(level=bytes([7])))


@pytest.mark.parametrize(
    ("namespace", "name"),
    [
        ("/", "omnicrawler/bridge: watchdog"),
        ("/robot1", "robot1/omnicrawler/bridge: watchdog"),
        ("/fleet/robot2", "fleet/robot2/omnicrawler/bridge: watchdog"),
    ],
)
def test_diagnostic_names_carry_the_namespace(namespace, name):
    diag = Diagnostic("omnicrawler/bridge: watchdog", Level.OK, "commands fresh")
    assert [s.name for s in diagnostic_array(1.0, [diag], namespace).status] == [name]


@pytest.mark.parametrize("t_s", [0.0, 1.5, 12.999999999, 1e6 + 0.25])
def test_stamp_round_trip(t_s):
    assert stamp_to_s(s_to_stamp(t_s)) == pytest.approx(t_s, abs=1e-9)


@pytest.mark.parametrize("t_s", [-1.0, math.nan, math.inf])
def test_stamp_rejects_bad_time(t_s):
    with pytest.raises(MalformedMessageError, match="stamp"):
        s_to_stamp(t_s)


@pytest.mark.parametrize("axis", [[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 0, 1]])
@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0, -120.0, 179.0])
def test_roll_about_axis(axis, angle_deg):
    # base_link x along the pipe axis, z toward the reference (world up, or world x for a
    # vertical pipe); rotating that body by an angle about the pipe axis gives exactly that roll.
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    up = np.array([1.0, 0, 0]) if abs(a[2]) > 0.9 else np.array([0, 0, 1.0])
    ref = up - a * (up @ a)
    ref /= np.linalg.norm(ref)
    body = np.column_stack([a, np.cross(ref, a), ref])
    rot = Rotation.from_rotvec(a * math.radians(angle_deg)) * Rotation.from_matrix(body)
    roll = roll_about_axis(rot.as_quat(), axis)
    assert math.degrees(roll) == pytest.approx(angle_deg, abs=1e-6)


def test_backend_registry():
    assert BACKENDS == ("sim", "can", "can-emulated")
    with pytest.raises(TypeError):
        Backend()  # abstract


def test_interfaces_doc_lists_every_topic_and_service():
    from pathlib import Path

    from crawler_msgs_py import Services
    from crawler_msgs_py.topics import TOPICS

    doc = (Path(__file__).parents[1] / "docs" / "interfaces.md").read_text()
    services = [v for k, v in vars(Services).items() if k.isupper()]
    missing = [name for name in [*TOPICS, *services] if f"| `{name}` |" not in doc]
    assert missing == []
