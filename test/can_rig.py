"""Test rig for the CAN driver: a stand-in plant (NOT physics) and host + emulated boards.

It integrates each commanded velocity into a position and echoes commanded torques as efforts,
so a test can see exactly which command reached the plant and when. Physical claims are tested
against the pybullet SimBackend only (test_can_sim.py).
"""

from __future__ import annotations

import numpy as np

from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.messages import ImuState, ModuleCommand, RobotCommand, RobotState, SeaCommand
from crawler_msgs_py.names import ALL_JOINTS, MODULE_ACTUATORS, SEA_MOTORS

_INDEX = {name: i for i, name in enumerate(ALL_JOINTS)}
_MODULE = np.array([_INDEX[n] for n in MODULE_ACTUATORS])
_SEA = np.array([_INDEX[n] for n in SEA_MOTORS])

#: The command the rig tests send: every module actuator at 2 rad/s with 0.1 Nm feed-forward.
MOVE = RobotCommand(
    ModuleCommand(
        velocity=np.full(len(MODULE_ACTUATORS), 2.0), effort=np.full(len(MODULE_ACTUATORS), 0.1)
    ),
    SeaCommand(effort=np.array([0.3, -0.2])),
)
HELD = MOVE.hold()  # zero speed, feed-forward and SEA torques kept
TORQUES = np.r_[MOVE.module.effort, MOVE.sea.effort]


def same_command(a: RobotCommand, b: RobotCommand) -> bool:
    """Exactly the same velocities and torques."""
    return all(
        np.array_equal(getattr(x, attr), getattr(y, attr))
        for x, y in ((a.module, b.module), (a.sea, b.sea))
        for attr in ("velocity", "effort")
    )


class EchoPlant(Backend):
    """Positions integrate commanded velocities; efforts echo commanded torques."""

    simulated = True

    def __init__(self) -> None:
        self.t = 0.0
        self.position = np.zeros(len(ALL_JOINTS))
        self.velocity = np.zeros(len(ALL_JOINTS))
        self.effort = np.zeros(len(ALL_JOINTS))
        self.commands: list[tuple[float, RobotCommand]] = []
        self.started = self.stopped = False

    def start(self) -> None:
        self.started = True

    def stop(self) -> None:
        self.stopped = True

    def now_s(self) -> float:
        return self.t

    def write(self, command: RobotCommand) -> None:
        self.commands.append((self.t, command))
        self.velocity[:] = 0.0
        self.velocity[_MODULE] = command.module.velocity
        self.effort[:] = 0.0
        self.effort[_MODULE] = command.module.effort
        self.effort[_SEA] = command.sea.effort

    def advance(self, dt_s: float) -> None:
        self.position += self.velocity * dt_s
        self.t += dt_s

    def read(self) -> BackendSample:
        imu = ImuState(self.t, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.array([0, 0, 9.81]))
        return BackendSample(RobotState(self.t, self.position, self.velocity, self.effort), imu=imu)


class Rig:
    """Host CanBackend + FirmwareEmulator over an EchoPlant on a private virtual channel, plus a
    spy bus that sees every frame. ``run`` advances host, boards and plant in lockstep."""

    def __init__(self, params: dict | None = None, **emulator_kwargs) -> None:
        import uuid

        import can

        from crawler_hw_bridge.backend import CanBackend
        from crawler_hw_bridge.codec import Codec
        from crawler_hw_bridge.config import CanConfig
        from crawler_hw_bridge.emulator import FirmwareEmulator

        self.plant = EchoPlant()
        self.plant.start()
        # not ending in digits: python-can's BLF writer takes a trailing number for the channel
        self.channel = f"can-{uuid.uuid4().hex}-test"
        self.emulator = FirmwareEmulator(self.plant, self.channel, **emulator_kwargs)
        self.emulator.start()
        self.spy = can.Bus(interface="virtual", channel=self.channel, preserve_timestamps=True)
        self.spy_codec = Codec.from_file()
        self.frames: list = []  # (timestamp, Decoded | None, can.Message)
        config = CanConfig.from_params(
            {"interface": "virtual", "channel": self.channel, **(params or {})}
        )
        self.backend = CanBackend(
            config, open_bus=self.emulator.host_bus_opener(), clock=self.plant.now_s
        )
        self.backend.start()
        self.command = RobotCommand.zero()

    def run(self, seconds: float, dt: float = 0.005, host: bool = True) -> None:
        """``host=False``: the host is silent (not serviced) while boards and plant go on."""
        for _ in range(round(seconds / dt)):
            if host:
                self.backend.write(self.command)
                self.backend.advance(dt)
            self.emulator.step(dt)
            if host:
                self.backend.poll()
            self._spy()

    def _spy(self) -> None:
        while (msg := self.spy.recv(timeout=0.0)) is not None:
            decoded = self.spy_codec.decode(msg.arbitration_id, msg.data)
            self.frames.append((msg.timestamp, decoded, msg))

    def seen(self, board: str, kind: str, since: float = -1.0) -> list:
        """Decoded values of ``board``'s ``kind`` frames seen on the bus after ``since``."""
        self._spy()
        return [
            (t, d.values)
            for t, d, _ in self.frames
            if d is not None and d.board == board and d.kind == kind and t > since
        ]

    def states(self) -> dict:
        return {name: b.state for name, b in self.emulator.boards.items()}

    def diag(self, suffix: str) -> Diagnostic:
        """The host's diagnostic whose name ends with ``suffix``."""
        return next(d for d in self.backend.diagnostics() if d.name.endswith(suffix))

    def plant_velocity(self, joint: str) -> float:
        """The velocity the plant was last commanded for a module actuator."""
        return self.plant.commands[-1][1].module.velocity[MODULE_ACTUATORS.index(joint)]

    def torques_since(self, t0: float) -> np.ndarray:
        """Every torque (module feed-forward and SEA) the plant got after ``t0``, one row each."""
        return np.array(
            [np.r_[c.module.effort, c.sea.effort] for t, c in self.plant.commands if t > t0]
        )

    def close(self) -> None:
        self.backend.stop()
        self.emulator.stop()
        self.spy.shutdown()
