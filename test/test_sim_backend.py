"""SimBackend as a contract Backend: lifecycle, time, measurements, limits, faults, pictures.

pybullet DIRECT, 1 kHz unless a test says otherwise; each test simulates well under 2 s.
"""

from __future__ import annotations

import math

import matplotlib.image
import numpy as np
import pybullet
import pytest
from pybullet_utils import bullet_client

from crawler_bridge.registry import load_plugin
from crawler_bringup.sim_report import crawl_command, record
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand, roll_about_axis
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS, PASSIVE_JOINTS
from crawler_sim_bridge.backend import SimBackend
from crawler_sim_bridge.errors import SimError
from crawler_sim_bridge.urdf import urdf_path


@pytest.fixture
def sim():
    backend = SimBackend("vertical_acrylic", physics_hz=1000.0)
    backend.start()
    yield backend
    backend.stop()


def test_registered_as_the_sim_backend() -> None:
    plugin = load_plugin("sim")
    assert plugin.make.__module__ == "crawler_sim_bridge.plugin"
    assert SimBackend.simulated


def test_lifecycle_errors_and_idempotent_stop() -> None:
    backend = SimBackend("horizontal", physics_hz=240.0)
    with pytest.raises(SimError, match="start"):
        backend.read()
    backend.start()
    with pytest.raises(SimError, match="already"):
        backend.start()
    backend.stop()
    backend.stop()
    with pytest.raises(SimError):
        backend.advance(0.01)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"physics_hz": 10.0}, "physics_hz"),
        ({"mu": -0.1}, "mu"),
        ({"joints": {"j1": {"mode": "sea"}}}, "mode"),
        ({"joints": {"j5": {}}}, "unknown joint"),
        ({"joints": {"j2": {"stiff": 1.0}}}, "unknown keys"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        SimBackend("vertical_acrylic", **kwargs)


def test_advance_counts_whole_steps_without_drift(sim: SimBackend) -> None:
    for _ in range(3):
        sim.advance(0.0015)
    assert round(sim.now_s() * 1000) in (4, 5)  # 4.5 steps asked: rounded either way
    sim.advance(0.0005)
    assert sim.now_s() == pytest.approx(0.005)  # ... and made up on the next call
    with pytest.raises(ValueError, match="dt_s"):
        sim.advance(-1.0)
    with pytest.raises(ValueError, match="dt_s"):
        sim.advance(math.nan)


def test_read_gives_every_joint_quantised_and_the_truth(sim: SimBackend) -> None:
    sim.advance(0.2)
    sample = sim.read()
    assert isinstance(sample, BackendSample)
    state = sample.state
    assert state.stamp_s == pytest.approx(0.2)
    assert len(state.position) == len(ALL_JOINTS)
    counts = sim.actuation.encoders.counts_per_rev
    ticks = state.position * counts / (2 * math.pi)
    assert np.allclose(ticks, np.round(ticks), atol=1e-6)
    # Braced in Ø75 mm: j1 = j4 = −β, j2 = j3 = +β, β = asin((D − d)/L) = 24.6°.
    beta = math.degrees(math.asin((0.075 - 0.050) / 0.060))
    q = np.degrees(state.select(PASSIVE_JOINTS))
    assert q == pytest.approx([-beta, beta, beta, -beta], abs=0.4)
    # SEA effort = k_s (θm − θj) from the encoders: the held preload (paper springs).
    assert state.select(["j2", "j3"], "effort") == pytest.approx(sim.sea_hold_effort_nm, abs=0.01)
    # At rest the accelerometer reads +g upward; the IMU orientation is the true base pose.
    up_in_body = pybullet.getMatrixFromQuaternion(sample.imu.orientation.tolist())[6:9]
    assert sample.imu.linear_acceleration @ np.array(up_in_body) == pytest.approx(9.81, abs=0.2)
    assert np.linalg.norm(sample.imu.linear_acceleration) == pytest.approx(9.81, abs=0.2)
    assert sample.imu.orientation == pytest.approx(sample.pose.orientation)
    assert roll_about_axis(sample.imu.orientation, [0, 0, 1]) == pytest.approx(0.0, abs=0.01)
    assert np.all(sample.contacts.normal_force_n > 1.0)
    assert sum(sample.contacts.traction_force_n) == pytest.approx(4.807, abs=0.1)  # the weight


def test_sprocket_encoders_follow_the_climb(sim: SimBackend) -> None:
    before = sim.read().state.select(DRIVE_JOINTS)
    rec = record(sim, 1.0, speed_mps=0.1)
    after = sim.read()
    climbed = rec.axial_m[-1] - rec.axial_m[0] + 0.0
    turned = after.state.select(DRIVE_JOINTS) - before
    r = sim.model.robot.sprocket_radius_m
    assert turned * r == pytest.approx([after.contacts.axial_position_m] * 6, abs=0.002)
    assert climbed > 0.08
    speed = after.state.select(DRIVE_JOINTS, "velocity")
    assert speed == pytest.approx([0.1 / r] * 6, rel=0.05)


def test_every_actuator_is_saturated(sim: SimBackend) -> None:
    sim.write(
        RobotCommand(
            ModuleCommand(velocity=[1e3] * 9, effort=[50.0] * 9),
            SeaCommand(effort=[20.0, -20.0]),
        )
    )
    sim.advance(0.05)
    sample = sim.read()
    m = sim.model
    effort = sample.state.select(DRIVE_JOINTS, "effort")
    assert np.all(np.abs(effort) <= m.drive.saturation_torque_nm + 1e-9)
    assert np.all(
        np.abs(sample.state.select(["m1_roll", "m2_roll", "m3_roll"], "effort"))
        <= (m.roll.saturation_torque_nm + 1e-9)
    )
    sea_effort = sample.state.select(["j2_sea_motor", "j3_sea_motor"], "effort")
    sea_speed = sample.state.select(["j2_sea_motor", "j3_sea_motor"], "velocity")
    assert np.all(np.abs(sea_effort) <= m.sea.motor.saturation_torque_nm + 1e-9)
    assert sea_effort[0] > 0 > sea_effort[1]
    # On the torque–speed line: the faster the rotor runs, the less torque is left.
    assert np.all(np.abs(sea_speed) <= m.sea.motor.no_load_speed_radps * 1.05)
    assert np.all(
        np.abs(sample.contacts.traction_force_n) <= sim.mu * sample.contacts.normal_force_n + 1e-6
    )
    assert np.all(np.isfinite(sample.state.velocity))


def test_traction_fault_injection(sim: SimBackend) -> None:
    with pytest.raises(ValueError, match="module_index"):
        sim.set_traction(3, False)
    sim.set_traction(1, False)
    rec = record(sim, 0.3)
    assert rec.traction_n[-1][1] == 0.0
    assert rec.normal_n[-1][1] > 1.0  # still pressed against the wall
    assert all(rec.in_pipe)


def test_diagnostics_report_health(sim: SimBackend) -> None:
    record(sim, 0.3)
    names = {d.name.split(": ")[1]: d for d in sim.diagnostics()}
    assert set(names) == {"physics", "traction", "sea", "pipe"}
    assert all(d.level == Level.OK for d in names.values())
    assert names["physics"].values["scenario"] == "vertical_acrylic"


def test_a_falling_robot_is_reported_not_fatal() -> None:
    backend = SimBackend("vertical_acrylic", physics_hz=240.0, mu=0.2)
    backend.start()
    try:
        rec = record(backend, 2.0)
        diags = {d.name.split(": ")[1]: d for d in backend.diagnostics()}
        assert rec.axial_m[-1] < -0.3
        assert not rec.in_pipe[-1]
        assert diags["pipe"].level == Level.ERROR
        assert np.all(np.isfinite(backend.read().state.position))
    finally:
        backend.stop()


def test_snapshot_renders_the_robot(sim: SimBackend, tmp_path) -> None:
    path = sim.snapshot(tmp_path / "snap.png", width=120, height=200)
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (200, 120)
    orange = (image[..., 0] > 0.6) & (image[..., 1] < 0.6) & (image[..., 2] < 0.35)
    assert orange.sum() > 100  # the modules' chassis colour
    assert sim.client.getNumBodies() == len(sim.world.pieces) + 1  # visuals removed again


def test_robot_description_is_the_installed_urdf(sim: SimBackend) -> None:
    assert sim.robot_description() == urdf_path().read_text(encoding="utf-8")


def test_gui_without_a_display_is_refused(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(SimError, match="DISPLAY"):
        SimBackend("horizontal", gui=True).start()


def test_injected_client_is_used_and_kept() -> None:
    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    try:
        backend = SimBackend("horizontal", physics_hz=240.0, client=client)
        backend.start()
        backend.write(crawl_command(backend))
        backend.advance(0.05)
        assert backend.client is client
        backend.stop()
        assert client.getNumBodies() > 0  # not disconnected by stop
    finally:
        client.disconnect()
