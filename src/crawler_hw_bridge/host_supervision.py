"""How the host follows each board from what it receives (pure: no bus, no clock): its state,
fault reports and configuration acknowledgements from the frames it accepts; stale after
``rx_timeout_s`` of silence; held while a protected stream of it is invalid; *lost* when it
faults, goes stale or leaves ENABLED/HOLD unasked (the safety rules of
`crawler_hw_bridge.backend`).
"""

from __future__ import annotations

import logging

from crawler_hw_bridge.codec import HOST, Codec, Decoded
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.e2e import ACCEPTED
from crawler_hw_bridge.enums import ENABLED_STATES, BoardState, ConfigKey, Fault
from crawler_hw_bridge.host_rx import Feedback
from crawler_hw_bridge.host_status import PROTOCOL_WARN_HOLD_S, BoardLink

_LOG = logging.getLogger("crawler_hw_bridge")


class BoardSupervisor:
    """Updates the host's :class:`BoardLink` of a board from its frames and their silence.

    Args:
        codec: the protocol.
        feedback: the E2E check of the boards' frames and the store of their measurements.
        config: ``rx_timeout_s`` and the board parameters whose acknowledgement is checked.
    """

    def __init__(self, codec: Codec, feedback: Feedback, config: CanConfig):
        self._codec = codec
        self._feedback = feedback
        self._config = config

    def on_frame(self, link: BoardLink, decoded: Decoded, now: float, leave_expected: bool) -> bool:
        """Take in a decoded frame of ``link``'s board at ``now``, s. ``leave_expected``: the
        host is not enabling (e-stop latched, not armed, or stopped), so a board leaving
        ENABLED/HOLD is not lost. Returns False if the frame failed the E2E check (ignored)."""
        if HOST in self._codec.message(decoded.board, decoded.kind).senders:
            return True  # another host's command frame: not ours to interpret
        status = self._feedback.check(decoded, now)
        if status is not None and status not in ACCEPTED:
            if now - link.last_e2e_log_s >= PROTOCOL_WARN_HOLD_S:
                link.last_e2e_log_s = now
                _LOG.error("board %s: %s frame %s: ignored", link.name, decoded.kind, status)
            return False
        link.last_rx_s = now
        kind, values = decoded.kind, decoded.values
        if kind == "Heartbeat":
            _on_state(link, BoardState(values["State"]), Fault(values["Fault"]), leave_expected)
            link.rx_errors_reported = int(values["RxErrors"])
        elif kind == "FaultReport":
            link.fault_reports += 1
            link.last_fault_report = (
                f"{values['Code']} on {values['Source']} after {values['Age']:.3f} s"
            )
            _LOG.error("board %s fault: %s", link.name, link.last_fault_report)
            _on_state(link, BoardState.FAULT, Fault(values["Code"]), leave_expected)
        elif kind == "ConfigAck":
            key = ConfigKey(values["Key"])
            if abs(float(values["Value"]) - self._config.board_timeout_s(key)) <= 0.0015:
                link.config_acked.add(key)
            else:
                _LOG.error(
                    "board %s applied %s = %s s, not %s s",
                    link.name,
                    key,
                    values["Value"],
                    self._config.board_timeout_s(key),
                )
        else:
            self._feedback.store(decoded)
        return True

    def supervise(self, link: BoardLink, now: float, armed: bool, bus_healthy: bool) -> None:
        """Mark ``link``'s board stale after ``rx_timeout_s`` of silence (lost if it was enabled
        while ``armed``) and held while a protected stream of it is invalid (logged only while
        ``bus_healthy``: a bus fault is logged as such)."""
        rx_timeout_s = self._config.rx_timeout_s
        stale = now - link.last_rx_s > rx_timeout_s
        if stale and not link.stale:
            link.stale_events += 1
            _LOG.error(
                "board %s stale: no frame for %.3f s (> %.3f s); sent the hold",
                link.name,
                now - link.last_rx_s,
                rx_timeout_s,
            )
            if link.state in ENABLED_STATES and armed:
                _lose(link, f"stale for more than {rx_timeout_s} s")
            link.state = None  # unknown until its next heartbeat: never act on an old one
        elif not stale and link.stale and link.stale_events:
            _LOG.warning("board %s heard again", link.name)
        link.stale = stale
        invalid = self._feedback.e2e.reasons(link.name, now)
        if invalid and not link.e2e_hold and not stale:
            link.e2e_holds += 1
            if bus_healthy:
                _LOG.error("board %s: frames invalid %s: sent the hold", link.name, invalid)
        elif not invalid and link.e2e_hold and link.e2e_holds:
            _LOG.warning("board %s: frames valid again", link.name)
        link.e2e_hold, link.e2e_reasons = bool(invalid), invalid


def _on_state(link: BoardLink, state: BoardState, fault: Fault, leave_expected: bool) -> None:
    old = link.state
    link.state, link.fault = state, fault
    if state is old:
        return
    _LOG.info("board %s: %s -> %s (%s)", link.name, old, state, fault)
    if state is BoardState.BOOT:
        link.config_acked.clear()
    if state is BoardState.HOLD:
        _LOG.error("board %s in HOLD: its command frames failed the E2E check", link.name)
    if state is BoardState.FAULT:
        _lose(link, f"FAULT {fault}")
    elif old in ENABLED_STATES and state not in ENABLED_STATES and not leave_expected:
        _lose(link, f"left {old}: {state}")


def _lose(link: BoardLink, reason: str) -> None:
    if not link.lost:
        link.lost, link.lost_reason = True, reason
        _LOG.error("board %s lost (%s): sent the hold until re-enabled", link.name, reason)
