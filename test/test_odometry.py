"""The odometry core (crawler_control.odometry), the contract's OdometryState and the run's
odometry check, on synthetic samples (no ROS graph, no physics)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from crawler_bringup.odometry_check import OdometryCheck
from crawler_control.odometry import ODOMETRY_SPECS, OdometryConfig, PipeOdometry, pipe_direction
from crawler_model.config import RobotParams
from crawler_model.params import defaults
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS, MODULES
from crawler_msgs_py.odometry import OdometryState

ROBOT = RobotParams.from_yaml()
R = ROBOT.sprocket_radius_m
D = 0.075
HZ = 1000.0
#: base_link's x straight up (a vertical pipe, module 1 up), and horizontal along world x.
UP = Rotation.from_euler("y", -90.0, degrees=True)
LEVEL = Rotation.identity()
# J1..J4 of the chain braced in Ø75 mm: d + L |sin q| = D
BRACE = math.asin((D - ROBOT.module_diameter_m) / ROBOT.link_length_m)
#: base_link (on module 2's axis) lies this far from the pipe axis, toward its −z.
OFFSET = (D - ROBOT.module_diameter_m) / 2


def sample(t, track_m, speed_mps, joints=(-BRACE, BRACE, BRACE, -BRACE)):
    """Joint states with each module's two chains at ``track_m`` (m of track) and
    ``speed_mps``, J1..J4 at ``joints`` (default: the chain braced in Ø75 mm)."""
    n = len(ALL_JOINTS)
    pos, vel = np.zeros(n), np.zeros(n)
    for i, m in enumerate(MODULES):
        for side in ("left", "right"):
            k = ALL_JOINTS.index(f"{m}_drive_{side}")
            pos[k], vel[k] = track_m[i] / R, speed_mps[i] / R
    for j, q in zip(("j1", "j2", "j3", "j4"), joints, strict=True):
        pos[ALL_JOINTS.index(j)] = q
    return RobotState(t, pos, vel, np.zeros(n))


def imu(t, rot, omega=(0.0, 0.0, 0.0)):
    return ImuState(t, rot.as_quat(), np.asarray(omega, float), np.array([0.0, 0.0, 9.81]))


def drive(odo, seconds, speeds, rot=UP, omega=(0.0, 0.0, 0.0), t0=0.0, track0=(0.0,) * 3):
    """Modules at constant ``speeds`` (m/s of track) for ``seconds``; the last estimate."""
    track = np.asarray(track0, float)
    est = None
    for k in range(round(seconds * HZ) + 1):
        t = t0 + k / HZ
        est = odo.update(sample(t, track + np.asarray(speeds) * k / HZ, speeds), imu(t, rot, omega))
    return est


def new(**params):
    return PipeOdometry(ROBOT, OdometryConfig.from_params(params))


@pytest.mark.parametrize(
    ("speeds", "distance", "gripping"),
    [
        ((0.1, 0.1, 0.1), 0.2, (True, True, True)),  # straight climb
        ((0.1, 0.25, 0.1), 0.2, (True, False, True)),  # m2 spins: left out
        ((0.0, 0.1, 0.1), 0.2, (False, True, True)),  # m1 stalled, dragged: left out
        ((-0.1, -0.1, -0.1), -0.2, (True, True, True)),  # descent
        ((-0.1, -0.1, -0.16), -0.2, (True, True, False)),  # descent, m3 slipping
        ((0.104, 0.1, 0.096), 0.2, (True, True, True)),  # within the tolerance: kept
    ],
)
def test_distance_trusts_the_modules_that_grip(speeds, distance, gripping):
    est = drive(new(), 2.0, speeds)
    assert est.distance_m == pytest.approx(distance, abs=1e-3)
    assert est.travelled_m == pytest.approx(abs(distance), abs=1e-3)
    assert est.gripping == gripping
    assert est.slip_travelled_m == pytest.approx(0.0 if all(gripping) else abs(distance), 1e-6)
    assert est.speed_mps == pytest.approx(distance / 2.0, abs=2e-3)
    # vertical pipe: the pose runs straight up (down for the descent)
    assert est.position_m == pytest.approx([0.0, 0.0, distance], abs=1e-6)
    assert est.imu_fresh


def test_covariance_grows_with_the_distance_and_more_while_a_module_slips():
    cfg = OdometryConfig.from_params()
    grip, slip = new(), new()
    drive(grip, 2.0, (0.1, 0.1, 0.1))
    drive(slip, 2.0, (0.1, 0.25, 0.1))
    pose = grip.odometry().pose_covariance
    along = cfg.distance_fraction * 0.2
    across = cfg.orientation_rad * 0.2
    # vertical: z is along the path, x and y across it
    assert np.diag(pose)[:3] == pytest.approx([across**2, across**2, along**2], rel=1e-2)
    assert np.diag(pose)[3:] == pytest.approx([cfg.orientation_rad**2] * 3)
    assert pose == pytest.approx(pose.T)
    assert slip.odometry().pose_covariance[2, 2] == pytest.approx(
        (cfg.slip_fraction * 0.2) ** 2, rel=1e-2
    )
    twist = grip.odometry().twist_covariance
    assert np.diag(twist) == pytest.approx(
        [cfg.speed_mps**2] * 3 + [cfg.angular_velocity_radps**2] * 3
    )


def test_pose_follows_the_imu_heading():
    """Horizontal along world x, then the body yawed 90° (the IMU): the pose turns with it."""
    odo = new()
    drive(odo, 1.0, (0.1, 0.1, 0.1), rot=LEVEL)
    yawed = Rotation.from_euler("z", 90.0, degrees=True)
    est = drive(odo, 1.0, (0.1, 0.1, 0.1), rot=yawed, t0=1.0 + 1 / HZ, track0=(0.1,) * 3)
    assert est.distance_m == pytest.approx(0.2, abs=1e-3)
    assert est.position_m == pytest.approx([0.1, 0.1, 0.0], abs=1e-3)
    assert est.orientation == pytest.approx(yawed.as_quat())


def test_a_bend_in_the_zigzag_plane_is_measured_on_the_pipe_axis():
    """Turning about base_link's y at ω through 90°: the wall contacts of modules 1/3 (+z) and 2
    (−z) run at v + ω z_i; the distance is the axis' and the pose follows the arc, base_link
    OFFSET off the axis."""
    v, radius = 0.1, 0.2
    omega = -v / radius  # the turn toward +z (modules 1 and 3 on the inside)
    seconds = (math.pi / 2) / abs(omega)
    wall = 0.5 * D * np.array([1.0, -1.0, 1.0])
    speeds = v + omega * wall
    odo = new()
    n = round(seconds * HZ)
    for k in range(n + 1):
        t = k / HZ
        rot = UP * Rotation.from_rotvec([0.0, omega * t, 0.0])
        est = odo.update(sample(t, speeds * t, speeds), imu(t, rot, (0.0, omega, 0.0)))
    assert est.gripping == (True, True, True)  # the walls' speeds differ by 2 ω D/2 = 0.0375
    assert est.distance_m == pytest.approx(v * n / HZ, rel=1e-3)
    # up the vertical run, then bent toward base_link's z at the start (world −x): the axis
    # point runs R up and R along −x, base_link is OFFSET from it along −z_b (world −x, then +z)
    assert est.position_m == pytest.approx([-radius - OFFSET, 0.0, radius + OFFSET], abs=1e-3)


def test_rolling_about_the_pipe_axis_carries_base_link_round_it():
    """90° of roll in the vertical pipe, tracks standing: no distance, and base_link (OFFSET off
    the pipe axis) moves a quarter circle round it."""
    odo = new()
    for k in range(1001):
        rot = UP * Rotation.from_rotvec([math.pi / 2 * k / 1000, 0.0, 0.0])
        est = odo.update(sample(k / HZ, (0.0,) * 3, (0.0,) * 3), imu(k / HZ, rot))
    z0, z1 = UP.apply([0.0, 0.0, 1.0]), rot.apply([0.0, 0.0, 1.0])
    assert est.distance_m == 0.0
    assert est.position_m == pytest.approx(OFFSET * (z0 - z1), abs=1e-9)
    assert np.linalg.norm(est.position_m) == pytest.approx(OFFSET * math.sqrt(2))


def test_a_tilted_module_2_dead_reckons_along_the_pipe_not_its_own_axis():
    """The posture measured after bend_90: modules 1 and 3 parallel to the pipe (j1 + j2 =
    −(j3 + j4) = 10.4°), module 2 (base_link) tilted 10.4° against it. The line through
    modules 1 and 3 gives the pipe: the pose climbs straight up the vertical pipe. Module 2's
    track runs over the wall at cos 10.4° of the chain's speed (`axial_cos`) and counts so."""
    joints = np.radians([-24.8, 35.2, -10.4, 0.0])
    direction = pipe_direction(ROBOT, sample(0.0, (0.0,) * 3, (0.0,) * 3, joints))
    tilt = math.atan2(direction[2], direction[0])
    assert math.degrees(tilt) == pytest.approx(10.4, abs=0.2)
    bent = np.radians([-14.8, 24.8, 34.4, -24.4])  # modules 1 and 3 20° apart: a bend
    assert pipe_direction(ROBOT, sample(0.0, (0.0,) * 3, (0.0,) * 3, bent)) == pytest.approx(
        [1.0, 0.0, 0.0]
    )
    rot = UP * Rotation.from_rotvec([0.0, tilt, 0.0])  # base_link's x 10.4° off the pipe
    odo = new()
    k2 = math.cos(tilt)
    for k in range(2001):
        t = k / HZ
        tracks, speeds = (0.1 * t, 0.1 * t * k2, 0.1 * t), (0.1, 0.1 * k2, 0.1)
        est = odo.update(sample(t, tracks, speeds, joints), imu(t, rot))
    assert est.gripping == (True, True, True)
    assert est.distance_m == pytest.approx(0.2, abs=1e-5)
    assert est.position_m == pytest.approx([0.0, 0.0, 0.2], abs=1e-5)


def test_repeated_samples_and_missing_imu():
    odo = new()
    first = odo.update(sample(1.0, (0.0,) * 3, (0.1,) * 3), None)
    assert first.distance_m == 0.0 and not first.imu_fresh
    moved = odo.update(sample(1.1, (0.01,) * 3, (0.1,) * 3), None)
    assert odo.update(sample(1.1, (0.05,) * 3, (0.1,) * 3), None) is moved  # repeated stamp
    assert moved.distance_m == pytest.approx(0.01)
    assert moved.position_m == pytest.approx([0.0, 0.0, 0.0])  # no heading: no pose
    stale = odo.update(sample(1.2, (0.02,) * 3, (0.1,) * 3), imu(1.0, UP))
    assert not stale.imu_fresh and stale.distance_m == pytest.approx(0.02)
    with pytest.raises(ValueError, match="no joint-state sample"):
        new().odometry()


def test_config_comes_from_the_parameter_table():
    assert OdometryConfig.from_params() == OdometryConfig.from_params(defaults(ODOMETRY_SPECS))
    with pytest.raises(ValueError, match=r"slip\.speed_tolerance_mps"):
        OdometryConfig.from_params({"slip.speed_tolerance_mps": 0.0})
    with pytest.raises(ValueError, match="not a parameter"):
        OdometryConfig.from_params({"speed_tolerance": 0.1})


def test_odometry_state_round_trips_and_rejects_bad_messages():
    odo = new()
    drive(odo, 0.5, (0.1, 0.1, 0.1))
    state = odo.odometry()
    msg = state.to_msg()
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    back = OdometryState.from_msg(msg)
    assert back.stamp_s == pytest.approx(0.5)
    for attr in ("position", "orientation", "linear_velocity", "pose_covariance"):
        assert np.array_equal(getattr(back, attr), getattr(state, attr)), attr
    tf = state.to_transform()
    assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
    assert tf.transform.translation.z == pytest.approx(0.05, abs=1e-3)
    msg.child_frame_id = "imu_link"
    with pytest.raises(MalformedMessageError, match="frames"):
        OdometryState.from_msg(msg)
    msg.child_frame_id = "base_link"
    msg.pose.pose.orientation.w = 2.0
    with pytest.raises(MalformedMessageError, match="norm"):
        OdometryState.from_msg(msg)
    msg.pose.pose.orientation.w = 1.0
    msg.pose.pose.position.x = math.nan
    with pytest.raises(MalformedMessageError, match=r"odom\.position"):
        OdometryState.from_msg(msg)


def test_run_check_compares_with_the_truth_at_the_odometry_stamps():
    check = OdometryCheck()
    assert check.report([], [])["odom_distance_m"] is None
    t = np.arange(0.0, 2.001, 0.001)
    axial = 0.1 * t - 0.05 * np.maximum(t - 1.5, 0.0)  # slows down after 1.5 s
    for ti in t:
        check.add_pose(float(ti), (0.0, 0.0, 0.3 + float(np.interp(ti, t, axial))))
    check.add_odom(0.5, (0.0, 0.0, 0.0))
    check.add_distance(0.0)
    check.add_odom(1.9, (0.003, 0.0, 0.141))
    check.add_distance(0.142)
    report = check.report(t.tolist(), axial.tolist())
    truth = float(np.interp(1.9, t, axial) - np.interp(0.5, t, axial))
    assert report["odom_distance_m"] == 0.142
    assert report["odom_error_m"] == pytest.approx(0.142 - truth, abs=1e-6)
    assert report["odom_travelled_m"] == pytest.approx(truth, abs=1e-6)
    assert report["odom_error_pct"] == pytest.approx(100 * abs(0.142 - truth) / truth, abs=1e-3)
    assert report["odom_position_error_m"] == pytest.approx(math.hypot(0.003, 0.141 - truth), 1e-4)
