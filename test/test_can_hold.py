"""The safe state holds the robot, over CAN and in physics: EmulatedCanBackend (CanBackend +
emulated boards) on the pybullet SimBackend, the robot clamped by its SEAs in the vertical
glossy pipe (μ 0.55). Through an e-stop, the host going silent, a bus-off of the host and the
host's shutdown the boards hold (drives at zero speed with their feed-forward, SEAs at their
torque setpoints) and the robot stays put for 10 s; an explicit disable releases and it falls.
"""

from collections.abc import Callable

import numpy as np
import pytest

from crawler_bringup.closed_loop import HEADLINE_SEA_SCHEDULE
from crawler_can_emulated.backend import EmulatedCanBackend
from crawler_control.sea_control import scheduled_setpoints
from crawler_hw_bridge.codec import BoardState, Fault
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, SEA_MOTORS
from crawler_sim_bridge.backend import SimBackend

SCENARIO = "vertical_glossy"
PHYSICS_HZ = 240.0
SETTLE_S = 1.0  # the robot settles into its clamp (~4 mm) before the drift is measured
HOLD_S = 10.0
SAMPLE_S = 0.25
MAX_DRIFT_M = 0.005
TORQUE_STEP_NM = 1e-4  # DBC resolution of the torque signals


def _clamped() -> tuple[EmulatedCanBackend, RobotCommand]:
    """A started emulated stack holding still: SEAs at the scheduled setpoints of the pipe, drives
    at zero speed with the weight as feed-forward; settled for SETTLE_S."""
    backend = EmulatedCanBackend(SimBackend(SCENARIO, physics_hz=PHYSICS_HZ))
    backend.start()
    plant = backend.plant
    robot = plant.model.robot
    sea = scheduled_setpoints(robot, plant.diameter_m, **HEADLINE_SEA_SCHEDULE)
    ff = robot.total_weight_n * robot.sprocket_radius_m / len(DRIVE_JOINTS)
    effort = np.array([ff if j in DRIVE_JOINTS else 0.0 for j in MODULE_ACTUATORS])
    command = RobotCommand(
        ModuleCommand(velocity=np.zeros(len(MODULE_ACTUATORS)), effort=effort),
        SeaCommand(effort=sea.effort),
    )
    _run(backend, SETTLE_S, command)
    return backend, command


def _axial_m(backend: EmulatedCanBackend) -> float:
    return backend.emulator.last_sample.contacts.axial_position_m


def _run(backend: EmulatedCanBackend, seconds: float, command: RobotCommand | None) -> None:
    """``seconds`` of exchanges: the host writes ``command`` and services the bus, the boards
    step the plant; ``command=None``: the host is silent, boards and plant go on."""
    h = backend.exchange_period_s
    for _ in range(round(seconds / h)):
        if command is None:
            backend.emulator.step(h)
        else:
            backend.write(command)
            backend.advance(h)


def _hold_and_measure(backend: EmulatedCanBackend, command: RobotCommand | None) -> float:
    """Run HOLD_S (host as for `_run`); the largest axial drift from the start, m."""
    z0, drift = _axial_m(backend), 0.0
    for _ in range(round(HOLD_S / SAMPLE_S)):
        _run(backend, SAMPLE_S, command)
        drift = max(drift, abs(_axial_m(backend) - z0))
    return drift


def _board_outputs(backend: EmulatedCanBackend) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for board in backend.emulator.boards.values():
        out.update(board.outputs())
    return out


# An event starts the hold; it returns what the host then writes every cycle (None: silent).
Event = Callable[[EmulatedCanBackend, RobotCommand], RobotCommand | None]


def _e_stop(backend: EmulatedCanBackend, command: RobotCommand) -> RobotCommand | None:
    backend.set_e_stop(True)
    return command  # the host carries on; the boards in ESTOP ignore the setpoints


def _host_silent(backend: EmulatedCanBackend, command: RobotCommand) -> RobotCommand | None:
    return None  # the boards lose the host: their watchdogs trip


def _bus_off(backend: EmulatedCanBackend, command: RobotCommand) -> RobotCommand | None:
    backend.emulator.force_bus_off(1.0)  # the boards lose the host, which then comes back
    return command


def _host_stop(backend: EmulatedCanBackend, command: RobotCommand) -> RobotCommand | None:
    backend.can.stop()  # shutdown / SIGINT: the e-stop frame, then the host is gone
    backend.emulator.receive_pending()
    return None


@pytest.mark.parametrize(
    ("event", "state", "fault"),
    [
        (_e_stop, BoardState.ESTOP, Fault.NONE),
        (_host_silent, BoardState.FAULT, Fault.SETPOINT_TIMEOUT),
        (_bus_off, BoardState.FAULT, Fault.SETPOINT_TIMEOUT),
        (_host_stop, BoardState.ESTOP, Fault.NONE),
    ],
    ids=["e_stop", "host_silent", "bus_off", "host_stop"],
)
def test_the_boards_hold_the_clamped_robot_in_the_vertical_pipe(event: Event, state, fault):
    backend, command = _clamped()
    try:
        drift = _hold_and_measure(backend, event(backend, command))
        boards = backend.emulator.boards.values()
        assert {(b.state, b.fault) for b in boards} == {(state, fault)}
        assert all(b.holding for b in boards)
        outputs = _board_outputs(backend)
        for k, motor in enumerate(SEA_MOTORS):  # the SEAs keep their torque setpoints
            assert outputs[motor]["effort"] == pytest.approx(
                command.sea.effort[k], abs=TORQUE_STEP_NM
            )
        for j, joint in enumerate(MODULE_ACTUATORS):  # zero speed, the feed-forward kept
            assert outputs[joint]["velocity"] == 0.0
            assert outputs[joint]["effort"] == pytest.approx(
                command.module.effort[j], abs=TORQUE_STEP_NM
            )
        assert drift < MAX_DRIFT_M, f"drifted {drift * 1e3:.2f} mm"
        assert backend.plant.robot_in_pipe()
    finally:
        backend.stop()


def test_an_explicit_disable_releases_and_the_robot_falls():
    backend, command = _clamped()
    try:
        z0 = _axial_m(backend)
        backend.set_enabled(False)
        _run(backend, 1.0, command)
        boards = backend.emulator.boards.values()
        assert {b.state for b in boards} == {BoardState.READY}
        outputs = _board_outputs(backend)
        assert all(outputs[m]["effort"] == 0.0 for m in SEA_MOTORS)  # the SEAs released
        assert all(out == {"velocity": 0.0, "effort": 0.0} for out in outputs.values())
        assert _axial_m(backend) - z0 < -0.05  # unclamped, it slides down the pipe
    finally:
        backend.stop()
