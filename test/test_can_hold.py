"""The safe state holds the robot, over CAN and in physics: EmulatedCanBackend (CanBackend +
emulated boards) on the pybullet SimBackend, the robot clamped by its SEAs in the vertical
glossy pipe (μ 0.55). Through an e-stop, the host going silent, a bus-off of the host and the
host's shutdown the boards hold (drives at zero speed with their feed-forward, SEAs at their
torque setpoints) and the robot stays put for 10 s; an explicit disable releases and it falls.
Mid-climb, a 0.5 s bus-off holds it within 5 mm (the boards' HOLD on their E2E timeout), and a
forged bus-off error frame drops nothing.
"""

from collections.abc import Callable

import can
import numpy as np
import pytest

from crawler_bringup.closed_loop import HEADLINE_SEA_SCHEDULE
from crawler_can_emulated.backend import EmulatedCanBackend
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_hw_bridge.bus import CAN_ERR_BUSOFF, BusHealth
from crawler_hw_bridge.enums import BoardState, Fault
from crawler_hw_bridge.wiring import WIRING
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, SEA_MOTORS
from crawler_sim_bridge.backend import SimBackend

SCENARIO = "vertical_glossy"
PHYSICS_HZ = 240.0
SETTLE_S = 1.0  # the robot settles into its clamp (~4 mm) before the drift is measured
HOLD_S = 10.0
SAMPLE_S = 0.25
MAX_DRIFT_M = 0.005
CLIMB_MPS = 0.1
CLIMB_S = 1.0
BUS_OFF_S = 0.5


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


def _torque_step_nm(backend: EmulatedCanBackend, joint: str) -> float:
    """The DBC resolution of ``joint``'s torque command signal, Nm."""
    w = next(w for w in WIRING if w.joint == joint)
    sig = backend.can.codec.message(w.board, w.command_effort.kind)
    return sig.get_signal_by_name(w.command_effort.signal).scale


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
                command.sea.effort[k], abs=_torque_step_nm(backend, motor) / 2
            )
        for j, joint in enumerate(MODULE_ACTUATORS):  # zero speed, the feed-forward kept
            assert outputs[joint]["velocity"] == 0.0
            assert outputs[joint]["effort"] == pytest.approx(
                command.module.effort[j], abs=_torque_step_nm(backend, joint) / 2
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


def _climb(backend: EmulatedCanBackend, command: RobotCommand) -> RobotCommand:
    """``command`` with the drives crawling up at CLIMB_MPS."""
    sprocket = CLIMB_MPS / backend.plant.model.robot.sprocket_radius_m
    velocity = np.array([sprocket if j in DRIVE_JOINTS else 0.0 for j in MODULE_ACTUATORS])
    return RobotCommand(ModuleCommand(velocity=velocity, effort=command.module.effort), command.sea)


def _track(backend: EmulatedCanBackend, seconds: float, command: RobotCommand):
    """Run ``seconds`` exchange by exchange; (axial displacement at each, m, and the smallest
    SEA torque the boards applied, Nm)."""
    z0, moved, sea = _axial_m(backend), [], []
    for _ in range(round(seconds / backend.exchange_period_s)):
        _run(backend, backend.exchange_period_s, command)
        moved.append(_axial_m(backend) - z0)
        outputs = _board_outputs(backend)
        sea.append(min(abs(outputs[m]["effort"]) for m in SEA_MOTORS))
    return np.array(moved), min(sea)


def test_a_bus_off_mid_climb_holds_the_robot_within_5_mm():
    backend, command = _clamped()
    try:
        climb = _climb(backend, command)
        climbed, _ = _track(backend, CLIMB_S, climb)
        assert climbed[-1] > 0.3 * CLIMB_MPS * CLIMB_S  # it is climbing (from rest)
        t0 = backend.now_s()
        backend.emulator.force_bus_off(BUS_OFF_S)
        moved, sea_min = _track(backend, HOLD_S, climb)  # the controllers carry on commanding
        boards = backend.emulator.boards.values()
        # each board held within 3 cycles of its command frames, long before its watchdog
        first = [next(t for t in b.transitions if t.time_s >= t0) for b in boards]
        assert all(t.new is BoardState.HOLD and t.time_s - t0 <= 0.035 for t in first), first
        assert {(b.state, b.fault) for b in boards} == {(BoardState.FAULT, Fault.SETPOINT_TIMEOUT)}
        assert all(b.holding for b in boards) and sea_min > 0.05  # the SEAs kept clamping
        bus = backend.can.bus
        assert bus.stats.bus_off_events >= 1 and bus.health is BusHealth.ACTIVE  # re-opened
        assert all(link.lost for link in backend.can.boards.values())  # held until re-enabled
        drift = float(np.max(np.abs(moved)))
        assert drift < MAX_DRIFT_M, f"drifted {drift * 1e3:.2f} mm"
        assert backend.plant.robot_in_pipe()
    finally:
        backend.stop()


def test_a_forged_bus_off_error_frame_mid_climb_drops_nothing():
    backend, command = _clamped()
    forger = can.Bus(interface="virtual", channel=backend.emulator.channel)
    try:
        climb = _climb(backend, command)
        _track(backend, CLIMB_S, climb)
        forger.send(can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, dlc=8))
        moved, sea_min = _track(backend, 1.0, climb)
        bus = backend.can.bus
        assert (bus.stats.bus_off_reports, bus.stats.bus_off_refuted) == (1, 1)
        assert bus.stats.bus_off_events == 0 and bus.health is BusHealth.ACTIVE
        boards = backend.emulator.boards.values()
        assert {b.state for b in boards} == {BoardState.ENABLED}
        assert all(t.new is not BoardState.FAULT for b in boards for t in b.transitions)
        assert sea_min > 0.05  # the SEAs never let go
        assert moved[-1] == pytest.approx(CLIMB_MPS, rel=0.2)  # it climbed on
    finally:
        forger.shutdown()
        backend.stop()
