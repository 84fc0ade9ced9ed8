"""What the host sends and when: the host heartbeat and the boards' setpoint frames at their DBC
cycle times, the e-stop frame once per e-stop cycle while it is due, each board's configuration
and state requests at most every REQUEST_INTERVAL_S. Every frame is encoded by the codec; a
clamp to the DBC range is logged the first time and counted. Which command and which e-stop
action are due is the caller's (the safety rules of `crawler_hw_bridge.backend`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

from crawler_hw_bridge.bus import CanBus
from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.enums import ENABLED_STATES, BoardState, ConfigKey, EStopAction, Request
from crawler_hw_bridge.host_status import BoardLink, SafetyFlags
from crawler_hw_bridge.wiring import BOARDS, command_signals
from crawler_msgs_py.messages import RobotCommand
from crawler_msgs_py.names import MODULE_ACTUATORS, SEA_MOTORS

_LOG = logging.getLogger("crawler_hw_bridge")
#: Shortest interval between two state/config requests to one board (until it answers), s.
REQUEST_INTERVAL_S = 0.02


class HostTx:
    """The host's frames, sent on the bus given to :meth:`start`.

    Args:
        codec: the protocol.
        config: the board parameters sent as configuration.
        clock: monotonic time source, s (when a clamp happened).
        log_clock: time stamps of the frames sent.
    """

    def __init__(
        self,
        codec: Codec,
        config: CanConfig,
        clock: Callable[[], float],
        log_clock: Callable[[], float],
    ):
        self._codec = codec
        self._config = config
        self._clock = clock
        self._log_clock = log_clock
        self._bus: CanBus | None = None
        self._commands = {b: command_signals(b) for b in BOARDS}
        self._cmd_index = {n: i for i, n in enumerate(MODULE_ACTUATORS)}
        self._sea_index = {n: i for i, n in enumerate(SEA_MOTORS)}
        self._next_tx: dict[tuple[str, str], float] = {}
        self._period = {(b, k): p for b, k, p in codec.cyclic(HOST)}
        self._estop_period_s = codec.message(HOST, "EStop").cycle_time / 1000.0
        self.next_estop_s = -math.inf  # -inf: the next e-stop frame goes out at once
        self._hb_counter = 0
        self.clamps: dict[tuple[str, str], int] = {}  # (message, signal) -> times clamped
        self.last_clamp_s = -math.inf

    def start(self, bus: CanBus, now: float) -> None:
        """Send on ``bus`` (open); every cyclic frame is due at ``now``, s."""
        self._bus = bus
        self._next_tx = dict.fromkeys(self._period, now)

    def send(self, board: str, kind: str, values: Mapping[str, Any]) -> None:
        """Encode and send ``board``'s ``kind`` frame (see `Codec.encode`)."""
        encoded = self._codec.encode(board, kind, values)
        for clamp in encoded.clamps:
            key = (clamp.message, clamp.signal)
            if key not in self.clamps:
                _LOG.warning(
                    "clamped %s.%s: %s -> %s (DBC range)", *key, clamp.requested, clamp.applied
                )
            self.clamps[key] = self.clamps.get(key, 0) + 1
            self.last_clamp_s = self._clock()
        self._bus.send(encoded.arbitration_id, encoded.data, self._log_clock())

    def send_e_stop(self, action: EStopAction, now: float) -> None:
        """Send the e-stop frame with ``action`` if its cycle is due at ``now``, s."""
        if now >= self.next_estop_s:
            self.send(HOST, "EStop", {"Active": action})
            self.next_estop_s = now + self._estop_period_s

    def send_cyclic(self, now: float, command: Callable[[], RobotCommand]) -> None:
        """Send every cyclic frame due at ``now``, s: the host heartbeat, and the boards'
        setpoints from ``command()`` (asked per frame: a failed send can change what is safe)."""
        for key, due in self._next_tx.items():
            if now + 1e-9 < due:
                continue
            period = self._period[key]
            self._next_tx[key] = due + period if now - due < period else now + period
            board, kind = key
            if board == HOST:
                self._hb_counter = (self._hb_counter + 1) % 256
                self.send(HOST, "Heartbeat", {"Counter": self._hb_counter})
            else:
                self.send(board, kind, self._setpoints(board, kind, command()))

    def _setpoints(self, board: str, kind: str, command: RobotCommand) -> dict[str, float]:
        """The signal values of ``board``'s ``kind`` frame from ``command``."""
        values = {}
        for signal, joint, attr in self._commands[board][kind]:
            if joint in self._sea_index:
                values[signal] = float(command.sea.effort[self._sea_index[joint]])
            else:
                values[signal] = float(getattr(command.module, attr)[self._cmd_index[joint]])
        return values

    def request(self, link: BoardLink, now: float, flags: SafetyFlags) -> None:
        """State requests and configuration, at most once per REQUEST_INTERVAL_S per board."""
        if link.stale or link.state is None or now < link.next_request_s:
            return
        period = REQUEST_INTERVAL_S
        missing = [k for k in ConfigKey if k not in link.config_acked]
        if missing:
            for key in missing:
                value = self._config.board_timeout_s(key)
                self.send(link.name, "ConfigSet", {"Key": key, "Value": value})
            link.next_request_s = now + period
            return
        enabling = flags.armed and not flags.e_stop_latched and not link.lost
        request = None
        if flags.released:  # the explicit release, repeated until enabled/FAULT boards leave
            if link.release_pending or link.state in (*ENABLED_STATES, BoardState.FAULT):
                request = Request.IDLE
                link.release_pending = False
        elif enabling and link.state in (BoardState.READY, BoardState.FAULT):
            request = Request.ENABLE  # FAULT (after a re-enable): clears the latch, from the hold
        if request is not None:
            self.send(link.name, "SetState", {"Request": request})
            link.next_request_s = now + period
