"""The host's end of the emulated CAN bus: python-can's ``virtual`` bus that goes bus-off on
request, as a SocketCAN controller does."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can

from crawler_hw_bridge.bus import CAN_ERR_BUSOFF


@dataclass
class BusOff:
    """An injected bus-off: active while ``clock()`` (s) is before ``until_s``."""

    until_s: float = -math.inf
    clock: Callable[[], float] = field(default=lambda: 0.0)

    def active(self) -> bool:
        """True while the bus is off."""
        return self.clock() < self.until_s


class InjectedFaultBus(can.BusABC):
    """The host's side of the emulated bus: a virtual bus that goes bus-off on request.

    While bus-off it reports ``BusState.ERROR``, delivers one BUSOFF error frame and then fails
    every send and receive with ``can.CanOperationError``, as a SocketCAN controller does.
    """

    def __init__(self, channel: str, bus_off: BusOff, **kwargs: Any):
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"emulated {channel}"
        self._inner = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
        self._bus_off = bus_off
        self._reported = False

    @property
    def state(self) -> can.BusState:
        return can.BusState.ERROR if self._bus_off.active() else can.BusState.ACTIVE

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._bus_off.active():
            raise can.CanOperationError("bus-off (injected)")
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._bus_off.active():
            if not self._reported:
                self._reported = True
                err = can.Message(
                    arbitration_id=CAN_ERR_BUSOFF,
                    is_error_frame=True,
                    dlc=8,
                    data=bytes(8),
                    is_extended_id=False,
                )
                return err, False
            raise can.CanOperationError("bus-off (injected)")
        self._reported = False
        return self._inner.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()
