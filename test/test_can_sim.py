"""End to end over CAN: EmulatedCanBackend (CanBackend + emulated boards + pybullet plant) climbs
like the SimBackend alone under the same command stream, directly and through `omnicrawler run`."""

import json
import os
import subprocess

import numpy as np
import pytest

from commands import executable
from crawler_can_emulated.backend import EmulatedCanBackend
from crawler_hw_bridge.enums import BoardState
from crawler_hw_bridge.wiring import WIRING, torque_constants
from crawler_msgs_py.diagnostics import Level
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS, MODULE_ACTUATORS
from crawler_sim_bridge.backend import SimBackend

RATE_HZ = 200.0
DURATION_S = 3.0
SPEED_MPS = 0.1


def _climb(backend, plant) -> tuple[float, list]:
    """Crawl up at SPEED_MPS with the SEAs holding their start preload; returns the axial
    displacement (ground truth, m) and the diagnostics at WARN or above."""
    backend.start()
    try:
        sprocket = SPEED_MPS / plant.model.robot.sprocket_radius_m
        velocity = np.array([sprocket if j in DRIVE_JOINTS else 0.0 for j in MODULE_ACTUATORS])
        command = RobotCommand(
            ModuleCommand(velocity=velocity), SeaCommand(effort=plant.sea_hold_effort_nm)
        )
        for _ in range(round(DURATION_S * RATE_HZ)):
            backend.write(command)
            backend.advance(1.0 / RATE_HZ)
        sample = backend.read()
        problems = [d for d in backend.diagnostics() if d.level is not Level.OK]
        return sample.contacts.axial_position_m, problems
    finally:
        backend.stop()


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["vertical_acrylic", "vertical_glossy"])
def test_emulated_can_climbs_like_the_sim(scenario):
    sim = SimBackend(scenario)
    sim_climb, sim_problems = _climb(sim, sim)
    emulated = EmulatedCanBackend(SimBackend(scenario=scenario))
    can_climb, can_problems = _climb(emulated, emulated.plant)
    assert sim_climb > 0.2  # it really climbs (0.1 m/s for 3 s)
    assert can_climb == pytest.approx(sim_climb, rel=0.05)
    # no faults from the CAN path: every CAN status OK, and no plant status the sim alone lacks
    assert [d for d in can_problems if d.name.startswith("omnicrawler/can")] == []
    assert {d.name for d in can_problems} <= {d.name for d in sim_problems}
    assert all(d.level is not Level.ERROR for d in sim_problems + can_problems)
    assert {b.state for b in emulated.emulator.boards.values()} == {BoardState.ESTOP}  # stop()
    codec = emulated.can.codec
    board_rate = sum(1.0 / p for b in codec.boards for _, _, p in codec.cyclic(b))  # frames/s
    expected = board_rate * (DURATION_S + emulated.bench_time_s)
    assert codec.stats.rejected == 0 and codec.stats.clamped == 0
    assert codec.stats.decoded == pytest.approx(expected, rel=0.02)  # every frame, on schedule


def _run(backend: str) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    result = subprocess.run(
        [
            *executable("omnicrawler", "crawler_bringup.cli"),
            "run",
            "--scenario",
            "vertical_glossy",
            "--backend",
            backend,
            "--duration",
            "3",
            "--json",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.multiprocess
def test_omnicrawler_run_over_can_reaches_the_sim_outcome():
    sim, can = _run("sim"), _run("can-emulated")
    assert can["backend"] == "can-emulated" and sim["climbed_m"] > 0.2
    assert can["climbed_m"] == pytest.approx(sim["climbed_m"], rel=0.05)
    assert not can["fell"] and set(can["faults"]) <= set(sim["faults"])


def test_every_joint_and_the_imu_arrive_over_can_as_the_plant_measures_them():
    emulated = EmulatedCanBackend(SimBackend(scenario="vertical_acrylic"))
    emulated.start()  # boards enabled on the bench: feedback of the plant at t = 0 has arrived
    try:
        over_can, truth = emulated.read(), emulated.plant.read()
        kt = torque_constants()
        codec = emulated.can.codec
        rows = _by_joint()

        def step(w, ref):  # the DBC resolution of a wired signal
            return codec.message(w.board, ref.kind).get_signal_by_name(ref.signal).scale

        effort_tol = [step(w, w.current) * kt[w.actuator] / 2 if w.actuator else 1e-9 for w in rows]
        velocity_tol = [step(w, w.velocity) / 2 + 1e-9 for w in rows]
        quat_step = codec.message("M2", "ImuQuat").get_signal_by_name("W").scale
        assert np.allclose(over_can.state.position, truth.state.position, atol=1e-9)
        assert np.all(np.abs(over_can.state.velocity - truth.state.velocity) <= velocity_tol)
        assert np.all(np.abs(over_can.state.effort - truth.state.effort) <= effort_tol)
        assert np.allclose(over_can.imu.orientation, truth.imu.orientation, atol=quat_step)
        assert np.allclose(
            over_can.imu.linear_acceleration, truth.imu.linear_acceleration, atol=1e-3
        )
    finally:
        emulated.stop()


def _by_joint():
    rows = {w.joint: w for w in WIRING}
    return [rows[j] for j in ALL_JOINTS]
