"""The bus layer: one CAN bus behind an injected opener, with fault detection and recovery.

The bus object itself comes from a factory (``can.Bus(interface=..., channel=..., bitrate=...)``
on the robot, a ``virtual`` bus or a test double elsewhere), so nothing here knows a channel
name. :class:`CanBus` never blocks longer than ``tx_timeout_s`` per frame and never raises on a
bus fault once open; it detects

- bus-off: ``bus.state == BusState.ERROR``, or ``error_threshold`` send/receive failures in a
  row;
- a bus-off *report*: an error frame of class BUSOFF. One frame proves nothing (anyone on a
  virtual bus, or a faulty driver, can produce it), so the bus stays open and reports
  BUS_OFF_REPORTED (the backend holds the robot meanwhile) until the report is confirmed — the
  interface's state says ERROR, or sends/receives fail ``error_threshold`` times: bus-off — or
  refuted: the interface reports another state, or a data frame arrives (a bus-off controller
  receives nothing): ACTIVE again, the refuted report counted;
- error-passive: an error frame with the controller's RX/TX-passive flags, or
  ``bus.state == BusState.PASSIVE`` (cleared by an error-active/restarted frame, a state
  report back to ACTIVE, or ``passive_clear_s`` without error frames),

and recovers from bus-off by shutting the bus down and re-opening it with exponential back-off
(``backoff_initial_s`` doubling up to ``backoff_max_s``; reset after ``backoff_max_s`` of
healthy operation). Every frame sent or received can be handed to ``can.Listener`` s, e.g. a
``can.Logger`` writing .asc/.blf.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import can

from crawler_hw_bridge.errors import CanInitError, translate

_LOG = logging.getLogger("crawler_hw_bridge.bus")

# Linux SocketCAN error-frame classes (linux/can/error.h), carried in the arbitration id.
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_BUSERROR = 0x080
CAN_ERR_RESTARTED = 0x100
# data[1] flags of a CAN_ERR_CRTL frame.
CAN_ERR_CRTL_RX_PASSIVE = 0x10
CAN_ERR_CRTL_TX_PASSIVE = 0x20
CAN_ERR_CRTL_ACTIVE = 0x40


class BusHealth(StrEnum):
    ACTIVE = "ACTIVE"
    ERROR_PASSIVE = "ERROR_PASSIVE"
    BUS_OFF_REPORTED = "BUS_OFF_REPORTED"  # an error frame said bus-off; open, not yet confirmed
    BUS_OFF = "BUS_OFF"  # closed, waiting for the next re-open attempt
    CLOSED = "CLOSED"  # not opened yet, or closed by the user


@dataclass
class BusStats:
    """Monotonic counters of one :class:`CanBus`."""

    tx: int = 0
    rx: int = 0
    tx_failed: int = 0  # send raised
    tx_dropped: int = 0  # not attempted: bus off
    rx_failed: int = 0
    error_frames: int = 0
    bus_off_reports: int = 0  # BUSOFF error frames
    bus_off_refuted: int = 0  # ... that the interface state or arriving frames contradicted
    bus_off_events: int = 0
    error_passive_events: int = 0
    reopen_attempts: int = 0
    reopens: int = 0


def bus_opener(
    interface: str, channel: str, bitrate: int, **kwargs: Any
) -> Callable[[], can.BusABC]:
    """A factory for ``can.Bus(interface=..., channel=..., bitrate=..., **kwargs)``."""

    def open_bus() -> can.BusABC:
        return can.Bus(interface=interface, channel=channel, bitrate=bitrate, **kwargs)

    return open_bus


def _state_is_reported(bus: can.BusABC) -> bool:
    """True if the interface implements ``state`` (BusABC's default always says ACTIVE)."""
    return type(bus).state is not can.BusABC.state


class CanBus:
    """A self-healing CAN bus (see the module docstring).

    Args:
        open_bus: returns a new, open ``can.BusABC`` (called at :meth:`open` and on recovery).
        clock: monotonic time source, s (the backend's clock; sim time under emulation).
        tx_timeout_s: longest a single send may block.
        error_threshold: consecutive send/receive failures that count as bus-off.
        backoff_initial_s, backoff_max_s: re-open back-off, s.
        passive_clear_s: error-passive is cleared after this long without error frames, s.
        listeners: receive every frame sent (``is_rx=False``) and received, incl. error frames.
    """

    def __init__(
        self,
        open_bus: Callable[[], can.BusABC],
        clock: Callable[[], float],
        *,
        tx_timeout_s: float = 0.002,
        error_threshold: int = 3,
        backoff_initial_s: float = 0.1,
        backoff_max_s: float = 2.0,
        passive_clear_s: float = 1.0,
        listeners: Iterable[can.Listener] = (),
    ):
        if not 0 < backoff_initial_s <= backoff_max_s:
            raise ValueError("need 0 < backoff_initial_s <= backoff_max_s")
        if error_threshold < 1:
            raise ValueError("error_threshold must be >= 1")
        self._open_bus = open_bus
        self._clock = clock
        self.tx_timeout_s = tx_timeout_s
        self.error_threshold = error_threshold
        self.backoff_initial_s = backoff_initial_s
        self.backoff_max_s = backoff_max_s
        self.passive_clear_s = passive_clear_s
        self.listeners = list(listeners)
        self.stats = BusStats()
        self.health = BusHealth.CLOSED
        self.last_error = ""
        self._bus: can.BusABC | None = None
        self._consecutive_failures = 0
        self._backoff_s = backoff_initial_s
        self._next_reopen_s = 0.0
        self._opened_at_s = 0.0
        self._last_error_frame_s = -1e9
        self.last_refuted_s = -1e9  # when a bus-off report was last refuted

    @property
    def is_open(self) -> bool:
        return self._bus is not None

    @property
    def backoff_s(self) -> float:
        """The wait before the next re-open attempt after a failure, s."""
        return self._backoff_s

    @property
    def next_reopen_s(self) -> float:
        return self._next_reopen_s

    def open(self) -> None:
        """Open the bus for the first time.

        Raises:
            CanInitError: the interface could not be opened (with python-can's reason).
        """
        try:
            self._bus = self._open_bus()
        except Exception as exc:  # python-can raises CanError subclasses, OSError or ValueError
            raise CanInitError(f"cannot open CAN bus: {translate(exc)}") from exc
        self._opened_at_s = self._clock()
        self.health = BusHealth.ACTIVE
        self._consecutive_failures = 0

    def close(self) -> None:
        """Shut the bus down and stop the listeners (idempotent)."""
        self._shutdown_bus()
        self.health = BusHealth.CLOSED
        for listener in self.listeners:
            try:
                listener.stop()
            except Exception as exc:  # a full disk must not prevent a clean stop
                _LOG.warning("CAN log listener failed to stop: %s", exc)
        self.listeners = []

    def _shutdown_bus(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # already broken; nothing else to do
                _LOG.debug("bus shutdown raised %s", exc)

    def _log(self, msg: can.Message) -> None:
        for listener in self.listeners:
            listener.on_message_received(msg)

    # --- fault handling -----------------------------------------------------------------------

    def _failure(self, what: str, exc: BaseException) -> None:
        self.last_error = f"{what}: {translate(exc)}"
        self._consecutive_failures += 1
        if self._consecutive_failures >= self.error_threshold:
            n = self._consecutive_failures
            self._enter_bus_off(f"{n} consecutive failures, last {self.last_error}")

    def _enter_bus_off(self, reason: str) -> None:
        if self.health is BusHealth.BUS_OFF:
            return
        now = self._clock()
        self.stats.bus_off_events += 1
        self.last_error = reason
        if now - self._opened_at_s >= self.backoff_max_s:
            self._backoff_s = self.backoff_initial_s  # it had been healthy: start over
        self._next_reopen_s = now + self._backoff_s
        _LOG.error("CAN bus-off (%s); re-opening in %.3f s", reason, self._backoff_s)
        self._shutdown_bus()
        self.health = BusHealth.BUS_OFF

    def _set_passive(self, passive: bool, reason: str) -> None:
        if passive and self.health is BusHealth.ACTIVE:
            self.stats.error_passive_events += 1
            self.last_error = reason
            self.health = BusHealth.ERROR_PASSIVE
            _LOG.warning("CAN error-passive (%s)", reason)
        elif not passive and self.health is BusHealth.ERROR_PASSIVE:
            self.health = BusHealth.ACTIVE
            _LOG.info("CAN error-active again (%s)", reason)

    def _error_frame(self, msg: can.Message) -> None:
        self.stats.error_frames += 1
        self._last_error_frame_s = self._clock()
        cls = msg.arbitration_id
        flags = msg.data[1] if len(msg.data) > 1 else 0
        if cls & CAN_ERR_BUSOFF:
            self._report_bus_off(f"error frame: bus-off (class 0x{cls:03x})")
        elif cls & CAN_ERR_RESTARTED or (cls & CAN_ERR_CRTL and flags & CAN_ERR_CRTL_ACTIVE):
            self._set_passive(False, "controller restarted / error-active")
        elif cls & CAN_ERR_CRTL and flags & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE):
            self._set_passive(True, f"error frame: controller error-passive (0x{flags:02x})")

    def _report_bus_off(self, reason: str) -> None:
        self.stats.bus_off_reports += 1
        if self.health not in (BusHealth.ACTIVE, BusHealth.ERROR_PASSIVE):
            return
        self.last_error = reason
        self.health = BusHealth.BUS_OFF_REPORTED
        _LOG.error("CAN %s: holding until confirmed or refuted", reason)

    def _refute(self, reason: str, passive: bool = False) -> None:
        self.stats.bus_off_refuted += 1
        self.last_refuted_s = self._clock()
        self.health = BusHealth.ERROR_PASSIVE if passive else BusHealth.ACTIVE
        self.last_error = f"bus-off report refuted: {reason}"
        _LOG.warning("CAN %s", self.last_error)

    def service(self) -> None:
        """Poll the interface state and re-open a bus-off bus when its back-off has passed."""
        now = self._clock()
        if self.health is BusHealth.BUS_OFF:
            if now >= self._next_reopen_s:
                self._reopen(now)
            return
        if self._bus is None:
            return
        if _state_is_reported(self._bus):
            self._poll_state()
        elif (
            self.health is BusHealth.ERROR_PASSIVE
            and now - self._last_error_frame_s >= self.passive_clear_s
        ):
            self._set_passive(False, f"no error frames for {self.passive_clear_s} s")

    def _poll_state(self) -> None:
        try:
            state = self._bus.state
        except Exception as exc:  # an interface that cannot report its state is not fatal
            self._failure("state", exc)
            return
        if state is can.BusState.ERROR:
            self._enter_bus_off("interface reports BusState.ERROR")
        elif self.health is BusHealth.BUS_OFF_REPORTED:
            self._refute(f"interface reports {state.name}", state is can.BusState.PASSIVE)
        else:
            self._set_passive(state is can.BusState.PASSIVE, f"interface reports {state.name}")

    def _reopen(self, now: float) -> None:
        self.stats.reopen_attempts += 1
        try:
            self._bus = self._open_bus()
        except Exception as exc:
            self.last_error = f"re-open: {translate(exc)}"
            self._backoff_s = min(2 * self._backoff_s, self.backoff_max_s)
            self._next_reopen_s = now + self._backoff_s
            _LOG.warning("CAN re-open failed (%s); next attempt in %.3f s", exc, self._backoff_s)
            return
        self.stats.reopens += 1
        self._opened_at_s = now
        self._consecutive_failures = 0
        self._backoff_s = min(2 * self._backoff_s, self.backoff_max_s)
        self.health = BusHealth.ACTIVE
        _LOG.warning("CAN bus re-opened (attempt %d)", self.stats.reopen_attempts)

    # --- traffic ------------------------------------------------------------------------------

    def send(self, arbitration_id: int, data: bytes, timestamp: float = 0.0) -> bool:
        """Send one 11-bit data frame. False (counted) if the bus is off or the send failed."""
        if self._bus is None:
            self.stats.tx_dropped += 1
            return False
        msg = can.Message(
            timestamp=timestamp,
            arbitration_id=arbitration_id,
            data=data,
            is_extended_id=False,
            is_rx=False,
        )
        try:
            self._bus.send(msg, timeout=self.tx_timeout_s)
        except Exception as exc:  # CanError, OSError: counted and handled, never raised
            self.stats.tx_failed += 1
            self._failure("send", exc)
            return False
        self._consecutive_failures = 0
        self.stats.tx += 1
        if self.listeners:
            self._log(msg)
        return True

    def receive(self, max_frames: int = 10_000) -> list[can.Message]:
        """Every data frame waiting (non-blocking), oldest first; error frames are consumed here."""
        frames: list[can.Message] = []
        while self._bus is not None and len(frames) < max_frames:
            try:
                msg = self._bus.recv(timeout=0.0)
            except Exception as exc:
                self.stats.rx_failed += 1
                self._failure("receive", exc)
                break
            if msg is None:
                break
            self._consecutive_failures = 0
            if self.listeners:
                self._log(msg)
            if msg.is_error_frame:
                self._error_frame(msg)
                continue
            if self.health is BusHealth.BUS_OFF_REPORTED:
                self._refute("a data frame arrived")
            self.stats.rx += 1
            frames.append(msg)
        if (
            self.health is BusHealth.BUS_OFF_REPORTED
            and self._bus is not None
            and _state_is_reported(self._bus)
        ):
            self._poll_state()  # confirm or refute at once, before anything is sent
        return frames
