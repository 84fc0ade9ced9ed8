"""Firmware emulator: the robot's CAN boards on python-can's ``virtual`` bus, backed by a plant.

Each board runs its firmware (`crawler_hw_bridge.firmware.EmulatedBoard`: state machine,
watchdogs, setpoints, feedback schedule). The :class:`FirmwareEmulator` is the bus loop: it
routes the host's frames to the boards, turns their outputs into a :class:`RobotCommand` for
the plant (any :class:`Backend`, normally the pybullet SimBackend), advances it, and sends the
plant's readings back as feedback frames at the DBC cycle times, quantised by the DBC scaling
(encoder counts, current resolution). The host's end of the bus is
`crawler_hw_bridge.fault_bus.InjectedFaultBus`.

Fault injection: :meth:`FirmwareEmulator.drop_board`, :meth:`delay_frames`,
:meth:`corrupt_payloads`, :meth:`flood`, :meth:`force_bus_off`, :meth:`fail_board`. Time is the
plant's time.
"""

from __future__ import annotations

import heapq
import math
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from itertools import count

import can
import numpy as np

from crawler_hw_bridge.codec import CMD_BITS, HOST, Codec
from crawler_hw_bridge.enums import Fault
from crawler_hw_bridge.fault_bus import BusOff, InjectedFaultBus
from crawler_hw_bridge.firmware import EmulatedBoard, Frame
from crawler_hw_bridge.wiring import torque_constants as robot_torque_constants
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import MODULE_ACTUATORS, SEA_MOTORS


@dataclass
class BoardFaults:
    """Fault injection state of one board."""

    dropped: bool = False
    delay_s: float = 0.0
    corrupt_probability: float = 0.0


@dataclass
class EmulatorStats:
    """Frame counters of the boards' side of the bus."""

    sent: int = 0
    corrupted: int = 0
    delayed: int = 0
    suppressed: int = 0  # frames a dropped board did not send
    flood: int = 0
    send_errors: int = 0


class FirmwareEmulator:
    """The robot's boards on the ``virtual`` channel ``channel``, driving ``plant``.

    Args:
        plant: the Backend the boards actuate and read (started by the caller).
        channel: private virtual channel name (unique per emulator).
        codec: the boards' protocol (default: the installed DBC).
        torque_constants: Nm/A per actuator group (default: robot.yaml).
        boot_time_s, heartbeat_timeout_s, setpoint_timeout_s: firmware defaults (the host
            may change the timeouts with ConfigSet).
        seed: seeds payload corruption and flooding.
        clock: the boards' time, s (default: the plant's time).
    """

    def __init__(
        self,
        plant: Backend,
        channel: str,
        *,
        codec: Codec | None = None,
        torque_constants: Mapping[str, float] | None = None,
        boot_time_s: float = 0.05,
        heartbeat_timeout_s: float = 0.3,
        setpoint_timeout_s: float = 0.1,
        seed: int = 0,
        clock: Callable[[], float] | None = None,
    ):
        self.plant = plant
        self.channel = channel
        self.codec = codec if codec is not None else Codec.from_file()
        if torque_constants is None:
            torque_constants = robot_torque_constants()
        self._kt = dict(torque_constants)
        self._board_args = {
            "boot_time_s": boot_time_s,
            "heartbeat_timeout_s": heartbeat_timeout_s,
            "setpoint_timeout_s": setpoint_timeout_s,
        }
        self._rng = random.Random(seed)
        self.stats = EmulatorStats()
        self.faults = {b: BoardFaults() for b in self.codec.boards}
        self.boards: dict[str, EmulatedBoard] = {}
        self.last_sample: BackendSample | None = None
        self._by_node = {n: b for b, n in self.codec.node_ids.items()}
        self._bus: can.BusABC | None = None
        self._clock = clock if clock is not None else plant.now_s
        self._bus_off = BusOff(clock=self._clock)
        self._delayed: list[tuple[float, int, can.Message]] = []
        self._seq = count()
        self._flood_until_s = -math.inf
        self._flood_rate = 0.0
        self._flood_credit = 0.0
        self._known_ids = {
            self.codec.arbitration_id(b, k)
            for b in (HOST, *self.codec.boards)
            for k in self.codec.kinds(b)
        }

    def start(self) -> None:
        """Join the virtual channel and power the boards up (state BOOT) at plant time."""
        self._bus = can.Bus(interface="virtual", channel=self.channel, preserve_timestamps=True)
        now = self._clock()
        self.boards = {
            b: EmulatedBoard(b, self.codec, self._kt, now, **self._board_args)
            for b in self.codec.boards
        }

    def stop(self) -> None:
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def host_bus_opener(self) -> Callable[[], can.BusABC]:
        """Opens the host's end of this emulator's channel (subject to :meth:`force_bus_off`)."""
        return lambda: InjectedFaultBus(self.channel, self._bus_off)

    # --- fault injection ----------------------------------------------------------------------

    def drop_board(self, board: str, dropped: bool = True) -> None:
        """Disconnect ``board`` from the bus (it neither sends nor receives; its firmware and
        watchdogs keep running) or reconnect it."""
        self.faults[board].dropped = dropped

    def delay_frames(self, board: str, delay_s: float) -> None:
        """Deliver every frame ``board`` sends ``delay_s`` s late (0 = no delay)."""
        self.faults[board].delay_s = max(0.0, delay_s)

    def corrupt_payloads(self, board: str, probability: float) -> None:
        """Replace each frame ``board`` sends, with ``probability``, by 0–8 random bytes."""
        self.faults[board].corrupt_probability = min(max(probability, 0.0), 1.0)

    def flood(self, rate_fps: float, duration_s: float) -> None:
        """Send ``rate_fps`` frames/s of random payload on ids the DBC does not use, for
        ``duration_s`` s. (The virtual bus has no arbitration: this loads the receivers, it does
        not delay other frames as a real bus would.)"""
        self._flood_rate = rate_fps
        self._flood_until_s = self._clock() + duration_s

    def force_bus_off(self, duration_s: float) -> None:
        """Put the host's controller bus-off for ``duration_s`` s of plant time."""
        self._bus_off.until_s = self._clock() + duration_s

    def fail_board(self, board: str, fault: Fault) -> None:
        """A fault of ``board`` itself (e.g. OVERCURRENT): it enters FAULT and reports it; it
        releases its actuators unless ``fault`` is a watchdog code (`enums.HOLDING_FAULTS`)."""
        now = self._clock()
        self._send(board, [self.boards[board].fail(fault, now)], now)

    # --- the step -----------------------------------------------------------------------------

    def step(self, dt_s: float, hold_plant: bool = False) -> None:
        """Boards handle what the host sent, actuate the plant for ``dt_s``, send feedback.

        ``hold_plant``: the plant is not written or stepped (the robot held on the bench while
        the boards power up); the caller's clock advances by itself.
        """
        now = self._clock()
        for msg in self._receive():
            self._route(msg, now)
        for name, board in self.boards.items():
            self._send(name, board.tick(now), now)
        if not hold_plant:
            self.plant.write(self._plant_command())
            self.plant.advance(dt_s)
            self.last_sample = None
        now = self._clock()
        if self.last_sample is None:
            self.last_sample = self.plant.read()
        sample = self.last_sample
        for name, board in self.boards.items():
            self._send(name, board.due_frames(now, sample), now)
        self._release_delayed(now)
        self._flood_step(dt_s, now)

    def receive_pending(self) -> None:
        """Let the boards handle what is waiting on the bus without stepping the plant (e.g. the
        host's final e-stop frame)."""
        now = self._clock()
        for msg in self._receive():
            self._route(msg, now)

    def _receive(self) -> list[can.Message]:
        frames = []
        while self._bus is not None:
            msg = self._bus.recv(timeout=0.0)
            if msg is None:
                break
            frames.append(msg)
        return frames

    def _route(self, msg: can.Message, now: float) -> None:
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
            return
        node = msg.arbitration_id >> CMD_BITS
        targets = list(self.boards) if node == 0 else [self._by_node.get(node)]
        targets = [t for t in targets if t is not None and not self.faults[t].dropped]
        if not targets:
            return
        decoded = self.codec.decode(msg.arbitration_id, msg.data)
        for name in targets:
            board = self.boards[name]
            if decoded is None:
                board.rx_errors += 1
                continue
            self._send(name, board.receive(decoded, now), now)

    def _plant_command(self) -> RobotCommand:
        outputs: dict[str, dict[str, float]] = {}
        for board in self.boards.values():
            outputs.update(board.outputs())
        zero = {"velocity": 0.0, "effort": 0.0}
        module = ModuleCommand(
            velocity=np.array([outputs.get(j, zero)["velocity"] for j in MODULE_ACTUATORS]),
            effort=np.array([outputs.get(j, zero)["effort"] for j in MODULE_ACTUATORS]),
        )
        sea = SeaCommand(effort=np.array([outputs.get(j, zero)["effort"] for j in SEA_MOTORS]))
        return RobotCommand(module=module, sea=sea)

    def _send(self, board: str, frames: list[Frame], now: float) -> None:
        faults = self.faults[board]
        for kind, values in frames:
            if faults.dropped:
                self.stats.suppressed += 1
                continue
            encoded = self.codec.encode(board, kind, values)
            data = encoded.data
            if faults.corrupt_probability and self._rng.random() < faults.corrupt_probability:
                data = bytes(self._rng.getrandbits(8) for _ in range(self._rng.randint(0, 8)))
                self.stats.corrupted += 1
            msg = can.Message(
                timestamp=now,
                arbitration_id=encoded.arbitration_id,
                data=data,
                is_extended_id=False,
            )
            if faults.delay_s > 0.0:
                self.stats.delayed += 1
                heapq.heappush(self._delayed, (now + faults.delay_s, next(self._seq), msg))
            else:
                self._put(msg)

    def _release_delayed(self, now: float) -> None:
        while self._delayed and self._delayed[0][0] <= now + 1e-9:
            _, _, msg = heapq.heappop(self._delayed)
            msg.timestamp = now
            self._put(msg)

    def _flood_step(self, dt_s: float, now: float) -> None:
        if now >= self._flood_until_s:
            return
        self._flood_credit += self._flood_rate * dt_s
        while self._flood_credit >= 1.0:
            self._flood_credit -= 1.0
            arbitration_id = self._rng.randrange(0x800)
            while arbitration_id in self._known_ids:
                arbitration_id = self._rng.randrange(0x800)
            data = bytes(self._rng.getrandbits(8) for _ in range(8))
            self._put(
                can.Message(
                    timestamp=now, arbitration_id=arbitration_id, data=data, is_extended_id=False
                )
            )
            self.stats.flood += 1

    def _put(self, msg: can.Message) -> None:
        if self._bus is None:
            return
        try:
            self._bus.send(msg)
        except can.CanError:
            self.stats.send_errors += 1
            return
        self.stats.sent += 1
