"""``EmulatedCanBackend``: the whole CAN path in one process, on a private ``virtual`` channel.

The host side is an unmodified :class:`CanBackend`; the boards are the
:class:`~crawler_hw_bridge.emulator.FirmwareEmulator`, which actuates a plant Backend (the
pybullet SimBackend by default). Everything the controllers see went through the DBC: commands
are clamped and quantised, measurements are encoder counts and current readings at the DBC
cycle times, faults and watchdogs are the firmware's. Only the ground truth (pose, contacts) is
taken from the plant directly, as the sim bridge does.

:meth:`advance` exchanges frames at least once per shortest DBC cycle time: the host services
the bus, the boards step the plant, the host receives the feedback.
"""

from __future__ import annotations

import logging
import math
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

from crawler_hw_bridge.backend import CanBackend
from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.emulator import FirmwareEmulator
from crawler_hw_bridge.wiring import BOARDS
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.messages import RobotCommand

_LOG = logging.getLogger("crawler_hw_bridge")


class EmulatedCanBackend(Backend):
    """A CanBackend talking to emulated boards that drive ``plant``.

    Args:
        plant: the Backend the boards actuate (the pybullet SimBackend in the ``can-emulated``
            plugin).
        config: CAN parameters (interface/channel are replaced by a private virtual channel).
        emulator: keyword arguments of :class:`FirmwareEmulator` (boot_time_s, seed, ...).
        bench_time_s: at :meth:`start` the boards power up, are configured and (with
            ``auto_enable``) enabled during this much protocol time while the plant is held —
            the robot is switched on before it is let go in the pipe. Protocol time is plant
            time minus ``bench_time_s`` during it, plant time afterwards.
    """

    simulated = True

    def __init__(
        self,
        plant: Backend,
        *,
        config: CanConfig | None = None,
        emulator: Mapping[str, Any] | None = None,
        bench_time_s: float = 0.5,
    ):
        self.plant = plant
        self.bench_time_s = float(bench_time_s)
        self._offset_s = 0.0
        # not ending in digits: python-can's BLF writer takes a trailing number for the channel
        channel = f"omnicrawler-{uuid.uuid4().hex[:12]}-emulated"
        cfg = replace(config or CanConfig.from_params({}), interface="virtual", channel=channel)
        node_ids = dict(zip(BOARDS, cfg.node_ids, strict=True))
        board_codec = Codec.from_file(None, node_ids)
        self.emulator = FirmwareEmulator(
            plant, channel, codec=board_codec, clock=self._now, **dict(emulator or {})
        )
        senders = (HOST, *board_codec.boards)
        self.exchange_period_s = min(p for s in senders for _, _, p in board_codec.cyclic(s))
        self.can = CanBackend(
            cfg,
            open_bus=self.emulator.host_bus_opener(),
            clock=self._now,
            log_clock=lambda: self._now() + self.bench_time_s,  # time since power-up
            codec=Codec.from_file(None, node_ids),
            spring_model=_spring_model(plant),
        )
        self._last: BackendSample | None = None

    def _now(self) -> float:
        return self.plant.now_s() + self._offset_s

    def start(self) -> None:
        """Start the plant, power the boards up on the bench, open the host's bus."""
        self.plant.start()
        self.can.write(self.initial_command())
        self._offset_s = -self.bench_time_s
        self.emulator.start()
        self.can.start()
        h = self.exchange_period_s
        steps = max(1, round(self.bench_time_s / h))
        for i in range(steps):
            self.can.advance(h)
            self.emulator.step(h, hold_plant=True)
            self.can.poll()
            self._offset_s = -self.bench_time_s + (i + 1) * self.bench_time_s / steps
        self._offset_s = 0.0
        if self.can.config.auto_enable and not self.can.armed:
            _LOG.warning(
                "emulated boards not enabled after %.3f s on the bench: %s",
                self.bench_time_s,
                {b.name: b.state for b in self.can.boards.values()},
            )

    def stop(self) -> None:
        """The host sends its e-stop, the boards act on it (they hold), then the bus and the
        plant are shut down."""
        self.can.stop()
        try:
            self.emulator.receive_pending()
        finally:
            self.emulator.stop()
            self.plant.stop()

    def now_s(self) -> float:
        return self.plant.now_s()

    def advance(self, dt_s: float) -> None:
        steps = max(1, math.ceil(dt_s / self.exchange_period_s - 1e-9))
        for _ in range(steps):
            self.can.advance(dt_s / steps)
            self.emulator.step(dt_s / steps)
            self.can.poll()

    def read(self) -> BackendSample:
        sample = self.can.read()
        truth = self.emulator.last_sample
        if truth is None:
            return sample
        return BackendSample(sample.state, sample.imu, truth.pose, truth.contacts)

    def write(self, command: RobotCommand) -> None:
        self.can.write(command)

    def initial_command(self) -> RobotCommand:
        """The plant's command before any other (the sim's SEAs holding their start preload);
        like every command it reaches the plant as CAN setpoints."""
        initial = getattr(self.plant, "initial_command", None)
        return initial() if callable(initial) else RobotCommand.zero()

    def diagnostics(self) -> list[Diagnostic]:
        return self.can.diagnostics() + self.plant.diagnostics()

    def set_e_stop(self, active: bool) -> None:
        self.can.set_e_stop(active)

    def set_enabled(self, enabled: bool) -> None:
        self.can.set_enabled(enabled)

    def robot_description(self) -> str | None:
        describe = getattr(self.plant, "robot_description", None)
        return describe() if callable(describe) else None


def _spring_model(
    plant: Backend,
) -> tuple[Sequence[float], Sequence[float], Sequence[float]] | None:
    """J1/J4 (stiffness Nm/rad, preload Nm, reference rad) of a SimBackend plant — the
    calibration a real robot would get on the bench; None for other plants."""
    setup = getattr(plant, "joint_setup", None)
    angles = getattr(plant, "in_pipe_angles_rad", None)
    if setup is None or angles is None:
        return None
    q0 = angles()
    ends = (0, len(setup) - 1)
    return (
        [setup[i].stiffness_nm_per_rad for i in ends],
        [setup[i].preload_nm for i in ends],
        [float(q0[i]) for i in ends],
    )
